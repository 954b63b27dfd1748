"""How a long experiment says where it is: its phases, in words, and the throws it simulated.

Simulated throws are what the comparison's time goes to (physics, ``docs/speed.md``), so
a bar counted in throws moves through every phase that simulates and its ETA holds; the
phases between (building a library, fitting, drawing) are said in words.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any, Protocol

__all__ = ["SILENT", "Progress", "ThrowBar", "counting"]


class Progress(Protocol):
    """Where an experiment is: told each phase, each detail of it and each batch of throws."""

    def phase(self, text: str) -> None:
        """A new phase begins (a line of words)."""

    def detail(self, text: str) -> None:
        """Where the phase is now (a few words, e.g. a learning run's round)."""

    def throws(self, n: int) -> None:
        """``n`` more throws were simulated."""


class _Silent:
    """A :class:`Progress` that shows nothing."""

    def phase(self, text: str) -> None:
        """Say nothing."""

    def detail(self, text: str) -> None:
        """Say nothing."""

    def throws(self, n: int) -> None:
        """Count nothing."""


SILENT: Progress = _Silent()
"""The progress of an experiment run without a display."""


class ThrowBar:
    """A :class:`Progress` on a tqdm bar of ``total`` throws (to stderr): each phase a line
    above the bar, whole (never cut to the terminal's width) and after the seconds elapsed
    when it began, the detail beside the bar."""

    def __init__(self, total: int) -> None:
        from tqdm import tqdm

        self._bar = tqdm(total=int(total), desc="throws", unit=" throws", dynamic_ncols=True)

    def phase(self, text: str) -> None:
        """Write the phase above the bar, after the time elapsed (s); clear the detail."""
        self._bar.write(f"{self._bar.format_dict['elapsed']:6.1f} s  {text}", file=sys.stderr)
        self._bar.set_postfix_str("")

    def detail(self, text: str) -> None:
        """Show ``text`` beside the bar."""
        self._bar.set_postfix_str(text)

    def throws(self, n: int) -> None:
        """Move the bar by ``n`` throws."""
        self._bar.update(int(n))

    def close(self) -> None:
        """Stop the bar where it is."""
        self._bar.close()


def counting(execute: Callable[..., Any], progress: Progress) -> Callable[..., Any]:
    """``execute(goals, batch, **kwargs)`` (a learning run's physics,
    :data:`baselines.experiments.learning.Executor`) that tells ``progress`` every throw it
    simulates (one per goal)."""

    def run(goals: Any, batch: Any, **kwargs: Any) -> Any:
        result = execute(goals, batch, **kwargs)
        progress.throws(len(goals))
        return result

    return run
