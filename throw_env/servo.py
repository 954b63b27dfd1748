"""The records of the controller's law (:mod:`throw_env.control`): what it plans per servo
cycle, what a run carries between its steps, and what a throw's execution gives (SI units).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

__all__ = ["ExecutionResult", "ServoPlan", "ServoRun", "release_steps", "tracking_summary"]

NO_NOISE = np.zeros((2, 0, 7))
"""The feedback noise of a perfect sensor: no rows (:attr:`ServoPlan.noise`)."""

NO_ACTUATOR = np.zeros((0, 7))
"""The torque path of a perfect actuator: no state (:attr:`ServoRun.actuator`)."""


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
        end_time: when the plan ends (s): the release for a throw (the commanded release
            plus the hand's opening delay on a robot).
        noise: (2, n_steps, 7) measurement noise added to the fed-back q (rad) and qd
            (rad/s) per step, or :data:`NO_NOISE` (no rows): a perfect sensor.
        velocity_error: (3,) relative error of the ball's release velocity per axis, or
            None: the ball leaves with the hand's velocity.
    """

    ref_q: np.ndarray
    drive: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    n_full: int
    partial: float
    end_time: float
    noise: np.ndarray = field(default_factory=lambda: NO_NOISE)
    velocity_error: np.ndarray | None = None

    @property
    def n_steps(self) -> int:
        """Steps in all (the partial step counts as one)."""
        return self.n_full + (1 if self.partial > 0 else 0)


@dataclass(frozen=True)
class ServoRun:
    """A plan being stepped on one simulation state (``data`` of ``model``), and the record
    of its steps: ``qs`` (n_steps, 7) the posture at each step's start (rad), ``taus``
    (n_steps, 7) the commanded torques (N m). ``actuator`` is the torque path's state
    between steps (:func:`throw_env.control.servo_steps`): :data:`NO_ACTUATOR` for a
    perfect actuator, else (1 + d, 7) rows, the applied torque (N m) and a queue of the
    torques still delayed by d servo cycles, NaN until the first step; ``cycle`` (1,)
    counts the steps taken (the queue's position)."""

    model: mujoco.MjModel
    data: mujoco.MjData
    plan: ServoPlan
    qs: np.ndarray
    taus: np.ndarray
    actuator: np.ndarray = field(default_factory=lambda: NO_ACTUATOR)
    cycle: np.ndarray | None = None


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
    finite_rows = np.all(np.isfinite(errors), axis=1)
    finite = errors if finite_rows.all() else errors[finite_rows]  # (the same values)
    if not finite.size:
        return float("inf"), float("inf")
    return float(np.sqrt(np.mean(finite**2))), float(np.abs(finite).max())
