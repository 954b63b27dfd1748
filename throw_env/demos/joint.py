"""Example throws in joint space: inverse kinematics of the designed ball-centre paths.

:func:`joint_library` turns a Cartesian library into joint trajectories;
:func:`joint_conversion` does the same and also returns how well each example was converted
(a :class:`JointConversion`); :func:`joint_movements` converts synthesized ball-centre
movements into joint-space spline coefficients the same way. :func:`ball_library` goes
back: the ball-centre paths of a joint-space library by forward kinematics. MuJoCo (through
:class:`throw_env.arm.Arm`) is imported only when a conversion runs, so the throw designer
itself stays free of it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from synthesis.library import MovementLibrary, finite_difference

if TYPE_CHECKING:
    from synthesis.lwr import SynthesisBatch
    from throw_env.arm import Arm

__all__ = [
    "JOINT_IK_STEP_TOL",
    "JOINT_IK_TOL",
    "MAX_IK_RESIDUAL",
    "JointConversion",
    "ball_library",
    "joint_conversion",
    "joint_library",
    "joint_movements",
]

JOINT_IK_TOL = 1e-7
"""Position tolerance (m) of the inverse kinematics of every joint-space sample."""

JOINT_IK_STEP_TOL = 1e-9
"""Posture-iteration tolerance (rad) of the inverse kinematics (the posture is iterated to
the minimum-cost one, so the joint trajectory is a smooth function of the path)."""

MAX_IK_RESIDUAL = 1e-4
"""A conversion fails if any sample's IK position residual reaches this (m), 0.1 mm."""


@dataclass(frozen=True)
class JointConversion:
    """How well :func:`joint_conversion` converted each example (all per example, SI units).

    Attributes:
        max_residual: (K,) largest IK position residual along the example (m).
        min_limit_margin: (K,) smallest distance of any joint angle to its limits (rad).
        max_velocity_error: (K,) largest ||J(q) qd - v|| of the stored joint velocities
            against the Cartesian design's exact velocities (m/s).
    """

    max_residual: np.ndarray
    min_limit_margin: np.ndarray
    max_velocity_error: np.ndarray


def _solve_path(arm: Arm, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (n, 7) (rad) and IK residuals (n,) (m) of ball-centre targets (n, 3) (m),
    each sample warm-started by cubic extrapolation of the previous three solutions."""
    q = np.empty((len(targets), len(arm.lower)))
    res = np.empty(len(targets))
    for k, target in enumerate(targets):
        if k == 0:
            guess = arm.rest_posture
        elif k < 3:
            guess = q[k - 1]
        else:
            guess = 3.0 * q[k - 1] - 3.0 * q[k - 2] + q[k - 3]
        sol = arm.inverse_kinematics(target, q0=guess, tol=JOINT_IK_TOL, step_tol=JOINT_IK_STEP_TOL)
        q[k] = sol.q[0]
        res[k] = sol.residual[0]
    return q, res


def _joint_velocities(
    arm: Arm, times: np.ndarray, q: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray, float]:
    """Joint velocities (n, 7) (rad/s) of the samples q (n, 7) (rad) at ``times`` (n,) (s)
    whose task-space part is the Cartesian velocity v (n, 3) (m/s), and the largest
    remaining ||J(q) qd - v|| (m/s)."""
    qd = finite_difference(times, q)
    jac = np.stack([arm.ball_jacobian(x) for x in q])  # (n, 3, 7)
    task_err = v - np.einsum("nij,nj->ni", jac, qd)
    qd = qd + np.einsum("nji,ni->nj", np.linalg.pinv(jac), task_err)
    vel_err = np.linalg.norm(v - np.einsum("nij,nj->ni", jac, qd), axis=1).max()
    return qd, vel_err


def joint_conversion(cartesian: MovementLibrary) -> tuple[MovementLibrary, JointConversion]:
    """Turn a Cartesian library of ball-centre paths into joint trajectories by IK, and say
    how well each example was converted.

    Every sample is solved by :meth:`throw_env.arm.Arm.inverse_kinematics` (tolerance
    :data:`JOINT_IK_TOL`), warm-started by cubic extrapolation of the previous three
    solutions; the first sample of every example starts from the arm's rest posture, so all
    examples share one posture style (the minimum-cost posture of the IK's metric: a planar
    swing of shoulder flexion, elbow and wrist flexion with the other joints at 0) and the
    same start posture. Joint velocities are fourth-order finite differences of the joint
    samples, corrected in task space by the Jacobian pseudo-inverse so that
    ``J(q) qd`` equals the design's exact Cartesian velocity (the null-space part stays the
    finite difference). Times, durations and release phases are copied.

    Args:
        cartesian: a library with ``space="cartesian"`` and dof_names ("x", "y", "z").

    Returns:
        The joint-space library (dof_names :data:`throw_env.arm.JOINT_NAMES`, angles in
        rad, velocities in rad/s; its ``meta["ik"]`` holds the tolerances and the worst
        residual and limit margin) and the per-example :class:`JointConversion`.

    Raises:
        ValueError: if the library is not Cartesian, or a sample cannot be reached to
            :data:`MAX_IK_RESIDUAL` or only outside the joint limits.
    """
    from throw_env.arm import JOINT_NAMES, Arm

    if cartesian.space != "cartesian" or tuple(cartesian.dof_names) != ("x", "y", "z"):
        raise ValueError("joint_library needs a Cartesian library of ball-centre positions")
    arm = Arm()
    trajectories, velocities = [], []
    residuals, margins, vel_errors = [], [], []
    for i in range(cartesian.n_examples):
        q, res = _solve_path(arm, cartesian.trajectories[i])
        if res.max() >= MAX_IK_RESIDUAL:
            raise ValueError(
                f"example {i} (goal {cartesian.goals[i].tolist()}): IK residual "
                f"{res.max():.3g} m exceeds 0.1 mm"
            )
        margin = float(np.min(np.minimum(q - arm.lower, arm.upper - q)))
        if margin < 0.0:
            raise ValueError(f"example {i}: a joint leaves its limits")
        qd, vel_err = _joint_velocities(arm, cartesian.times[i], q, cartesian.sample_velocities(i))
        trajectories.append(q)
        velocities.append(qd)
        residuals.append(res.max())
        margins.append(margin)
        vel_errors.append(vel_err)
    meta = dict(cartesian.meta)
    meta.update(
        {
            "trajectory": "joint angles (rad) by IK of the ball-centre path",
            "ik": {
                "tol_m": JOINT_IK_TOL,
                "step_tol_rad": JOINT_IK_STEP_TOL,
                "max_residual_m": float(max(residuals)),
                "min_limit_margin_rad": float(min(margins)),
                "velocities": "4th-order finite differences, task part made exact by J^+",
            },
        }
    )
    library = MovementLibrary(
        goals=cartesian.goals,
        trajectories=trajectories,
        durations=cartesian.durations,
        release_phases=cartesian.release_phases,
        space="joint",
        dof_names=JOINT_NAMES,
        meta=meta,
        times=cartesian.times,
        velocities=velocities,
    )
    diagnostics = JointConversion(np.array(residuals), np.array(margins), np.array(vel_errors))
    return library, diagnostics


def joint_library(cartesian: MovementLibrary) -> MovementLibrary:
    """The joint-space library of a Cartesian library of ball-centre paths (m), by IK of
    every sample; see :func:`joint_conversion` (which also returns per-example
    diagnostics).

    Raises:
        ValueError: as :func:`joint_conversion`.
    """
    return joint_conversion(cartesian)[0]


def joint_movements(
    batch: SynthesisBatch, goals: np.ndarray, knots: np.ndarray, rate: float = 500.0
) -> np.ndarray:
    """Joint-space spline coefficients (Q, N, 7) on ``knots`` of Q synthesized ball-centre
    movements (``batch``, Cartesian, m) for ``goals`` (Q, 2) (m): each movement sampled at
    ``rate`` Hz, converted by :func:`joint_conversion` and fitted as an example is
    (:func:`synthesis.knots.fit_examples`); durations and release phases are the batch's.

    Raises:
        ValueError: as :func:`joint_conversion`, e.g. a path the arm cannot reach.
    """
    from synthesis.knots import fit_examples

    times, paths, velocities = [], [], []
    for i in range(len(batch)):
        movement = batch.movement(i)
        t = np.linspace(0.0, movement.duration, round(movement.duration * rate) + 1)
        times.append(t)
        paths.append(movement.position(t))
        velocities.append(movement.velocity(t))
    cartesian = MovementLibrary(
        goals=goals,
        trajectories=paths,
        durations=batch.durations,
        release_phases=batch.release_phases,
        space="cartesian",
        dof_names=("x", "y", "z"),
        times=times,
        velocities=velocities,
    )
    return fit_examples(joint_library(cartesian), knots).coefficients


def ball_library(joint: MovementLibrary) -> MovementLibrary:
    """The Cartesian library of a joint-space library: every sample's ball-centre position
    (m) and velocity ``J(q) qd`` (m/s) by the arm's forward kinematics (e.g. a coached
    library's paths for Cartesian training); goals, times and timing are copied."""
    from throw_env.arm import Arm

    if joint.space != "joint":
        raise ValueError("ball_library needs a joint-space library")
    arm = Arm()
    paths, velocities = [], []
    for i in range(joint.n_examples):
        q, qd = joint.trajectories[i], joint.sample_velocities(i)
        paths.append(arm.ball_positions(q))
        velocities.append(np.stack([arm.ball_jacobian(x) @ v for x, v in zip(q, qd, strict=True)]))
    return MovementLibrary(
        goals=joint.goals,
        trajectories=paths,
        durations=joint.durations,
        release_phases=joint.release_phases,
        space="cartesian",
        dof_names=("x", "y", "z"),
        meta={**joint.meta, "trajectory": "ball-centre position (m) by forward kinematics"},
        times=joint.times,
        velocities=velocities,
    )
