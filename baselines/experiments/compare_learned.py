"""The synthesizers that learn from their own throws, in the comparison.

Each :class:`LearnedRun` is run (or continued, or found finished) in a folder of the
comparison's output by :func:`~.learning_run.grow`, exactly as
``scripts/learn_from_throws.py`` runs it; the synthesizer it grew (the one
:func:`~.learning_run.load_learned` refits from the run's files) is then evaluated on the
comparison's goals like every other policy.
"""

from __future__ import annotations

import dataclasses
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
    grow,
    missing_data,
    pending_throws,
)
from baselines.experiments.progress import SILENT, Progress, counting
from baselines.experiments.robot_trial import RobotTrial, instance_means
from baselines.policies import SynthesisPolicy
from throw_env.task import PAPER_AREA

__all__ = [
    "AIM_RUNS",
    "CURVE_HELD_OUT",
    "LEARNED_RUNS",
    "LearnedRun",
    "learned_results",
    "planned_throws",
]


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
        aim = "_aim" if s.learn_by == "aim" else ""
        return f"grid{s.start_grid}_{'active' if s.active else 'random'}{aim}_s{s.seed}{robot}"

    @property
    def label(self) -> str:
        """Its row label."""
        mode = "active" if self.settings.active else "random"
        how = ", aim model" if self.settings.learn_by == "aim" else ""
        return f"LWR learning from throws{how} ({self.n_start} examples + {self.throws} {mode})"

    @property
    def command(self) -> str:
        """The ``learn_from_throws.py`` command that makes the same run."""
        s = self.settings
        flags = f" --held-out {s.n_held_out}"
        if s.learn_by != "relabel":
            flags += f" --learn-by {s.learn_by} --aim-bandwidth {s.aim_bandwidth:g}"
        if s.robot != "ideal":
            flags = (f" --robot {s.robot} --robot-seed {s.robot_seed}{flags} "
                     f"--timing-smoothing {s.timing_smoothing:g}")  # fmt: skip
        return (
            f"python scripts/learn_from_throws.py --start-grid {s.start_grid} --throws "
            f"{self.throws}{' --active' if s.active else ''} --seed {s.seed}{flags} --out "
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

    def made(self, robot: RobotTrial | None) -> dict[int | None, LearnedRun]:
        """The runs that make this one in a comparison, by robot instance (None: this run,
        on the ideal robot)."""
        if robot is None:
            return {None: self}
        return {i: self.on_robot(robot.robot, i) for i in robot.instances}


ROBOT_TIMING_SMOOTHING = 0.1
"""The timing model's smoothing of a run on a robot (``docs/robot.md``: the measured
examples' noisy landings make an unsmoothed T and s_r fit swing, down to T < 0)."""

ROBOT_HELD_OUT = 200
"""Held-out baskets of a run on a robot (its curve's; the comparison judges every run on its
own baskets)."""

CURVE_HELD_OUT = 100
"""Held-out baskets of the learning curve of a run on the ideal robot, judged after every
round (``basket-throw learn`` measures its curve on 500 by default; the comparison judges
every run on its own baskets)."""

LEARNED_RUNS = (
    LearnedRun(LearningSettings(start_grid=1.0, active=True, n_held_out=CURVE_HELD_OUT), 500),
    LearnedRun(LearningSettings(start_grid=0.5, active=True, n_held_out=CURVE_HELD_OUT), 1000),
)
"""The README's two active runs: 15 examples + 500 throws, 45 examples + 1000 throws."""

AIM_RUNS = (
    LearnedRun(LearningSettings(start_grid=1.0, learn_by="aim"), 1000),
    LearnedRun(LearningSettings(start_grid=0.5, learn_by="aim"), 1000),
)
"""The robot comparison's aim-model runs (``docs/robot.md``): 15 and 45 coached examples,
1000 throws at random baskets each."""


def _folder(parent: str | Path, run: LearnedRun) -> Path:
    """The folder of ``run`` under ``parent``; a run's record left without its data files
    (the ``.npz`` are not in git) is removed there, to be made anew."""
    out = Path(parent) / run.folder
    if missing_data(out):
        for name in RECORD_FILES:
            (out / name).unlink(missing_ok=True)
    return out


def planned_throws(
    runs: Sequence[LearnedRun],
    folder: str | Path,
    n_goals: int,
    robot: RobotTrial | None = None,
) -> int:
    """The throws :func:`learned_results` simulates for ``runs`` in ``folder``: what each
    run (on a ``robot``, each instance's) has left (:func:`~.learning_run.pending_throws`;
    a record without its data files counts from the start) and the ``n_goals`` comparison
    baskets of each row."""
    left = sum(
        pending_throws(Path(folder) / each.folder, each.settings, each.throws)
        for run in runs
        for each in run.made(robot).values()
    )
    return left + len(runs) * int(n_goals)


def learned_results(
    runs: Sequence[LearnedRun],
    folder: str | Path,
    goals: np.ndarray,
    n_threads: int = 2,
    progress: Progress = SILENT,
    robot: RobotTrial | None = None,
) -> tuple[list[PolicyResult], dict[str, list[dict[str, Any]]]]:
    """Run (or continue) each run in ``folder/<run.folder>``, evaluate its grown synthesizer
    on baskets ``goals`` (Q, 2) (m) of ``BasketThrow-v0``; return the rows and each run's
    learning curve (its ``curve.csv`` rows) by row label. On a ``robot`` each run is made
    by every instance (:meth:`LearnedRun.on_robot`), each instance's synthesizer throws at
    that instance's baskets, and the curve is the instances' mean. ``progress`` is told
    each run's phase, its rounds and every throw (:func:`planned_throws` in all)."""
    env = gym.make("BasketThrow-v0")
    layout = env.unwrapped.task.name
    results, curves = [], {}
    try:
        for run in runs:
            made = run.made(robot)
            states, policies = {}, {}
            for key, each in made.items():
                on = "" if key is None else f" on {robot.robot} #{key}"
                progress.phase(f"{run.label}{on}: learning, its curve on "
                               f"{each.settings.n_held_out} held-out baskets")  # fmt: skip
                out = _folder(folder, each)
                execute = counting(
                    physics_executor(n_threads, each.settings.robot, each.settings.robot_seed),
                    progress,
                )
                states[key], grown = grow(out, each.settings, each.throws, execute,
                                          _rounds(progress, each.throws))  # fmt: skip
                policies[key] = SynthesisPolicy(grown, env)
            progress.phase(f"{run.label}: throwing at {len(goals)} baskets")
            errors, success, extra = judged(policies.__getitem__, lambda p: p.codec, goals,
                                            layout, n_threads, robot)  # fmt: skip
            progress.throws(len(goals))
            wall = float(np.mean([state["wall_s"] for state in states.values()]))
            notes = (
                f"{run.throws} learning throws in {wall:.0f} s; made by "
                f"`{next(iter(made.values())).command}`"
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
                    wall,
                    seconds_per_decision(next(iter(policies.values())), goals),
                    prior_knowledge=_prior_knowledge(run.settings, robot is not None),
                    notes=notes,
                    extra=extra,
                    example_goals=PAPER_AREA.grid(run.settings.start_grid),
                )
            )
            curves[run.label] = _mean_curve([state["curve"] for state in states.values()])
    finally:
        env.close()
    return results, curves


def _prior_knowledge(settings: LearningSettings, on_robot: bool) -> str:
    """What a run learned from, in words."""
    if settings.learn_by == "aim":
        return "the examples; its own throws' measured landings, as a smooth aim offset"
    return "the examples; its own throws, relabeled" + (
        " with their measured landings" if on_robot else ""
    )


def _rounds(progress: Progress, throws: int) -> Callable[[dict[str, Any]], None]:
    """A learning run's ``progress`` callback: each new curve row (of a run of ``throws``
    learning throws) beside the bar."""

    def show(row: dict[str, Any]) -> None:
        progress.detail(f"{row['throws']}/{throws} throws: {row['mean_cm']:.3f} cm")

    return show


def _mean_curve(curves: list[list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """The rows of one run's curve, or the mean of several runs' (same rounds) row by row."""
    if len(curves) == 1:
        return list(curves[0])
    return [
        {key: float(np.mean([rows[k][key] for rows in curves])) for key in curves[0][k]}
        for k in range(min(map(len, curves)))
    ]
