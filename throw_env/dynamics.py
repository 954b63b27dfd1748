"""The arm alone, for speed: a model without the scene's passive parts, and the inverse
dynamics of many reference points at once.

Up to the release the ball rides in the hand (its mass lumped into the ``hand`` body), the
free ball body only serves rendering, the basket is a mocap body and the geoms touch
nothing (contacts are disabled). None of them changes a single bit of the arm's motion,
but MuJoCo still computes them every step. :func:`arm_model` compiles the scene without
them (no ball, basket, geoms, lights or cameras) and with the held model's hand; a probe
checks that it steps and inverts exactly like the held model (bit for bit), else the held
model itself is used. :class:`InverseDynamics` runs ``mj_inverse`` over many points: in a
compiled loop (numba, the optional extra ``fast``) that calls MuJoCo's C function without
holding the GIL, or in a Python loop without numba; both give the same bits.
"""

from __future__ import annotations

import ctypes
import functools
import glob
import os
import threading
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from throw_env.arm import DEFAULT_MODEL_PATH

__all__ = [
    "InverseDynamics",
    "arm_model",
    "c_function",
    "compiled_available",
    "same_arm_dynamics",
]

_PASSIVE_BODIES = ("ball", "basket")


def arm_model(held: mujoco.MjModel, model_path: str | Path | None = None) -> mujoco.MjModel:
    """The arm of ``held`` alone: the scene at ``model_path`` compiled without the ball and
    basket bodies, geoms, lights and cameras, with ``held``'s hand inertia (the ball's mass
    lumped in) and its options. Returns ``held`` itself when the result would not reproduce
    ``held``'s arm dynamics bit for bit (:func:`same_arm_dynamics`)."""
    path = Path(model_path) if model_path is not None else DEFAULT_MODEL_PATH
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        for name in _PASSIVE_BODIES:
            body = spec.body(name)
            if body is not None:
                spec.delete(body)
        for kind in ("geoms", "lights", "cameras"):
            for element in list(getattr(spec, kind)):
                spec.delete(element)
        arm = spec.compile()
    except Exception:  # a scene this recipe does not fit: keep the full model
        return held
    if arm.nbody > held.nbody or arm.nv > held.nv:
        return held
    nb = arm.nbody
    for field in ("body_mass", "body_ipos", "body_iquat", "body_inertia"):
        getattr(arm, field)[:] = getattr(held, field)[:nb]
    for field in ("timestep", "integrator", "disableflags", "enableflags", "gravity"):
        setattr(arm.opt, field, getattr(held.opt, field))
    return arm if same_arm_dynamics(arm, held) else held


def same_arm_dynamics(arm: mujoco.MjModel, held: mujoco.MjModel, n_probes: int = 64) -> bool:
    """Whether one step and one inverse dynamics of ``arm`` equal those of ``held`` bit for
    bit on the arm's degrees of freedom, from random states (postures within and slightly
    beyond the joint limits, velocities of about 10 rad/s, torques within the actuator limits)."""
    nv, nu = arm.nv, arm.nu
    if nu != held.nu or held.nv < nv or arm.nq != nv:
        return False
    if not np.array_equal(arm.jnt_range, held.jnt_range[: arm.njnt]):
        return False
    rng = np.random.default_rng(0)
    lo, hi = arm.jnt_range[:, 0], arm.jnt_range[:, 1]
    da, dh = mujoco.MjData(arm), mujoco.MjData(held)
    for _ in range(n_probes):
        q = rng.uniform(lo - 0.02, hi + 0.02)
        qd = rng.normal(0.0, 10.0, nv)
        u = rng.uniform(arm.actuator_ctrlrange[:, 0], arm.actuator_ctrlrange[:, 1])
        for model, data in ((arm, da), (held, dh)):
            mujoco.mj_resetData(model, data)
            data.qpos[:nv], data.qvel[:nv], data.ctrl[:] = q, qd, u
            mujoco.mj_step(model, data)
        if not (np.array_equal(da.qpos, dh.qpos[:nv]) and np.array_equal(da.qvel, dh.qvel[:nv])):
            return False
        qdd = rng.normal(0.0, 100.0, nv)
        for model, data in ((arm, da), (held, dh)):
            data.qpos[:nv], data.qvel[:nv], data.qacc[:nv] = q, qd, qdd
            mujoco.mj_inverse(model, data)
        if not np.array_equal(da.qfrc_inverse, dh.qfrc_inverse[:nv]):
            return False
    return True


@functools.cache
def c_function(name: str) -> Any | None:
    """MuJoCo's C function ``name(const mjModel*, mjData*)`` (``mj_inverse``, ``mj_step``) as
    a ctypes function, from the library the bindings load (looked up once per name); None
    if it cannot be found."""
    folder = os.path.dirname(mujoco.__file__)
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        for path in sorted(glob.glob(os.path.join(folder, pattern))):
            try:
                library = ctypes.CDLL(path)
                prototype = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)
                return prototype((name, library))
            except (OSError, AttributeError):
                continue
    return None


def _compiled_kernel() -> tuple[Any, Any] | None:
    """(numba kernel, mj_inverse pointer), or None without numba or the C library."""
    try:
        from throw_env._compiled import inverse_dynamics_loop
    except ImportError:
        return None
    pointer = c_function("mj_inverse")
    return None if pointer is None else (inverse_dynamics_loop, pointer)


def compiled_available() -> bool:
    """Whether the compiled loops can run (numba installed, MuJoCo's C library found)."""
    return _compiled_kernel() is not None


class InverseDynamics:
    """Joint torques (N m) realizing (q, qd, qdd) at many points, by ``mj_inverse`` on one
    model; the first ``n`` degrees of freedom are set (the rest stay at rest). Each thread
    that calls it gets its own ``MjData``.

    Args:
        model: the model (e.g. :func:`arm_model`'s); read only.
        compiled: use the compiled loop (``None``: when numba is installed). The result does
            not depend on it: each point is one ``mj_inverse`` call.
    """

    def __init__(self, model: mujoco.MjModel, compiled: bool | None = None) -> None:
        self.model = model
        kernel = _compiled_kernel() if compiled is not False else None
        if compiled and kernel is None:
            raise ImportError(
                "the compiled inverse dynamics need numba: pip install 'basket-throw[fast]'"
            )
        self._kernel = kernel
        self._local = threading.local()

    @property
    def compiled(self) -> bool:
        """Whether the compiled loop runs."""
        return self._kernel is not None

    def __call__(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Torques (P, n) (N m) at P points (P, n) of positions (rad), velocities (rad/s) and
        accelerations (rad/s^2)."""
        q, qd, qdd = (np.ascontiguousarray(x, dtype=np.float64) for x in (q, qd, qdd))
        if not (q.ndim == 2 and q.shape == qd.shape == qdd.shape and q.shape[1] <= self.model.nv):
            raise ValueError(f"q, qd and qdd must have one shape (P, n <= nv), got {q.shape}")
        if not (np.isfinite(q).all() and np.isfinite(qd).all() and np.isfinite(qdd).all()):
            raise ValueError("inverse dynamics of non-finite states")
        data = getattr(self._local, "data", None)
        if data is None:
            data = self._local.data = mujoco.MjData(self.model)
        out, n = np.empty_like(q), q.shape[1]
        qpos, qvel, qacc, force = data.qpos[:n], data.qvel[:n], data.qacc[:n], data.qfrc_inverse
        if self._kernel is not None:
            kernel, pointer = self._kernel
            address = self.model._address, data._address
            kernel(pointer, *address, qpos, qvel, qacc, force[:n], q, qd, qdd, out)
            return out
        model, inverse = self.model, mujoco.mj_inverse
        for a, b, c, row in zip(q, qd, qdd, out, strict=True):
            qpos[:], qvel[:], qacc[:] = a, b, c
            inverse(model, data)
            row[:] = force[:n]
        return out
