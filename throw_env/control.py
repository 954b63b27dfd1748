"""Trajectory tracking of the throwing arm: computed torque + PD at the servo rate.

The physics recipe:

- RK4 at the model's timestep (2 ms, i.e. the paper's 500 Hz servo rate); contacts are
  disabled in the simulation model (the arm's own geoms touch nothing in a throw and
  the ball's flight is computed in closed form after release).
- The ball is attached kinematically: until release its mass and inertia are lumped into
  the ``hand`` body (at the ``ball_site``); the ball's own free body is gravity-compensated
  and does not interact with anything, so it never disturbs the arm (the renderer moves it).
- The commanded torque of step k (held over the step) is

      tau_k = tau_ff(t_k + h/2) + Kp (q_ref(t_k) - q_k) + Kd (qd_ref(t_k) - qd_k),

  with the feed-forward ``tau_ff`` the inverse dynamics (``mj_inverse``) of the reference
  at mid-step, precomputed along the whole reference before the loop, and the gains
  ``Kp = m_ii wn^2``, ``Kd = 2 m_ii wn`` from the diagonal of the joint-space inertia at
  the start posture (ball held). MuJoCo clamps the torque to the actuators' limits;
  ``torque_saturated`` reports whether any commanded torque exceeded them.
- The release instant t_r = s_r T generally falls between steps: the simulation runs to
  the last step before it and takes one partial step (the model's timestep temporarily
  set to the remainder) to reach t_r exactly. The release state is the ``ball_site``'s
  world position and velocity (its Jacobian times the joint velocities) at t_r.

By default (``until="release"``) the simulation stops at the release: what the arm does
afterwards cannot change the ball's flight. ``until="end"`` runs the follow-through to T
(the hand's lumped ball mass removed at release) and may hold the final posture longer,
for rendering.
"""

from __future__ import annotations

import copy
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import mujoco
import numpy as np

from synthesis.bspline import SplineMovement
from throw_env.arm import DEFAULT_MODEL_PATH, JOINT_NAMES

__all__ = [
    "DEFAULT_WN",
    "MAX_JOINT_SPEED",
    "ExecutionResult",
    "ThrowController",
    "execute",
    "load_model",
    "release_steps",
    "tracking_summary",
]

DEFAULT_WN = 150.0
"""Natural frequency of the PD tracking loop (rad/s); unstable near 350 at 2 ms steps."""

MAX_JOINT_SPEED = 500.0
"""A joint speed above this (rad/s) marks a simulation as unstable."""

N_ARM = len(JOINT_NAMES)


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


_FATAL_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)
"""MuJoCo warnings that mean the simulation blew up (checking only these is cheaper)."""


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


Observer = Callable[[mujoco.MjData, float, bool], None]
"""Called as ``observer(data, t, released)`` with kinematics up to date (for rendering)."""


class ThrowController:
    """Computed-torque + PD execution of joint-space movements on one simulation model.

    The controller owns its models: it copies the one it is given (or loads the scene)
    into a model with the ball's mass lumped into the hand (up to the release) and one
    without (the follow-through), and never writes to a model someone else holds. Its
    scratch state is per thread, so one controller may execute movements in several
    threads at once; the ``data`` passed to :meth:`execute` must be the caller's own.

    Args:
        model: a model from :func:`load_model` (RK4; its timestep is the servo period),
            copied; default: :func:`load_model`'s.
        wn: PD natural frequency (rad/s).
    """

    def __init__(self, model: mujoco.MjModel | None = None, wn: float = DEFAULT_WN) -> None:
        if not (np.isfinite(wn) and wn > 0):
            raise ValueError(f"wn must be a positive frequency (rad/s), got {wn}")
        model = load_model() if model is None else copy.copy(model)
        self.model = model
        """The model without the ball in the hand (the follow-through's); read-only."""
        self.wn = float(wn)
        self.timestep = float(model.opt.timestep)
        jids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES]
        if min(jids) < 0:
            raise ValueError("the model lacks some of the arm's joints")
        self.qadr = model.jnt_qposadr[jids]
        self.vadr = model.jnt_dofadr[jids]
        if not (
            np.array_equal(self.qadr, np.arange(N_ARM))
            and np.array_equal(self.vadr, np.arange(N_ARM))
        ):
            raise ValueError("the arm's joints must come first in qpos and qvel")
        aids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in JOINT_NAMES]
        if not np.array_equal(aids, np.arange(N_ARM)):
            raise ValueError("the arm's motors must be the first actuators, in joint order")
        self.torque_limits = np.abs(model.actuator_forcerange[:N_ARM]).min(axis=1)
        self.site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "ball_site")
        self.hand = int(model.site_bodyid[self.site])
        self.ball_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "ball")
        self.ball_qadr = (
            int(model.jnt_qposadr[model.body_jntadr[self.ball_body]]) if self.ball_body >= 0 else -1
        )
        self.ball_vadr = (
            int(model.jnt_dofadr[model.body_jntadr[self.ball_body]]) if self.ball_body >= 0 else -1
        )
        self._held = copy.copy(model)
        self._set_hand(self._held, self._lumped_inertial())
        self._local = threading.local()

    @property
    def held_model(self) -> mujoco.MjModel:
        """The model simulated up to the release (the ball's mass lumped into the hand);
        read-only."""
        return self._held

    # ------------------------------------------------------------- hand inertia
    def _lumped_inertial(self) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """Hand + ball as one rigid body (mass kg, COM m, principal quat, inertia kg m^2)."""
        m, b = self.model, self.hand
        mh, ch, qh, ih = (
            float(m.body_mass[b]),
            m.body_ipos[b].copy(),
            m.body_iquat[b].copy(),
            m.body_inertia[b].copy(),
        )
        if self.ball_body < 0:
            return mh, ch, qh, ih
        mb = float(m.body_mass[self.ball_body])
        ib = m.body_inertia[self.ball_body]
        cb = m.site_pos[self.site].copy()
        mass = mh + mb
        com = (mh * ch + mb * cb) / mass
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, qh)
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
        return mass, com, quat, values

    def _set_hand(
        self, model: mujoco.MjModel, params: tuple[float, np.ndarray, np.ndarray, np.ndarray]
    ) -> None:
        b = self.hand
        model.body_mass[b], model.body_ipos[b], model.body_iquat[b], model.body_inertia[b] = params

    def _workspace(self) -> SimpleNamespace:
        """This thread's scratch state: MjData for inverse dynamics and the gains, a copy of
        the held model for the partial release step (its timestep varies), a Jacobian."""
        ws = getattr(self._local, "ws", None)
        if ws is None:
            ws = SimpleNamespace(
                held=mujoco.MjData(self._held),
                free=mujoco.MjData(self.model),
                partial=copy.copy(self._held),
                jac=np.zeros((3, self.model.nv)),
            )
            self._local.ws = ws
        return ws

    # --------------------------------------------------------------- reference
    def _inverse_dynamics(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, held: bool = True
    ) -> np.ndarray:
        """Joint torques (n, 7) (N m) realizing (q, qd, qdd) (n, 7), the ball held or not."""
        ws = self._workspace()
        inv, model = (ws.held, self._held) if held else (ws.free, self.model)
        out = np.empty_like(q)
        qpos, qvel, qacc = inv.qpos, inv.qvel, inv.qacc
        for k in range(len(q)):
            qpos[:N_ARM] = q[k]
            qvel[:N_ARM] = qd[k]
            qacc[:N_ARM] = qdd[k]
            mujoco.mj_inverse(model, inv)
            out[k] = inv.qfrc_inverse[:N_ARM]
        return out

    def gains(self, q0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """PD gains Kp (N m/rad) and Kd (N m s/rad), each (7,), at posture q0 (rad), with
        the ball held."""
        inv, model = self._workspace().held, self._held
        inv.qpos[:N_ARM] = q0
        mujoco.mj_fwdPosition(model, inv)
        full = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, inv, full)
        m_ii = np.diag(full)[:N_ARM]
        return m_ii * self.wn**2, 2.0 * m_ii * self.wn

    # ----------------------------------------------------------------- execute
    def execute(
        self,
        data: mujoco.MjData,
        movement: SplineMovement,
        *,
        until: str = "release",
        hold: float | Callable[[np.ndarray, np.ndarray], float] = 0.0,
        observer: Observer | None = None,
        observe_every: int = 10,
    ) -> ExecutionResult:
        """Run ``movement`` (joint space, 7 DoF) from rest at its first posture.

        Args:
            data: simulation state (reset here); afterwards it holds the final state.
            movement: the commanded joint trajectory with its release phase.
            until: ``"release"`` (stop at t_r, the default and fastest) or ``"end"``
                (follow through to T, then hold the last posture ``hold`` more seconds).
            hold: extra seconds after T (only with ``until="end"``), or a function of the
                release position and velocity giving them.
            observer: called every ``observe_every`` steps, at release and at the end.
            observe_every: steps between observer calls.

        Returns:
            :class:`ExecutionResult`; never raises on an unstable simulation.
        """
        if movement.n_dof != N_ARM:
            raise ValueError(f"movement must have {N_ARM} joint dimensions, got {movement.n_dof}")
        if until not in ("release", "end"):
            raise ValueError(f"until must be 'release' or 'end', got {until!r}")
        model, h = self._held, self.timestep
        t_r = movement.release_time
        n_full, partial = release_steps(t_r, h)
        t_start = np.arange(n_full) * h
        t_mid = np.append(t_start + 0.5 * h, n_full * h + 0.5 * partial)
        ref_q = movement.position(np.append(t_start, n_full * h))
        ref_qd = movement.velocity(np.append(t_start, n_full * h))
        ff = self._inverse_dynamics(
            movement.position(t_mid), movement.velocity(t_mid), movement.acceleration(t_mid)
        )
        kp, kd = self.gains(ref_q[0])
        drive = ff + kp * ref_q + kd * ref_qd  # tau_k = drive_k - kp q_k - kd qd_k

        mujoco.mj_resetData(model, data)
        data.qpos[:N_ARM] = ref_q[0]
        mujoco.mj_kinematics(model, data)
        self.pose_ball(data, data.site_xpos[self.site], np.zeros(3))
        n_total = n_full + (1 if partial > 0 else 0)
        qs = np.empty((n_total, N_ARM))
        taus = np.empty((n_total, N_ARM))
        qpos, qvel, ctrl = data.qpos[:N_ARM], data.qvel[:N_ARM], data.ctrl
        for k in range(n_full):
            if observer is not None and k % observe_every == 0:
                self._observe(model, data, observer, k * h, False)
            q = qs[k]
            q[:] = qpos
            tau = taus[k]
            np.subtract(drive[k], kp * q + kd * qvel, out=tau)
            ctrl[:] = tau
            mujoco.mj_step(model, data)
        if partial > 0:
            qs[-1] = qpos
            np.subtract(drive[-1], kp * qs[-1] + kd * qvel, out=taus[-1])
            ctrl[:] = taus[-1]
            step_model = self._workspace().partial
            step_model.opt.timestep = partial
            mujoco.mj_step(step_model, data)
        release_pos, release_vel = self._site_state(model, data)
        unstable = self._unstable(data) or not (
            np.all(np.isfinite(release_pos)) and np.all(np.isfinite(release_vel))
        )
        errors = ref_q[:n_total] - qs
        saturated = bool(np.any(np.abs(taus) > self.torque_limits))
        n_steps = n_total
        if observer is not None:
            self._observe(self.model, data, observer, t_r, True, release_pos, release_vel, t_r)
        if until == "end" and not unstable:
            if callable(hold):
                hold = float(hold(release_pos, release_vel))
            n_steps += self._follow_through(
                data, movement, kp, kd, hold, observer, observe_every, release_pos, release_vel
            )
            unstable = self._unstable(data)
        if unstable:
            release_pos, release_vel = np.zeros(3), np.zeros(3)
        rmse, max_err = tracking_summary(errors, bool(unstable))
        return ExecutionResult(
            release_position=release_pos,
            release_velocity=release_vel,
            release_time=float(t_r),
            tracking_rmse=rmse,
            max_tracking_error=max_err,
            torque_saturated=saturated,
            unstable=bool(unstable),
            n_steps=int(n_steps),
        )

    # --------------------------------------------------------------- helpers
    def _site_state(
        self, model: mujoco.MjModel, data: mujoco.MjData
    ) -> tuple[np.ndarray, np.ndarray]:
        """Ball-site position (m) and velocity (m/s) of the current state."""
        jac = self._workspace().jac
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jac, None, self.site)
        pos = data.site_xpos[self.site].copy()
        vel = jac[:, :N_ARM] @ data.qvel[:N_ARM]
        return pos, vel

    def _unstable(self, data: mujoco.MjData) -> bool:
        if any(data.warning[w].number > 0 for w in _FATAL_WARNINGS):
            return True
        state = np.concatenate([data.qpos[:N_ARM], data.qvel[:N_ARM]])
        return bool(
            not np.all(np.isfinite(state)) or np.abs(data.qvel[:N_ARM]).max() > MAX_JOINT_SPEED
        )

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
        """Reset ``data`` to the arm at rest at posture ``q`` (7,) (rad) holding the ball,
        with kinematics up to date (e.g. to render the start of a throw)."""
        mujoco.mj_resetData(self.model, data)
        data.qpos[:N_ARM] = q
        mujoco.mj_kinematics(self.model, data)
        self.pose_ball(data, data.site_xpos[self.site].copy(), np.zeros(3))
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_comPos(self.model, data)

    def _observe(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        observer: Observer,
        t: float,
        released: bool,
        pos0: np.ndarray | None = None,
        vel0: np.ndarray | None = None,
        t_r: float = 0.0,
    ) -> None:
        """Put the ball where it is (in the hand, or on its exact parabola) and observe."""
        mujoco.mj_kinematics(model, data)
        if not released:
            self.pose_ball(data, data.site_xpos[self.site].copy(), np.zeros(3))
        else:
            dt = t - t_r
            g = np.array([0.0, 0.0, -9.81])
            self.pose_ball(data, pos0 + vel0 * dt + 0.5 * g * dt**2, vel0 + g * dt)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_camlight(model, data)
        observer(data, t, released)

    def _follow_through(
        self,
        data: mujoco.MjData,
        movement: SplineMovement,
        kp: np.ndarray,
        kd: np.ndarray,
        hold: float,
        observer: Observer | None,
        observe_every: int,
        pos0: np.ndarray,
        vel0: np.ndarray,
    ) -> int:
        """Steps from t_r to T (then ``hold`` s at the last posture), ball mass removed."""
        model, h, T = self.model, self.timestep, movement.duration
        t_r = movement.release_time
        times = t_r + h * np.arange(1, int(np.ceil((T + hold - t_r) / h)) + 1)
        start = times - h
        mid = np.minimum(start + 0.5 * h, T)
        rq = movement.position(np.minimum(start, T))
        rqd = np.where((start < T)[:, None], movement.velocity(np.minimum(start, T)), 0.0)
        mq = movement.position(mid)
        mqd = np.where((start + 0.5 * h < T)[:, None], movement.velocity(mid), 0.0)
        mqdd = np.where((start + 0.5 * h < T)[:, None], movement.acceleration(mid), 0.0)
        ff = self._inverse_dynamics(mq, mqd, mqdd, held=False)
        for k, t in enumerate(start):
            if observer is not None and k % observe_every == 0 and k > 0:
                self._observe(model, data, observer, float(t), True, pos0, vel0, t_r)
            data.ctrl[:] = (
                ff[k] + kp * (rq[k] - data.qpos[:N_ARM]) + kd * (rqd[k] - data.qvel[:N_ARM])
            )
            mujoco.mj_step(model, data)
        if observer is not None:
            self._observe(
                model,
                data,
                observer,
                float(times[-1]) if len(times) else t_r,
                True,
                pos0,
                vel0,
                t_r,
            )
        return len(times)


def execute(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    movement: SplineMovement,
    wn: float = DEFAULT_WN,
    **kwargs: object,
) -> ExecutionResult:
    """Execute ``movement`` on ``model`` (from :func:`load_model`); see
    :meth:`ThrowController.execute` for the keyword arguments. Building the controller
    costs about a millisecond; reuse a :class:`ThrowController` for many movements."""
    return ThrowController(model, wn).execute(data, movement, **kwargs)
