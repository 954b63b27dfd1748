"""The command line's one error path: which exit code an error gets, and its one line.

Every subcommand's error ends as ``basket-throw <command>: error: <message>`` on stderr
and one of the exit codes of :data:`EXIT_CODES` (documented in ``basket-throw --help``
and docs/cli.md); the traceback is printed only with ``--debug``. An exception this table
does not know is a bug: Python prints its traceback and exits with 1.

Only the standard library is imported here (the project's error classes are matched by
name and module, so that classifying an error imports nothing heavy).
"""

from __future__ import annotations

import errno
from pathlib import Path

__all__ = [
    "BAD_FILE",
    "BAD_INPUT",
    "EXIT_CODES",
    "FAILED",
    "INTERRUPTED",
    "MISSING_EXTRA",
    "OUTPUT_BUSY",
    "OUTPUT_UNWRITABLE",
    "CommandError",
    "exit_code",
    "message",
]

FAILED = 1
BAD_INPUT = 2
BAD_FILE = 3
OUTPUT_UNWRITABLE = 4
MISSING_EXTRA = 5
OUTPUT_BUSY = 75  # baselines.outputs.LOCKED_EXIT_STATUS (EX_TEMPFAIL), a test checks
INTERRUPTED = 130

EXIT_CODES = {
    0: "done",
    FAILED: "the command ran and found failures (fuzz), or a bug (its traceback is printed)",
    BAD_INPUT: "bad input: a flag, a value or a combination the command refuses",
    BAD_FILE: "bad file: a file the command reads is missing, unreadable or malformed",
    OUTPUT_UNWRITABLE: "the output folder (--out) cannot be written (permissions, full disk)",
    MISSING_EXTRA: "an optional dependency is missing; the message names the extra to install",
    OUTPUT_BUSY: "the output folder is in use by another run (its lock is held)",
    INTERRUPTED: "interrupted (Ctrl-C)",
}
"""Exit code -> what it means."""

_BY_NAME = {
    ("baselines", "MissingExtraError"): MISSING_EXTRA,
    ("baselines", "OutputLockedError"): OUTPUT_BUSY,
    ("filelock", "Timeout"): OUTPUT_BUSY,
    ("synthesis", "LibraryFormatError"): BAD_FILE,
    ("baselines", "UntrustedAgentError"): BAD_INPUT,  # the remedy is a flag: --trust-agent
    ("synthesis", "NotFittedError"): BAD_INPUT,
}
"""Project (and filelock) errors by (top-level package, class name), along the MRO."""
_FILE_ERRORS = ("JSONDecodeError", "UnicodeDecodeError", "BadZipFile", "UnpicklingError")
_OUTPUT_ERRNOS = {errno.EROFS, errno.ENOSPC, errno.EDQUOT, errno.EACCES, errno.EPERM}


class CommandError(Exception):
    """An error a subcommand reports itself: its message and exit ``code``."""

    def __init__(self, message: str, code: int = BAD_INPUT) -> None:
        super().__init__(message)
        self.code = code


def _touches(exc: OSError, out: Path) -> bool:
    """Whether the OSError ``exc`` is about ``out``: the path itself, a path inside it or
    one of its parents (a folder that could not be made)."""
    for name in (exc.filename, exc.filename2):
        if name is None:
            continue
        path = Path(str(name)).resolve()
        if path == out or out in path.parents or path in out.parents:
            return True
    return False


def exit_code(exc: BaseException, outputs: tuple[Path, ...] = ()) -> int | None:
    """The exit code of :data:`EXIT_CODES` of the error ``exc``, or None for an error the
    table does not know (a bug). ``outputs``: the command's output paths (its ``--out``):
    an OSError about one of them is :data:`OUTPUT_UNWRITABLE`."""
    if isinstance(exc, CommandError):
        return exc.code
    if isinstance(exc, KeyboardInterrupt):
        return INTERRUPTED
    for cls in type(exc).__mro__:
        code = _BY_NAME.get((cls.__module__.partition(".")[0], cls.__name__))
        if code is not None:
            return code
    if isinstance(exc, ModuleNotFoundError):
        return None  # not an extra's module: a broken install, worth its traceback
    if isinstance(exc, OSError):
        resolved = tuple(Path(p).resolve() for p in outputs)
        if any(_touches(exc, out) for out in resolved) and (
            exc.errno in _OUTPUT_ERRNOS or isinstance(exc, (NotADirectoryError, FileExistsError))
        ):
            return OUTPUT_UNWRITABLE
        return BAD_FILE
    if any(cls.__name__ in _FILE_ERRORS for cls in type(exc).__mro__):
        return BAD_FILE
    if isinstance(exc, (ValueError, TypeError)):
        return BAD_INPUT
    return None


def message(exc: BaseException) -> str:
    """The one-line message of ``exc``: its text (an OSError's reason and file), newlines
    folded."""
    if isinstance(exc, KeyboardInterrupt):
        return "interrupted"
    if isinstance(exc, OSError) and exc.strerror:
        files = " -> ".join(str(f) for f in (exc.filename, exc.filename2) if f is not None)
        text = f"{exc.strerror}: {files}" if files else exc.strerror
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(text.split())
