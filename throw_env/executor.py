"""Many throws at once: :class:`ThrowController`'s law, in compiled loops or ``mujoco.batch``.

:class:`BatchExecutor` executes B joint-space movements with exactly the law of
:meth:`throw_env.control.ThrowController.execute` (up to the release): from rest at the
movement's first posture, one zero-order-hold torque per 2 ms step,

    tau_k = tau_ff(t_k + h/2) + Kp (q_ref(t_k) - q_k) + Kd (qd_ref(t_k) - qd_k),

with the feed-forward ``tau_ff`` from ``mj_inverse`` of the reference at mid-step, the gains
from the joint-space inertia at the start posture (ball held), the torque clamped by the
actuators, a partial last step to reach t_r = s_r T exactly, and the release state (the
``ball_site``'s position, its Jacobian times the joint velocities) at t_r. The references,
feed-forward and gains of all throws are computed first (the feed-forward shared among
``n_threads`` threads); then the throws are stepped:

- with numba (the ``fast`` extra): each throw in a compiled loop of the PD law and
  ``mj_step`` on one ``MjData`` (no Python per step, the GIL released), the throws shared
  among the threads;
- without: side by side by ``mujoco.batch`` on the threads, the PD law in numpy across the
  throws; throws of different lengths are ragged (a released throw is not stepped any more).

The result equals :meth:`ThrowController.execute` bit for bit, throw by throw, whatever the
engine, the batch's composition and the number of threads: each simulation is stepped as
``mj_step`` steps it, each feed-forward point is one ``mj_inverse``, and every per-throw
sum is taken over the same numbers in the same order. The simulated model is the arm alone
(:func:`throw_env.dynamics.arm_model`: the scene's passive parts removed), whose dynamics
equal the controller's held model bit for bit.
"""

from __future__ import annotations

import copy
import itertools
import os
import threading
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, fields
from pathlib import Path

import mujoco
import mujoco.batch
import numpy as np
from scipy.interpolate import BSpline

from synthesis.bspline import DEGREE, SplineMovement
from synthesis.lwr import SynthesisBatch
from throw_env.control import (
    _FATAL_WARNINGS,
    DEFAULT_WN,
    MAX_JOINT_SPEED,
    N_ARM,
    ExecutionResult,
    ThrowController,
    load_model,
    release_steps,
    tracking_summary,
)
from throw_env.dynamics import InverseDynamics, arm_model, c_function, compiled_available

__all__ = [
    "BATCH_THROWS_PER_THREAD",
    "BatchExecution",
    "BatchExecutor",
    "available_cores",
    "default_threads",
]

Movements = SynthesisBatch | Sequence[SplineMovement]


def available_cores() -> int:
    """CPU cores this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


BATCH_THROWS_PER_THREAD = 4
"""Throws per call that each ``mujoco.batch`` thread gets at least by default
(:func:`default_threads`). Measured on 2 cores (16-knot actions, vector env steps alone,
throws/s with 1 / 2 threads): 306 / 248 at 2 throws per step, 337 / 343 at 4, 366 / 403 at
8, 392 / 427 at 16, 417 / 640 at 64: below about 4 throws per thread, the threads' Python
parts (the PD law between the steps) wait for each other more than the simulations gain.
The compiled engine has no Python per step: one throw per thread is enough."""


def default_threads(n_throws: int, compiled: bool | None = None) -> int:
    """Threads for calls of ``n_throws`` throws: every available core, but at most one per
    throw with the compiled engine (``compiled``; None: whether numba is installed) and one
    per :data:`BATCH_THROWS_PER_THREAD` throws with ``mujoco.batch``; at least one."""
    if compiled is None:
        compiled = compiled_available()
    per_thread = 1 if compiled else BATCH_THROWS_PER_THREAD
    return max(1, min(available_cores(), int(n_throws) // per_thread))


@dataclass(frozen=True)
class BatchExecution:
    """Per-throw results of :meth:`BatchExecutor.execute`, each array of length B (SI units);
    entry i is :class:`throw_env.control.ExecutionResult`'s field of throw i.

    Attributes:
        release_position: (B, 3) ball-centre world position at release (m).
        release_velocity: (B, 3) ball-centre world velocity at release (m/s).
        release_time: (B,) t_r = s_r T (s).
        tracking_rmse: (B,) RMS of q_ref - q up to release (rad).
        max_tracking_error: (B,) largest |q_ref - q| up to release (rad).
        torque_saturated: (B,) whether a commanded torque exceeded its actuator limit.
        unstable: (B,) whether the simulation diverged (its release state is then zeros).
        n_steps: (B,) physics steps simulated (the partial release step counts as one).
    """

    release_position: np.ndarray
    release_velocity: np.ndarray
    release_time: np.ndarray
    tracking_rmse: np.ndarray
    max_tracking_error: np.ndarray
    torque_saturated: np.ndarray
    unstable: np.ndarray
    n_steps: np.ndarray

    def __len__(self) -> int:
        return len(self.n_steps)

    def result(self, index: int) -> ExecutionResult:
        """Throw ``index`` as the controller's :class:`ExecutionResult`."""
        return ExecutionResult(
            release_position=self.release_position[index].copy(),
            release_velocity=self.release_velocity[index].copy(),
            release_time=float(self.release_time[index]),
            tracking_rmse=float(self.tracking_rmse[index]),
            max_tracking_error=float(self.max_tracking_error[index]),
            torque_saturated=bool(self.torque_saturated[index]),
            unstable=bool(self.unstable[index]),
            n_steps=int(self.n_steps[index]),
        )


@dataclass
class _Plan:
    """One chunk's references, sorted by decreasing number of steps (index j)."""

    order: np.ndarray  # (b,) throw index of sorted slot j
    n_full: np.ndarray  # (b,) whole steps
    partial: np.ndarray  # (b,) length of the partial last step (s), 0 if none
    n_total: np.ndarray  # (b,) steps in all
    ref_q: np.ndarray  # (K + 1, b, 7) q_ref at the step starts (rad)
    drive: np.ndarray  # (K + 1, b, 7) tau_ff + Kp q_ref + Kd qd_ref (N m)
    kp: np.ndarray  # (b, 7) N m/rad
    kd: np.ndarray  # (b, 7) N m s/rad
    release_time: np.ndarray  # (b,) s


def _columns(run: BatchExecution) -> list[np.ndarray]:
    return [getattr(run, f.name) for f in fields(BatchExecution)]


def _reference(
    movement: SplineMovement, t: np.ndarray, start: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions (rad) and velocities (rad/s) at times ``t`` (s), accelerations (rad/s^2) at
    ``t[start:]``: the values of ``movement.position`` etc., computed alike in fewer calls."""
    duration = movement.duration
    spline = BSpline(movement.knots, movement.coefficients, DEGREE, extrapolate=False)
    phase = np.clip(t, 0.0, duration) / duration
    return (
        spline(phase, 0) / duration**0,
        spline(phase, 1) / duration**1,
        spline(phase[start:], 2) / duration**2,
    )


class _CompiledThrows:
    """Throws stepped one by one in a compiled loop on one ``MjData`` each (no per-step
    Python, the GIL released: threads run throws side by side): the batch's law and
    ``mj_step`` calls, hence its bits, without its per-step overhead."""

    def __init__(self, model: mujoco.MjModel) -> None:
        from throw_env._compiled import pd_steps

        self.model = model
        self._kernel, self._step = pd_steps, c_function("mj_step")
        self._local = threading.local()

    def _own(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """This thread's data, and its model for partial last steps (its own timestep)."""
        own = getattr(self._local, "own", None)
        if own is None:
            own = self._local.own = (copy.copy(self.model), mujoco.MjData(self.model))
        return own

    def run(self, plan: _Plan, slots: range, out: tuple[np.ndarray, ...]) -> None:
        """Simulate the plan's throws in ``slots``, writing their final qpos, qvel, fatal
        warning flag, and postures (rad) and torques (N m) of every step into the rows or
        columns ``slots`` of ``out`` = (qpos (b, nq), qvel (b, nv), warned (b,), qs (K, b, 7),
        taus (K, b, 7)), as :meth:`BatchExecutor._execute_batch` computes them."""
        last_step, data = self._own()
        model, kernel, step = self.model, self._kernel, self._step
        qpos, qvel, warned, qs, taus = out
        views = data.qpos[:N_ARM], data.qvel[:N_ARM], data.ctrl[:N_ARM]
        for j in slots:
            mujoco.mj_resetData(model, data)
            data.qpos[:N_ARM] = plan.ref_q[0, j]
            n_full, n = int(plan.n_full[j]), int(plan.n_total[j])
            drive, gains = np.ascontiguousarray(plan.drive[:n, j]), (plan.kp[j], plan.kd[j])
            kernel(step, model._address, data._address, *views, drive[:n_full], *gains,
                   qs[:n_full, j], taus[:n_full, j])  # fmt: skip
            if n > n_full:
                last_step.opt.timestep = plan.partial[j]
                kernel(step, last_step._address, data._address, *views, drive[n_full:], *gains,
                       qs[n_full:n, j], taus[n_full:n, j])  # fmt: skip
            qpos[j], qvel[j] = data.qpos, data.qvel
            warned[j] = any(data.warning[int(w)].number > 0 for w in _FATAL_WARNINGS)


class BatchExecutor:
    """Executes many movements at once with :class:`ThrowController`'s law (see the module).

    An executor runs its own threads; it must not be called from several threads at once
    (make one per thread).

    Args:
        model_path: the scene (default: the package's); loaded by
            :func:`throw_env.control.load_model`.
        wn: PD natural frequency (rad/s).
        n_threads: threads that step the simulations and evaluate the feed-forward;
            ``None`` for every available core.
        chunk_size: throws simulated together at most (bounds the memory: about 0.1 MB
            per throw and second of release time).
        compiled: evaluate the feed-forward and step the throws in compiled loops (numba);
            ``None``: when numba is installed. The results do not depend on it.
    """

    def __init__(
        self,
        model_path: str | Path | None = None,
        wn: float = DEFAULT_WN,
        n_threads: int | None = 1,
        chunk_size: int = 512,
        compiled: bool | None = None,
    ) -> None:
        n_threads = available_cores() if n_threads is None else int(n_threads)
        if n_threads < 1 or int(chunk_size) < 1:
            raise ValueError(
                f"n_threads and chunk_size must be positive, got {n_threads}, {chunk_size}"
            )
        self.controller = ThrowController(load_model(model_path), wn)
        """The reference controller (same model, same gains); the single-throw law."""
        self.model = arm_model(self.controller.held_model, model_path)
        """The simulated model: the arm alone, or the held model if that is not exact."""
        self.n_threads = n_threads
        self.chunk_size = int(chunk_size)
        self.timestep = self.controller.timestep
        self._inverse = InverseDynamics(self.model, compiled)
        self._site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, "ball_site")
        self._data = mujoco.MjData(self.model)  # for the release kinematics
        self._jac_arm = np.zeros((3, self.model.nv))
        # the release Jacobian in the controller's layout, so that J qd sums alike
        self._jac = np.zeros((3, self.controller.held_model.nv))
        self._sims: mujoco.batch.Batch | None = None
        self._compiled = _CompiledThrows(self.model) if self.compiled else None
        self._pool = ThreadPoolExecutor(n_threads, "executor") if n_threads > 1 else None

    @property
    def compiled(self) -> bool:
        """Whether the feed-forward and the steps run in the compiled loops."""
        return self._inverse.compiled

    def close(self) -> None:
        """Stop the threads."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    # ---------------------------------------------------------------- execute
    def execute(self, movements: Movements) -> BatchExecution:
        """Execute B joint-space movements (7 DoF), each from rest at its first posture.

        Args:
            movements: a :class:`synthesis.lwr.SynthesisBatch` or a sequence of
                :class:`synthesis.bspline.SplineMovement` (any knots).

        Returns:
            A :class:`BatchExecution`; never raises on an unstable simulation.
        """
        if isinstance(movements, SynthesisBatch):
            movements = [movements.movement(i) for i in range(len(movements))]
        movements = list(movements)
        for m in movements:
            if not isinstance(m, SplineMovement):
                raise TypeError(f"movements must be SplineMovements, got {type(m).__name__}")
            if m.n_dof != N_ARM:
                raise ValueError(f"movements must have {N_ARM} joint dimensions, got {m.n_dof}")
        parts = [
            self._execute_chunk(movements[s : s + self.chunk_size])
            for s in range(0, len(movements), self.chunk_size)
        ]
        if not parts:
            return self._empty()
        return BatchExecution(*(np.concatenate(x) for x in zip(*map(_columns, parts), strict=True)))

    @staticmethod
    def _empty() -> BatchExecution:
        none, flags = np.zeros(0), np.zeros(0, dtype=bool)
        return BatchExecution(
            np.zeros((0, 3)), np.zeros((0, 3)), none, none, none, flags, flags,
            np.zeros(0, dtype=np.int64),
        )  # fmt: skip

    # ----------------------------------------------------------------- stages
    def _plan(self, movements: list[SplineMovement]) -> _Plan:
        """References, feed-forward and gains, exactly as the controller computes them."""
        h, b = self.timestep, len(movements)
        steps = [release_steps(m.release_time, h) for m in movements]
        n_full = np.array([s[0] for s in steps])
        partial = np.array([s[1] for s in steps])
        n_total = n_full + (partial > 0)
        refs, mids = [], []
        for m, (nf, part) in zip(movements, steps, strict=True):
            t_start = np.arange(nf) * h
            t_ref = np.append(t_start, nf * h)
            t_mid = np.append(t_start + 0.5 * h, nf * h + 0.5 * part)
            pos, vel, acc = _reference(m, np.concatenate([t_ref, t_mid]), nf + 1)
            refs.append((pos[: nf + 1], vel[: nf + 1]))
            mids.append((pos[nf + 1 :], vel[nf + 1 :], acc))
        ff = self._feedforward(*(np.concatenate([x[i] for x in mids]) for i in range(3)))
        offsets = np.cumsum([0, *(n_full + 1)])
        order = np.argsort(-n_total, kind="stable")
        k_max = int(n_total.max())
        ref_q = np.zeros((k_max + 1, b, N_ARM))
        drive = np.zeros((k_max + 1, b, N_ARM))
        kp, kd = np.empty((b, N_ARM)), np.empty((b, N_ARM))
        for j, i in enumerate(order):
            rq, rqd = refs[i]
            kp[j], kd[j] = self.controller.gains(rq[0])
            drive[: n_full[i] + 1, j] = ff[offsets[i] : offsets[i + 1]] + kp[j] * rq + kd[j] * rqd
            ref_q[: n_full[i] + 1, j] = rq
        return _Plan(
            order=order,
            n_full=n_full[order],
            partial=partial[order],
            n_total=n_total[order],
            ref_q=ref_q,
            drive=drive,
            kp=kp,
            kd=kd,
            release_time=np.array([m.release_time for m in movements])[order],
        )

    def _feedforward(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """``mj_inverse`` at every point, the points shared among the threads."""
        if self._pool is None or len(q) < 256:
            return self._inverse(q, qd, qdd)
        bounds = np.linspace(0, len(q), self.n_threads + 1).astype(int).tolist()
        slices = [slice(a, b) for a, b in itertools.pairwise(bounds)]
        parts = self._pool.map(lambda s: self._inverse(q[s], qd[s], qdd[s]), slices)
        return np.concatenate(list(parts))

    def _execute_chunk(self, movements: list[SplineMovement]) -> BatchExecution:
        plan = self._plan(movements)
        if self._compiled is not None:
            return self._execute_compiled(plan)
        return self._execute_batch(plan)

    def _execute_compiled(self, plan: _Plan) -> BatchExecution:
        """The plan's throws stepped one by one in the compiled loop, shared among the threads."""
        b, k_max = len(plan.order), int(plan.n_total[0])
        out = (
            np.zeros((b, self.model.nq)),
            np.zeros((b, self.model.nv)),
            np.zeros(b, dtype=bool),
            np.zeros((k_max, b, N_ARM)),
            np.zeros((k_max, b, N_ARM)),
        )
        if self._pool is None or b == 1:
            self._compiled.run(plan, range(b), out)
        else:  # every thread takes every n-th throw: the throws are sorted by length
            n = self.n_threads
            list(self._pool.map(lambda i: self._compiled.run(plan, range(i, b, n), out), range(n)))
        return self._finish(plan, *out)

    def _execute_batch(self, plan: _Plan) -> BatchExecution:
        """The plan's throws stepped side by side by ``mujoco.batch``."""
        b, k_max = len(plan.order), int(plan.n_total[0])
        if self._sims is None or self._sims.nsim < b:
            self._sims = mujoco.batch.Batch(self.model, b, nthread=self.n_threads)
        sims = self._sims
        every = sims.nsim == b
        sims.reset(ids=None if every else np.arange(b, dtype=np.int32), stage=0)
        timestep = sims.expand("opt.timestep")
        timestep[:] = self.timestep
        qpos, qvel, ctrl = sims.qpos, sims.qvel, sims.ctrl
        qpos[:b, :N_ARM] = plan.ref_q[0]
        qs = np.zeros((k_max, b, N_ARM))
        taus = np.zeros((k_max, b, N_ARM))
        active = (plan.n_total[None, :] > np.arange(k_max)[:, None]).sum(axis=1)
        ends = {int(k): np.flatnonzero((plan.n_full == k) & (plan.partial > 0)) for k in
                np.unique(plan.n_full[plan.partial > 0])}  # fmt: skip
        kp, kd, drive = plan.kp, plan.kd, plan.drive
        views = {  # per number m of throws still running: their state, gains and ids
            m: (
                qpos[:m, :N_ARM],
                qvel[:m, :N_ARM],
                ctrl[:m, :N_ARM],
                kp[:m],
                kd[:m],
                None if (every and m == b) else np.arange(m, dtype=np.int32),
            )
            for m in np.unique(active).tolist()
        }
        for k, m in enumerate(active.tolist()):
            q, qd, u, kp_m, kd_m, ids = views[m]
            qs[k, :m] = q
            u[:] = np.subtract(drive[k, :m], kp_m * q + kd_m * qd, out=taus[k, :m])
            if k in ends:
                timestep[ends[k]] = plan.partial[ends[k]]
            sims.step(ids=ids)
        warned = np.zeros(b, dtype=bool)
        for w in _FATAL_WARNINGS:
            warned |= sims.warning[:b, int(w), 1] > 0
        return self._finish(plan, sims.qpos[:b], sims.qvel[:b], warned, qs, taus)

    def _finish(
        self,
        plan: _Plan,
        qpos: np.ndarray,
        qvel: np.ndarray,
        warned: np.ndarray,
        qs: np.ndarray,
        taus: np.ndarray,
    ) -> BatchExecution:
        """Release states, instability and tracking, per throw as the controller does, from
        the final states (b, nq), (b, nv), the fatal-warning flags (b,), and the postures
        (rad) and torques (N m) of every step (K, b, 7)."""
        b = len(plan.order)
        errors = plan.ref_q[: len(qs)] - qs
        saturated = (np.abs(taus) > self.controller.torque_limits).any(axis=(0, 2))
        arm_q, arm_qd = qpos[:, :N_ARM], qvel[:, :N_ARM]
        with np.errstate(invalid="ignore"):
            unstable = (
                warned
                | ~np.isfinite(arm_q).all(axis=1)
                | ~np.isfinite(arm_qd).all(axis=1)
                | (np.abs(arm_qd).max(axis=1) > MAX_JOINT_SPEED)
            )
        pos, vel = np.zeros((b, 3)), np.zeros((b, 3))
        rmse, max_err = np.zeros(b), np.zeros(b)
        data, model, site = self._data, self.model, self._site
        for j in range(b):
            data.qpos[:] = qpos[j]
            data.qvel[:] = qvel[j]
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            mujoco.mj_jacSite(model, data, self._jac_arm, None, site)
            self._jac[:, : model.nv] = self._jac_arm
            p = data.site_xpos[site].copy()
            v = self._jac[:, :N_ARM] @ data.qvel[:N_ARM]
            if not (np.isfinite(p).all() and np.isfinite(v).all()):
                unstable[j] = True
            if not unstable[j]:
                pos[j], vel[j] = p, v
            n = int(plan.n_total[j])
            rmse[j], max_err[j] = tracking_summary(
                np.ascontiguousarray(errors[:n, j]), bool(unstable[j])
            )
        back = np.empty(b, dtype=np.int64)
        back[plan.order] = np.arange(b)
        return BatchExecution(
            release_position=pos[back],
            release_velocity=vel[back],
            release_time=plan.release_time[back],
            tracking_rmse=rmse[back],
            max_tracking_error=max_err[back],
            torque_saturated=saturated[back],
            unstable=unstable[back],
            n_steps=plan.n_total[back].astype(np.int64),
        )
