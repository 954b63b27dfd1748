"""The hand path of the example throws and the speed profile along it.

The path (see :mod:`throw_env.demos.design` for the whole design) lies in the plane y = 0
and is parameterized by its arc length sigma (m) from the start: a straight wind-up part of
:data:`LINE_LENGTH`, a curvature blend of :data:`BLEND_LENGTH`, and a circular arc of
:data:`ARC_RADIUS` centred on :data:`SHOULDER` from the arc angle :data:`ARC_START` on. Points
are (x, z) pairs (m) here; :func:`to_xyz` puts them into the world.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "ARC_RADIUS",
    "ARC_START",
    "BLEND_LENGTH",
    "FOLLOW_THROUGH",
    "LINE_LENGTH",
    "PRE_ARC",
    "SHOULDER",
    "SHOULDER_XZ",
    "START_POSITION",
    "arc_point",
    "kinematics",
    "path_at",
    "rise",
    "speed_profile",
    "to_xyz",
]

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

PRE_ARC = LINE_LENGTH + BLEND_LENGTH
"""Arc length from the start of the path to the circle (m)."""

SHOULDER_XZ = np.array([SHOULDER[0], SHOULDER[2]])
"""The shoulder's (x, z) in the throwing plane (m): the centre of the arc."""
SHOULDER_XZ.flags.writeable = False

_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(24)
_GAUSS_X = 0.5 * (_GAUSS_X + 1.0)  # nodes on [0, 1]
_GAUSS_W = 0.5 * _GAUSS_W
_LINE_HEADING = ARC_START - BLEND_LENGTH / (2.0 * ARC_RADIUS)


def to_xyz(xz: np.ndarray) -> np.ndarray:
    """World points (..., 3) (m) of points (..., 2) (x, z) (m) of the plane y = 0."""
    out = np.zeros((*xz.shape[:-1], 3))
    out[..., 0] = xz[..., 0]
    out[..., 2] = xz[..., 1]
    return out


def _blend_heading(u: np.ndarray) -> np.ndarray:
    """Heading (rad) in the blend at its normalized arc length u in [0, 1]."""
    # curvature = S(u) / R with S the quintic smoothstep; heading = psi0 + (L_b / R) int S.
    integral = u**6 - 3.0 * u**5 + 2.5 * u**4
    return _LINE_HEADING + (BLEND_LENGTH / ARC_RADIUS) * integral


def _blend_offset(u: np.ndarray) -> np.ndarray:
    """(..., 2) displacement (x, z) (m) from the blend's start to normalized arc length u."""
    psi = _blend_heading(u[..., None] * _GAUSS_X)
    dx = (np.cos(psi) * _GAUSS_W).sum(axis=-1)
    dz = (np.sin(psi) * _GAUSS_W).sum(axis=-1)
    return BLEND_LENGTH * u[..., None] * np.stack([dx, dz], axis=-1)


_ARC_START_XZ = SHOULDER_XZ + ARC_RADIUS * np.array([math.sin(ARC_START), -math.cos(ARC_START)])
_BLEND_START_XZ = _ARC_START_XZ - _blend_offset(np.array(1.0))
_LINE_DIRECTION = np.array([math.cos(_LINE_HEADING), math.sin(_LINE_HEADING)])

START_POSITION = to_xyz(_BLEND_START_XZ - LINE_LENGTH * _LINE_DIRECTION)
"""Ball-centre position at the start of every example throw (m)."""
START_POSITION.flags.writeable = False


def path_at(sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position (n, 2) (m), heading (n,) (rad) and curvature (n,) (1/m) at arc lengths
    sigma (n,) (m).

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

    blend = (sigma > LINE_LENGTH) & (sigma < PRE_ARC)
    u = (sigma[blend] - LINE_LENGTH) / BLEND_LENGTH
    pos[blend] = _BLEND_START_XZ + _blend_offset(u)
    heading[blend] = _blend_heading(u)
    kappa[blend] = (u**3 * (10.0 - 15.0 * u + 6.0 * u**2)) / ARC_RADIUS

    arc = sigma >= PRE_ARC
    phi = ARC_START + (sigma[arc] - PRE_ARC) / ARC_RADIUS
    pos[arc] = SHOULDER_XZ + ARC_RADIUS * np.stack([np.sin(phi), -np.cos(phi)], axis=-1)
    heading[arc] = phi
    kappa[arc] = 1.0 / ARC_RADIUS
    return pos, heading, kappa


def arc_point(phi: np.ndarray) -> np.ndarray:
    """(..., 2) point (x, z) (m) of the circle at arc angle phi (...,) (rad)."""
    return SHOULDER_XZ + ARC_RADIUS * np.stack([np.sin(phi), -np.cos(phi)], axis=-1)


def rise(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Septic smoothstep f(u), its integral F(u) = int_0^u f and derivative f'(u), u in
    [0, 1]."""
    f = u**4 * (35.0 - 84.0 * u + 70.0 * u**2 - 20.0 * u**3)
    integral = u**5 * (7.0 - 14.0 * u + 10.0 * u**2 - 2.5 * u**3)
    slope = 140.0 * u**3 * (1.0 - u) ** 3
    return f, integral, slope


def speed_profile(
    t: np.ndarray, speed: float, t_a: float, t_d: float, sigma_r: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arc length (m), speed (m/s) and tangential acceleration (m/s^2) at times t (s).

    Args:
        t: times (s) in [0, t_a + t_d].
        speed: v_r, the peak speed at the release (m/s).
        t_a: start to release (s).
        t_d: release to rest (s).
        sigma_r: path length from the start to the release (m).
    """
    before = t <= t_a
    u = np.clip(t / t_a, 0.0, 1.0)
    w = np.clip((t - t_a) / t_d, 0.0, 1.0)
    f_u, int_u, slope_u = rise(u)
    f_w, int_w, slope_w = rise(w)
    sigma = np.where(before, speed * t_a * int_u, sigma_r + speed * t_d * (w - int_w))
    sigma_dot = np.where(before, speed * f_u, speed * (1.0 - f_w))
    sigma_ddot = np.where(before, speed * slope_u / t_a, -speed * slope_w / t_d)
    return sigma, sigma_dot, sigma_ddot


def kinematics(
    sigma: np.ndarray, speed: np.ndarray, tangential: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World position (m), velocity (m/s) and acceleration (m/s^2), each (..., 3), from the
    arc length (m), speed (m/s) and tangential acceleration (m/s^2), each (...,)."""
    pos, heading, kappa = path_at(np.ravel(sigma))
    speed = np.ravel(speed)
    tangential = np.ravel(tangential)
    tangent = np.stack([np.cos(heading), np.sin(heading)], axis=-1)
    normal = np.stack([-np.sin(heading), np.cos(heading)], axis=-1)
    vel = tangent * speed[..., None]
    acc = tangent * tangential[..., None] + normal * (kappa * speed**2)[..., None]
    shape = np.shape(sigma)
    return tuple(to_xyz(a).reshape((*shape, 3)) for a in (pos, vel, acc))
