"""The controller's law written out plainly in numpy, step by step, as a test oracle.

This is the law as :mod:`throw_env.control` defined it before it became one kernel
(``ThrowController.execute`` up to the release): the same models, the same arithmetic in
the same order, but none of the production code's plan, kernel, release or checks. The
production law must equal it bit for bit.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from synthesis.bspline import SplineMovement
from throw_env.dynamics import held_model

N_ARM = 7
MAX_JOINT_SPEED = 500.0
FATAL = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)


def reference_execute(model: mujoco.MjModel, movement: SplineMovement, wn: float) -> dict:
    """Execute ``movement`` on ``model`` (a :func:`throw_env.dynamics.load_model` scene) to
    its release: a dict of :class:`throw_env.control.ExecutionResult`'s fields."""
    held = held_model(model)
    data = mujoco.MjData(held)
    h = float(held.opt.timestep)
    t_r = movement.release_time
    n_full = int(np.floor(t_r / h))
    partial = t_r - n_full * h
    if partial <= 1e-9 * h:
        partial = 0.0
    t_start = np.arange(n_full) * h
    t_mid = np.append(t_start + 0.5 * h, n_full * h + 0.5 * partial)
    ref_q = movement.position(np.append(t_start, n_full * h))
    ref_qd = movement.velocity(np.append(t_start, n_full * h))
    mid_q, mid_qd = movement.position(t_mid), movement.velocity(t_mid)
    mid_qdd = movement.acceleration(t_mid)
    inv = mujoco.MjData(held)
    ff = np.empty_like(mid_q)
    for k in range(len(mid_q)):
        inv.qpos[:N_ARM], inv.qvel[:N_ARM], inv.qacc[:N_ARM] = mid_q[k], mid_qd[k], mid_qdd[k]
        mujoco.mj_inverse(held, inv)
        ff[k] = inv.qfrc_inverse[:N_ARM]
    inv.qpos[:N_ARM] = ref_q[0]
    mujoco.mj_fwdPosition(held, inv)
    full = np.zeros((held.nv, held.nv))
    mujoco.mj_fullM(held, inv, full)
    m_ii = np.diag(full)[:N_ARM]
    kp, kd = m_ii * wn**2, 2.0 * m_ii * wn
    drive = ff + kp * ref_q + kd * ref_qd

    mujoco.mj_resetData(held, data)
    data.qpos[:N_ARM] = ref_q[0]
    n_total = n_full + (1 if partial > 0 else 0)
    qs, taus = np.empty((n_total, N_ARM)), np.empty((n_total, N_ARM))
    qpos, qvel = data.qpos[:N_ARM], data.qvel[:N_ARM]
    for k in range(n_total):
        qs[k] = qpos
        np.subtract(drive[k], kp * qs[k] + kd * qvel, out=taus[k])
        data.ctrl[:] = taus[k]
        if k < n_full:
            mujoco.mj_step(held, data)
        else:
            last = copy.copy(held)
            last.opt.timestep = partial
            mujoco.mj_step(last, data)

    site = mujoco.mj_name2id(held, mujoco.mjtObj.mjOBJ_SITE, "ball_site")
    jac = np.zeros((3, held.nv))
    mujoco.mj_kinematics(held, data)
    mujoco.mj_comPos(held, data)
    mujoco.mj_jacSite(held, data, jac, None, site)
    pos = data.site_xpos[site].copy()
    vel = jac[:, :N_ARM] @ data.qvel[:N_ARM]
    state = np.concatenate([data.qpos[:N_ARM], data.qvel[:N_ARM]])
    unstable = bool(
        any(data.warning[w].number > 0 for w in FATAL)
        or not np.all(np.isfinite(state))
        or np.abs(data.qvel[:N_ARM]).max() > MAX_JOINT_SPEED
        or not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel)))
    )
    errors = ref_q[:n_total] - qs
    limits = np.abs(held.actuator_forcerange[:N_ARM]).min(axis=1)
    if unstable:
        pos, vel, rmse, max_err = np.zeros(3), np.zeros(3), float("nan"), float("nan")
    else:
        finite = errors[np.all(np.isfinite(errors), axis=1)]
        rmse = float(np.sqrt(np.mean(finite**2))) if finite.size else float("inf")
        max_err = float(np.abs(finite).max()) if finite.size else float("inf")
    return {
        "release_position": pos,
        "release_velocity": vel,
        "release_time": float(t_r),
        "tracking_rmse": rmse,
        "max_tracking_error": max_err,
        "torque_saturated": bool(np.any(np.abs(taus) > limits)),
        "unstable": unstable,
        "n_steps": n_total,
    }
