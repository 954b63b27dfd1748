"""The task: areas, layouts and the judge."""

import numpy as np
import pytest

from throw_env import ballistics, task
from throw_env.task import FLOOR, PAPER, Area


def test_paper_and_floor_layouts_place_the_rim_in_the_world() -> None:
    goals = np.array([[2.0, 0.7], [4.5, 1.9]])
    np.testing.assert_array_equal(PAPER.goal_xyz(goals), [[2.0, 0.0, 0.7], [4.5, 0.0, 1.9]])
    np.testing.assert_array_equal(
        FLOOR.goal_xyz(goals), [[2.0, 0.7, FLOOR.rim_height], [4.5, 1.9, FLOOR.rim_height]]
    )
    assert task.goal_xyz(goals[0], "floor").shape == (3,)
    assert PAPER.area.axes == ("x", "z") and FLOOR.area.axes == ("x", "y")
    assert FLOOR.area.bounds("y") == (-1.0, 1.0)
    with pytest.raises(ValueError, match="layout"):
        task.get_layout("ceiling")
    with pytest.raises(ValueError, match="axis"):
        PAPER.area.bounds("y")


def test_grids_are_first_axis_major_and_the_test_grid_has_13041_goals() -> None:
    grid = PAPER.area.grid(0.5)
    assert grid.shape == (45, 2)
    np.testing.assert_array_equal(grid[:5, 0], 1.2)  # the first axis varies slowest
    np.testing.assert_allclose(grid[:5, 1], [0.1, 0.6, 1.1, 1.6, 2.1])
    assert PAPER.area.test_grid().shape == (161 * 81, 2)
    assert len(FLOOR.area.grid(1.0)) == 15
    with pytest.raises(ValueError, match="multiples"):
        PAPER.area.grid(0.3)
    with pytest.raises(ValueError, match="positive"):
        PAPER.area.grid(-1.0)


def test_sampling_is_uniform_inside_and_seeded() -> None:
    area = FLOOR.area
    a = area.sample(np.random.default_rng(4), 20000)
    b = area.sample(np.random.default_rng(4), 20000)
    np.testing.assert_array_equal(a, b)
    assert area.contains(a).all()
    # uniform: each quarter of each axis holds a quarter of the draws (binomial 4 sigma)
    for axis in range(2):
        counts = np.histogram(a[:, axis], bins=4, range=(area.low[axis], area.high[axis]))[0]
        assert np.all(np.abs(counts - 5000) < 4 * np.sqrt(20000 * 0.25 * 0.75))
    assert area.sample(np.random.default_rng(0)).shape == (2,)
    with pytest.raises(TypeError, match="Generator"):
        area.sample(0, 3)


def test_shrunk_and_contains() -> None:
    reduced = PAPER.area.shrunk(1.0)
    assert reduced.low == pytest.approx((2.2, 1.1)) and reduced.high == pytest.approx((4.2, 1.1))
    assert reduced.contains(np.array([3.0, 1.1])) and not reduced.contains(np.array([3.0, 1.2]))
    assert PAPER.area.contains(np.array([5.2 + 1e-7, 1.0]), tol=1e-6)
    assert not PAPER.area.contains(np.array([5.2 + 1e-5, 1.0]), tol=1e-6)
    with pytest.raises(ValueError, match="low <= high"):
        PAPER.area.shrunk(1.5)
    with pytest.raises(ValueError, match="finite"):
        Area((0.0, np.nan), (1.0, 1.0))


def test_judge_clips_scores_unstable_and_thresholds_success() -> None:
    basket = np.array([3.0, 0.0, 1.0])
    pos = np.array([0.0, 0.0, 1.3])
    hit = ballistics.release_velocity(pos, basket)
    out = task.judge(pos, hit, basket)
    assert out.error_m < 1e-9 and out.is_success and out.reached
    np.testing.assert_allclose(out.crossing_point, basket, atol=1e-9)
    # shift the launch so that the ball lands just inside and just outside the success radius
    for factor, success in ((0.999, True), (1.1, False)):
        miss = task.judge(pos, hit * factor, basket)
        raw, _ = ballistics.miss_distance(pos, hit * factor, basket)
        assert miss.error_m == raw and bool(miss.is_success) == (raw < task.SUCCESS_RADIUS)
        assert bool(miss.is_success) is success
    far = task.judge(pos, 100 * hit, basket)
    assert far.error_m == task.MAX_ERROR and not far.is_success
    assert task.judge(pos, 100 * hit, basket, max_error=np.inf).error_m > task.MAX_ERROR
    unstable = task.judge(np.full(3, np.nan), np.full(3, np.nan), basket, unstable=True)
    assert unstable.error_m == task.MAX_ERROR and not unstable.is_success
    assert not unstable.reached and np.all(unstable.crossing_point == 0)


def test_judge_is_vectorized_row_by_row() -> None:
    rng = np.random.default_rng(2)
    pos = rng.uniform(-0.3, 0.3, (50, 3)) + np.array([0.0, 0.0, 1.3])
    vel = rng.uniform([2, -0.5, 1], [8, 0.5, 6], (50, 3))
    baskets = PAPER.goal_xyz(PAPER.area.sample(rng, 50))
    unstable = rng.uniform(size=50) < 0.2
    batch = task.judge(pos, vel, baskets, unstable)
    for i in range(50):
        one = task.judge(pos[i], vel[i], baskets[i], bool(unstable[i]))
        assert one.error_m == batch.error_m[i] and one.is_success == batch.is_success[i]
        np.testing.assert_array_equal(one.crossing_point, batch.crossing_point[i])
