"""Example throws designed with Eq. 13, and the :class:`~synthesis.MovementLibrary` of them.

Geometry (world frame, z up, throwing plane y = 0, SI units): the robot's base is at
``BASE_XZ`` and the arm's shoulder at ``SHOULDER``; goals are the (x, z) of the basket's
rim centre inside ``PAPER_AREA``.

Design of one example throw (the ball's centre; the hand holds it until release)
---------------------------------------------------------------------------------
*Path.* An underarm swing in the plane y = 0, parameterized by its arc length sigma from
the start. It is the same curve for every goal up to where it ends:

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

import dataclasses
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from synthesis.bspline import check_times
from synthesis.library import MovementLibrary
from throw_env.ballistics import DEFAULT_ENTRY_ANGLE, G, finite_vectors, release_velocity

DESIGN_VERSION = "demos-1"
"""Identifies this throw design in a library's ``meta``."""

BASE_XZ = (-0.5, 0.1)
"""Robot base (x, z) in the throwing plane (m)."""

SHOULDER = np.array([-0.5, 0.0, 1.6])
"""World position of the arm's shoulder joint centre (m)."""
SHOULDER.flags.writeable = False

ARC_RADIUS = 0.55
"""Radius of the circular part of the hand path, centred on the shoulder (m)."""

ARC_START = float(np.deg2rad(-20.0))
"""Arc angle where the curvature blend reaches the circle (rad, from straight down)."""

BLEND_LENGTH = 0.20
"""Arc length of the curvature blend between the straight part and the arc (m)."""

LINE_LENGTH = 0.10
"""Length of the straight wind-up part (m)."""

FOLLOW_THROUGH = float(np.deg2rad(75.0))
"""Arc angle swept by the hand after the release (rad)."""

ENTRY_ANGLE = DEFAULT_ENTRY_ANGLE
"""Entry angle below the horizontal at the basket (rad), 60 degrees as in the paper."""

_TAN_ENTRY = math.tan(ENTRY_ANGLE)
_PRE_ARC = LINE_LENGTH + BLEND_LENGTH  # arc length from the start to the circle (m)
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(24)
_GAUSS_X = 0.5 * (_GAUSS_X + 1.0)  # nodes on [0, 1]
_GAUSS_W = 0.5 * _GAUSS_W


@dataclass(frozen=True)
class Area:
    """An axis-aligned rectangle of goals (x, z) in the throwing plane (m)."""

    x_min: float = 1.2
    x_max: float = 5.2
    z_min: float = 0.1
    z_max: float = 2.1

    def __post_init__(self) -> None:
        values = (self.x_min, self.x_max, self.z_min, self.z_max)
        if not all(math.isfinite(v) for v in values):
            raise ValueError("area bounds must be finite (m)")
        if not (self.x_min < self.x_max and self.z_min < self.z_max):
            raise ValueError("area needs x_min < x_max and z_min < z_max (m)")

    @property
    def size(self) -> tuple[float, float]:
        """Side lengths (x_max - x_min, z_max - z_min) (m)."""
        return (self.x_max - self.x_min, self.z_max - self.z_min)

    def contains(self, goals: np.ndarray, tol: float = 1e-12) -> np.ndarray:
        """(...,) bools: whether goals (..., 2) (x, z) (m) lie in the area, edges included."""
        g = _goals_array(goals)
        return (
            (g[..., 0] >= self.x_min - tol)
            & (g[..., 0] <= self.x_max + tol)
            & (g[..., 1] >= self.z_min - tol)
            & (g[..., 1] <= self.z_max + tol)
        )

    def shrunk(self, margin: float) -> Area:
        """The area shrunk by ``margin`` (m) on every edge (the paper's "reduced" area)."""
        margin = float(margin)
        if not (math.isfinite(margin) and margin >= 0.0):
            raise ValueError(f"margin must be a non-negative length (m), got {margin}")
        return Area(
            self.x_min + margin, self.x_max - margin, self.z_min + margin, self.z_max - margin
        )

    def grid(self, spacing: float) -> np.ndarray:
        """(n, 2) goals (x, z) (m) on a square grid of ``spacing`` (m), edges included.

        Order: x-major (x varies slowest, z fastest): ``goals[i * n_z + j] = (x_i, z_j)``.
        Spacing 1.0 / 0.5 / 0.25 m gives 15 / 45 / 153 goals on the paper's area.

        Raises:
            ValueError: if ``spacing`` is not positive or the sides are not integer
                multiples of it.
        """
        n_x, n_z = self.grid_shape(spacing)
        xs = np.linspace(self.x_min, self.x_max, n_x)
        zs = np.linspace(self.z_min, self.z_max, n_z)
        xx, zz = np.meshgrid(xs, zs, indexing="ij")
        return np.stack([xx.ravel(), zz.ravel()], axis=-1)

    def grid_shape(self, spacing: float) -> tuple[int, int]:
        """Number of grid lines (n_x, n_z) for ``spacing`` (m); see :meth:`grid`."""
        try:
            spacing = float(spacing)
        except (TypeError, ValueError):
            raise ValueError(f"grid spacing must be a number (m), got {spacing!r}") from None
        if not (math.isfinite(spacing) and spacing > 0.0):
            raise ValueError(f"grid spacing must be positive and finite (m), got {spacing}")
        counts = []
        for side in self.size:
            steps = side / spacing
            if abs(steps - round(steps)) > 1e-9 * max(1.0, steps) or round(steps) < 1:
                raise ValueError(
                    f"area sides {self.size} m must be integer multiples of the grid "
                    f"spacing, got {spacing} m"
                )
            counts.append(round(steps) + 1)
        return counts[0], counts[1]

    def test_grid(self) -> np.ndarray:
        """The paper's 2.5 cm test grid over the area, x-major (161 x 81 = 13041 goals)."""
        return self.grid(0.025)


PAPER_AREA = Area()
"""The paper's goal area: rim centre x in [1.2, 5.2] m, z in [0.1, 2.1] m (plane y = 0)."""


FLOOR_AREA = Area(x_min=1.2, x_max=5.2, z_min=-1.0, z_max=1.0)
"""Goal area of the floor layout (``BasketThrowFloor-v0``): the basket's (x, y) on the floor
(m); :class:`Area`'s second coordinate is y here."""

FLOOR_RIM_HEIGHT = 0.15
"""Rim height (m) of the basket standing on the floor in the floor layout (the 0.15 m deep
cup rests on the floor)."""


def test_grid(area: Area = PAPER_AREA) -> np.ndarray:
    """(13041, 2) goals of the paper's 2.5 cm test grid (m), x-major; see :meth:`Area.grid`.

    (Import the module, not this name, into test files, or pytest collects it as a test.)
    """
    return area.test_grid()


test_grid.__test__ = False  # not a pytest test, whatever imports it


def _goals_array(goals: object) -> np.ndarray:
    return finite_vectors("goals (x, z)", goals, width=2)


def _to_xyz(xz: np.ndarray) -> np.ndarray:
    out = np.zeros((*xz.shape[:-1], 3))
    out[..., 0] = xz[..., 0]
    out[..., 2] = xz[..., 1]
    return out


# --- the path: arc length -> position, tangent, curvature -----------------------------


def _blend_heading(u: np.ndarray) -> np.ndarray:
    """Heading (rad) in the blend at its normalized arc length u in [0, 1]."""
    # curvature = S(u) / R with S the quintic smoothstep; heading = psi0 + (L_b / R) int S.
    integral = u**6 - 3.0 * u**5 + 2.5 * u**4
    return _LINE_HEADING + (BLEND_LENGTH / ARC_RADIUS) * integral


def _blend_offset(u: np.ndarray) -> np.ndarray:
    """(..., 2) displacement (x, z) from the blend's start to normalized arc length u."""
    psi = _blend_heading(u[..., None] * _GAUSS_X)
    dx = (np.cos(psi) * _GAUSS_W).sum(axis=-1)
    dz = (np.sin(psi) * _GAUSS_W).sum(axis=-1)
    return BLEND_LENGTH * u[..., None] * np.stack([dx, dz], axis=-1)


_LINE_HEADING = ARC_START - BLEND_LENGTH / (2.0 * ARC_RADIUS)
_SHOULDER_XZ = np.array([SHOULDER[0], SHOULDER[2]])
_ARC_START_XZ = _SHOULDER_XZ + ARC_RADIUS * np.array([math.sin(ARC_START), -math.cos(ARC_START)])
_BLEND_START_XZ = _ARC_START_XZ - _blend_offset(np.array(1.0))
_LINE_DIRECTION = np.array([math.cos(_LINE_HEADING), math.sin(_LINE_HEADING)])
START_POSITION = _to_xyz(_BLEND_START_XZ - LINE_LENGTH * _LINE_DIRECTION)
"""Ball-centre position at the start of every example throw (m)."""
START_POSITION.flags.writeable = False


def _path(sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position (n, 2), heading (n,) (rad) and curvature (n,) (1/m) at arc lengths sigma (m).

    The arc continues past any release (phi grows without bound); callers stop at the end.
    """
    sigma = np.asarray(sigma, dtype=float)
    pos = np.empty((*sigma.shape, 2))
    heading = np.empty(sigma.shape)
    kappa = np.empty(sigma.shape)

    line = sigma <= LINE_LENGTH
    pos[line] = _BLEND_START_XZ + (sigma[line] - LINE_LENGTH)[:, None] * _LINE_DIRECTION
    heading[line] = _LINE_HEADING
    kappa[line] = 0.0

    blend = (sigma > LINE_LENGTH) & (sigma < _PRE_ARC)
    u = (sigma[blend] - LINE_LENGTH) / BLEND_LENGTH
    pos[blend] = _BLEND_START_XZ + _blend_offset(u)
    heading[blend] = _blend_heading(u)
    kappa[blend] = (u**3 * (10.0 - 15.0 * u + 6.0 * u**2)) / ARC_RADIUS

    arc = sigma >= _PRE_ARC
    phi = ARC_START + (sigma[arc] - _PRE_ARC) / ARC_RADIUS
    pos[arc] = _SHOULDER_XZ + ARC_RADIUS * np.stack([np.sin(phi), -np.cos(phi)], axis=-1)
    heading[arc] = phi
    kappa[arc] = 1.0 / ARC_RADIUS
    return pos, heading, kappa


def _arc_point(phi: np.ndarray) -> np.ndarray:
    """(..., 2) point (x, z) of the circle at arc angle phi (rad)."""
    return _SHOULDER_XZ + ARC_RADIUS * np.stack([np.sin(phi), -np.cos(phi)], axis=-1)


# --- the speed profile ------------------------------------------------------------------


def _rise(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Septic smoothstep f(u), its integral F(u) = int_0^u f and derivative f'(u)."""
    f = u**4 * (35.0 - 84.0 * u + 70.0 * u**2 - 20.0 * u**3)
    integral = u**5 * (7.0 - 14.0 * u + 10.0 * u**2 - 2.5 * u**3)
    slope = 140.0 * u**3 * (1.0 - u) ** 3
    return f, integral, slope


def release_angles(goals: np.ndarray) -> np.ndarray:
    """Arc angles phi_r (...,) (rad) of the release for goals (..., 2) (x, z) (m).

    phi_r is the arc angle whose tangent direction is the launch direction that
    :func:`~throw_env.ballistics.release_velocity` requires from the arc point there.

    Raises:
        ValueError: on non-finite goals or goals no release on the arc can reach.
    """
    g = _goals_array(goals)
    lo = np.full(g.shape[:-1], -0.5 * np.pi)
    hi = np.full(g.shape[:-1], 0.5 * np.pi)

    def residual(phi: np.ndarray) -> np.ndarray:
        p = _arc_point(phi)
        dist = g[..., 0] - p[..., 0]
        drop = p[..., 1] - g[..., 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.arctan(_TAN_ENTRY - 2.0 * drop / dist) - phi

    if np.any(g[..., 0] <= _SHOULDER_XZ[0] + ARC_RADIUS):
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


# --- one example --------------------------------------------------------------------------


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
        return _profile(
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
        return _kinematics(sigma, speed, tangential)

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """Ball-centre position (m) at times t (s): scalar -> (3,), (n,) -> (n, 3)."""
        return self.state(t)[0]

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """Ball-centre velocity (m/s) at times t (s): scalar -> (3,), (n,) -> (n, 3)."""
        return self.state(t)[1]

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        """Ball-centre acceleration (m/s^2) at times t (s): scalar -> (3,), (n,) -> (n, 3)."""
        return self.state(t)[2]


def _profile(
    t: np.ndarray, speed: float, t_a: float, t_d: float, sigma_r: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arc length, speed and tangential acceleration of the speed profile at times t (s)."""
    before = t <= t_a
    u = np.clip(t / t_a, 0.0, 1.0)
    w = np.clip((t - t_a) / t_d, 0.0, 1.0)
    f_u, int_u, slope_u = _rise(u)
    f_w, int_w, slope_w = _rise(w)
    sigma = np.where(before, speed * t_a * int_u, sigma_r + speed * t_d * (w - int_w))
    sigma_dot = np.where(before, speed * f_u, speed * (1.0 - f_w))
    sigma_ddot = np.where(before, speed * slope_u / t_a, -speed * slope_w / t_d)
    return sigma, sigma_dot, sigma_ddot


def _kinematics(
    sigma: np.ndarray, speed: np.ndarray, tangential: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World position, velocity and acceleration from arc length and its time derivatives."""
    pos, heading, kappa = _path(np.ravel(sigma))
    speed = np.ravel(speed)
    tangential = np.ravel(tangential)
    tangent = np.stack([np.cos(heading), np.sin(heading)], axis=-1)
    normal = np.stack([-np.sin(heading), np.cos(heading)], axis=-1)
    vel = tangent * speed[..., None]
    acc = tangent * tangential[..., None] + normal * (kappa * speed**2)[..., None]
    shape = np.shape(sigma)
    return tuple(_to_xyz(a).reshape((*shape, 3)) for a in (pos, vel, acc))


def _check_rate(rate: float) -> float:
    try:
        rate = float(rate)
    except (TypeError, ValueError):
        raise ValueError(f"rate must be a number of samples per second, got {rate!r}") from None
    if not (math.isfinite(rate) and rate > 0.0):
        raise ValueError(f"rate must be positive and finite (Hz), got {rate}")
    return rate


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
    g = _goals_array(goals)
    phi_r = release_angles(g)
    if np.any(phi_r <= ARC_START) or np.any(phi_r + FOLLOW_THROUGH >= np.pi):
        raise ValueError(
            f"some goals need a release angle outside the arc "
            f"({ARC_START:.3f}, {np.pi - FOLLOW_THROUGH:.3f}) rad"
        )
    release_pos = _to_xyz(_arc_point(phi_r))
    speed = np.linalg.norm(release_velocity(release_pos, _to_xyz(g), ENTRY_ANGLE), axis=-1)
    sigma_r = _PRE_ARC + ARC_RADIUS * (phi_r - ARC_START)
    sigma_f = ARC_RADIUS * FOLLOW_THROUGH
    return DesignTiming(
        phi_r, speed, 2.0 * (sigma_r + sigma_f) / speed, sigma_r / (sigma_r + sigma_f)
    )


def design_throw(goal_xz: np.ndarray, rate: float = 500.0) -> ThrowDesign:
    """Design the example throw for the basket rim centre ``goal_xz`` = (x, z) (m).

    See the module docstring for the path, the release point and the speed profile.
    Goals outside ``PAPER_AREA`` are accepted where the design is feasible.

    Args:
        goal_xz: (2,) goal (x, z) (m).
        rate: sample rate of ``times`` / ``positions`` / ``velocities`` (Hz).

    Raises:
        ValueError: on a malformed or non-finite goal, a bad rate, or a goal the design
            cannot reach.
    """
    goal = _goals_array(goal_xz)
    if goal.shape != (2,):
        raise ValueError(f"goal_xz must have shape (2,), got {goal.shape}")
    rate = _check_rate(rate)
    timing = design_timing(goal)
    phi_r, speed = float(timing.release_angle), float(timing.release_speed)
    goal_xyz = _to_xyz(goal)
    release_pos = _to_xyz(_arc_point(np.array(phi_r)))
    release_vel = release_velocity(release_pos, goal_xyz, ENTRY_ANGLE)
    sigma_r = _PRE_ARC + ARC_RADIUS * (phi_r - ARC_START)
    sigma_f = ARC_RADIUS * FOLLOW_THROUGH
    t_a = 2.0 * sigma_r / speed
    t_d = 2.0 * sigma_f / speed
    duration = float(timing.duration)
    n = math.ceil(duration * rate) + 1
    times = np.linspace(0.0, duration, n)
    sigma, sigma_dot, sigma_ddot = _profile(times, speed, t_a, t_d, sigma_r)
    positions, velocities, accelerations = _kinematics(sigma, sigma_dot, sigma_ddot)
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
    """The design's constants, JSON-serializable (m, rad), for a library's ``meta``."""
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


def make_library(
    grid: float = 0.5,
    space: str = "cartesian",
    area: Area = PAPER_AREA,
    rate: float = 500.0,
) -> MovementLibrary:
    """A library with one designed example throw per goal of ``area.grid(grid)``.

    Cartesian examples: trajectories are the ball-centre positions (n_i, 3) (m) with
    ``dof_names`` ("x", "y", "z"), their sample ``times`` (s) and exact ``velocities`` (m/s).

    Joint examples (``space="joint"``): the same designs turned into joint angles (n_i, 7)
    (rad) by inverse kinematics of every sample (see :func:`joint_library`), with
    ``dof_names`` = :data:`throw_env.arm.JOINT_NAMES`, the same times, durations and release
    phases, and joint velocities (rad/s) whose task-space part is exact.

    Args:
        grid: training-grid spacing (m); the area's sides must be integer multiples of it.
        space: ``"cartesian"`` or ``"joint"``.
        area: the goal area.
        rate: sample rate (Hz).

    Raises:
        ValueError: on a bad grid, area, space or rate.
    """
    if not isinstance(area, Area):
        raise ValueError(f"area must be an Area, got {type(area).__name__}")
    meta = {
        "grid_m": float(grid),
        "grid_order": "x-major (x slowest, z fastest)",
        "area_m": {
            "x_min": area.x_min,
            "x_max": area.x_max,
            "z_min": area.z_min,
            "z_max": area.z_max,
        },
    }
    return library_for_goals(area.grid(grid), space, rate, meta)


def library_for_goals(
    goals: np.ndarray, space: str = "cartesian", rate: float = 500.0, meta: dict | None = None
) -> MovementLibrary:
    """A library with one designed example throw for each goal (K, 2) (x, z) (m), e.g. the
    paper's robot experiment's five baskets along a line; see :func:`make_library`.

    Raises:
        ValueError: on a bad space or rate, or a goal the design cannot reach.
    """
    if space not in ("cartesian", "joint"):
        raise ValueError(f"space must be 'cartesian' or 'joint', got {space!r}")
    rate = _check_rate(rate)
    goals = _goals_array(goals)
    if goals.ndim != 2 or goals.shape[1] != 2:
        raise ValueError(f"goals must have shape (K, 2), got {goals.shape}")
    designs = [design_throw(goal, rate) for goal in goals]
    meta = {
        "source": "throw_env.demos",
        "version": DESIGN_VERSION,
        **(meta or {}),
        "rate_hz": rate,
        "entry_angle_rad": ENTRY_ANGLE,
        "goal": "basket rim centre (x, z) in the plane y = 0 (m)",
        "trajectory": "ball-centre position (m)",
        "design": design_parameters(),
    }
    library = MovementLibrary(
        goals=goals,
        trajectories=[d.positions for d in designs],
        durations=np.array([d.duration for d in designs]),
        release_phases=np.array([d.release_phase for d in designs]),
        space="cartesian",
        dof_names=("x", "y", "z"),
        meta=meta,
        times=[d.times for d in designs],
        velocities=[d.velocities for d in designs],
    )
    if space == "joint":
        return joint_library(library)
    return library


def release_at_samples(library: MovementLibrary) -> MovementLibrary:
    """The library as a recording at its sample rate gives it: each example's release phase
    moved to the example's sample nearest the designed release instant.

    The paper's examples were recorded at 500 Hz, so their release times (the timing model's
    targets, Eqs. 10-11) are known only to a sample period; the hand path itself is unchanged.
    """
    phases = []
    for times, duration, phase in zip(
        library.times, library.durations, library.release_phases, strict=True
    ):
        nearest = times[np.argmin(np.abs(times - phase * duration))]
        phases.append(nearest / duration)
    return dataclasses.replace(
        library,
        release_phases=np.array(phases),
        meta={**library.meta, "release": "at the sample nearest the designed release"},
    )


def floor_library(grid: float = 0.5, space: str = "joint", rate: float = 500.0) -> MovementLibrary:
    """Example throws for baskets on the floor at (x, y) on ``FLOOR_AREA.grid(grid)``.

    Each is the planar design for the basket's horizontal distance from the shoulder and the
    rim height :data:`FLOOR_RIM_HEIGHT`, turned about the vertical axis through the shoulder
    towards the basket: the arm aims sideways (up to 30 degrees). Goals are (x, y) (m).

    Raises:
        ValueError: on a bad grid, space or rate.
    """
    if space not in ("cartesian", "joint"):
        raise ValueError(f"space must be 'cartesian' or 'joint', got {space!r}")
    goals = FLOOR_AREA.grid(grid)
    offsets = goals - SHOULDER[:2]
    distances = np.hypot(offsets[:, 0], offsets[:, 1])
    planar = library_for_goals(
        np.column_stack([SHOULDER[0] + distances, np.full(len(goals), FLOOR_RIM_HEIGHT)]),
        "cartesian",
        rate,
    )
    trajectories, velocities = [], []
    for i, (dx, dy) in enumerate(offsets):
        c, s = np.array([dx, dy]) / distances[i]
        turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        trajectories.append((planar.trajectories[i] - SHOULDER) @ turn.T + SHOULDER)
        velocities.append(planar.velocities[i] @ turn.T)
    meta = {
        **planar.meta,
        "layout": "floor",
        "grid_m": float(grid),
        "goal": "basket rim centre (x, y) on the floor (m)",
        "rim_height_m": FLOOR_RIM_HEIGHT,
    }
    library = MovementLibrary(
        goals=goals,
        trajectories=trajectories,
        durations=planar.durations,
        release_phases=planar.release_phases,
        space="cartesian",
        dof_names=("x", "y", "z"),
        meta=meta,
        times=planar.times,
        velocities=velocities,
    )
    return joint_library(library) if space == "joint" else library


# --- joint space ----------------------------------------------------------------------------

JOINT_IK_TOL = 1e-7
"""Position tolerance (m) of the inverse kinematics of every joint-space sample."""

JOINT_IK_STEP_TOL = 1e-9
"""Posture-iteration tolerance (rad) of the inverse kinematics (the posture is iterated to
the minimum-cost one, so the joint trajectory is a smooth function of the path)."""


@dataclass(frozen=True)
class JointConversion:
    """Diagnostics of :func:`joint_library` (all per example, SI units).

    Attributes:
        max_residual: (K,) largest IK position residual along the example (m).
        min_limit_margin: (K,) smallest distance of any joint angle to its limits (rad).
        max_velocity_error: (K,) largest ||J(q) qd - v|| of the stored joint velocities
            against the Cartesian design's exact velocities (m/s).
    """

    max_residual: np.ndarray
    min_limit_margin: np.ndarray
    max_velocity_error: np.ndarray


def joint_library(
    cartesian: MovementLibrary, return_diagnostics: bool = False
) -> MovementLibrary | tuple[MovementLibrary, JointConversion]:
    """Turn a Cartesian library of ball-centre paths into joint trajectories by IK.

    Every sample is solved by :meth:`throw_env.arm.Arm.inverse_kinematics` (tolerance
    :data:`JOINT_IK_TOL`), warm-started by cubic extrapolation of the previous three
    solutions; the first sample of every example starts from the arm's rest posture, so all
    examples share one posture style (the minimum-cost posture of the IK's metric: a planar
    swing of shoulder flexion, elbow and wrist flexion with the other joints at 0) and the
    same start posture. Joint velocities are fourth-order finite differences of the joint
    samples, corrected in task space by the Jacobian pseudo-inverse so that
    ``J(q) qd`` equals the design's exact Cartesian velocity (the null-space part stays the
    finite difference). Times, durations and release phases are copied.

    Args:
        cartesian: a library with ``space="cartesian"`` and dof_names ("x", "y", "z").
        return_diagnostics: also return a :class:`JointConversion`.

    Raises:
        ValueError: if the library is not Cartesian, or a sample cannot be reached to
            0.1 mm or only outside the joint limits.
    """
    # Imported here so that the throw designer itself stays free of MuJoCo.
    from synthesis.library import finite_difference
    from throw_env.arm import JOINT_NAMES, Arm

    if cartesian.space != "cartesian" or tuple(cartesian.dof_names) != ("x", "y", "z"):
        raise ValueError("joint_library needs a Cartesian library of ball-centre positions")
    arm = Arm()
    trajectories, velocities = [], []
    residuals, margins, vel_errors = [], [], []
    for i in range(cartesian.n_examples):
        targets = cartesian.trajectories[i]
        q = np.empty((len(targets), len(JOINT_NAMES)))
        res = np.empty(len(targets))
        for k, target in enumerate(targets):
            if k == 0:
                guess = arm.rest_posture
            elif k < 3:
                guess = q[k - 1]
            else:
                guess = 3.0 * q[k - 1] - 3.0 * q[k - 2] + q[k - 3]
            sol = arm.inverse_kinematics(
                target, q0=guess, tol=JOINT_IK_TOL, step_tol=JOINT_IK_STEP_TOL
            )
            q[k] = sol.q[0]
            res[k] = sol.residual[0]
        if res.max() >= 1e-4:
            raise ValueError(
                f"example {i} (goal {cartesian.goals[i].tolist()}): IK residual "
                f"{res.max():.3g} m exceeds 0.1 mm"
            )
        margin = float(np.min(np.minimum(q - arm.lower, arm.upper - q)))
        if margin < 0.0:
            raise ValueError(f"example {i}: a joint leaves its limits")
        qd = finite_difference(cartesian.times[i], q)
        jac = np.stack([arm.ball_jacobian(x) for x in q])  # (n, 3, 7)
        v = cartesian.sample_velocities(i)
        task_err = v - np.einsum("nij,nj->ni", jac, qd)
        qd = qd + np.einsum("nji,ni->nj", np.linalg.pinv(jac), task_err)
        vel_err = np.linalg.norm(v - np.einsum("nij,nj->ni", jac, qd), axis=1).max()
        trajectories.append(q)
        velocities.append(qd)
        residuals.append(res.max())
        margins.append(margin)
        vel_errors.append(vel_err)
    meta = dict(cartesian.meta)
    meta.update(
        {
            "trajectory": "joint angles (rad) by IK of the ball-centre path",
            "ik": {
                "tol_m": JOINT_IK_TOL,
                "step_tol_rad": JOINT_IK_STEP_TOL,
                "max_residual_m": float(max(residuals)),
                "min_limit_margin_rad": float(min(margins)),
                "velocities": "4th-order finite differences, task part made exact by J^+",
            },
        }
    )
    library = MovementLibrary(
        goals=cartesian.goals,
        trajectories=trajectories,
        durations=cartesian.durations,
        release_phases=cartesian.release_phases,
        space="joint",
        dof_names=JOINT_NAMES,
        meta=meta,
        times=cartesian.times,
        velocities=velocities,
    )
    if return_diagnostics:
        return library, JointConversion(
            np.array(residuals), np.array(margins), np.array(vel_errors)
        )
    return library
