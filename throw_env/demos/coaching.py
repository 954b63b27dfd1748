"""Coaching: the paper's way of acquiring examples on a robot (Section II).

A designed example throw is executed on the robot, its mean landing point is measured over
a few repetitions (averaging the random effects), and the example is corrected from the
observed miss until that mean miss is below a tolerance. The correction re-times the whole
movement: the example keeps its joint path and its release phase, and its duration T is
scaled by ``c``, which scales every joint velocity by ``1 / c`` and the throw's distance by
about ``1 / c^2``. The signed miss along the throwing direction is a smooth, monotone
function of ``c``: a Newton step from the ballistic slope starts the search and secant steps
finish it.

The coached library holds the *desired* (commanded) trajectories, re-timed, as the paper's
robot experiment requires: synthesized throws then relate directly to the robot's commands.
On the ideal robot every designed example already lands within the tolerance, so coaching
changes nothing.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from synthesis.bspline import SplineMovement
from synthesis.knots import fit_examples
from synthesis.library import MovementLibrary
from throw_env.executor import BatchExecutor
from throw_env.robot import RobotModel
from throw_env.task import get_layout, judge

__all__ = ["MAX_STEP", "CoachingReport", "coach", "coach_library", "retimed"]

MAX_STEP = 0.05
"""Largest change of a duration scale in one correction: a noisy secant (the robot's random
spread is larger than the step it measures) cannot throw the search far off."""

Executor = Callable[[np.ndarray, int], tuple[np.ndarray, np.ndarray]]
"""``executor(scales (K,), repeats) -> (misses (K, repeats), distances (K,))``: executes each
example re-timed by its scale ``repeats`` times on the robot, and returns the signed misses
along the throwing direction (m; > 0: too far) and each example's horizontal distance from
its release to its basket (m)."""


@dataclass(frozen=True)
class CoachingReport:
    """What coaching did, per example (SI units).

    Attributes:
        duration_scale: (K,) final factor on each example's duration.
        initial_miss_m: (K,) mean signed miss of the designed example (m; > 0: too far).
        final_miss_m: (K,) mean signed miss of the coached example (m).
        iterations: (K,) corrections made.
        throws: (K,) throws executed on the robot.
        converged: (K,) whether the mean miss ended within the tolerance.
    """

    duration_scale: np.ndarray
    initial_miss_m: np.ndarray
    final_miss_m: np.ndarray
    iterations: np.ndarray
    throws: np.ndarray
    converged: np.ndarray

    @property
    def total_throws(self) -> int:
        """Throws spent on coaching the whole library."""
        return int(self.throws.sum())


def retimed(library: MovementLibrary, scales: np.ndarray) -> MovementLibrary:
    """``library`` with example i's duration multiplied by ``scales[i]`` (its sample times
    likewise, its sample velocities divided by it; paths and release phases unchanged)."""
    scales = np.asarray(scales, dtype=float)
    if scales.shape != (library.n_examples,) or not np.all(np.isfinite(scales) & (scales > 0)):
        raise ValueError(f"scales must be ({library.n_examples},) positive numbers")
    if np.all(scales == 1.0):
        return library
    velocities = library.velocities
    return MovementLibrary(
        goals=library.goals,
        trajectories=library.trajectories,
        durations=library.durations * scales,
        release_phases=library.release_phases,
        space=library.space,
        dof_names=library.dof_names,
        meta={**library.meta, "coached": True},
        times=[t * c for t, c in zip(library.times, scales, strict=True)],
        velocities=None
        if velocities is None
        else [v / c for v, c in zip(velocities, scales, strict=True)],
    )


def coach_library(
    library: MovementLibrary,
    knots: np.ndarray,
    robot: str | RobotModel = "ideal",
    *,
    robot_seed: int = 0,
    seed: int = 0,
    layout: str = "paper",
    repeats: int = 8,
    tolerance: float = 0.005,
    max_iterations: int = 8,
    n_threads: int = 2,
) -> tuple[MovementLibrary, CoachingReport]:
    """Coach every example of a joint-space ``library`` on a robot: execute it (fitted on
    ``knots``) ``repeats`` times, and re-time it until its mean miss is within ``tolerance``.

    Args:
        library: the designed examples (goals in ``layout``'s coordinates, m).
        knots: the knot vector the examples are fitted on and executed with.
        robot: who executes them (:func:`throw_env.robot.get_robot`).
        robot_seed: which instance of the robot.
        seed: seeds the robot's random effects over all the coaching throws.
        layout: where the goals lie in the world (:func:`throw_env.task.get_layout`).
        repeats, tolerance, max_iterations: as :func:`coach`'s.
        n_threads: threads that run the throws.

    Returns:
        As :func:`coach`.
    """
    coefficients = fit_examples(library, knots).coefficients
    world = get_layout(layout).goal_xyz(library.goals)
    rng = np.random.default_rng(seed)
    executor = BatchExecutor(n_threads=n_threads, robot=robot, robot_seed=robot_seed)

    def execute(scales: np.ndarray, reps: int) -> tuple[np.ndarray, np.ndarray]:
        goals = np.repeat(world, reps, axis=0)
        movements = [
            SplineMovement.from_checked(knots, c, float(t), float(s))
            for c, t, s in zip(
                np.repeat(coefficients, reps, axis=0),
                np.repeat(library.durations * scales, reps),
                np.repeat(library.release_phases, reps),
                strict=True,
            )
        ]
        run = executor.execute(movements, np.random.default_rng(int(rng.integers(2**63))))
        crossing = judge(run.release_position, run.release_velocity, goals, run.unstable)
        ahead = (goals - run.release_position)[:, :2]
        distance = np.linalg.norm(ahead, axis=1)
        miss = np.sum((crossing.crossing_point - goals)[:, :2] * ahead, axis=1) / distance
        k = library.n_examples
        return miss.reshape(k, reps), distance.reshape(k, reps).mean(axis=1)

    try:
        return coach(library, execute, repeats=repeats, tolerance=tolerance,
                     max_iterations=max_iterations)  # fmt: skip
    finally:
        executor.close()


def coach(
    library: MovementLibrary,
    executor: Executor,
    *,
    repeats: int = 8,
    tolerance: float = 0.005,
    max_iterations: int = 8,
) -> tuple[MovementLibrary, CoachingReport]:
    """Correct every example of a joint-space ``library`` on the robot ``executor`` until
    its mean miss is within ``tolerance`` (m): a Newton step from the ballistic slope
    d(miss)/dc = -2 distance, then secant steps, on each example's duration scale c.

    Args:
        library: the designed examples.
        executor: runs re-timed examples on the robot (see :data:`Executor`).
        repeats: executions averaged per measurement.
        tolerance: largest accepted mean miss (m).
        max_iterations: corrections at most per example.

    Returns:
        The coached library (the same object if nothing needed correcting) and a
        :class:`CoachingReport`.
    """
    if library.space != "joint":
        raise ValueError("coaching executes joint-space examples; got a Cartesian library")
    if int(repeats) < 1 or int(max_iterations) < 0 or not tolerance > 0:
        raise ValueError("repeats >= 1, max_iterations >= 0 and tolerance > 0 are required")
    k = library.n_examples
    scale, throws, iterations = np.ones(k), np.zeros(k, dtype=int), np.zeros(k, dtype=int)
    misses, distance = executor(scale, repeats)
    miss = misses.mean(axis=1)
    throws += repeats
    initial = miss.copy()
    ballistic = -2.0 * distance
    previous = (scale.copy(), miss.copy())
    for _ in range(int(max_iterations)):
        todo = np.abs(miss) > tolerance
        if not todo.any():
            break
        secant = _secant_slope(previous, scale, miss, ballistic)
        slope = np.where(iterations == 0, ballistic, secant)
        previous = (scale.copy(), miss.copy())
        step = np.clip(-miss / slope, -MAX_STEP, MAX_STEP)
        scale = np.where(todo, scale + step, scale)
        iterations += todo
        measured = executor(scale, repeats)[0].mean(axis=1)
        miss = np.where(todo, measured, miss)
        throws += repeats * todo
    report = CoachingReport(
        duration_scale=scale,
        initial_miss_m=initial,
        final_miss_m=miss,
        iterations=iterations,
        throws=throws,
        converged=np.abs(miss) <= tolerance,
    )
    return retimed(library, scale), report


def _secant_slope(
    previous: tuple[np.ndarray, np.ndarray],
    scale: np.ndarray,
    miss: np.ndarray,
    ballistic: np.ndarray,
) -> np.ndarray:
    """d(miss)/d(scale) through the last two measurements; the ballistic slope where they
    give none (no step taken) or one of the wrong sign (the noise exceeded the step)."""
    ds = scale - previous[0]
    dm = miss - previous[1]
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = dm / ds
    return np.where(np.isfinite(slope) & (slope < 0), slope, ballistic)
