"""The arm's simulation models, and the inverse dynamics of many reference points at once.

:func:`load_model` gives the scene as a simulation model (RK4, contacts disabled) and
:func:`held_model` its copy with the ball's mass lumped into the hand (the model up to the
release). Then the free ball body only serves rendering, the basket is a mocap body and
the geoms touch nothing (contacts are disabled): none of them changes a single bit of the
arm's motion, but MuJoCo still computes them every step. :func:`arm_model` compiles the
scene without them (no ball, basket, geoms, lights or cameras) and with the held model's
hand; a probe checks that it steps and inverts exactly like the held model (bit for bit),
else the held model itself is used. :class:`InverseDynamics` runs ``mj_inverse`` over many
points: in a compiled loop (numba) that calls MuJoCo's C function without holding the GIL,
or the same loop as Python on MuJoCo's Python bindings; both give the same bits.

The kernels (:func:`inverse_dynamics_loop`, :func:`throw_env.control.servo_steps`) are
plain Python functions; :func:`compiled_kernel` compiles one at its first compiled use
(numba's on-disk cache, :mod:`synthesis.user_cache`), so a process that never runs a
compiled loop never imports numba (0.3 s) nor starts its dispatcher (0.2 s).
"""

from __future__ import annotations

import copy
import ctypes
import functools
import glob
import os
import threading
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from synthesis.user_cache import njit
from throw_env.arm import DEFAULT_MODEL_PATH, JOINT_NAMES

__all__ = [
    "InverseDynamics",
    "arm_model",
    "c_function",
    "check_arm_layout",
    "compiled_available",
    "compiled_choice",
    "compiled_kernel",
    "held_model",
    "inverse_dynamics_loop",
    "load_model",
    "same_arm_dynamics",
]

_PASSIVE_BODIES = ("ball", "basket")


def load_model(model_path: str | Path | None = None) -> mujoco.MjModel:
    """The scene as a simulation model: RK4, contacts disabled, the free ball body
    gravity-compensated (it only serves rendering). Units: the MJCF's (SI)."""
    path = Path(model_path) if model_path is not None else DEFAULT_MODEL_PATH
    model = mujoco.MjModel.from_xml_path(str(path))
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    ball = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "ball")
    if ball >= 0:
        model.body_gravcomp[ball] = 1.0
    return model


def check_arm_layout(model: mujoco.MjModel) -> None:
    """Raise ValueError unless the arm's joints come first in ``model``'s qpos and qvel and
    its motors are the first actuators, in joint order (the layout the law relies on)."""
    jids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES]
    if min(jids) < 0:
        raise ValueError("the model lacks some of the arm's joints")
    arm = np.arange(len(JOINT_NAMES))
    if not (
        np.array_equal(model.jnt_qposadr[jids], arm) and np.array_equal(model.jnt_dofadr[jids], arm)
    ):
        raise ValueError("the arm's joints must come first in qpos and qvel")
    aids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in JOINT_NAMES]
    if not np.array_equal(aids, arm):
        raise ValueError("the arm's motors must be the first actuators, in joint order")


def held_model(model: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of ``model`` with the ball's mass and inertia lumped into the ``hand`` body
    (the body of the ``ball_site``, where the ball is held) as one rigid body; ``model``
    is not written. A model without a ball body is copied as it is."""
    held = copy.copy(model)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "ball_site")
    ball = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "ball")
    if site < 0 or ball < 0:
        return held
    hand = int(model.site_bodyid[site])
    mh, ch, ih = float(model.body_mass[hand]), model.body_ipos[hand], model.body_inertia[hand]
    mb, cb, ib = float(model.body_mass[ball]), model.site_pos[site], model.body_inertia[ball]
    mass = mh + mb
    com = (mh * ch + mb * cb) / mass
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.body_iquat[hand])
    rot = rot.reshape(3, 3)
    inertia = rot @ np.diag(ih) @ rot.T + np.eye(3) * ib.mean()
    for mass_i, c in ((mh, ch), (mb, cb)):
        d = c - com
        inertia += mass_i * ((d @ d) * np.eye(3) - np.outer(d, d))
    values, vectors = np.linalg.eigh(inertia)
    if np.linalg.det(vectors) < 0:
        vectors[:, 0] *= -1.0
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, vectors.ravel())
    held.body_mass[hand], held.body_ipos[hand] = mass, com
    held.body_iquat[hand], held.body_inertia[hand] = quat, values
    return held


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


def inverse_dynamics_loop(
    mj_inverse: Any,
    model: Any,
    data: Any,
    qpos: np.ndarray,
    qvel: np.ndarray,
    qacc: np.ndarray,
    force: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    out: np.ndarray,
) -> None:
    """For each row k: write (q, qd, qdd)[k] into ``data`` (through its views ``qpos``,
    ``qvel``, ``qacc``), call ``mj_inverse(model, data)`` and copy the first n entries of
    ``qfrc_inverse`` (the view ``force``) into ``out[k]`` (N m). Compiled
    (:func:`compiled_kernel`): MuJoCo's C function and the model's and data's addresses; as
    Python: the Python bindings'."""
    n = q.shape[1]
    for k in range(q.shape[0]):
        for j in range(n):
            qpos[j] = q[k, j]
            qvel[j] = qd[k, j]
            qacc[j] = qdd[k, j]
        mj_inverse(model, data)
        for j in range(n):
            out[k, j] = force[j]


@functools.cache
def compiled_available() -> bool:
    """Whether the compiled loops can run (numba importable with its JIT enabled, MuJoCo's
    C library found); imports numba (once per process). Without it the loops run as Python,
    the same bits, slower."""
    try:
        import numba
    except ImportError:
        return False
    return not numba.config.DISABLE_JIT and c_function("mj_step") is not None


@functools.cache
def compiled_kernel(kernel: Any) -> Any:
    """numba's compiled form of ``kernel`` (a loop of this package that calls a MuJoCo C
    function it is given), made at its first use and cached on disk: the same bits as
    ``kernel`` run as Python."""
    return njit(cache=True, nogil=True)(kernel)


def compiled_choice(compiled: bool | None) -> bool:
    """``compiled`` resolved: None means :func:`compiled_available`; True when the compiled
    loops cannot run raises ImportError."""
    if compiled is None:
        return compiled_available()
    if compiled and not compiled_available():
        raise ImportError("the compiled loops need numba's JIT and MuJoCo's C library")
    return bool(compiled)


class InverseDynamics:
    """Joint torques (N m) realizing (q, qd, qdd) at many points, by ``mj_inverse`` on one
    model; the first ``n`` degrees of freedom are set (the rest stay at rest). Each thread
    that calls it gets its own ``MjData``.

    Args:
        model: the model (e.g. :func:`arm_model`'s); read only.
        compiled: use the compiled loop, else its Python form (``None``:
            :func:`compiled_available`). The result does not depend on it: each point is one
            ``mj_inverse`` call.
    """

    def __init__(self, model: mujoco.MjModel, compiled: bool | None = None) -> None:
        self.model = model
        self.compiled = compiled_choice(compiled)
        """Whether the compiled loop runs."""
        self._local = threading.local()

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
        views = data.qpos[:n], data.qvel[:n], data.qacc[:n], data.qfrc_inverse[:n]
        if self.compiled:
            loop, inverse = compiled_kernel(inverse_dynamics_loop), c_function("mj_inverse")
            model, handle = self.model._address, data._address
        else:
            loop, inverse = inverse_dynamics_loop, mujoco.mj_inverse
            model, handle = self.model, data
        loop(inverse, model, handle, *views, q, qd, qdd, out)
        return out
