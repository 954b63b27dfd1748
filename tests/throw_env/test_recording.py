"""throw_env.demos.recording and the joint/Cartesian conversions of throw_env.demos.joint."""

import numpy as np
import pytest

from synthesis.bspline import SplineMovement
from synthesis.knots import fit_examples, select_common_knots
from synthesis.lwr import LWRSynthesizer
from throw_env.arm import Arm
from throw_env.demos import library_for_goals
from throw_env.demos.joint import JOINT_IK_TOL, ball_library, joint_movements
from throw_env.demos.recording import recorded_library
from throw_env.executor import BatchExecutor

GOALS = np.array([[1.63, 0.1], [1.98, 0.1]])


@pytest.fixture(scope="module")
def line():
    library = library_for_goals(GOALS, "joint")
    return library, select_common_knots(library)


def test_on_the_ideal_robot_the_recording_is_the_command_within_its_tracking_error(line):
    library, knots = line
    recorded = recorded_library(library, knots, "ideal")
    fits = fit_examples(library, knots)
    movements = [
        SplineMovement(knots, c, t, s)
        for c, t, s in zip(
            fits.coefficients, library.durations, library.release_phases, strict=True
        )
    ]
    executor = BatchExecutor()
    tracking = executor.execute(movements).max_tracking_error.max()
    for i, movement in enumerate(movements):
        assert recorded.times[i][0] == 0.0 and recorded.times[i][-1] == library.durations[i]
        deviation = np.abs(recorded.trajectories[i] - movement.position(recorded.times[i])).max()
        # the ideal arm's tracking error (~5e-6 rad to the release), the swing after the
        # release and the filter's smoothing of it: all a few 1e-5 rad, far under the
        # realistic robot's lag (test below)
        assert tracking < 1e-5 and deviation < 3e-5
    np.testing.assert_array_equal(recorded.goals, library.goals)
    np.testing.assert_array_equal(recorded.durations, library.durations)
    np.testing.assert_array_equal(recorded.release_phases, library.release_phases)
    assert recorded.meta["recorded"] == {"robot": "ideal", "robot_seed": 0, "seed": 0}


def test_a_realistic_recording_lags_the_command_and_repeats_for_its_seed(line):
    library, knots = line
    first = recorded_library(library, knots, "realistic", robot_seed=1, seed=3)
    again = recorded_library(library, knots, "realistic", robot_seed=1, seed=3)
    other = recorded_library(library, knots, "realistic", robot_seed=1, seed=4)
    ideal = recorded_library(library, knots, "ideal")
    np.testing.assert_array_equal(first.trajectories[1], again.trajectories[1])
    assert not np.array_equal(first.trajectories[1], other.trajectories[1])
    gap = np.abs(first.trajectories[1] - ideal.trajectories[1]).max()
    assert 1e-4 < gap < 0.05  # the robot's tracking error: visible, and a fraction of a degree


def test_recording_refuses_a_cartesian_library():
    with pytest.raises(ValueError, match="joint-space"):
        recorded_library(library_for_goals(GOALS, "cartesian"), np.linspace(0, 1, 12))


def test_forward_kinematics_of_the_joint_library_gives_back_the_designed_paths():
    cartesian = library_for_goals(GOALS, "cartesian")
    back = ball_library(library_for_goals(GOALS, "joint"))
    assert back.space == "cartesian" and back.dof_names == ("x", "y", "z")
    for i in range(len(GOALS)):
        # the joint library is IK of these paths to JOINT_IK_TOL
        assert np.abs(back.trajectories[i] - cartesian.trajectories[i]).max() < 10 * JOINT_IK_TOL
        np.testing.assert_allclose(back.velocities[i], cartesian.velocities[i], atol=1e-9)
    with pytest.raises(ValueError, match="joint-space"):
        ball_library(cartesian)


def test_synthesized_ball_paths_become_joint_commands_that_trace_them(line):
    library, knots = line
    cartesian = ball_library(library)
    synthesizer = LWRSynthesizer(knots=select_common_knots(cartesian)).fit(cartesian)
    goals = np.array([[1.8, 0.1]])
    batch = synthesizer.synthesize_batch(goals)
    coefficients = joint_movements(batch, goals, knots)
    assert coefficients.shape == (1, len(knots) - 6, 7)
    joint = SplineMovement(knots, coefficients[0], batch.durations[0], batch.release_phases[0])
    ball = ball_library(library_for_goals(goals, "joint")).trajectories[0]  # any 500 Hz grid
    times = np.linspace(0.0, joint.duration, len(ball))
    traced = Arm().ball_positions(joint.position(times))
    # the joint fit's tolerance (2e-5 rad) times the arm's reach (~1 m), with a margin
    assert np.abs(traced - batch.movement(0).position(times)).max() < 2e-4
