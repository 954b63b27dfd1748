"""Execute many (goal, movement) pairs in physics, fast, in worker processes.

``evaluate_movements`` runs exactly what ``BasketThrowEnv.step`` runs (the same controller
and the same judge, :func:`throw_env.task.judge`) without the env's codec, and also returns the
ideal-ballistic error of the commanded movements (the flight from the reference's own
release state, by forward kinematics), so physics and commanded errors can be compared.
Deterministic: the number of workers does not change the results.
"""

from __future__ import annotations

import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import mujoco
import numpy as np

from synthesis.bspline import SplineMovement, validate_knots
from throw_env.ballistics import miss_distance
from throw_env.control import DEFAULT_WN, ThrowController
from throw_env.task import MAX_ERROR, get_layout, judge

__all__ = ["BatchResult", "evaluate_movements"]


@dataclass(frozen=True)
class BatchResult:
    """Per-throw results of :func:`evaluate_movements`, each array of length Q (SI units).

    Attributes:
        error_m: physics error (m), clipped at ``max_error``; ``max_error`` if unstable.
        ideal_error_m: error of the commanded movement's own release state (m), unclipped.
        is_success: error_m < basket radius - ball radius.
        reached: the ball comes down through the rim plane.
        release_position, release_velocity: (Q, 3) physics release state (m, m/s).
        tracking_rmse: RMS joint tracking error up to release (rad).
        torque_saturated, unstable: flags as in the env's ``info``.
        n_steps: physics steps simulated per throw.
    """

    error_m: np.ndarray
    ideal_error_m: np.ndarray
    is_success: np.ndarray
    reached: np.ndarray
    release_position: np.ndarray
    release_velocity: np.ndarray
    tracking_rmse: np.ndarray
    torque_saturated: np.ndarray
    unstable: np.ndarray
    n_steps: np.ndarray


_WORKER: dict = {}


def _init_worker(wn: float) -> None:
    from throw_env.arm import Arm

    controller = ThrowController(wn=wn)
    _WORKER["controller"] = controller
    _WORKER["data"] = mujoco.MjData(controller.model)
    _WORKER["arm"] = Arm()


def _run_chunk(args: tuple) -> dict[str, np.ndarray]:
    goals, coefficients, durations, phases, knots, max_error = args
    ctl, data, arm = _WORKER["controller"], _WORKER["data"], _WORKER["arm"]
    n = len(goals)
    out = {k: np.zeros(n) for k in ("ideal_error_m", "tracking_rmse", "n_steps")}
    out["torque_saturated"] = np.zeros(n, dtype=bool)
    out["unstable"] = np.zeros(n, dtype=bool)
    out["release_position"] = np.zeros((n, 3))
    out["release_velocity"] = np.zeros((n, 3))
    for i in range(n):
        mv = SplineMovement(knots, coefficients[i], float(durations[i]), float(phases[i]))
        res = ctl.execute(data, mv)
        q_r, qd_r = mv.release_state()
        p_ideal = arm.ball_position(q_r)
        v_ideal = arm.ball_jacobian(q_r) @ qd_r
        out["ideal_error_m"][i] = miss_distance(p_ideal, v_ideal, goals[i])[0]
        out["release_position"][i] = res.release_position
        out["release_velocity"][i] = res.release_velocity
        out["tracking_rmse"][i] = res.tracking_rmse
        out["torque_saturated"][i] = res.torque_saturated
        out["unstable"][i] = res.unstable
        out["n_steps"][i] = res.n_steps
    outcome = judge(
        out["release_position"], out["release_velocity"], goals, out["unstable"], max_error
    )
    out["error_m"] = outcome.error_m
    out["is_success"] = outcome.is_success
    out["reached"] = outcome.reached
    return out


def evaluate_movements(
    goals: np.ndarray,
    coefficients: np.ndarray,
    durations: np.ndarray,
    release_phases: np.ndarray,
    knots: np.ndarray,
    *,
    layout: str = "paper",
    n_workers: int = 2,
    chunk_size: int = 256,
    wn: float | None = None,
    max_error: float | None = None,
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
        n_workers: processes (spawned); 1 runs in this process.
        chunk_size: throws per task.
        wn: PD natural frequency (rad/s); default :data:`throw_env.control.DEFAULT_WN`.
        max_error: error clip (m); default :data:`throw_env.task.MAX_ERROR`.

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
    if int(n_workers) < 1 or int(chunk_size) < 1:
        raise ValueError("n_workers and chunk_size must be positive integers")
    tasks = [
        (
            world[s : s + chunk_size],
            coefficients[s : s + chunk_size],
            durations[s : s + chunk_size],
            release_phases[s : s + chunk_size],
            knots,
            max_error,
        )
        for s in range(0, q, chunk_size)
    ]
    if n_workers == 1 or len(tasks) == 1:
        _init_worker(wn)
        parts = [_run_chunk(t) for t in tasks]
    else:
        with ProcessPoolExecutor(
            int(n_workers),
            mp_context=mp.get_context("spawn"),
            initializer=_init_worker,
            initargs=(wn,),
        ) as pool:
            parts = list(pool.map(_run_chunk, tasks))
    merged = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    merged["n_steps"] = merged["n_steps"].astype(np.int64)
    return BatchResult(**merged)
