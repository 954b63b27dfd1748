"""Compiled (numba) loops that call MuJoCo's C functions: the inverse dynamics of many
points, and the PD-controlled steps of one throw.

Optional: this module needs numba (``pip install "basket-throw[fast]"``); without it
:class:`throw_env.dynamics.InverseDynamics` runs the same ``mj_inverse`` calls in a Python
loop and :class:`throw_env.executor.BatchExecutor` steps every throw with ``mujoco.batch``,
with the same results bit for bit. The loops release the GIL, so several threads (each
with its own ``MjData``) run at once.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def inverse_dynamics_loop(
    mj_inverse: Any,
    model: int,
    data: int,
    qpos: np.ndarray,
    qvel: np.ndarray,
    qacc: np.ndarray,
    force: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    out: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """For each row k: write (q, qd, qdd)[k] into the ``MjData`` at address ``data`` (through
    its views ``qpos``, ``qvel``, ``qacc``), call ``mj_inverse(model, data)`` and copy the
    first n entries of ``qfrc_inverse`` (the view ``force``) into ``out[k]`` (N m)."""
    n = q.shape[1]
    for k in range(q.shape[0]):
        for j in range(n):
            qpos[j] = q[k, j]
            qvel[j] = qd[k, j]
            qacc[j] = qdd[k, j]
        mj_inverse(model, data)
        for j in range(n):
            out[k, j] = force[j]


@njit(cache=True, nogil=True)
def pd_steps(
    mj_step: Any,
    model: int,
    data: int,
    qpos: np.ndarray,
    qvel: np.ndarray,
    ctrl: np.ndarray,
    drive: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    qs: np.ndarray,
    taus: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """For each row k of ``qs``: record the posture ``qs[k] = q`` (rad) of the ``MjData`` at
    address ``data`` (through its views ``qpos``, ``qvel``, ``ctrl``), apply the PD torque
    ``taus[k] = drive[k] - (kp q + kd qd)`` (N m) as its control and call
    ``mj_step(model, data)``: :class:`throw_env.executor.BatchExecutor`'s law of one step."""
    n = kp.shape[0]
    for k in range(qs.shape[0]):
        for j in range(n):
            q = qpos[j]
            tau = drive[k, j] - (kp[j] * q + kd[j] * qvel[j])
            qs[k, j] = q
            taus[k, j] = tau
            ctrl[j] = tau
        mj_step(model, data)
