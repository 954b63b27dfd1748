"""The learning-from-throws figure: held-out physics error vs learning throws (needs the
``plots`` extra, matplotlib, drawn off-screen; written atomically)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from baselines.experiments.plots import finish_figure, pyplot

__all__ = ["learning_curve_figure", "runs_figure"]


def learning_curve_figure(
    curves: Sequence[Mapping[str, Any]] | Mapping[str, Sequence[Mapping[str, Any]]],
    path: Path,
    targets_cm: Sequence[float] = (),
    title: str | None = None,
) -> Path:
    """Mean (solid) and max (dotted) held-out error (cm, log scale) vs learning throws (log
    scale), one colour per run; each run's start (no throw yet) as a marker at the left edge.

    Args:
        curves: a run's ``curve`` rows (``throws``, ``examples``, ``mean_cm``, ``max_cm``),
            or several runs by label.
        path: the PNG to write.
        targets_cm: horizontal reference lines (cm), e.g. the targets, labelled on the axis.
        title: the figure's title; default: one run's start examples and throws, or the
            number of runs.
    """
    runs = {"learning from throws": curves} if not isinstance(curves, Mapping) else curves
    title = title or _default_title(runs)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    first = min((r["throws"] for rows in runs.values() for r in rows if r["throws"] > 0), default=1)
    start_x = first / 2
    for (label, rows), color in zip(runs.items(), [f"C{i}" for i in range(10)], strict=False):
        start = [r for r in rows if r["throws"] == 0]
        later = [r for r in rows if r["throws"] > 0]
        xs = [start_x] * len(start) + [r["throws"] for r in later]
        ax.plot(xs, [r["mean_cm"] for r in start + later], ".-", color=color, ms=4, label=label)
        ax.plot(xs, [r["max_cm"] for r in start + later], ":", color=color, lw=1)
    for value in targets_cm:
        ax.axhline(value, color="0.4", ls="--", lw=0.8)
        ax.text(1.005, value, f"{value:g} cm", transform=ax.get_yaxis_transform(), va="center")
    ax.plot([], [], "k:", lw=1, label="max")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(f"learning throws (log; the start, 0 throws, drawn at {start_x:g})")
    ax.set_ylabel("held-out physics error (cm): mean, max")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="upper right")
    return finish_figure(fig, path, 120)


def _default_title(runs: Mapping[str, Sequence[Mapping[str, Any]]]) -> str:
    """The title that says which run: its start examples and its last row's throws."""
    if len(runs) != 1:
        return f"Learning from its own throws: {len(runs)} runs (hindsight relabeling)"
    rows = next(iter(runs.values()))
    if not rows:
        return "Learning from its own throws (no rounds yet)"
    start, last = rows[0], rows[-1]
    return (
        f"Learning from its own throws: {start['examples']} examples "
        f"+ {last['throws']} throws (hindsight relabeling)"
    )


def runs_figure(runs: Sequence[Path], path: Path, targets_cm: Sequence[float] = ()) -> Path:
    """:func:`learning_curve_figure` of finished runs (their folders), each labelled by its
    start examples, basket choice and seed."""
    import json

    curves = {}
    for run in runs:
        state = json.loads((Path(run) / "state.json").read_text())
        settings = json.loads((Path(run) / "settings.json").read_text())["learning"]
        start = state["curve"][0]["examples"]
        choice = "active" if settings["active"] else "random"
        curves[f"{start} examples + {choice} baskets, seed {settings['seed']}"] = state["curve"]
    return learning_curve_figure(curves, path, targets_cm)
