"""Tests of throw_env.ballistics (Eq. 13 in 3-D)."""

import numpy as np
import pytest

from throw_env import ballistics as bl
from throw_env.ballistics import G, miss_distance, release_velocity, rim_crossing

BETA = np.deg2rad(60.0)


def _random_throws(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Release points near the shoulder and targets across the paper's area (and off-plane)."""
    release = np.column_stack(
        [rng.uniform(-1.1, 0.1, n), rng.uniform(-0.3, 0.3, n), rng.uniform(1.0, 2.2, n)]
    )
    target = np.column_stack(
        [rng.uniform(1.2, 5.2, n), rng.uniform(-1.0, 1.0, n), rng.uniform(0.1, 2.1, n)]
    )
    return release, target


def test_release_velocity_round_trip() -> None:
    rng = np.random.default_rng(0)
    release, target = _random_throws(rng, 2000)
    vel = release_velocity(release, target)
    assert vel.shape == (2000, 3)
    error, reached = miss_distance(release, vel, target)
    assert np.all(reached)
    assert error.max() < 1e-9
    crossing = rim_crossing(release, vel, target[:, 2])
    np.testing.assert_allclose(crossing.point, target, atol=1e-9)
    vz = vel[:, 2] - G * crossing.time
    entry = np.arctan2(-vz, np.hypot(vel[:, 0], vel[:, 1]))
    np.testing.assert_allclose(entry, BETA, atol=1e-9)
    # The horizontal direction points at the target.
    delta = target - release
    cross = delta[:, 0] * vel[:, 1] - delta[:, 1] * vel[:, 0]
    assert np.abs(cross).max() < 1e-9
    assert np.all(delta[:, 0] * vel[:, 0] + delta[:, 1] * vel[:, 1] > 0)


def test_release_velocity_other_angles_and_broadcast() -> None:
    release = np.array([0.0, 0.0, 1.5])
    targets = np.array([[2.0, 0.0, 0.5], [4.0, 0.0, 2.0]])
    angles = np.deg2rad([[45.0], [70.0]])  # (2, 1) against (2,) targets -> (2, 2)
    vel = release_velocity(release, targets, angles)
    assert vel.shape == (2, 2, 3)
    crossing = rim_crossing(release, vel, targets[:, 2])
    np.testing.assert_allclose(crossing.point, np.broadcast_to(targets, (2, 2, 3)), atol=1e-9)
    entry = np.arctan2(-(vel[..., 2] - G * crossing.time), np.hypot(vel[..., 0], vel[..., 1]))
    np.testing.assert_allclose(entry, np.broadcast_to(angles, (2, 2)), atol=1e-9)


def test_release_velocity_matches_formula() -> None:
    release = np.array([-0.3, 0.0, 1.2])
    target = np.array([3.0, 0.0, 0.6])
    dist, drop = 3.3, 0.6
    u = np.sqrt(G * dist**2 / (2 * (dist * np.tan(BETA) - drop)))
    expected = np.array([u, 0.0, G * dist / u - u * np.tan(BETA)])
    np.testing.assert_allclose(release_velocity(release, target), expected, rtol=1e-14)


@pytest.mark.parametrize(
    ("release", "target", "angle", "match"),
    [
        ([0, 0, 1], [0, 0, 0.5], BETA, "D = 0"),
        ([0, 0, 5.0], [1.0, 0, 0.0], BETA, "unreachable"),
        ([0, 0, 1], [2, 0, np.nan], BETA, "NaN"),
        ([0, 0, 1], [2, 0], BETA, "shape"),
        ([[0, 0, 1]] * 2, [[2, 0, 1]] * 3, BETA, "broadcast"),
        ([0, 0, 1], [2, 0, 1], 0.0, "entry_angle"),
        ([0, 0, 1], [2, 0, 1], np.pi / 2, "entry_angle"),
        ([0, 0, 1], [2, 0, 1], np.inf, "entry_angle"),
    ],
)
def test_release_velocity_rejects_bad_input(release, target, angle, match) -> None:
    with pytest.raises(ValueError, match=match):
        release_velocity(release, target, angle)


def test_release_velocity_rejects_what_is_not_numbers() -> None:
    with pytest.raises(TypeError, match="release_pos must be a numeric array of 3-vectors"):
        release_velocity("abc", [2, 0, 1], BETA)
    with pytest.raises(TypeError, match=r"target .* complex"):
        release_velocity([0, 0, 1], [2, 0, 1j], BETA)


def _parabola(p0: np.ndarray, v0: np.ndarray, t: np.ndarray) -> np.ndarray:
    return p0 + v0 * t[..., None] - 0.5 * G * t[..., None] ** 2 * np.array([0.0, 0.0, 1.0])


def test_rim_crossing_against_parabola() -> None:
    rng = np.random.default_rng(1)
    n = 1000
    p0 = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.uniform(0.5, 2, n)])
    v0 = np.column_stack([rng.uniform(-5, 5, n), rng.uniform(-5, 5, n), rng.uniform(-3, 8, n)])
    height = rng.uniform(-1.0, 3.0, n)
    crossing = rim_crossing(p0, v0, height)
    assert crossing.point.shape == (n, 3) and crossing.time.shape == (n,)
    assert np.all(np.isfinite(crossing.point)) and np.all(np.isfinite(crossing.time))
    apex_z = p0[:, 2] + np.maximum(v0[:, 2], 0) ** 2 / (2 * G)
    ok = crossing.reached
    # Reached exactly when the remaining flight's apex is at or above the plane.
    np.testing.assert_array_equal(ok, apex_z >= height)
    assert 0 < ok.sum() < n
    direct = _parabola(p0, v0, crossing.time)
    np.testing.assert_allclose(crossing.point[ok], direct[ok], atol=1e-12)
    np.testing.assert_allclose(crossing.point[ok, 2], height[ok], atol=1e-12)
    # Descending at the crossing, and it is the later root.
    assert np.all(v0[ok, 2] - G * crossing.time[ok] <= 1e-12)
    assert np.all(crossing.time[ok] >= 0)
    # Unreached: the apex of the remaining flight, finite.
    t_apex = np.maximum(v0[:, 2], 0) / G
    np.testing.assert_allclose(crossing.time[~ok], t_apex[~ok], atol=1e-15)
    np.testing.assert_allclose(crossing.point[~ok], direct[~ok], atol=1e-12)
    np.testing.assert_allclose(crossing.point[~ok, 2], apex_z[~ok], atol=1e-12)


def test_rim_crossing_stable_near_release_height() -> None:
    # Plane a hair below a ball thrown down: the naive formula cancels catastrophically.
    p0 = np.array([0.0, 0.0, 1.0])
    v0 = np.array([1.0, 0.0, -3.0])
    height = 1.0 - 1e-9
    dh = 1.0 - height  # exact in floating point
    crossing = rim_crossing(p0, v0, height)
    assert crossing.reached
    # z(t) = 1 - 3 t - G t^2 / 2 = 1 - dh  ->  t = 2 dh / (3 + sqrt(9 + 2 G dh)) ~ dh / 3
    naive = (-3.0 + np.sqrt(9.0 + 2 * G * dh)) / G
    stable = 2 * dh / (3.0 + np.sqrt(9.0 + 2 * G * dh))
    assert abs(naive - stable) > 1e-9 * stable  # the naive root really is inaccurate here
    np.testing.assert_allclose(crossing.time, stable, rtol=1e-14)
    # At the release height, descending: the crossing is the release itself.
    assert rim_crossing(p0, v0, 1.0).time == 0.0
    # Already below the plane and descending: not reached, apex = release point.
    below = rim_crossing(p0, v0, 1.5)
    assert not below.reached and below.time == 0.0
    np.testing.assert_array_equal(below.point, p0)


def test_rim_crossing_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="NaN"):
        rim_crossing([0, 0, 1], [1, 0, np.inf], 0.5)
    with pytest.raises(ValueError, match="NaN"):
        rim_crossing([0, 0, 1], [1, 0, 1], np.nan)
    with pytest.raises(ValueError, match="shape"):
        rim_crossing([0, 0, 1, 2], [1, 0, 1, 2], 0.5)
    with pytest.raises(ValueError, match="broadcast"):
        rim_crossing(np.zeros((2, 3)), np.ones((2, 3)), np.zeros(3))


def test_miss_distance() -> None:
    p0 = np.array([0.0, 0.0, 1.0])
    v0 = np.array([3.0, 0.0, 4.0])
    goal = np.array([2.0, 0.5, 0.5])
    error, reached = miss_distance(p0, v0, goal)
    t = (4.0 + np.sqrt(16.0 + 2 * G * 0.5)) / G
    assert reached
    np.testing.assert_allclose(error, np.hypot(3.0 * t - 2.0, 0.5), rtol=1e-14)
    # Unreached: 3-D distance from the apex, finite and flagged.
    high = np.array([2.0, 0.0, 10.0])
    error, reached = miss_distance(p0, v0, high)
    apex = np.array([3.0 * 4.0 / G, 0.0, 1.0 + 16.0 / (2 * G)])
    assert not reached
    np.testing.assert_allclose(error, np.linalg.norm(apex - high), rtol=1e-14)
    # Vectorized over leading dims.
    error, reached = miss_distance(np.zeros((4, 1, 3)) + p0, v0, np.stack([goal, high]))
    assert error.shape == reached.shape == (4, 2)
    with pytest.raises(ValueError, match="goal_xyz"):
        miss_distance(p0, v0, [1.0, 2.0])


def test_flight_and_launch_angle() -> None:
    p = bl.flight([0, 0, 1], [1, 0, 1], [0.0, 0.5])
    np.testing.assert_allclose(p, [[0, 0, 1], [0.5, 0, 1.5 - G / 8]])
    np.testing.assert_allclose(bl.launch_angle([1.0, 1.0, np.sqrt(2.0)]), np.pi / 4)
