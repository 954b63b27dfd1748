"""The ``basket-throw`` command line (also ``python -m baselines``): one subcommand per job.

Each subcommand is a module of this package with ``add_arguments(parser)`` (its flags) and
``run(args) -> int`` (its job, returning the exit code); ``scripts/*.py`` call
:func:`main` with their subcommand. Only the chosen subcommand's module is imported, and
each imports what is heavy (numpy, MuJoCo, torch) inside ``run``, so ``--help`` is fast.
Errors end in one line and a documented exit code (:mod:`baselines.cli.errors`).
"""

from __future__ import annotations

import argparse
import importlib
import shlex
import sys
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path

from baselines.cli.errors import EXIT_CODES, exit_code, message

__all__ = ["COMMANDS", "HelpFormatter", "build_parser", "main", "script_main"]

PROG = "basket-throw"
COMMANDS = {
    "compare": "compare the synthesizers, the learning runs and the shipped RL agents",
    "train": "train an SB3 agent (PPO / SAC / TD3) on BasketThrow-v0",
    "learn": "learn from throws: a synthesizer whose every throw becomes an example",
    "study": "a multi-seed study on Ray Tune, reported with rliable (the study extra)",
    "reproduce": "reproduce the paper's Tables I and II and its figures",
    "render": "render a synthesized throw to a video",
    "benchmark": "speed benchmarks of the synthesizer, the env and training",
    "fuzz": "fuzz the public entry points with random and hostile inputs",
    "probe-residual": "how far a residual on T can take the paper's LWR",
    "calibrate-robot": "calibrate the realistic robot to the paper's robot line; its noise floor",
    "robot-findings": "the paper's robot findings on the realistic robot (designed vs coached)",
}
"""Subcommand -> its one-line summary; its module is ``baselines.cli.<name>`` (``-`` as
``_``)."""


class HelpFormatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """The description as written; every flag's help ends with its default, unless the
    default says nothing (None, False) or the help already names it."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        quiet = action.default is None or action.default is False
        if quiet or action.default == argparse.SUPPRESS or "default" in text:
            return text
        return super()._get_help_string(action)


def _epilog() -> str:
    codes = "\n".join(f"  {code:3d}  {meaning}" for code, meaning in EXIT_CODES.items())
    return (
        f"exit codes:\n{codes}\n\nAn error is one line on stderr, '{PROG} <command>: error: "
        f"<message>';\n--debug adds its traceback. See docs/cli.md."
    )


def _module(command: str) -> str:
    return f"baselines.cli.{command.replace('-', '_')}"


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every subcommand; only ``command``'s flags are added (its module is
    imported), the others are listed by name and summary."""
    debug = argparse.ArgumentParser(add_help=False)
    debug.add_argument(
        "--debug",
        action="store_true",
        default=argparse.SUPPRESS,
        help="print the full traceback of an error",
    )
    parser = argparse.ArgumentParser(
        prog=PROG,
        description=__doc__.split("\n\n")[0],
        epilog=_epilog(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--debug", action="store_true", help="print the full traceback of an error")
    parser.add_argument("--version", action=_Version)
    subparsers = parser.add_subparsers(dest="subcommand", metavar="COMMAND", required=True)
    for name, summary in COMMANDS.items():
        sub = subparsers.add_parser(
            name, help=summary, parents=[debug], formatter_class=HelpFormatter, epilog=_epilog()
        )
        if name == command:
            module = importlib.import_module(_module(name))
            sub.description = module.__doc__
            module.add_arguments(sub)
            sub.set_defaults(run=module.run)
    return parser


class _Version(argparse.Action):
    """``--version``: print the package's version (read only when asked) and exit."""

    def __init__(self, option_strings: list[str], dest: str, **kwargs: object) -> None:
        super().__init__(
            option_strings, dest, nargs=0, default=argparse.SUPPRESS, help="print the version"
        )

    def __call__(self, parser: argparse.ArgumentParser, *args: object) -> None:
        from baselines import __version__

        print(f"{PROG} {__version__}")
        parser.exit()


def _chosen(argv: Sequence[str]) -> str | None:
    """The subcommand in ``argv`` (its first word that is not an option), or None."""
    return next((a for a in argv if not a.startswith("-")), None)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``basket-throw`` with ``argv`` (default: the process's arguments); return the
    exit code (a usage error exits with 2, as argparse does)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    command, args = _chosen(argv), None
    try:
        args = build_parser(command).parse_args(argv)
        args.command_line = shlex.join([PROG, *argv])
        return args.run(args)
    except (Exception, KeyboardInterrupt) as exc:
        out = getattr(args, "out", None)
        error = _named_extra(exc)
        code = exit_code(error, () if out is None else (Path(out),))
        if code is None:
            raise
        if getattr(args, "debug", False) or "--debug" in argv:
            traceback.print_exc()
        print(f"{PROG} {command}: error: {message(error)}", file=sys.stderr)
        return code


def _named_extra(exc: BaseException) -> BaseException:
    """``exc``, or the error naming the extra to install if it is a missing module of one."""
    if not isinstance(exc, ImportError):
        return exc
    from baselines.extras import missing_extra

    return missing_extra(exc) or exc


def script_main(command: str) -> Callable[[Sequence[str] | None], int]:
    """The ``main(argv=None) -> int`` of ``scripts/<name>.py``: ``basket-throw command``
    with ``argv`` (default: the process's arguments)."""
    if command not in COMMANDS:
        raise ValueError(f"unknown command {command!r}; commands: {', '.join(COMMANDS)}")

    def script(argv: Sequence[str] | None = None) -> int:
        return main([command, *(sys.argv[1:] if argv is None else argv)])

    script.__doc__ = f"``{PROG} {command}`` with ``argv`` (default: the process's arguments)."
    return script
