"""Judging synthesized throws: the ideal ballistic judge of the paper (Eq. 13).

A throw is judged by the ball's free flight from the synthesized (commanded)
release state to the basket's rim plane; the error is the horizontal distance
from the basket's centre where the ball's centre comes down through that plane.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synthesis.lwr import SynthesisBatch
from throw_env.ballistics import miss_distance


def goals_to_xyz(goals_xz: np.ndarray) -> np.ndarray:
    """Basket rim centres (Q, 3) in the world frame from (x, z) goals (Q, 2) (m)."""
    goals_xz = np.asarray(goals_xz, dtype=float)
    return np.column_stack([goals_xz[:, 0], np.zeros(len(goals_xz)), goals_xz[:, 1]])


@dataclass(frozen=True)
class ThrowErrors:
    """Errors of Q throws.

    Attributes:
        error_m: (Q,) horizontal miss at the rim plane (m); for a ball that never comes
            down through that plane, the distance from its apex to the rim centre.
        reached: (Q,) whether the ball came down through the rim plane.
    """

    error_m: np.ndarray
    reached: np.ndarray

    def summary(self, mask: np.ndarray | None = None) -> dict[str, float]:
        """Mean, median and max error (cm) and count over the throws selected by ``mask``."""
        e = self.error_m if mask is None else self.error_m[mask]
        if e.size == 0:
            raise ValueError("no throws selected")
        return {
            "mean_cm": float(e.mean() * 100),
            "median_cm": float(np.median(e) * 100),
            "max_cm": float(e.max() * 100),
            "n": int(e.size),
        }


def ball_release_states(
    batch: SynthesisBatch, space: str, arm=None
) -> tuple[np.ndarray, np.ndarray]:
    """Commanded ball-centre release positions (Q, 3) (m) and velocities (Q, 3) (m/s).

    Cartesian movements are the ball centre's own trajectory; joint-space movements are
    mapped through the arm's forward kinematics and Jacobian (``arm``: a
    :class:`throw_env.arm.Arm`).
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
    release_positions: np.ndarray, release_velocities: np.ndarray, goals_xz: np.ndarray
) -> ThrowErrors:
    """The ideal judge: errors of free flights from the given release states (m, m/s)."""
    error, reached = miss_distance(release_positions, release_velocities, goals_to_xyz(goals_xz))
    return ThrowErrors(error_m=error, reached=reached)


def ideal_errors(batch: SynthesisBatch, goals_xz: np.ndarray, space: str, arm=None) -> ThrowErrors:
    """The ideal judge applied to synthesized movements' commanded release states."""
    return ballistic_errors(*ball_release_states(batch, space, arm), goals_xz)
