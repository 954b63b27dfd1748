"""throw_env.demos.coaching: examples executed on a robot and re-timed until they land."""

import numpy as np
import pytest

from synthesis.knots import select_common_knots
from throw_env.demos import library_for_goals
from throw_env.demos.coaching import MAX_STEP, coach, coach_library, retimed
from throw_env.robot import PRESETS

GOALS = np.array([[1.63, 0.1], [1.98, 0.1]])


@pytest.fixture(scope="module")
def line():
    library = library_for_goals(GOALS, "joint")
    return library, select_common_knots(library)


def test_retiming_scales_durations_and_times_and_keeps_paths(line):
    library, _ = line
    scaled = retimed(library, np.array([1.1, 0.9]))
    np.testing.assert_allclose(scaled.durations, library.durations * [1.1, 0.9], rtol=1e-15)
    np.testing.assert_allclose(scaled.times[1], library.times[1] * 0.9, rtol=1e-15)
    np.testing.assert_array_equal(scaled.trajectories[0], library.trajectories[0])
    np.testing.assert_array_equal(scaled.release_phases, library.release_phases)
    assert retimed(library, np.ones(2)) is library
    with pytest.raises(ValueError, match="positive"):
        retimed(library, np.array([1.0, -1.0]))


def test_the_ideal_robots_examples_need_no_coaching(line):
    library, knots = line
    coached, report = coach_library(library, knots, "ideal", repeats=2)
    assert coached is library
    assert report.iterations.tolist() == [0, 0] and report.total_throws == 4
    assert np.all(np.abs(report.final_miss_m) < 0.005)


def test_coaching_on_the_realistic_robot_brings_the_mean_miss_within_tolerance(line):
    library, knots = line
    coached, report = coach_library(library, knots, PRESETS["realistic"], robot_seed=0, seed=0)
    assert report.converged.all()
    assert np.all(np.abs(report.final_miss_m) <= 0.005)
    assert report.total_throws == 8 * (2 + report.iterations.sum())
    np.testing.assert_allclose(coached.durations, library.durations * report.duration_scale)
    again = coach_library(library, knots, PRESETS["realistic"], robot_seed=0, seed=0)[1]
    np.testing.assert_array_equal(again.final_miss_m, report.final_miss_m)


def test_coach_follows_a_known_miss_to_its_root_with_bounded_steps(line):
    library, _ = line
    root = np.array([1.02, 0.97])  # the scale at which each example lands

    def executor(scales, repeats):
        miss = -2.0 * 3.0 * (scales - root)
        return np.repeat(miss[:, None], repeats, axis=1), np.full(2, 2.0)

    _, report = coach(library, executor, repeats=1, tolerance=1e-6, max_iterations=20)
    assert report.converged.all()
    np.testing.assert_allclose(report.duration_scale, root, atol=1e-6 / 6)
    assert report.iterations.max() >= np.ceil(0.02 / MAX_STEP)
