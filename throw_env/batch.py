"""Execute many (goal, movement) pairs in physics, fast, on threads.

``evaluate_movements`` runs exactly what ``BasketThrowEnv.step`` runs (the controller's law,
:mod:`throw_env.control`, in :class:`throw_env.executor.BatchExecutor`, and the same judge,
:func:`throw_env.task.judge`) without the env's codec, and also returns
the ideal-ballistic error of the commanded movements (the flight from the reference's own
release state, by forward kinematics), so physics and commanded errors can be compared.
Deterministic: the number of threads does not change the results.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from synthesis.bspline import SplineMovement, validate_knots
from synthesis.lwr import release_states
from throw_env.ballistics import miss_distance
from throw_env.control import DEFAULT_WN
from throw_env.executor import BatchExecutor
from throw_env.robot import RobotModel
from throw_env.task import MAX_ERROR, get_layout, judge

if TYPE_CHECKING:
    from throw_env.arm import Arm

__all__ = ["BatchResult", "evaluate_movements"]


@dataclass(frozen=True)
class BatchResult:
    """Per-throw results of :func:`evaluate_movements`, each array of length Q (SI units).

    Attributes:
        error_m: physics error (m), clipped at ``max_error``; ``max_error`` if unstable.
        ideal_error_m: error of the commanded movement's own release state (m), unclipped.
        is_success: error_m < basket radius - ball radius.
        reached: the ball comes down through the rim plane.
        crossing_point: (Q, 3) where the ball's centre comes down through the rim plane (m;
            the apex where it never does).
        release_position, release_velocity: (Q, 3) physics release state (m, m/s).
        tracking_rmse: RMS joint tracking error up to release (rad).
        torque_saturated, unstable: flags as in the env's ``info``.
        n_steps: physics steps simulated per throw.
    """

    error_m: np.ndarray
    ideal_error_m: np.ndarray
    is_success: np.ndarray
    reached: np.ndarray
    crossing_point: np.ndarray
    release_position: np.ndarray
    release_velocity: np.ndarray
    tracking_rmse: np.ndarray
    torque_saturated: np.ndarray
    unstable: np.ndarray
    n_steps: np.ndarray


def evaluate_movements(
    goals: np.ndarray,
    coefficients: np.ndarray,
    durations: np.ndarray,
    release_phases: np.ndarray,
    knots: np.ndarray,
    *,
    layout: str = "paper",
    n_threads: int = 2,
    wn: float | None = None,
    max_error: float | None = None,
    robot: str | RobotModel = "ideal",
    robot_seed: int = 0,
    seed: int = 0,
) -> BatchResult:
    """Execute Q joint-space movements in physics, each aimed at its own goal.

    Args:
        goals: (Q, 2) basket positions in the layout's observation coordinates (m), or
            (Q, 3) rim centres in the world (m).
        coefficients: (Q, N, 7) spline coefficients (rad), N = len(knots) - 6.
        durations: (Q,) T (s).
        release_phases: (Q,) s_r.
        knots: the clamped quintic knot vector on [0, 1].
        layout: ``"paper"`` or ``"floor"`` (how (Q, 2) goals map to the world).
        n_threads: threads that run the throws.
        wn: PD natural frequency (rad/s); default :data:`throw_env.control.DEFAULT_WN`.
        max_error: error clip (m); default :data:`throw_env.task.MAX_ERROR`.
        robot: who executes the throws (:func:`throw_env.robot.get_robot`).
        robot_seed: which instance of the robot (its systematic effects).
        seed: seeds the robot's random effects, drawn throw by throw in order (unused by
            the ideal robot).

    Returns:
        A :class:`BatchResult`.
    """
    wn = DEFAULT_WN if wn is None else float(wn)
    max_error = MAX_ERROR if max_error is None else float(max_error)
    knots = validate_knots(knots)
    goals = np.asarray(goals, dtype=float)
    if goals.ndim != 2 or goals.shape[1] not in (2, 3):
        raise ValueError(f"goals must have shape (Q, 2) or (Q, 3), got {goals.shape}")
    world = get_layout(layout).goal_xyz(goals) if goals.shape[1] == 2 else goals
    coefficients = np.asarray(coefficients, dtype=float)
    durations = np.asarray(durations, dtype=float).ravel()
    release_phases = np.asarray(release_phases, dtype=float).ravel()
    q = len(goals)
    if coefficients.shape != (q, len(knots) - 6, 7):
        raise ValueError(
            f"coefficients must have shape ({q}, {len(knots) - 6}, 7), got {coefficients.shape}"
        )
    if durations.shape != (q,) or release_phases.shape != (q,):
        raise ValueError(f"durations and release_phases must have shape ({q},)")
    if int(n_threads) < 1:
        raise ValueError(f"n_threads must be a positive integer, got {n_threads}")
    if not (np.isfinite(coefficients).all() and np.isfinite(world).all()):
        raise ValueError("coefficients and goals must be finite")
    movements = [
        SplineMovement.from_checked(knots, coefficients[i], float(durations[i]), float(phases))
        for i, phases in enumerate(release_phases)
    ]
    executor = BatchExecutor.shared(wn, int(n_threads), robot, robot_seed)
    try:
        run = executor.execute(movements, np.random.default_rng(seed))
    finally:
        executor.close()
    outcome = judge(run.release_position, run.release_velocity, world, run.unstable, max_error)
    return BatchResult(
        error_m=outcome.error_m,
        ideal_error_m=_ideal_errors(knots, coefficients, durations, release_phases, world),
        is_success=outcome.is_success,
        reached=outcome.reached,
        crossing_point=outcome.crossing_point,
        release_position=run.release_position,
        release_velocity=run.release_velocity,
        tracking_rmse=run.tracking_rmse,
        torque_saturated=run.torque_saturated,
        unstable=run.unstable,
        n_steps=run.n_steps,
    )


def _ideal_errors(
    knots: np.ndarray,
    coefficients: np.ndarray,
    durations: np.ndarray,
    release_phases: np.ndarray,
    world: np.ndarray,
) -> np.ndarray:
    """Errors (Q,) (m), unclipped, of the flights from the commanded release states of Q
    movements (coefficients (Q, N, 7) rad on ``knots``, T (s), s_r) at rim centres (Q, 3)
    (m): the release states of all of them in one evaluation of the basis."""
    if not len(coefficients):
        return np.zeros(0)
    q_r, qd_r = release_states(knots, coefficients, durations, release_phases)
    arm = _arm()
    pos, vel = np.empty((len(q_r), 3)), np.empty((len(q_r), 3))
    for i, (q, qd) in enumerate(zip(q_r, qd_r, strict=True)):
        pos[i], vel[i] = arm.ball_position(q), arm.ball_velocity(q, qd)
    return np.asarray(miss_distance(pos, vel, world)[0], dtype=float)


_ARMS = threading.local()


def _arm() -> Arm:
    """This thread's :class:`throw_env.arm.Arm` (its kinematics state is its own)."""
    arm = getattr(_ARMS, "arm", None)
    if arm is None:
        from throw_env.arm import Arm

        arm = _ARMS.arm = Arm()
    return arm
