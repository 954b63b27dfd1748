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

from synthesis.library import MovementLibrary

__all__ = ["CoachingReport", "coach_library", "retimed"]

Executor = Callable[[MovementLibrary, np.ndarray, int], np.ndarray]
"""``executor(library, scales (K,), repeats) -> (K, repeats) signed misses (m)``: executes each
example re-timed by its scale ``repeats`` times on the robot."""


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
    executor: Executor,
    throw_distance: np.ndarray,
    *,
    repeats: int = 8,
    tolerance: float = 0.005,
    max_iterations: int = 8,
) -> tuple[MovementLibrary, CoachingReport]:
    """Correct every example of a joint-space ``library`` on the robot until its mean miss
    is within ``tolerance`` (m).

    Args:
        library: the designed examples.
        executor: runs re-timed examples on the robot (see :data:`Executor`).
        throw_distance: (K,) horizontal distance from release to basket of each example (m):
            the Newton step's slope, d(miss)/dc = -2 distance.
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
    distance = np.asarray(throw_distance, dtype=float)
    if distance.shape != (k,) or not np.all(distance > 0):
        raise ValueError(f"throw_distance must be ({k},) positive distances (m)")
    scale, throws, iterations = np.ones(k), np.zeros(k, dtype=int), np.zeros(k, dtype=int)
    miss = executor(library, scale, repeats).mean(axis=1)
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
        scale = np.where(todo, scale - miss / slope, scale)
        iterations += todo
        measured = executor(library, scale, repeats).mean(axis=1)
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
