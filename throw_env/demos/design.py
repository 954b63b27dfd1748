"""Example throws designed with Eq. 13: one per goal, exact in closed form.

Geometry (world frame, z up, throwing plane y = 0, SI units): the robot's base is at
``BASE_XZ`` and the arm's shoulder at ``SHOULDER``; goals are the (x, z) of the basket's
rim centre inside :data:`throw_env.task.PAPER_AREA`.

Design of one example throw (the ball's centre; the hand holds it until release)
---------------------------------------------------------------------------------
*Path.* An underarm swing in the plane y = 0, parameterized by its arc length sigma from
the start (:mod:`throw_env.demos.path`). It is the same curve for every goal up to where it
ends:

1. a straight wind-up part of ``LINE_LENGTH`` behind and above the bottom of the swing,
2. a curvature blend of ``BLEND_LENGTH`` in which the curvature rises from 0 to
   1 / ``ARC_RADIUS`` as a quintic smoothstep of arc length (so the curvature and its
   first two derivatives are continuous: the path is C4 in arc length; an abrupt
   line-to-arc junction would make the acceleration jump),
3. a circular arc of radius ``ARC_RADIUS`` centred on the shoulder, starting at the arc
   angle ``ARC_START`` (arc angle phi: measured at the shoulder from straight down,
   positive towards +x; the hand is at ``SHOULDER + R (sin phi, 0, -cos phi)`` moving in
   the direction (cos phi, 0, sin phi)). The ball is released on the arc and the hand
   follows through along the same arc, upwards, for ``FOLLOW_THROUGH`` rad of arc.

*Release point.* The release is at the arc angle phi_r whose tangent is the launch
direction required there: phi_r solves ``launch_angle(release_velocity(p(phi_r), goal))
= phi_r`` (a smooth scalar equation with one root, solved to machine precision by
bisection). So the release point moves smoothly along the arc with the goal (far and high
goals release higher in front of the body), and the release velocity is exactly
``release_velocity(p(phi_r), goal, 60 deg)``: the ideal example hits its basket exactly.

*Speed profile.* The hand's speed along the path rises from rest to its peak v_r = |release
velocity| as a septic smoothstep of time (zero first three derivatives at both ends) over
t_a = 2 sigma_r / v_r, where sigma_r is the path length up to the release, and falls back
to rest by the mirrored profile over t_d = 2 sigma_f / v_r, where sigma_f = R *
FOLLOW_THROUGH is the follow-through length. The release is exactly at the peak of the
speed profile; the movement starts and ends at rest with zero acceleration (and jerk), and
the position is C4 in time (its fifth derivative jumps at the release and at the ends
of the curvature blend). The tangential acceleration peaks at 2.1875 v_r^2 /
(2 sigma) and the centripetal one at v_r^2 / R at the release.

*Timing.* T = t_a + t_d = 2 (sigma_r + sigma_f) / v_r and s_r = t_a / T = sigma_r /
(sigma_r + sigma_f) are smooth (analytic) functions of the goal; T is not rounded to the
sample period. Samples: n = ceil(T * rate) + 1 instants ``linspace(0, T, n)``; the release
instant s_r T need not be one of them.

Every point of every path lies between about 0.55 m and 0.59 m from the shoulder, far
above z = 0.3 m, so inverse kinematics of the human-sized arm (reach ~0.68 m) has margin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from synthesis.bspline import check_times
from throw_env.ballistics import DEFAULT_ENTRY_ANGLE, G, finite_vectors, release_velocity
from throw_env.demos.path import (
    ARC_RADIUS,
    ARC_START,
    BLEND_LENGTH,
    FOLLOW_THROUGH,
    LINE_LENGTH,
    PRE_ARC,
    SHOULDER,
    SHOULDER_XZ,
    arc_point,
    kinematics,
    speed_profile,
    to_xyz,
)

__all__ = [
    "BASE_XZ",
    "DESIGN_VERSION",
    "ENTRY_ANGLE",
    "DesignTiming",
    "ThrowDesign",
    "check_rate",
    "design_parameters",
    "design_throw",
    "design_timing",
    "goals_array",
    "release_angles",
]

DESIGN_VERSION = "demos-1"
"""Identifies this throw design in a library's ``meta`` and in the library cache's key;
change it whenever the designed throws change."""

BASE_XZ = (-0.5, 0.1)
"""Robot base (x, z) in the throwing plane (m)."""

ENTRY_ANGLE = DEFAULT_ENTRY_ANGLE
"""Entry angle below the horizontal at the basket (rad), 60 degrees as in the paper."""

_TAN_ENTRY = math.tan(ENTRY_ANGLE)


def goals_array(goals: object) -> np.ndarray:
    """``goals`` as a finite float array (..., 2) of (x, z) (m); ValueError otherwise."""
    return finite_vectors("goals (x, z)", goals, width=2)


def check_rate(rate: float) -> float:
    """``rate`` as a positive finite float (Hz); ValueError otherwise."""
    try:
        rate = float(rate)
    except (TypeError, ValueError):
        raise ValueError(f"rate must be a number of samples per second, got {rate!r}") from None
    if not (math.isfinite(rate) and rate > 0.0):
        raise ValueError(f"rate must be positive and finite (Hz), got {rate}")
    return rate


def release_angles(goals: np.ndarray) -> np.ndarray:
    """Arc angles phi_r (...,) (rad) of the release for goals (..., 2) (x, z) (m).

    phi_r is the arc angle whose tangent direction is the launch direction that
    :func:`~throw_env.ballistics.release_velocity` requires from the arc point there.

    Raises:
        ValueError: on non-finite goals or goals no release on the arc can reach.
    """
    g = goals_array(goals)
    lo = np.full(g.shape[:-1], -0.5 * np.pi)
    hi = np.full(g.shape[:-1], 0.5 * np.pi)

    def residual(phi: np.ndarray) -> np.ndarray:
        p = arc_point(phi)
        dist = g[..., 0] - p[..., 0]
        drop = p[..., 1] - g[..., 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.arctan(_TAN_ENTRY - 2.0 * drop / dist) - phi

    if np.any(g[..., 0] <= SHOULDER_XZ[0] + ARC_RADIUS):
        raise ValueError("goals must lie in front of the swing (x > shoulder x + arc radius)")
    for _ in range(64):  # bisection: 64 halvings of pi reach the float resolution
        mid = 0.5 * (lo + hi)
        positive = residual(mid) > 0.0
        lo = np.where(positive, mid, lo)
        hi = np.where(positive, hi, mid)
    phi = 0.5 * (lo + hi)
    if np.any(~np.isfinite(residual(phi))) or np.any(np.abs(residual(phi)) > 1e-9):
        raise ValueError("no release point on the arc reaches some of these goals")
    return phi


@dataclass(frozen=True)
class ThrowDesign:
    """One designed example throw of the ball's centre (SI units).

    The continuous design is the path (module docstring) traversed with the speed profile
    ``sigma(t)``; :meth:`position`, :meth:`velocity` and :meth:`acceleration` evaluate it at
    any t in [0, T]. ``times``, ``positions``, ``velocities`` and ``accelerations`` are its
    samples at ``rate`` Hz (n = ceil(T rate) + 1 instants, ``linspace(0, T, n)``).

    Attributes:
        goal: (2,) basket rim centre (x, z) (m).
        goal_xyz: (3,) the goal in the world (m), y = 0.
        release_angle: arc angle phi_r of the release (rad), also the launch elevation.
        release_speed: v_r, the peak hand speed (m/s).
        release_arc_length: sigma_r, path length from the start to the release (m).
        follow_through_length: sigma_f, path length after the release (m).
        accel_time: t_a, start to release (s).
        decel_time: t_d, release to rest (s).
        duration: T = t_a + t_d (s).
        release_phase: s_r = t_a / T.
        release_position: (3,) ball centre at release (m).
        release_velocity: (3,) ball velocity at release (m/s), from Eq. 13.
        rate: sample rate (Hz).
    """

    goal: np.ndarray
    goal_xyz: np.ndarray
    release_angle: float
    release_speed: float
    release_arc_length: float
    follow_through_length: float
    accel_time: float
    decel_time: float
    duration: float
    release_phase: float
    release_position: np.ndarray
    release_velocity: np.ndarray
    rate: float
    times: np.ndarray = field(repr=False)
    positions: np.ndarray = field(repr=False)
    velocities: np.ndarray = field(repr=False)
    accelerations: np.ndarray = field(repr=False)

    @property
    def release_time(self) -> float:
        """Release instant t_r = s_r T (s)."""
        return self.release_phase * self.duration

    def arc_length(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Path length sigma (m), speed (m/s) and tangential acceleration (m/s^2) at t (s)."""
        return speed_profile(
            np.asarray(t, dtype=float),
            self.release_speed,
            self.accel_time,
            self.decel_time,
            self.release_arc_length,
        )

    def state(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (m), velocity (m/s), acceleration (m/s^2) at times t (s) in [0, T].

        Scalar t gives (3,) arrays, t of shape (n,) gives (n, 3) arrays.
        """
        t = check_times(t, self.duration)
        sigma, speed, tangential = self.arc_length(t)
        return kinematics(sigma, speed, tangential)

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """Ball-centre position (m) at times t (s): scalar -> (3,), (n,) -> (n, 3)."""
        return self.state(t)[0]

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """Ball-centre velocity (m/s) at times t (s): scalar -> (3,), (n,) -> (n, 3)."""
        return self.state(t)[1]

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        """Ball-centre acceleration (m/s^2) at times t (s): scalar -> (3,), (n,) -> (n, 3)."""
        return self.state(t)[2]


class DesignTiming(NamedTuple):
    """Timing of designed throws, each (...,): release arc angle (rad), release speed (m/s),
    duration T (s) and release phase s_r."""

    release_angle: np.ndarray
    release_speed: np.ndarray
    duration: np.ndarray
    release_phase: np.ndarray


def design_timing(goals: np.ndarray) -> DesignTiming:
    """The exact duration T and release phase s_r of the designed throws for goals (..., 2)
    (x, z) (m), vectorized: the ground truth that a timing model (Eqs. 10-11) estimates.

    Raises:
        ValueError: for goals the design cannot reach.
    """
    g = goals_array(goals)
    phi_r = release_angles(g)
    if np.any(phi_r <= ARC_START) or np.any(phi_r + FOLLOW_THROUGH >= np.pi):
        raise ValueError(
            f"some goals need a release angle outside the arc "
            f"({ARC_START:.3f}, {np.pi - FOLLOW_THROUGH:.3f}) rad"
        )
    release_pos = to_xyz(arc_point(phi_r))
    speed = np.linalg.norm(release_velocity(release_pos, to_xyz(g), ENTRY_ANGLE), axis=-1)
    sigma_r = PRE_ARC + ARC_RADIUS * (phi_r - ARC_START)
    sigma_f = ARC_RADIUS * FOLLOW_THROUGH
    return DesignTiming(
        phi_r, speed, 2.0 * (sigma_r + sigma_f) / speed, sigma_r / (sigma_r + sigma_f)
    )


def design_throw(goal_xz: np.ndarray, rate: float = 500.0) -> ThrowDesign:
    """Design the example throw for the basket rim centre ``goal_xz`` = (x, z) (m).

    See the module docstring for the path, the release point and the speed profile.
    Goals outside :data:`throw_env.task.PAPER_AREA` are accepted where the design is
    feasible.

    Args:
        goal_xz: (2,) goal (x, z) (m).
        rate: sample rate of ``times`` / ``positions`` / ``velocities`` (Hz).

    Raises:
        ValueError: on a malformed or non-finite goal, a bad rate, or a goal the design
            cannot reach.
    """
    goal = goals_array(goal_xz)
    if goal.shape != (2,):
        raise ValueError(f"goal_xz must have shape (2,), got {goal.shape}")
    rate = check_rate(rate)
    timing = design_timing(goal)
    phi_r, speed = float(timing.release_angle), float(timing.release_speed)
    goal_xyz = to_xyz(goal)
    release_pos = to_xyz(arc_point(np.array(phi_r)))
    release_vel = release_velocity(release_pos, goal_xyz, ENTRY_ANGLE)
    sigma_r = PRE_ARC + ARC_RADIUS * (phi_r - ARC_START)
    sigma_f = ARC_RADIUS * FOLLOW_THROUGH
    t_a = 2.0 * sigma_r / speed
    t_d = 2.0 * sigma_f / speed
    duration = float(timing.duration)
    n = math.ceil(duration * rate) + 1
    times = np.linspace(0.0, duration, n)
    sigma, sigma_dot, sigma_ddot = speed_profile(times, speed, t_a, t_d, sigma_r)
    positions, velocities, accelerations = kinematics(sigma, sigma_dot, sigma_ddot)
    return ThrowDesign(
        goal=goal.copy(),
        goal_xyz=goal_xyz,
        release_angle=phi_r,
        release_speed=speed,
        release_arc_length=sigma_r,
        follow_through_length=sigma_f,
        accel_time=t_a,
        decel_time=t_d,
        duration=duration,
        release_phase=t_a / duration,
        release_position=release_pos,
        release_velocity=release_vel,
        rate=rate,
        times=times,
        positions=positions,
        velocities=velocities,
        accelerations=accelerations,
    )


def design_parameters() -> dict:
    """The design's constants, JSON-serializable (m, rad, m/s^2), for a library's ``meta``."""
    return {
        "shoulder_m": SHOULDER.tolist(),
        "base_xz_m": list(BASE_XZ),
        "arc_radius_m": ARC_RADIUS,
        "arc_start_rad": ARC_START,
        "blend_length_m": BLEND_LENGTH,
        "line_length_m": LINE_LENGTH,
        "follow_through_rad": FOLLOW_THROUGH,
        "speed_profile": "septic smoothstep up to the release, mirrored down to rest",
        "curvature_blend": "quintic smoothstep of arc length from 0 to 1/arc_radius",
        "gravity_m_s2": G,
    }
