"""Judging synthesized throws: the paper's ideal ballistic judge (Eq. 13), and physics.

The ideal judge flies the ball freely from the synthesized (commanded) release state to
the basket's rim plane (:func:`throw_env.task.judge`, unclipped); the physics judge
executes the movements in MuJoCo (:func:`throw_env.batch.evaluate_movements`, what
``env.step`` runs). Both report the horizontal distance from the basket's rim centre to
where the ball's centre comes down through the rim plane, and success as the task
defines it (:data:`throw_env.task.SUCCESS_RADIUS`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from synthesis.lwr import SynthesisBatch
from throw_env.task import Layout, goal_xyz, judge

if TYPE_CHECKING:
    from throw_env.arm import Arm

__all__ = [
    "ThrowErrors",
    "ball_release_states",
    "ballistic_errors",
    "ideal_errors",
    "physics_errors",
]


@dataclass(frozen=True)
class ThrowErrors:
    """Errors of Q throws.

    Attributes:
        error_m: (Q,) horizontal miss at the rim plane (m); for a ball that never comes
            down through that plane, the distance from its apex to the rim centre.
        reached: (Q,) whether the ball came down through the rim plane.
        is_success: (Q,) error below :data:`throw_env.task.SUCCESS_RADIUS` (and, in
            physics, a stable simulation).
    """

    error_m: np.ndarray
    reached: np.ndarray
    is_success: np.ndarray

    def summary(self, mask: np.ndarray | None = None) -> dict[str, float]:
        """Mean, median and max error (cm) and count over the throws selected by ``mask``.

        Raises:
            ValueError: if ``mask`` selects no throw.
        """
        e = self.error_m if mask is None else self.error_m[mask]
        if e.size == 0:
            raise ValueError("no throws selected")
        return {
            "mean_cm": float(e.mean() * 100),
            "median_cm": float(np.median(e) * 100),
            "max_cm": float(e.max() * 100),
            "n": int(e.size),
        }

    @property
    def success_pct(self) -> float:
        """Share of successful throws (%)."""
        return float(100 * self.is_success.mean())


def ball_release_states(
    batch: SynthesisBatch, space: str, arm: Arm | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Commanded ball-centre release positions (Q, 3) (m) and velocities (Q, 3) (m/s).

    Cartesian movements are the ball centre's own trajectory; joint-space movements are
    mapped through the arm's forward kinematics and Jacobian (``arm``: a
    :class:`throw_env.arm.Arm`).

    Raises:
        ValueError: for a space other than ``"cartesian"``, or ``"joint"`` without an arm.
    """
    positions, velocities = batch.release_states()
    if space == "cartesian":
        return positions, velocities
    if space != "joint" or arm is None:
        raise ValueError("joint-space release states need space='joint' and an Arm")
    ball = arm.ball_positions(positions)
    ball_velocity = np.stack(
        [arm.ball_jacobian(q) @ qd for q, qd in zip(positions, velocities, strict=True)]
    )
    return ball, ball_velocity


def ballistic_errors(
    release_positions: np.ndarray,
    release_velocities: np.ndarray,
    goals: np.ndarray,
    layout: str | Layout = "paper",
) -> ThrowErrors:
    """The ideal judge: errors of free flights from release states (Q, 3) (m, m/s) at goals
    (Q, 2) (m, the layout's observation coordinates); unclipped."""
    outcome = judge(
        release_positions, release_velocities, goal_xyz(goals, layout), max_error=float("inf")
    )
    return ThrowErrors(outcome.error_m, outcome.reached, outcome.is_success)


def ideal_errors(
    batch: SynthesisBatch,
    goals: np.ndarray,
    space: str,
    arm: Arm | None = None,
    layout: str | Layout = "paper",
) -> ThrowErrors:
    """The ideal judge applied to synthesized movements' commanded release states (see
    :func:`ball_release_states` for ``space`` and ``arm``)."""
    return ballistic_errors(*ball_release_states(batch, space, arm), goals, layout)


def physics_errors(
    batch: SynthesisBatch, goals: np.ndarray, layout: str = "paper", n_workers: int = 2
) -> ThrowErrors:
    """Errors of joint-space movements executed in MuJoCo (the env's controller, flight and
    error clip) at goals (Q, 2) (m); ``layout`` and ``n_workers`` (processes) as in
    :func:`throw_env.batch.evaluate_movements`."""
    from throw_env.batch import evaluate_movements

    result = evaluate_movements(
        goals,
        batch.coefficients,
        batch.durations,
        batch.release_phases,
        batch.knots,
        layout=layout,
        n_threads=n_workers,
    )
    return ThrowErrors(result.error_m, result.reached, result.is_success)
