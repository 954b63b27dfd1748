"""Drag-free ball flight (the paper's Eq. 13, in 3-D), rim crossings and release design.

World frame: z up, gravity ``-G`` along z, all SI units (m, s, rad). Every function takes
arrays whose last axis has length 3 (x, y, z) and broadcasts over the leading axes, like a
numpy ufunc. Inputs are validated: non-finite values or shapes that do not broadcast raise
``ValueError`` with what was wrong.

The flight of the ball's centre after release at ``p0`` with velocity ``v0`` is

    p(t) = p0 + v0 t - (0, 0, G t^2 / 2),   t >= 0.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from synthesis.validate import numeric_array

G = 9.81
"""Gravitational acceleration (m/s^2)."""

DEFAULT_ENTRY_ANGLE = float(np.deg2rad(60.0))
"""The paper's entry angle below the horizontal at the basket (rad)."""


class Crossing(NamedTuple):
    """Where and when a ball's centre comes down through a horizontal plane.

    Attributes:
        point: (..., 3) crossing point (m); the apex when ``reached`` is False.
        time: (...,) time after release (s); the apex time when ``reached`` is False.
        reached: (...,) bool, False when the ball never comes down through the plane
            in the future (its apex is below the plane, or it is already below it and
            descending).
    """

    point: np.ndarray
    time: np.ndarray
    reached: np.ndarray


def finite_vectors(name: str, value: object, width: int = 3) -> np.ndarray:
    """``value`` as a finite float array whose last axis has length ``width``; TypeError
    naming ``name`` if it is not real numbers, ValueError for another shape or NaN/inf."""
    array = numeric_array(value, name, f"a numeric array of {width}-vectors")
    if array.ndim < 1 or array.shape[-1] != width:
        raise ValueError(f"{name} must have shape (..., {width}), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} holds NaN or infinite values")
    return array


def _scalars(name: str, value: object) -> np.ndarray:
    """``value`` as a finite float array (any shape); TypeError if it is not real numbers."""
    array = numeric_array(value, name, "numeric")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} holds NaN or infinite values")
    return array


def _broadcast(names: tuple[str, ...], *shapes: tuple[int, ...]) -> tuple[int, ...]:
    try:
        return np.broadcast_shapes(*shapes)
    except ValueError:
        described = ", ".join(f"{n} {s}" for n, s in zip(names, shapes, strict=True))
        raise ValueError(f"shapes do not broadcast: {described}") from None


def flight(pos0: np.ndarray, vel0: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Position (..., 3) (m) of the ball's centre ``t`` seconds after release.

    Args:
        pos0: (..., 3) release position (m).
        vel0: (..., 3) release velocity (m/s).
        t: (...) time after release (s), broadcast against the leading axes.
    """
    pos0 = finite_vectors("pos0", pos0)
    vel0 = finite_vectors("vel0", vel0)
    t = _scalars("t", t)
    _broadcast(("pos0", "vel0", "t"), pos0.shape[:-1], vel0.shape[:-1], t.shape)
    t3 = t[..., None]
    drop = np.zeros(3)
    drop[2] = 0.5 * G
    return pos0 + vel0 * t3 - drop * t3**2


def release_velocity(
    release_pos: np.ndarray,
    target: np.ndarray,
    entry_angle: float | np.ndarray = DEFAULT_ENTRY_ANGLE,
) -> np.ndarray:
    """Release velocity (..., 3) (m/s) that makes the ball's centre pass through ``target``
    descending at ``entry_angle`` below the horizontal.

    With horizontal distance D and drop dz = z_release - z_target, the horizontal speed u
    satisfies u^2 = G D^2 / (2 (D tan(beta) - dz)), the vertical speed is
    G D / u - u tan(beta), and the horizontal direction points at the target.

    Args:
        release_pos: (..., 3) release position (m).
        target: (..., 3) point the ball's centre must pass through (m).
        entry_angle: beta in (0, pi/2) (rad), broadcast against the leading axes.

    Raises:
        ValueError: on non-finite values, bad shapes, an entry angle outside (0, pi/2),
            a target straight above or below the release point (D = 0), or a target that
            cannot be reached descending at ``entry_angle`` (D tan(beta) <= dz).
    """
    release_pos = finite_vectors("release_pos", release_pos)
    target = finite_vectors("target", target)
    beta = _scalars("entry_angle", entry_angle)
    _broadcast(
        ("release_pos", "target", "entry_angle"),
        release_pos.shape[:-1],
        target.shape[:-1],
        beta.shape,
    )
    if np.any((beta <= 0.0) | (beta >= 0.5 * np.pi)):
        raise ValueError("entry_angle must lie strictly inside (0, pi/2) rad")
    delta = target - release_pos
    dist = np.hypot(delta[..., 0], delta[..., 1])
    if np.any(dist == 0.0):
        raise ValueError("target is straight above or below the release point (D = 0)")
    drop = -delta[..., 2]
    tan_beta = np.tan(beta)
    margin = dist * tan_beta - drop
    if np.any(margin <= 0.0):
        raise ValueError(
            "target unreachable at this entry angle: need D tan(entry_angle) > "
            "z_release - z_target (the target is too far below the release point)"
        )
    u = np.sqrt(G * dist**2 / (2.0 * margin))
    vz = G * dist / u - u * tan_beta
    out = np.empty(np.broadcast_shapes(delta.shape, (*vz.shape, 3)))
    out[..., 0] = u * delta[..., 0] / dist
    out[..., 1] = u * delta[..., 1] / dist
    out[..., 2] = vz
    return out


def launch_angle(velocity: np.ndarray) -> np.ndarray:
    """Elevation (...,) of a velocity (..., 3) above the horizontal (rad), in [-pi/2, pi/2]."""
    velocity = finite_vectors("velocity", velocity)
    return np.arctan2(velocity[..., 2], np.hypot(velocity[..., 0], velocity[..., 1]))


def rim_crossing(pos0: np.ndarray, vel0: np.ndarray, height: float | np.ndarray) -> Crossing:
    """Where and when the ball's centre comes DOWN through the plane z = ``height``.

    This is the later root of z(t) = height, computed with the cancellation-free form of
    the quadratic formula. If the ball never comes down through the plane at t >= 0 (its
    apex is below the plane, or it starts below the plane moving down), ``reached`` is
    False and, so that results stay finite, ``point`` and ``time`` are those of the apex of
    the remaining flight (the release point itself, at time 0, when it starts descending).

    Args:
        pos0: (..., 3) release position (m).
        vel0: (..., 3) release velocity (m/s).
        height: (...) plane height (m), broadcast against the leading axes.

    Returns:
        :class:`Crossing` with ``point`` (..., 3) (m), ``time`` (...,) (s), ``reached`` (...,).
    """
    pos0 = finite_vectors("pos0", pos0)
    vel0 = finite_vectors("vel0", vel0)
    height = _scalars("height", height)
    shape = _broadcast(("pos0", "vel0", "height"), pos0.shape[:-1], vel0.shape[:-1], height.shape)
    z0 = np.broadcast_to(pos0[..., 2], shape)
    vz = np.broadcast_to(vel0[..., 2], shape)
    h = np.broadcast_to(height, shape)
    rise = h - z0  # how far the plane is above the release point
    disc = vz**2 - 2.0 * G * rise
    reached = (disc >= 0.0) & ((vz >= 0.0) | (rise <= 0.0))
    root = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        # vz >= 0: (vz + root) / G has no cancellation. vz < 0: use t+ = 2 (z0 - h) / (root - vz).
        t_up = (vz + root) / G
        t_down = -2.0 * rise / (root - vz)
    t_cross = np.where(vz >= 0.0, t_up, t_down)
    t_apex = np.maximum(vz, 0.0) / G
    time = np.where(reached, t_cross, t_apex)
    point = flight(pos0, vel0, time)
    point = np.array(np.broadcast_to(point, (*shape, 3)))
    point[..., 2] = np.where(reached, h, point[..., 2])
    return Crossing(point=point, time=np.asarray(time, dtype=float), reached=np.asarray(reached))


def miss_distance(
    pos0: np.ndarray, vel0: np.ndarray, goal_xyz: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Throw error (m): the horizontal distance between the goal and where the ball's centre
    comes down through the goal's height.

    When the ball never comes down through that height, the error is the (finite) 3-D
    distance from the apex of the flight to the goal, and ``reached`` is False.

    Args:
        pos0: (..., 3) release position (m).
        vel0: (..., 3) release velocity (m/s).
        goal_xyz: (..., 3) goal, e.g. the basket's rim centre (m).

    Returns:
        ``(error, reached)``: (...,) distances (m) and (...,) bools.
    """
    error, crossing = miss_and_crossing(pos0, vel0, goal_xyz)
    return error, crossing.reached


def miss_and_crossing(
    pos0: np.ndarray, vel0: np.ndarray, goal_xyz: np.ndarray
) -> tuple[np.ndarray, Crossing]:
    """:func:`miss_distance`'s error (m) together with the :class:`Crossing` it is measured at."""
    goal_xyz = finite_vectors("goal_xyz", goal_xyz)
    crossing = rim_crossing(pos0, vel0, goal_xyz[..., 2])
    delta = crossing.point - goal_xyz
    horizontal = np.hypot(delta[..., 0], delta[..., 1])
    full = np.sqrt(horizontal**2 + delta[..., 2] ** 2)
    error = np.where(crossing.reached, horizontal, full)
    return np.asarray(error, dtype=float), crossing
