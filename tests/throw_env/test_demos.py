"""Tests of throw_env.demos: the designed example throws and their libraries."""

import math

import numpy as np
import pytest

from synthesis import MovementLibrary
from tests.fresh_process import imported_packages
from throw_env import demos
from throw_env.ballistics import launch_angle, miss_distance
from throw_env.task import FLOOR_AREA, PAPER_AREA

AREA = PAPER_AREA


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch) -> None:
    """Libraries built here go to a temporary cache, not the user's."""
    monkeypatch.setenv("BASKET_THROW_CACHE", str(tmp_path / "cache"))


@pytest.fixture(scope="module")
def designs() -> list[demos.ThrowDesign]:
    return [demos.design_throw(goal) for goal in AREA.grid(0.25)]


def test_designing_does_not_import_mujoco() -> None:
    """The designer and the Cartesian libraries run without MuJoCo (only joint space needs
    it)."""
    code = (
        "from throw_env import demos\n"
        "demos.make_library(1.0, cache=False)\n"
        "demos.floor_library(1.0, 'cartesian', cache=False)"
    )
    assert imported_packages(code, ("mujoco",)) == []


def test_every_example_hits_its_basket(designs) -> None:
    for d in designs:
        t_r = d.release_time
        pos, vel = d.position(t_r), d.velocity(t_r)
        np.testing.assert_allclose(pos, d.release_position, atol=1e-12)
        np.testing.assert_allclose(vel, d.release_velocity, atol=1e-12)
        error, reached = miss_distance(pos, vel, d.goal_xyz)
        assert reached and error < 1e-9
        # The launch direction is the arc's tangent at the release point.
        assert launch_angle(vel) == pytest.approx(d.release_angle, abs=1e-12)


def test_release_at_peak_speed(designs) -> None:
    for d in designs:
        t_r = d.release_time
        fine = np.linspace(0.0, d.duration, 20001)
        speed = np.linalg.norm(d.velocity(fine), axis=1)
        v_r = np.linalg.norm(d.velocity(t_r))
        assert v_r == pytest.approx(d.release_speed, rel=1e-13)
        assert speed.max() <= v_r * (1 + 1e-12)
        assert np.linalg.norm(d.velocities, axis=1).max() <= v_r * (1 + 1e-12)
        # Zero tangential acceleration at the peak: the speed is stationary there.
        tangent = d.release_velocity / d.release_speed
        assert abs(d.acceleration(t_r) @ tangent) < 1e-9
        assert 0.0 < d.release_phase < 1.0
        assert t_r == pytest.approx(d.accel_time, rel=1e-14)


def test_rest_to_rest(designs) -> None:
    start = designs[0].positions[0]
    for d in designs:
        for t in (0.0, d.duration):
            np.testing.assert_allclose(d.velocity(t), 0.0, atol=1e-12)
            np.testing.assert_allclose(d.acceleration(t), 0.0, atol=1e-12)
        np.testing.assert_allclose(d.velocities[[0, -1]], 0.0, atol=1e-12)
        np.testing.assert_allclose(d.accelerations[[0, -1]], 0.0, atol=1e-12)
        # One style: every throw starts from the same posture.
        np.testing.assert_allclose(d.positions[0], start, atol=1e-12)
        np.testing.assert_allclose(d.positions[0], demos.START_POSITION, atol=1e-12)


def test_within_reach_and_in_plane(designs) -> None:
    for d in designs:
        dist = np.linalg.norm(d.positions - demos.SHOULDER, axis=1)
        assert dist.min() >= 0.25 and dist.max() <= 0.60
        assert d.positions[:, 2].min() > 0.3
        np.testing.assert_array_equal(d.positions[:, 1], 0.0)
        np.testing.assert_array_equal(d.velocities[:, 1], 0.0)


def test_plausible_speeds_accelerations_durations(designs) -> None:
    speeds = np.array([d.release_speed for d in designs])
    durations = np.array([d.duration for d in designs])
    peak_acc = np.array([np.linalg.norm(d.accelerations, axis=1).max() for d in designs])
    assert 2.0 < speeds.min() and speeds.max() < 9.0
    assert peak_acc.max() < 150.0
    assert 0.3 < durations.min() and durations.max() < 1.5


def test_sampling(designs) -> None:
    for d in designs[::7]:
        n = math.ceil(d.duration * 500.0) + 1
        assert d.times.shape == (n,) and d.positions.shape == d.velocities.shape == (n, 3)
        np.testing.assert_array_equal(d.times, np.linspace(0.0, d.duration, n))


def test_velocities_match_finite_differences(designs) -> None:
    for d in designs[::5]:
        dt = d.times[1] - d.times[0]
        p = d.positions
        # Fourth-order central differences of the sampled positions.
        fd = (p[:-4] - 8 * p[1:-3] + 8 * p[3:-1] - p[4:]) / (12 * dt)
        np.testing.assert_allclose(fd, d.velocities[2:-2], atol=2e-4 * d.release_speed)
        fd_a = (d.velocities[2:] - d.velocities[:-2]) / (2 * dt)
        np.testing.assert_allclose(fd_a, d.accelerations[1:-1], atol=0.02 * 150)


def test_acceleration_is_continuous() -> None:
    """C2 in time: on a fine time grid the acceleration's increments shrink with the step
    (a jump, e.g. an abrupt arc-to-line junction, would not)."""
    for goal in ([5.2, 2.1], [1.2, 0.1], [3.0, 1.0]):
        d = demos.design_throw(goal)
        for n in (50001, 100001):
            t = np.linspace(0.0, d.duration, n)
            jumps = np.linalg.norm(np.diff(d.acceleration(t), axis=0), axis=1)
            # Bounded jerk: |da| <= 10^4 m/s^3 * dt.
            assert jumps.max() < 1e4 * (t[1] - t[0])


def test_timing_is_smooth() -> None:
    """T and s_r are smooth in the goal: second differences scale as h^2 (quantizing T to
    the 2 ms sample period would give jumps of 2 ms)."""
    for direction in (np.array([1.0, 0.0]), np.array([0.0, 1.0])):
        curvature = []
        for h in (0.01, 0.005):
            ts = np.arange(0.0, 1.9, h) if direction[1] else np.arange(0.0, 3.9, h)
            goals = np.array([1.25, 0.15]) + ts[:, None] * direction
            ds = [demos.design_throw(g) for g in goals]
            values = np.array([[d.duration, d.release_phase] for d in ds])
            second = np.abs(np.diff(values, n=2, axis=0)).max(axis=0) / h**2
            curvature.append(second)
        assert np.all(curvature[0] < 5.0)  # s/m^2 and 1/m^2
        np.testing.assert_allclose(curvature[0], curvature[1], rtol=0.05)
    # Over the training grid too.
    goals = AREA.grid(0.25)
    shape = AREA.grid_shape(0.25)
    ds = [demos.design_throw(g) for g in goals]
    for values in (np.array([d.duration for d in ds]), np.array([d.release_phase for d in ds])):
        grid = values.reshape(shape)
        assert np.abs(np.diff(grid, n=2, axis=0)).max() < 0.05
        assert np.abs(np.diff(grid, n=2, axis=1)).max() < 0.05


def test_design_rejects_bad_goals() -> None:
    with pytest.raises(ValueError):
        demos.design_throw([np.nan, 1.0])
    with pytest.raises(ValueError):
        demos.design_throw([1.0, 2.0, 3.0])
    with pytest.raises(ValueError):
        demos.design_throw([-1.0, 1.0])
    with pytest.raises(ValueError, match="rate"):
        demos.design_throw([2.0, 1.0], rate=0.0)


def test_make_library() -> None:
    lib = demos.make_library(grid=0.5)
    assert isinstance(lib, MovementLibrary)
    assert lib.n_examples == 45 and lib.goal_dim == 2 and lib.n_dof == 3
    assert lib.space == "cartesian" and tuple(lib.dof_names) == ("x", "y", "z")
    np.testing.assert_array_equal(lib.goals, AREA.grid(0.5))
    assert lib.meta["grid_m"] == 0.5 and lib.meta["version"] == demos.DESIGN_VERSION
    assert lib.meta["area_m"] == {"low": [1.2, 0.1], "high": [5.2, 2.1], "axes": ["x", "z"]}
    assert lib.meta["entry_angle_rad"] == pytest.approx(np.deg2rad(60.0))
    for i in (0, 22, 44):
        d = demos.design_throw(lib.goals[i])
        np.testing.assert_array_equal(lib.trajectories[i], d.positions)
        np.testing.assert_array_equal(lib.sample_velocities(i), d.velocities)
        assert lib.durations[i] == d.duration and lib.release_phases[i] == d.release_phase


def test_make_library_counts_and_errors() -> None:
    assert demos.make_library(grid=1.0).n_examples == 15
    assert demos.make_library(grid=0.25).n_examples == 153
    with pytest.raises(ValueError, match="space"):
        demos.make_library(space="polar")
    for bad in (0.0, -1.0, 0.3, 0.7):
        with pytest.raises(ValueError, match="spacing"):
            demos.make_library(grid=bad)
    with pytest.raises(ValueError, match="rate"):
        demos.make_library(rate=-500.0)
    with pytest.raises(ValueError, match="Area"):
        demos.make_library(area=(1.2, 5.2, 0.1, 2.1))
    with pytest.raises(ValueError, match="floor_library"):
        demos.make_library(area=FLOOR_AREA)


def test_library_for_goals_takes_any_reachable_goals() -> None:
    goals = np.array([[1.5, 0.6], [2.3, 0.9], [3.1, 1.2], [3.9, 1.5], [4.7, 1.8]])
    lib = demos.library_for_goals(goals, meta={"experiment": "robot line"})
    assert lib.n_examples == 5 and lib.meta["experiment"] == "robot line"
    np.testing.assert_array_equal(lib.goals, goals)
    with pytest.raises(ValueError, match=r"\(K, 2\)"):
        demos.library_for_goals(goals[0])
    with pytest.raises(ValueError, match="space"):
        demos.library_for_goals(goals, space="polar")


def test_design_timing_is_the_vectorized_design():
    """design_timing over many goals at once gives each design's release phase, and T is
    the time the speed profile needs to cover the whole path (sigma_r + sigma_f)."""
    goals = np.array([[1.2, 0.1], [3.3, 1.7], [5.2, 2.1]])
    timing = demos.design_timing(goals)
    for k, goal in enumerate(goals):
        design = demos.design_throw(goal)
        assert timing.release_phase[k] == pytest.approx(design.accel_time / design.duration)
        # The profile integrated over [0, T] (trapezoid rule on a fine grid) is the path.
        t = np.linspace(0.0, timing.duration[k], 200001)
        speed = np.linalg.norm(design.velocity(t), axis=1)
        length = np.sum(0.5 * (speed[1:] + speed[:-1]) * np.diff(t))
        total = design.release_arc_length + design.follow_through_length
        assert length == pytest.approx(total, rel=1e-8)


def test_release_at_samples_moves_each_release_to_its_nearest_sample():
    library = demos.make_library(grid=1.0)
    sampled = demos.release_at_samples(library)
    for i in range(library.n_examples):
        times, duration = library.times[i], library.durations[i]
        designed = library.release_phases[i] * duration
        recorded = sampled.release_phases[i] * duration
        assert np.min(np.abs(times - recorded)) < 1e-12  # a sample instant
        period = times[1] - times[0]
        assert abs(recorded - designed) <= period / 2 + 1e-12
        assert np.array_equal(sampled.trajectories[i], library.trajectories[i])
    shift = (sampled.release_phases - library.release_phases) * library.durations
    assert np.abs(shift).max() > 0.2e-3  # the 2 ms sampling does move the releases
