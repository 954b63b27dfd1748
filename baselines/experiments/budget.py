"""What each method gets for the throws it uses: error against throws, and the throws it
needs to reach a given error.

A method's budget counts every throw it learned from: its designed examples (a
synthesizer's 15 or 45 example throws), the env throws it executed while learning (an RL
agent's training throws, a synthesizer's learning throws), or both (learning from throws
starts from examples; residual RL starts from LWR on its examples). A synthesizer is one
point, at its example count; a learner is a curve along its budget. The curves are each
method's own evaluations (an agent's fixed training-evaluation baskets, a learning run's
held-out baskets, a synthesizer's comparison goals), all over the paper's area.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from baselines.experiments.compare import agent_example_goals
from baselines.experiments.formats import markdown

__all__ = [
    "REACH_CM",
    "MethodCurve",
    "agent_curve",
    "agent_examples",
    "learning_run_curve",
    "reach_markdown",
    "reach_rows",
    "synthesizer_point",
    "throws_to_reach",
]

REACH_CM = (5.0, 2.0, 1.0, 0.5)
"""Mean errors (cm) of the "throws to reach" table."""


@dataclass(frozen=True)
class MethodCurve:
    """A method's mean error against its budget.

    Attributes:
        method: the comparison's row label.
        throws: (n,) increasing budgets: examples + env throws.
        mean_cm: (n,) mean error (cm) at each budget.
        measured_on: which baskets the errors are measured on (words).
    """

    method: str
    throws: np.ndarray
    mean_cm: np.ndarray
    measured_on: str

    def __post_init__(self) -> None:
        throws = np.asarray(self.throws, dtype=np.int64)
        mean = np.asarray(self.mean_cm, dtype=float)
        if throws.ndim != 1 or throws.shape != mean.shape or len(throws) == 0:
            raise ValueError(
                f"throws and mean_cm must be equal non-empty 1-D arrays ({self.method})"
            )
        if np.any(np.diff(throws) < 0):
            raise ValueError(f"throws must not decrease ({self.method})")
        object.__setattr__(self, "throws", throws)
        object.__setattr__(self, "mean_cm", mean)

    @property
    def is_point(self) -> bool:
        """Whether the method was evaluated at one budget only (a synthesizer)."""
        return len(self.throws) == 1


def throws_to_reach(curve: MethodCurve, levels_cm: Sequence[float] = REACH_CM) -> list[int | None]:
    """Per level (cm): the smallest budget at which the curve's mean error is at most that
    level, or None if it never is."""
    out: list[int | None] = []
    for level in levels_cm:
        hit = np.flatnonzero(curve.mean_cm <= level)
        out.append(int(curve.throws[hit[0]]) if len(hit) else None)
    return out


def synthesizer_point(result: Any) -> MethodCurve:
    """A synthesizer (:class:`~baselines.experiments.compare.PolicyResult` with
    ``n_examples``) as one point: its example count (plus the throws that coached them, if
    any) and mean error on the comparison goals; also any policy at its final budget."""
    return MethodCurve(
        result.policy,
        np.array([int(result.n_examples or 0) + int(result.n_env_throws or 0)]),
        np.array([float(result.errors_m.mean() * 100)]),
        "comparison goals",
    )


def agent_curve(name: str, rows: Sequence[Mapping[str, float]], n_examples: int = 0) -> MethodCurve:
    """An RL agent's training evaluations (rows with ``timesteps`` = env throws and
    ``mean_error_cm``), shifted by the ``n_examples`` example throws it starts from."""
    return MethodCurve(
        name,
        np.array([int(r["timesteps"]) + n_examples for r in rows]),
        np.array([float(r["mean_error_cm"]) for r in rows]),
        "its fixed training-evaluation baskets",
    )


def agent_examples(agent: Any) -> int:
    """The example throws an RL agent starts from: its
    :func:`~baselines.experiments.compare.agent_example_goals` (a residual agent's LWR
    examples), else 0."""
    goals = agent_example_goals(agent)
    return 0 if goals is None else len(goals)


def learning_run_curve(name: str, rows: Sequence[Mapping[str, float]]) -> MethodCurve:
    """A learning-from-throws run's curve (:data:`~.learning_run.CURVE_FIELDS` rows): its
    start examples (the first row's ``examples``) plus its learning ``throws``."""
    start = int(rows[0]["examples"])
    return MethodCurve(
        name,
        np.array([start + int(r["throws"]) for r in rows]),
        np.array([float(r["mean_cm"]) for r in rows]),
        "its held-out baskets",
    )


def reach_rows(
    curves: Sequence[MethodCurve], levels_cm: Sequence[float] = REACH_CM
) -> list[dict[str, Any]]:
    """One row per method: its final budget and mean error, and the budget it needed for
    each level (``reach_<level>cm``; None: not reached)."""
    rows = []
    for c in curves:
        row: dict[str, Any] = {
            "method": c.method,
            "measured_on": c.measured_on,
            "budget": int(c.throws[-1]),
            "final_mean_cm": float(c.mean_cm[-1]),
        }
        for level, hit in zip(levels_cm, throws_to_reach(c, levels_cm), strict=True):
            row[f"reach_{level:g}cm"] = hit
        rows.append(row)
    return rows


def reach_markdown(curves: Sequence[MethodCurve], levels_cm: Sequence[float] = REACH_CM) -> str:
    """The "throws to reach" table (markdown): budgets count examples + env throws; a
    synthesizer reaches a level at its example count or never."""
    header = ["method", "errors measured on", *(f"throws to {v:g} cm" for v in levels_cm),
              "budget", "final mean (cm)"]  # fmt: skip
    cells = []
    for row in reach_rows(curves, levels_cm):
        hits = [row[f"reach_{v:g}cm"] for v in levels_cm]
        cells.append(
            [row["method"], row["measured_on"]]
            + ["not reached" if h is None else f"{h:,}" for h in hits]
            + [f"{row['budget']:,}", f"{row['final_mean_cm']:.3g}"]
        )
    return markdown(header, cells, align="ll" + "r" * (len(levels_cm) + 2))
