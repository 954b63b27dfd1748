"""The controller's law: how a commanded movement becomes joint torques and a release.

The only place that knows it: every throw (the env's, the executor's, the rendered one) is
planned by :meth:`ThrowController.plan` and stepped by :func:`servo_steps`, compiled by
numba or as its Python form ``servo_steps.py_func`` (the same code, the same bits);
:meth:`ThrowController.run` executes a plan to the release.

- RK4 at the model's timestep h (2 ms: the paper's 500 Hz servo rate), contacts disabled
  (the ball's flight is computed in closed form after release). Up to the release the
  ball's mass rides in the hand (:func:`throw_env.dynamics.held_model`); the plant is the
  arm alone (:func:`throw_env.dynamics.arm_model`), which steps exactly as the scene does.
- The plan, from the controller's model: the reference q_ref, qd_ref at the step starts
  t_k = k h, the feed-forward ``tau_ff`` by ``mj_inverse`` of the reference at mid-step,
  and the gains ``Kp = m_ii wn^2``, ``Kd = 2 m_ii wn`` from the joint-space inertia's
  diagonal at the start posture (ball held). The torque of step k, held over the step, is

      tau_k = drive_k - (Kp q_k + Kd qd_k),
      drive_k = tau_ff(t_k + h/2) + Kp q_ref(t_k) + Kd qd_ref(t_k),

  clamped by MuJoCo to the actuators' limits (``torque_saturated`` reports an excess).
- The release t_r = s_r T generally falls between steps: the last step is a partial one
  (:func:`release_steps`). The release state is the ``ball_site``'s position and its
  Jacobian times the joint velocities at t_r (:meth:`ThrowController.release`);
  :meth:`ThrowController.unstable` and :func:`tracking_summary` judge the run.

A robot that is not a perfect tracker enters here, each effect in one place: a controller
model other than the plant (``controller_model``: the plan's feed-forward and gains), the
plant's friction and rotor inertia (the plant model's ``dof_frictionloss``,
``dof_armature``), sensor noise on the fed-back q, qd and a torque lag or a transport
delay of whole servo cycles (per-step arrays and a small state of :func:`servo_steps`), a
release delay (the release time of :meth:`ThrowController.plan`) and a release-velocity
error (:meth:`ThrowController.finish`).
"""

from __future__ import annotations

import copy
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import mujoco
import numpy as np

from synthesis.bspline import SplineMovement
from synthesis.user_cache import njit
from throw_env.arm import JOINT_NAMES
from throw_env.dynamics import (
    InverseDynamics,
    arm_model,
    c_function,
    check_arm_layout,
    compiled_choice,
    held_model,
    load_model,
    python_form,
)

__all__ = [
    "DEFAULT_WN",
    "FATAL_WARNINGS",
    "MAX_JOINT_SPEED",
    "N_ARM",
    "ExecutionResult",
    "ServoPlan",
    "ServoRun",
    "ThrowController",
    "release_steps",
    "servo_steps",
    "tracking_summary",
]

DEFAULT_WN = 150.0
"""Natural frequency of the PD tracking loop (rad/s); unstable near 350 at 2 ms steps."""

MAX_JOINT_SPEED = 500.0
"""A joint speed above this (rad/s) marks a simulation as unstable."""

N_ARM = len(JOINT_NAMES)
"""The arm's joints (the first degrees of freedom and actuators of every model)."""

FATAL_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)
"""MuJoCo warnings that mean the simulation blew up (checking only these is cheaper)."""


@dataclass(frozen=True)
class ExecutionResult:
    """Outcome of executing one movement (SI units).

    Attributes:
        release_position: (3,) ball-centre world position at release (m).
        release_velocity: (3,) ball-centre world velocity at release (m/s).
        release_time: t_r = s_r T (s).
        tracking_rmse: RMS over the steps up to release and the 7 joints of
            q_ref - q (rad); NaN if unstable.
        max_tracking_error: largest |q_ref - q| over those steps and joints (rad); NaN if
            unstable.
        torque_saturated: whether any commanded torque exceeded its actuator limit.
        unstable: NaN/inf state, MuJoCo warnings or a joint speed above
            :data:`MAX_JOINT_SPEED`; the release state is then meaningless (set to zeros).
        n_steps: physics steps simulated (the partial release step counts as one).
    """

    release_position: np.ndarray
    release_velocity: np.ndarray
    release_time: float
    tracking_rmse: float
    max_tracking_error: float
    torque_saturated: bool
    unstable: bool
    n_steps: int


@dataclass(frozen=True)
class ServoPlan:
    """What the controller commands, servo cycle by servo cycle (SI units).

    Attributes:
        ref_q: (n, 7) q_ref at the step starts (rad), n >= :attr:`n_steps`.
        drive: (n, 7) ``tau_ff + Kp q_ref + Kd qd_ref`` per step (N m); a throw's has
            n_full + 1 rows, the last the partial step's (unused when ``partial`` is 0).
        kp: (7,) N m/rad.
        kd: (7,) N m s/rad.
        n_full: whole steps.
        partial: length of the partial last step (s), 0 if none.
        end_time: when the plan ends (s): the release for a throw.
    """

    ref_q: np.ndarray
    drive: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    n_full: int
    partial: float
    end_time: float

    @property
    def n_steps(self) -> int:
        """Steps in all (the partial step counts as one)."""
        return self.n_full + (1 if self.partial > 0 else 0)


@dataclass(frozen=True)
class ServoRun:
    """A plan being stepped on one simulation state (``data`` of ``model``), and the record
    of its steps: ``qs`` (n_steps, 7) the posture at each step's start (rad), ``taus``
    (n_steps, 7) the commanded torques (N m)."""

    model: mujoco.MjModel
    data: mujoco.MjData
    plan: ServoPlan
    qs: np.ndarray
    taus: np.ndarray


def release_steps(release_time: float, timestep: float) -> tuple[int, float]:
    """The steps to the release at ``release_time`` (s): the number of whole steps of
    ``timestep`` (s) and the remainder (s) of the partial last step (0 when none is needed)."""
    n_full = int(np.floor(release_time / timestep))
    partial = release_time - n_full * timestep
    if partial <= 1e-9 * timestep:
        partial = 0.0
    return n_full, partial


def tracking_summary(errors: np.ndarray, unstable: bool) -> tuple[float, float]:
    """RMS and largest absolute tracking error (rad) of one throw's (n, 7) errors
    q_ref - q, over the steps whose errors are finite; NaN for an unstable throw (its
    tracking means nothing), inf if no step was finite."""
    if unstable:
        return float("nan"), float("nan")
    finite = errors[np.all(np.isfinite(errors), axis=1)]
    if not finite.size:
        return float("inf"), float("inf")
    return float(np.sqrt(np.mean(finite**2))), float(np.abs(finite).max())


@njit(cache=True, nogil=True)
def servo_steps(
    mj_step: Any,
    model: Any,
    data: Any,
    qpos: np.ndarray,
    qvel: np.ndarray,
    ctrl: np.ndarray,
    drive: np.ndarray,
    kp: np.ndarray,
    kd: np.ndarray,
    qs: np.ndarray,
    taus: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """The law's servo cycles, one per row k of ``qs``: read the posture q (rad) and velocity
    qd (rad/s) of ``data`` (through its views ``qpos``, ``qvel``), record ``qs[k] = q``,
    command ``taus[k] = drive[k] - (kp q + kd qd)`` (N m) through ``ctrl`` and call
    ``mj_step(model, data)``. Compiled: MuJoCo's C function and the model's and data's
    addresses; ``servo_steps.py_func``: ``mujoco.mj_step`` and the objects."""
    n = kp.shape[0]
    for k in range(qs.shape[0]):
        for j in range(n):
            q = qpos[j]
            tau = drive[k, j] - (kp[j] * q + kd[j] * qvel[j])
            qs[k, j] = q
            taus[k, j] = tau
            ctrl[j] = tau
        mj_step(model, data)


class ThrowController:
    """Computed-torque + PD execution of joint-space movements: the plan and the steps.

    The controller owns its models: the scene (:attr:`model`, the follow-through's), the
    scene with the ball in the hand (:attr:`held_model`), the plant stepped up to the
    release (:attr:`plant`, the arm alone) and the controller's model of it
    (:attr:`controller_model`, the plant itself: a perfect model). Its scratch state is per
    thread: one controller may execute movements in several threads at once.

    Args:
        model_path: the scene (default: the package's), loaded by
            :func:`throw_env.dynamics.load_model`.
        wn: PD natural frequency (rad/s).
        compiled: step in the compiled loops, else in their Python form (``None``: when
            numba's JIT can run). The results do not depend on it.
    """

    def __init__(
        self,
        model_path: str | Path | None = None,
        wn: float = DEFAULT_WN,
        compiled: bool | None = None,
    ) -> None:
        if not (np.isfinite(wn) and wn > 0):
            raise ValueError(f"wn must be a positive frequency (rad/s), got {wn}")
        self.model = load_model(model_path)
        """The scene without the ball in the hand (the follow-through's); read-only."""
        self.wn = float(wn)
        self.timestep = float(self.model.opt.timestep)
        check_arm_layout(self.model)
        self.held_model = held_model(self.model)
        """The scene with the ball's mass lumped into the hand (up to the release)."""
        self.plant = arm_model(self.held_model, model_path)
        """The model stepped up to the release: the arm alone (or :attr:`held_model`)."""
        self.controller_model = self.plant
        """The controller's model of the plant (feed-forward, gains)."""
        self.compiled = compiled_choice(compiled)
        self.torque_limits = np.abs(self.model.actuator_forcerange[:N_ARM]).min(axis=1)
        self.site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, "ball_site")
        self.ball_body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "ball")
        joint = self.model.body_jntadr[self.ball_body] if self.ball_body >= 0 else -1
        self.ball_qadr = int(self.model.jnt_qposadr[joint]) if joint >= 0 else -1
        self.ball_vadr = int(self.model.jnt_dofadr[joint]) if joint >= 0 else -1
        self._inverse = InverseDynamics(self.controller_model, self.compiled)
        self._inverse_free = InverseDynamics(self.model, self.compiled)
        self._local = threading.local()

    def _workspace(self) -> SimpleNamespace:
        """This thread's scratch state: data of the plant and for the gains, copies of the
        stepped models for partial steps (their timestep varies), the release Jacobian."""
        ws = getattr(self._local, "ws", None)
        if ws is None:
            ws = self._local.ws = SimpleNamespace(
                plant=mujoco.MjData(self.plant),
                gains=mujoco.MjData(self.controller_model),
                partial={},
                # the Jacobian in the scene's layout, so that J qd sums alike on every plant
                jac=np.zeros((3, self.held_model.nv)),
            )
        return ws

    # -------------------------------------------------------------------- plan
    def gains(self, q0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """PD gains Kp (N m/rad) and Kd (N m s/rad), each (7,), at posture q0 (rad), with
        the ball held, from the controller's model."""
        model, data = self.controller_model, self._workspace().gains
        data.qpos[:N_ARM] = q0
        mujoco.mj_fwdPosition(model, data)
        full = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, full)
        m_ii = np.diag(full)[:N_ARM]
        return m_ii * self.wn**2, 2.0 * m_ii * self.wn

    def plan(self, movements: Sequence[SplineMovement]) -> list[ServoPlan]:
        """The servo cycles of each of ``movements`` (joint space, 7 DoF) up to its release
        (the feed-forward of all of them in one pass)."""
        h, refs, mids = self.timestep, [], []
        for movement in movements:
            if movement.n_dof != N_ARM:
                raise ValueError(f"movements must have {N_ARM} joints, got {movement.n_dof}")
            n_full, partial = release_steps(movement.release_time, h)
            t_start = np.arange(n_full) * h
            t_mid = np.append(t_start + 0.5 * h, n_full * h + 0.5 * partial)
            times = np.concatenate([t_start, [n_full * h], t_mid])
            q, qd = movement.position(times), movement.velocity(times)
            refs.append((q[: n_full + 1], qd[: n_full + 1], n_full, partial))
            mids.append((q[n_full + 1 :], qd[n_full + 1 :], movement.acceleration(t_mid)))
        if not refs:
            return []
        ff = self._inverse(*(np.concatenate([m[i] for m in mids]) for i in range(3)))
        plans, start = [], 0
        for (q, qd, n_full, partial), movement in zip(refs, movements, strict=True):
            kp, kd = self.gains(q[0])
            drive = ff[start : start + n_full + 1] + kp * q + kd * qd
            start += n_full + 1
            plans.append(ServoPlan(q, drive, kp, kd, n_full, partial, movement.release_time))
        return plans

    def follow_through(self, movement: SplineMovement, plan: ServoPlan, hold: float) -> ServoPlan:
        """The servo cycles after ``movement``'s release (``plan``) to T and ``hold`` s more
        at the last posture, the ball's mass removed, with ``plan``'s gains."""
        h, duration = self.timestep, movement.duration
        t_r = movement.release_time
        times = t_r + h * np.arange(1, int(np.ceil((duration + hold - t_r) / h)) + 1)
        start = times - h
        mid = np.minimum(start + 0.5 * h, duration)
        ref_q = movement.position(np.minimum(start, duration))
        ref_qd = movement.velocity(np.minimum(start, duration))
        ref_qd = np.where((start < duration)[:, None], ref_qd, 0.0)
        moving = (start + 0.5 * h < duration)[:, None]
        ff = self._inverse_free(
            movement.position(mid),
            np.where(moving, movement.velocity(mid), 0.0),
            np.where(moving, movement.acceleration(mid), 0.0),
        )
        drive = ff + plan.kp * ref_q + plan.kd * ref_qd
        end = float(times[-1]) if len(times) else t_r
        return ServoPlan(ref_q, drive, plan.kp, plan.kd, len(times), 0.0, end)

    # -------------------------------------------------------------------- steps
    def start(self, model: mujoco.MjModel, data: mujoco.MjData, plan: ServoPlan) -> ServoRun:
        """Reset ``data`` (of ``model``) to the arm at rest at the plan's first posture and
        :meth:`resume` from there."""
        mujoco.mj_resetData(model, data)
        data.qpos[:N_ARM] = plan.ref_q[0]
        return self.resume(model, data, plan)

    @staticmethod
    def resume(model: mujoco.MjModel, data: mujoco.MjData, plan: ServoPlan) -> ServoRun:
        """A run of ``plan`` on ``model`` from ``data``'s present state (e.g. the
        follow-through after the release)."""
        record = np.empty((plan.n_steps, N_ARM)), np.empty((plan.n_steps, N_ARM))
        return ServoRun(model, data, plan, *record)

    def steps(self, run: ServoRun, first: int = 0, stop: int | None = None) -> None:
        """Run the servo cycles ``first`` to ``stop`` (default: the last) of ``run``'s plan,
        recording each step's posture and torque; the partial step runs on this thread's
        copy of the model with the remainder as its timestep."""
        plan, data = run.plan, run.data
        stop = plan.n_steps if stop is None else stop
        views = data.qpos[:N_ARM], data.qvel[:N_ARM], data.ctrl[:N_ARM]
        gains = plan.kp, plan.kd
        whole = min(stop, plan.n_full)
        if first < whole:
            kernel, *handles = self._handles(run.model, data)
            rows = slice(first, whole)
            kernel(*handles, *views, plan.drive[rows], *gains, run.qs[rows], run.taus[rows])
        if stop > plan.n_full >= first and plan.partial > 0:
            partial = self._workspace().partial
            if id(run.model) not in partial:
                partial[id(run.model)] = copy.copy(run.model)
            partial[id(run.model)].opt.timestep = plan.partial
            kernel, *handles = self._handles(partial[id(run.model)], data)
            last = slice(plan.n_full, plan.n_full + 1)
            kernel(*handles, *views, plan.drive[last], *gains, run.qs[last], run.taus[last])

    def _handles(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple[Any, ...]:
        """The kernel and its ``mj_step``, model and data arguments."""
        if self.compiled:
            return servo_steps, c_function("mj_step"), model._address, data._address
        return python_form(servo_steps), mujoco.mj_step, model, data

    # ------------------------------------------------------------------ release
    def release(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Ball-site position (m) and velocity (m/s) of ``data``'s state (of ``model``)."""
        jac = self._workspace().jac
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "ball_site")
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        own = jac if model.nv == jac.shape[1] else np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, data, own, None, site)
        jac[:, : model.nv] = own
        return data.site_xpos[site].copy(), jac[:, :N_ARM] @ data.qvel[:N_ARM]

    @staticmethod
    def unstable(data: mujoco.MjData, position: np.ndarray, velocity: np.ndarray) -> bool:
        """Whether a run blew up: a fatal MuJoCo warning (:data:`FATAL_WARNINGS`), a
        non-finite arm state or release state (``position`` (3,) m, ``velocity`` (3,) m/s),
        or a joint speed above :data:`MAX_JOINT_SPEED`."""
        if any(data.warning[int(w)].number > 0 for w in FATAL_WARNINGS):
            return True
        q, qd = data.qpos[:N_ARM], data.qvel[:N_ARM]
        with np.errstate(invalid="ignore"):
            return bool(
                not (np.isfinite(q).all() and np.isfinite(qd).all())
                or np.abs(qd).max() > MAX_JOINT_SPEED
                or not (np.isfinite(position).all() and np.isfinite(velocity).all())
            )

    def finish(self, run: ServoRun) -> ExecutionResult:
        """The result of a throw's ``run``, stepped to its release."""
        position, velocity = self.release(run.model, run.data)
        unstable = self.unstable(run.data, position, velocity)
        if unstable:
            position, velocity = np.zeros(3), np.zeros(3)
        plan = run.plan
        rmse, max_err = tracking_summary(plan.ref_q[: plan.n_steps] - run.qs, unstable)
        return ExecutionResult(
            release_position=position,
            release_velocity=velocity,
            release_time=plan.end_time,
            tracking_rmse=rmse,
            max_tracking_error=max_err,
            torque_saturated=bool(np.any(np.abs(run.taus) > self.torque_limits)),
            unstable=unstable,
            n_steps=plan.n_steps,
        )

    def run(self, plan: ServoPlan) -> ExecutionResult:
        """Execute a throw's ``plan`` from rest at its first posture to its release, on the
        plant (this thread's state); never raises on an unstable run."""
        run = self.start(self.plant, self._workspace().plant, plan)
        self.steps(run)
        return self.finish(run)

    # ------------------------------------------------------------------- scene
    def pose_ball(self, data: mujoco.MjData, pos: np.ndarray, vel: np.ndarray) -> None:
        """Put the (drawn) ball's centre at ``pos`` (3,) (m) moving at ``vel`` (3,) (m/s),
        unrotated; a model without a ball is left alone. Kinematics are not recomputed."""
        if self.ball_qadr < 0:
            return
        data.qpos[self.ball_qadr : self.ball_qadr + 3] = pos
        data.qpos[self.ball_qadr + 3 : self.ball_qadr + 7] = (1.0, 0.0, 0.0, 0.0)
        data.qvel[self.ball_vadr : self.ball_vadr + 3] = vel
        data.qvel[self.ball_vadr + 3 : self.ball_vadr + 6] = 0.0

    def pose(self, data: mujoco.MjData, q: np.ndarray) -> None:
        """Reset ``data`` (of the scene) to the arm at rest at posture ``q`` (7,) (rad)
        holding the ball, with kinematics up to date (e.g. to render a throw's start)."""
        mujoco.mj_resetData(self.model, data)
        data.qpos[:N_ARM] = q
        mujoco.mj_kinematics(self.model, data)
        self.pose_ball(data, data.site_xpos[self.site].copy(), np.zeros(3))
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_comPos(self.model, data)
