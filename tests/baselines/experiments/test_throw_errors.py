"""The ideal ballistic judge against closed-form flights, and against physics."""

import numpy as np
import pytest

from baselines.experiments.throw_errors import (
    ThrowErrors,
    ball_release_states,
    ballistic_errors,
    ideal_errors,
    physics_errors,
)
from throw_env.ballistics import G
from throw_env.task import FLOOR_RIM_HEIGHT, SUCCESS_RADIUS


def _descending_crossing_x(x0, z0, vx, vz, z_goal):
    """Where a drag-free ball from (x0, z0) with (vx, vz) comes down through z_goal."""
    t = (vz + np.sqrt(vz**2 + 2 * G * (z0 - z_goal))) / G
    return x0 + vx * t


def test_errors_are_the_horizontal_miss_of_the_closed_form_parabola():
    pos = np.array([[0.0, 0.0, 1.0], [0.2, 0.0, 1.5]])
    vel = np.array([[5.0, 0.0, 3.0], [4.0, 0.0, 4.5]])
    goals = np.array([[3.0, 0.5], [4.0, 2.0]])  # (x, z) on the paper's layout
    errors = ballistic_errors(pos, vel, goals)
    landing = _descending_crossing_x(pos[:, 0], pos[:, 2], vel[:, 0], vel[:, 2], goals[:, 1])
    np.testing.assert_allclose(errors.error_m, np.abs(landing - goals[:, 0]), rtol=0, atol=1e-12)
    assert errors.reached.all()
    np.testing.assert_array_equal(errors.is_success, errors.error_m < SUCCESS_RADIUS)


def test_a_ball_that_never_comes_down_through_the_rim_is_judged_from_its_apex():
    pos, vel = np.array([[0.0, 0.0, 1.0]]), np.array([[2.0, 0.0, 1.0]])
    goal = np.array([[3.0, 2.1]])  # above the flight's apex
    errors = ballistic_errors(pos, vel, goal)
    t = 1.0 / G
    apex = np.array([2.0 * t, 1.0 + 1.0 * t - 0.5 * G * t**2])
    assert not errors.reached[0] and not errors.is_success[0]
    np.testing.assert_allclose(errors.error_m[0], np.hypot(*(apex - goal[0])), rtol=1e-12)


def test_the_ideal_judge_is_unclipped():
    far = ballistic_errors(np.array([[0.0, 0.0, 1.0]]), np.array([[40.0, 0.0, 5.0]]), [[2.0, 1.0]])
    assert far.error_m[0] > 20.0


def test_floor_goals_are_judged_at_the_floor_rim_height():
    pos, vel = np.array([[0.0, 0.0, 1.0]]), np.array([[4.0, 1.0, 2.0]])
    on_floor = ballistic_errors(pos, vel, [[3.0, 0.6]], layout="floor")
    landing_t = (2.0 + np.sqrt(4.0 + 2 * G * (1.0 - FLOOR_RIM_HEIGHT))) / G
    expected = np.hypot(4.0 * landing_t - 3.0, 1.0 * landing_t - 0.6)
    np.testing.assert_allclose(on_floor.error_m[0], expected, rtol=1e-12)


def test_summary_in_cm_and_empty_selections_refused():
    errors = ThrowErrors(np.array([0.01, 0.02, 0.06]), np.ones(3, bool), np.ones(3, bool))
    s = errors.summary()
    assert (s["mean_cm"], s["median_cm"], s["max_cm"], s["n"]) == pytest.approx((3, 2, 6, 3))
    assert errors.summary(np.array([True, False, False]))["max_cm"] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="no throws"):
        errors.summary(np.zeros(3, bool))


def test_examples_own_fits_hit_their_baskets(cartesian_library):
    from baselines.interpolation import CoefficientInterpolator

    batch = (
        CoefficientInterpolator().fit(cartesian_library).synthesize_batch(cartesian_library.goals)
    )
    errors = ideal_errors(batch, cartesian_library.goals, "cartesian")
    assert errors.reached.all() and errors.is_success.all()
    assert errors.error_m.max() < 2e-3  # the spline-fit floor: a few mm at most


def test_joint_release_states_need_the_arm_and_physics_agrees_with_the_ideal_judge(
    lwr_05,
):
    from throw_env.arm import Arm

    goals = np.array([[1.6, 0.4], [3.3, 1.2], [4.8, 1.9]])
    batch = lwr_05.synthesize_batch(goals)
    with pytest.raises(ValueError, match="Arm"):
        ball_release_states(batch, "joint")
    ideal = ideal_errors(batch, goals, "joint", Arm())
    physics = physics_errors(batch, goals, n_threads=1)
    # the controller tracks the commanded movement: physics adds well under a millimetre
    np.testing.assert_allclose(physics.error_m, ideal.error_m, rtol=0, atol=1e-3)
    assert physics.is_success.all() and ideal.error_m.max() < 0.05
