"""Result files written safely: atomically, and by one run at a time per output folder.

- Atomic writes (:func:`atomic_path`, :func:`write_text`, :func:`write_bytes`,
  :func:`write_json`, :func:`save_figure`): the file is written under a
  temporary name in the same folder and moved into place with ``os.replace``, so a reader
  (or a run killed half-way) never sees half a file: it finds the old file or the new one.
- A lock on an output folder (:func:`output_lock`, :func:`run_locked`): ``<out>/.lock``,
  held with ``filelock`` (``flock`` on Linux and macOS) and holding the owner's pid, host
  and command. A second run on the same folder refuses (:class:`OutputLockedError`)
  instead of mixing its files with the first one's. The kernel drops the lock when its
  process dies (even by ``kill -9``), so a lock file left by a dead run is taken over,
  with a message. The lock file is removed on release.

Only the standard library and ``filelock`` (when a lock is taken) are imported here, so a
script can take its lock before it imports anything heavy.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import socket
import sys
import time
import uuid
from collections.abc import Callable, Iterator
from functools import partial
from pathlib import Path
from typing import Any

__all__ = [
    "LOCKED_EXIT_STATUS",
    "LOCK_NAME",
    "OutputLockedError",
    "atomic_path",
    "output_lock",
    "remove_temporaries",
    "run_locked",
    "save_figure",
    "sha256_file",
    "write_bytes",
    "write_json",
    "write_text",
]

LOCK_NAME = ".lock"
"""Name of the lock file in an output folder."""
LOCKED_EXIT_STATUS = 75
"""Exit status of a script whose output folder is locked by another run (EX_TEMPFAIL)."""


# ----------------------------------------------------------------------- atomic files
_TEMPORARY = re.compile(r"^\..*\.[0-9a-f]{12}\.tmp(\.[A-Za-z0-9]+)?$")
"""Names :func:`_temp_name` gives."""


def _temp_name(path: Path) -> Path:
    """A fresh hidden name beside ``path`` ending in the same suffix (writers that pick the
    format from the extension, such as matplotlib, imageio or ``np.savez``, still do)."""
    return path.with_name(f".{path.stem}.{uuid.uuid4().hex[:12]}.tmp{path.suffix}")


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path to write ``path``'s new content to; moved onto ``path`` when the
    block ends without an exception, removed otherwise. Creates the folder.

    Example::

        with atomic_path(out / "model.zip") as tmp:
            model.save(tmp)
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _temp_name(path)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def remove_temporaries(folder: str | Path) -> list[Path]:
    """Remove the temporary files in ``folder`` that writes cut short by a killed process
    left behind; return them. Call it only while holding the folder's lock."""
    found = [p for p in Path(folder).glob(".*.tmp*") if _TEMPORARY.match(p.name) and p.is_file()]
    for p in found:
        p.unlink(missing_ok=True)
    return found


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; return ``path``."""
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "xb") as handle:
        handle.write(data)
    return path


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (UTF-8, line endings as given); return ``path``.

    Raises:
        TypeError: if ``text`` is not a ``str`` (``path`` is left as it was).
    """
    if not isinstance(text, str):
        raise TypeError(f"text must be a str, got {type(text).__name__}")
    return write_bytes(path, text.encode("utf-8"))


def write_json(path: str | Path, value: Any, indent: int = 2) -> Path:
    """Write ``value`` as JSON (ending with a newline) to ``path`` atomically."""
    return write_text(path, json.dumps(value, indent=indent) + "\n")


def save_figure(fig: Any, path: str | Path, **kwargs: Any) -> Path:
    """``fig.savefig(path, **kwargs)`` atomically, the format taken from ``path``'s suffix."""
    path = Path(path)
    kwargs.setdefault("format", path.suffix.lstrip(".") or None)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **kwargs)
    return path


def sha256_file(path: str | Path) -> str:
    """The SHA-256 of the file at ``path``, as 64 hex digits."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


# ------------------------------------------------------------------------------ lock
class OutputLockedError(RuntimeError):
    """Another live process holds the lock of the output folder."""


_HELD: dict[Path, list[Any]] = {}
"""Locks this process holds: lock path -> [its ``filelock.FileLock``, nesting depth]."""


class _RemovedMeanwhile(Exception):
    """The lock file was released and removed by its holder while this process opened it."""


def _holder(lock: Path) -> str:
    """Who the lock file ``lock`` says holds it (``pid N on host, command``)."""
    try:
        info = json.loads(lock.read_text(encoding="utf-8") or "null")
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return "an unknown process"
    if not isinstance(info, dict):
        return "an unknown process"
    return f"pid {info.get('pid')} on {info.get('host')}, started {info.get('started')}: " + (
        " ".join(map(str, info.get("command") or []))
    )


def _claim(lock: Path, fd: int) -> None:
    """Once ``lock`` is locked on ``fd``: refuse a file its holder removed meanwhile, say
    whose lock a run that died left behind, and write this process's pid, host and command.

    Raises:
        _RemovedMeanwhile: if ``fd`` is no longer the file at ``lock``.
    """
    try:
        same = os.stat(lock).st_ino == os.fstat(fd).st_ino
    except FileNotFoundError:
        same = False
    if not same:
        raise _RemovedMeanwhile
    if os.fstat(fd).st_size:
        print(
            f"{lock}: taking over the lock left by {_holder(lock)}, which ended without "
            f"releasing it",
            file=sys.stderr,
        )
    info = {
        "pid": os.getpid(),
        "host": socket.gethostname(),
        "started": time.strftime("%Y-%m-%d %H:%M:%S"),
        "command": sys.argv,
    }
    os.ftruncate(fd, 0)
    os.pwrite(fd, (json.dumps(info) + "\n").encode("utf-8"), 0)


def _acquire(lock: Path) -> Any:
    """Take ``lock`` (a ``filelock.FileLock``, not waiting); return it.

    Raises:
        OutputLockedError: if a live process holds it.
    """
    from filelock import FileLock, Timeout

    while True:
        held = FileLock(lock, timeout=0, thread_local=False, on_acquired=partial(_claim, lock))
        try:
            held.acquire()
        except _RemovedMeanwhile:
            continue
        except Timeout:
            raise OutputLockedError(
                f"{lock.parent} is in use by another run ({_holder(lock)}); wait for it to "
                f"finish or write to another folder"
            ) from None
        return held


@contextlib.contextmanager
def output_lock(out: str | Path) -> Iterator[Path]:
    """Hold the lock ``<out>/.lock`` of the output folder ``out`` (created if needed) for the
    block; yield the lock file's path. Re-entrant within one process.

    Raises:
        OutputLockedError: if another live process holds it; its message names that process.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lock = (out / LOCK_NAME).resolve()
    if lock in _HELD:
        _HELD[lock][1] += 1
        try:
            yield lock
        finally:
            _HELD[lock][1] -= 1
        return
    held = _acquire(lock)
    _HELD[lock] = [held, 1]
    try:
        yield lock
    finally:
        del _HELD[lock]
        lock.unlink(missing_ok=True)  # while still holding it: no one can take it between
        held.release()


def run_locked(out: str | Path, main: Callable[[], int]) -> int:
    """``main()`` under :func:`output_lock` of ``out``: a script's body. Return its exit
    status, or print why and return :data:`LOCKED_EXIT_STATUS` if another run holds it."""
    try:
        with output_lock(out):
            return main()
    except OutputLockedError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return LOCKED_EXIT_STATUS
