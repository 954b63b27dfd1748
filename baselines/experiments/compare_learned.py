"""The synthesizers that learn from their own throws, in the comparison.

Each :class:`LearnedRun` is run (or continued, or found finished) in a folder of the
comparison's output by :func:`~.learning_run.run_learning`, exactly as
``scripts/learn_from_throws.py`` runs it; its grown synthesizer is then refitted from the
run's files (:func:`~.learning_run.load_learned`) and evaluated on the comparison's goals
like every other policy.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from baselines.experiments.compare import (
    PolicyResult,
    evaluate_policy_physics,
    seconds_per_decision,
)
from baselines.experiments.learning import LearningSettings, physics_executor
from baselines.experiments.learning_run import (
    RECORD_FILES,
    load_learned,
    missing_data,
    run_learning,
)
from baselines.policies import SynthesisPolicy
from throw_env.task import PAPER_AREA

__all__ = ["LEARNED_RUNS", "LearnedRun", "learned_results"]


@dataclass(frozen=True)
class LearnedRun:
    """A learning-from-throws run of the comparison: its settings and learning throws."""

    settings: LearningSettings
    throws: int

    @property
    def n_start(self) -> int:
        """The designed examples it starts from (the paper's grid at ``start_grid``)."""
        return len(PAPER_AREA.grid(self.settings.start_grid))

    @property
    def folder(self) -> str:
        """Its folder's name under the comparison's ``learning/``."""
        s = self.settings
        return f"grid{s.start_grid}_{'active' if s.active else 'random'}_s{s.seed}"

    @property
    def label(self) -> str:
        """Its row label."""
        mode = "active" if self.settings.active else "random"
        return f"LWR learning from throws ({self.n_start} examples + {self.throws} {mode})"

    @property
    def command(self) -> str:
        """The ``learn_from_throws.py`` command that makes the same run."""
        s = self.settings
        return (
            f"python scripts/learn_from_throws.py --start-grid {s.start_grid} --throws "
            f"{self.throws}{' --active' if s.active else ''} --seed {s.seed} --out "
            f"results/learn/{self.folder}"
        )


LEARNED_RUNS = (
    LearnedRun(LearningSettings(start_grid=1.0, active=True), 500),
    LearnedRun(LearningSettings(start_grid=0.5, active=True), 1000),
)
"""The README's two active runs: 15 examples + 500 throws, 45 examples + 1000 throws."""


def learned_results(
    runs: Sequence[LearnedRun],
    folder: str | Path,
    goals: np.ndarray,
    n_threads: int = 2,
    progress: Callable[[str], None] | None = None,
) -> tuple[list[PolicyResult], dict[str, list[dict[str, Any]]]]:
    """Run (or continue) each run in ``folder/<run.folder>``, evaluate its grown synthesizer
    on baskets ``goals`` (Q, 2) (m) of ``BasketThrow-v0``; return the rows and each run's
    learning curve (its ``curve.csv`` rows) by row label."""
    say = progress or (lambda s: None)
    env = gym.make("BasketThrow-v0")
    codec, layout = env.unwrapped.codec, env.unwrapped.task.name
    results, curves = [], {}
    try:
        for run in runs:
            say(f"learning from throws: {run.label}")
            out = Path(folder) / run.folder
            if missing_data(out):  # only its record is here (the npz are not in git): remake
                for name in RECORD_FILES:
                    (out / name).unlink(missing_ok=True)
            state = run_learning(out, run.settings, run.throws, physics_executor(n_threads))
            t = time.perf_counter()
            synth = load_learned(out)
            fit_s = time.perf_counter() - t
            policy = SynthesisPolicy(synth, env)
            errors, success = evaluate_policy_physics(policy, codec, goals, layout, n_threads)
            notes = (
                f"{run.throws} learning throws in {state['wall_s']:.0f} s, refitted in "
                f"{fit_s:.2f} s; made by `{run.command}`"
            )
            results.append(
                PolicyResult(
                    run.label,
                    errors,
                    success,
                    f"{run.n_start} examples + {run.throws} throws",
                    run.n_start,
                    run.throws,
                    float(state["wall_s"]) + fit_s,
                    seconds_per_decision(policy, goals),
                    prior_knowledge="the examples; its own throws, relabeled",
                    notes=notes,
                    example_goals=PAPER_AREA.grid(run.settings.start_grid),
                )
            )
            curves[run.label] = list(state["curve"])
    finally:
        env.close()
    return results, curves
