"""Compiled (numba) loop of MuJoCo's inverse dynamics over many points.

Optional: this module needs numba (``pip install "basket-throw[fast]"``); without it
:class:`throw_env.dynamics.InverseDynamics` runs the same ``mj_inverse`` calls in a Python
loop, with the same results bit for bit. The loop releases the GIL, so several threads
(each with its own ``MjData``) run at once.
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
