"""The synthesizers that learn from their own throws, in the comparison.

Each :class:`LearnedRun` is run (or continued, or found finished) in a folder of the
comparison's output by :func:`~.learning_run.run_learning`, exactly as
``scripts/learn_from_throws.py`` runs it; its grown synthesizer is then refitted from the
run's files (:func:`~.learning_run.load_learned`) and evaluated on the comparison's goals
like every other policy.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from baselines.experiments.compare import PolicyResult, judged, seconds_per_decision
from baselines.experiments.learning import LearningSettings, physics_executor
from baselines.experiments.learning_run import (
    RECORD_FILES,
    load_learned,
    missing_data,
    run_learning,
)
from baselines.experiments.robot_trial import RobotTrial, instance_means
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
        robot = "" if s.robot == "ideal" else f"_{s.robot}{s.robot_seed}"
        return f"grid{s.start_grid}_{'active' if s.active else 'random'}_s{s.seed}{robot}"

    @property
    def label(self) -> str:
        """Its row label."""
        mode = "active" if self.settings.active else "random"
        return f"LWR learning from throws ({self.n_start} examples + {self.throws} {mode})"

    @property
    def command(self) -> str:
        """The ``learn_from_throws.py`` command that makes the same run."""
        s = self.settings
        robot = ""
        if s.robot != "ideal":
            robot = (f" --robot {s.robot} --robot-seed {s.robot_seed} --held-out "
                     f"{s.n_held_out} --timing-smoothing {s.timing_smoothing:g}")  # fmt: skip
        return (
            f"python scripts/learn_from_throws.py --start-grid {s.start_grid} --throws "
            f"{self.throws}{' --active' if s.active else ''} --seed {s.seed}{robot} --out "
            f"results/learn/{self.folder}"
        )

    def on_robot(self, robot: str, robot_seed: int) -> LearnedRun:
        """The same run made by instance ``robot_seed`` of ``robot``: its noisy measured
        examples timed with :data:`ROBOT_TIMING_SMOOTHING`, its curve measured on
        :data:`ROBOT_HELD_OUT` baskets (every instance of the comparison makes each run)."""
        settings = dataclasses.replace(
            self.settings, robot=robot, robot_seed=robot_seed, n_held_out=ROBOT_HELD_OUT,
            timing_smoothing=ROBOT_TIMING_SMOOTHING,
        )  # fmt: skip
        return LearnedRun(settings, self.throws)


ROBOT_TIMING_SMOOTHING = 0.1
"""The timing model's smoothing of a run on a robot (``docs/robot.md``: the measured
examples' noisy landings make an unsmoothed T and s_r fit swing, down to T < 0)."""

ROBOT_HELD_OUT = 200
"""Held-out baskets of a run on a robot (its curve's; the comparison judges every run on its
own baskets)."""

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
    robot: RobotTrial | None = None,
) -> tuple[list[PolicyResult], dict[str, list[dict[str, Any]]]]:
    """Run (or continue) each run in ``folder/<run.folder>``, evaluate its grown synthesizer
    on baskets ``goals`` (Q, 2) (m) of ``BasketThrow-v0``; return the rows and each run's
    learning curve (its ``curve.csv`` rows) by row label. On a ``robot`` each run is made
    by every instance (:meth:`LearnedRun.on_robot`), each instance's synthesizer throws at
    that instance's baskets, and the curve is the instances' mean."""
    say = progress or (lambda s: None)
    env = gym.make("BasketThrow-v0")
    layout = env.unwrapped.task.name
    results, curves = [], {}
    try:
        for run in runs:
            say(f"learning from throws: {run.label}")
            made = {None: run} if robot is None else {
                i: run.on_robot(robot.robot, i) for i in robot.instances
            }  # fmt: skip
            states, policies, fit_s = {}, {}, 0.0
            for key, each in made.items():
                out = Path(folder) / each.folder
                if missing_data(out):  # only its record is here (the npz are not in git): remake
                    for name in RECORD_FILES:
                        (out / name).unlink(missing_ok=True)
                execute = physics_executor(n_threads, each.settings.robot, each.settings.robot_seed)
                states[key] = run_learning(out, each.settings, each.throws, execute)
                t = time.perf_counter()
                policies[key] = SynthesisPolicy(load_learned(out), env)
                fit_s += time.perf_counter() - t
            errors, success, extra = judged(policies.__getitem__, lambda p: p.codec, goals,
                                            layout, n_threads, robot)  # fmt: skip
            wall = float(np.mean([state["wall_s"] for state in states.values()]))
            notes = (
                f"{run.throws} learning throws in {wall:.0f} s, refitted in "
                f"{fit_s / len(made):.2f} s; made by `{next(iter(made.values())).command}`"
            )
            if robot is not None:
                floors = [state["noise_floor"]["mean_cm"] for state in states.values()]
                notes += (
                    f" (robot seeds {', '.join(map(str, robot.instances))}); instances' means "
                    f"{instance_means(extra['instance_mean_m'])}; their noise floors on their "
                    f"held-out baskets {np.mean(floors):.2f} cm"
                )
            results.append(
                PolicyResult(
                    run.label,
                    errors,
                    success,
                    f"{run.n_start} examples + {run.throws} throws",
                    run.n_start,
                    run.throws,
                    wall + fit_s / len(made),
                    seconds_per_decision(next(iter(policies.values())), goals),
                    prior_knowledge="the examples; its own throws, relabeled"
                    + ("" if robot is None else " with their measured landings"),
                    notes=notes,
                    extra=extra,
                    example_goals=PAPER_AREA.grid(run.settings.start_grid),
                )
            )
            curves[run.label] = _mean_curve([state["curve"] for state in states.values()])
    finally:
        env.close()
    return results, curves


def _mean_curve(curves: list[list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """The rows of one run's curve, or the mean of several runs' (same rounds) row by row."""
    if len(curves) == 1:
        return list(curves[0])
    return [
        {key: float(np.mean([rows[k][key] for rows in curves])) for key in curves[0][k]}
        for k in range(min(map(len, curves)))
    ]
