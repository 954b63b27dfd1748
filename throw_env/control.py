"""The controller's law: how a commanded movement becomes joint torques and a release.

The only place that knows it: every throw (the env's, the executor's, the rendered one) is
planned by :meth:`ThrowController.plan` and stepped by :func:`servo_steps`, compiled by
numba (:func:`throw_env.dynamics.compiled_kernel`) or run as Python (the same code, the
same bits);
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
import dataclasses
import threading
from collections.abc import Sequence
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import mujoco
import numpy as np

from synthesis.bspline import SplineMovement
from throw_env.arm import JOINT_NAMES
from throw_env.dynamics import (
    InverseDynamics,
    arm_model,
    c_function,
    check_arm_layout,
    compiled_available,
    compiled_choice,
    compiled_kernel,
    held_model,
    load_model,
)
from throw_env.robot import RobotInstance, ThrowNoise
from throw_env.servo import (
    ExecutionResult,
    ServoPlan,
    ServoRun,
    release_steps,
    tracking_summary,
)

__all__ = [
    "DEFAULT_WN",
    "FATAL_WARNINGS",
    "MAX_JOINT_SPEED",
    "N_ARM",
    "WARM_UP_THROWS",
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

WARM_UP_THROWS = 200
"""Throws a controller made with ``compiled=None`` plans as Python before it compiles its
loops. A throw as Python costs about 2 ms more than compiled, numba's import and start-up
about 0.5 s once: a process that throws fewer never pays for numba, and one that throws
more pays at most about twice the least it could (``docs/speed.md``, the cold start)."""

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
_FATAL_INDEX = np.array([int(w) for w in FATAL_WARNINGS])
"""Their rows in ``data.warning``."""

_NO_CYCLE = np.zeros(1, dtype=np.int64)
"""The cycle counter the kernel gets with a perfect actuator (never read)."""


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
    noise: np.ndarray,
    actuator: np.ndarray,
    cycle: np.ndarray,
    lag: float,
) -> None:  # pragma: no cover - compiled
    """The law's servo cycles, one per row k of ``qs``: read the posture q (rad) and velocity
    qd (rad/s) of ``data`` (through its views ``qpos``, ``qvel``), record ``qs[k] = q``,
    command ``taus[k] = drive[k] - (kp q_m + kd qd_m)`` (N m) from the measured
    q_m = q + noise[0, k], qd_m = qd + noise[1, k] (``noise`` with no rows: q_m = q), pass it
    through the actuator to ``ctrl`` and call ``mj_step(model, data)``.

    The actuator (``actuator`` with no rows: a perfect one, ``ctrl = tau``) applies the
    torque commanded d = len(actuator) - 1 cycles earlier (row 1 + cycle % d of its queue;
    the first command before that), through a first-order lag: applied += lag (delayed -
    applied), ``lag`` = 1 - exp(-h / time constant) (1: no lag). ``cycle[0]`` counts the
    cycles. Compiled (:func:`throw_env.dynamics.compiled_kernel`): MuJoCo's C function and
    the model's and data's addresses; as Python: ``mujoco.mj_step`` and the objects."""
    n = kp.shape[0]
    noisy = noise.shape[1] > 0
    delay = actuator.shape[0] - 1
    for k in range(qs.shape[0]):
        for j in range(n):
            q = qpos[j]
            qd = qvel[j]
            if noisy:
                tau = drive[k, j] - (kp[j] * (q + noise[0, k, j]) + kd[j] * (qd + noise[1, k, j]))
            else:
                tau = drive[k, j] - (kp[j] * q + kd[j] * qd)
            qs[k, j] = q
            taus[k, j] = tau
            if delay < 0:
                ctrl[j] = tau
                continue
            if np.isnan(actuator[0, j]):  # the first cycle: the queue holds its command
                for row in range(delay + 1):
                    actuator[row, j] = tau
            delayed = tau
            if delay > 0:
                slot = 1 + cycle[0] % delay
                delayed = actuator[slot, j]
                actuator[slot, j] = tau
            actuator[0, j] += lag * (delayed - actuator[0, j])
            ctrl[j] = actuator[0, j]
        cycle[0] += 1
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
        compiled: step in the compiled loops, else in their Python form; ``None``: the
            first :data:`WARM_UP_THROWS` throws as Python, then compiled where numba's JIT
            can run (a batch that would pass that count runs compiled at once). The
            results do not depend on it.
        robot: the robot instance that executes the throws (:mod:`throw_env.robot`); None:
            the ideal robot (the plant is the controller's model, no lag, delay or noise).
    """

    def __init__(
        self,
        model_path: str | Path | None = None,
        wn: float = DEFAULT_WN,
        compiled: bool | None = None,
        robot: RobotInstance | None = None,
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
        self.controller_model = arm_model(self.held_model, model_path)
        """The controller's model of the plant (feed-forward, gains): the arm alone (or
        :attr:`held_model`)."""
        self.robot = robot
        """The robot instance (None: ideal)."""
        perturbed = robot is not None and robot.perturbs_plant
        self.plant = robot.plant(self.controller_model) if perturbed else self.controller_model
        """The model stepped up to the release: the controller's model, or the robot's."""
        self._warming_up = compiled is None
        self._compiled = False if self._warming_up else compiled_choice(compiled)
        self._planned = 0
        self.torque_limits = np.abs(self.model.actuator_forcerange[:N_ARM]).min(axis=1)
        self.site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, "ball_site")
        self.ball_body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "ball")
        joint = self.model.body_jntadr[self.ball_body] if self.ball_body >= 0 else -1
        self.ball_qadr = int(self.model.jnt_qposadr[joint]) if joint >= 0 else -1
        self.ball_vadr = int(self.model.jnt_dofadr[joint]) if joint >= 0 else -1
        self._inverse = InverseDynamics(self.controller_model, self._compiled)
        self._inverse_free = InverseDynamics(self.model, self._compiled)
        self._local = threading.local()

    @property
    def compiled(self) -> bool:
        """Whether the loops run compiled now (with ``compiled=None``: once the controller
        has planned :data:`WARM_UP_THROWS` throws, where numba's JIT can run)."""
        return self._compiled

    def prepare(self, n_throws: int) -> None:
        """Get ready to plan ``n_throws`` more throws: while warming up, compile the loops
        (where numba can) if they would pass :data:`WARM_UP_THROWS` (the executor calls it
        with a whole batch, which it plans in parts)."""
        if self._warming_up and self._planned + n_throws > WARM_UP_THROWS:
            self._compiled = compiled_available()
            self._inverse.compiled = self._inverse_free.compiled = self._compiled
            self._warming_up = False

    def _workspace(self) -> SimpleNamespace:
        """This thread's scratch state: data of the plant and for the gains, copies of the
        stepped models for partial steps (their timestep varies), the release Jacobian."""
        ws = getattr(self._local, "ws", None)
        if ws is None:
            ws = self._local.ws = SimpleNamespace(
                plant=mujoco.MjData(self.plant),
                gains=mujoco.MjData(self.controller_model),
                partial={},
                sites={},  # id(model): (model, its ball site's id), per model released from
                # the Jacobian in the scene's layout, so that J qd sums alike on every plant
                jac=np.zeros((3, self.held_model.nv)),
                drawn=None,  # the plant of a drawn robot (domain randomization), made once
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

    def plan(
        self,
        movements: Sequence[SplineMovement],
        noises: Sequence[ThrowNoise | None] | None = None,
    ) -> list[ServoPlan]:
        """The servo cycles of each of ``movements`` (joint space, 7 DoF) up to its release
        (the feed-forward of all of them in one pass); on a robot, each throw's random
        effects ``noises`` (:meth:`throw_env.robot.RobotInstance.throw_noise`; None: none)
        delay its release and enter its feedback and release velocity."""
        h, refs, mids = self.timestep, [], []
        if noises is None:
            noises = [None] * len(movements)
        elif len(noises) != len(movements):
            raise ValueError(f"{len(noises)} throw noises for {len(movements)} movements")
        self.prepare(len(movements))
        self._planned += len(movements)
        for movement, noise in zip(movements, noises, strict=True):
            if movement.n_dof != N_ARM:
                raise ValueError(f"movements must have {N_ARM} joints, got {movement.n_dof}")
            release = movement.release_time
            if noise is not None:
                release = release + noise.release_delay
            n_full, partial = release_steps(release, h)
            t_start = np.arange(n_full) * h
            t_mid = np.append(t_start + 0.5 * h, n_full * h + 0.5 * partial)
            times = np.concatenate([t_start, [n_full * h], t_mid])
            q, qd, qdd = movement.states(times, n_full + 1)
            refs.append((q[: n_full + 1], qd[: n_full + 1], n_full, partial, release))
            mids.append((q[n_full + 1 :], qd[n_full + 1 :], qdd))
        if not refs:
            return []
        ff = self._inverse(*(np.concatenate([m[i] for m in mids]) for i in range(3)))
        plans, start = [], 0
        for (q, qd, n_full, partial, release), noise in zip(refs, noises, strict=True):
            kp, kd = self.gains(q[0])
            drive = ff[start : start + n_full + 1] + kp * q + kd * qd
            start += n_full + 1
            plan = ServoPlan(q, drive, kp, kd, n_full, partial, release)
            if noise is not None:
                plan = dataclasses.replace(
                    plan, noise=noise.feedback, velocity_error=noise.velocity_error
                )
            plans.append(plan)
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

    def resume(self, model: mujoco.MjModel, data: mujoco.MjData, plan: ServoPlan) -> ServoRun:
        """A run of ``plan`` on ``model`` from ``data``'s present state (e.g. the
        follow-through after the release), its actuator at rest."""
        record = np.empty((plan.n_steps, N_ARM)), np.empty((plan.n_steps, N_ARM))
        robot = self.robot
        if robot is None or not robot.has_actuator_dynamics:
            return ServoRun(model, data, plan, *record)
        actuator = np.full((1 + robot.model.delay_steps, N_ARM), np.nan)
        return ServoRun(model, data, plan, *record, actuator, np.zeros(1, dtype=np.int64))

    def steps(self, run: ServoRun, first: int = 0, stop: int | None = None) -> None:
        """Run the servo cycles ``first`` to ``stop`` (default: the last) of ``run``'s plan,
        recording each step's posture and torque; the partial step runs on this thread's
        copy of the model with the remainder as its timestep."""
        plan = run.plan
        stop = plan.n_steps if stop is None else stop
        whole = min(stop, plan.n_full)
        if first < whole:
            self._cycles(run, run.model, slice(first, whole), self.timestep)
        if stop > plan.n_full >= first and plan.partial > 0:
            partial = self._workspace().partial
            if id(run.model) not in partial:
                partial[id(run.model)] = copy.copy(run.model)
            partial[id(run.model)].opt.timestep = plan.partial
            self._cycles(run, partial[id(run.model)], slice(plan.n_full, plan.n_full + 1),
                         plan.partial)  # fmt: skip

    def _cycles(self, run: ServoRun, model: mujoco.MjModel, rows: slice, step: float) -> None:
        """The kernel over the plan's ``rows``, each stepped by ``model`` (timestep ``step``
        s), with the run's feedback noise and actuator state."""
        plan, data = run.plan, run.data
        kernel, *handles = self._handles(model, data)
        views = data.qpos[:N_ARM], data.qvel[:N_ARM], data.ctrl[:N_ARM]
        noise = plan.noise[:, rows] if plan.noise.shape[1] else plan.noise
        lag = self.robot.lag(step) if run.cycle is not None else 1.0
        cycle = run.cycle if run.cycle is not None else _NO_CYCLE
        kernel(*handles, *views, plan.drive[rows], plan.kp, plan.kd, run.qs[rows],
               run.taus[rows], noise, run.actuator, cycle, lag)  # fmt: skip

    def _handles(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple[Any, ...]:
        """The kernel and its ``mj_step``, model and data arguments."""
        if self._compiled:
            kernel = compiled_kernel(servo_steps)
            return kernel, c_function("mj_step"), model._address, data._address
        return servo_steps, mujoco.mj_step, model, data

    # ------------------------------------------------------------------ release
    def release(self, model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Ball-site position (m) and velocity (m/s) of ``data``'s state (of ``model``)."""
        ws = self._workspace()
        jac, known = ws.jac, ws.sites.get(id(model))
        if known is None or known[0] is not model:
            known = ws.sites[id(model)] = (
                model,
                mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "ball_site"),
            )
        site = known[1]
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
        if data.warning.number[_FATAL_INDEX].any():
            return True
        q, qd = data.qpos[:N_ARM], data.qvel[:N_ARM]
        with np.errstate(invalid="ignore"):
            return bool(
                not (np.isfinite(q).all() and np.isfinite(qd).all())
                or np.abs(qd).max() > MAX_JOINT_SPEED
                or not (np.isfinite(position).all() and np.isfinite(velocity).all())
            )

    def finish(self, run: ServoRun) -> ExecutionResult:
        """The result of a throw's ``run``, stepped to its release (the ball leaving with
        the hand's velocity, times 1 + the plan's release-velocity error on a robot)."""
        position, velocity = self.release(run.model, run.data)
        if run.plan.velocity_error is not None:
            velocity = velocity * (1.0 + run.plan.velocity_error)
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

    def run(self, plan: ServoPlan, robot: RobotInstance | None = None) -> ExecutionResult:
        """Execute a throw's ``plan`` from rest at its first posture to its release, on the
        plant (this thread's state), or on the plant of ``robot``, another instance of the
        controller's robot model (domain randomization); never raises on an unstable run."""
        ws = self._workspace()
        plant = self.plant if robot is None or robot is self.robot else self._plant_of(robot)
        run = self.start(plant, ws.plant, plan)
        self.steps(run)
        return self.finish(run)

    def _plant_of(self, robot: RobotInstance) -> mujoco.MjModel:
        """This thread's model of the drawn robots, made ``robot``'s plant in place (with
        its copy for the partial step, if there is one yet)."""
        if self.robot is None or robot.model != self.robot.model:
            raise ValueError("a throw's robot must be an instance of the controller's robot")
        ws = self._workspace()
        if ws.drawn is None:
            ws.drawn = copy.copy(self.controller_model)
        robot.perturb(ws.drawn, self.controller_model)
        if id(ws.drawn) in ws.partial:
            robot.perturb(ws.partial[id(ws.drawn)], self.controller_model)
        return ws.drawn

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
