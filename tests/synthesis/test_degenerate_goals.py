"""Nearly collinear or coincident goals are refused at fit, alike by every synthesizer and
the timing model; a synthesized timing that is no movement's is named as such."""

import numpy as np
import pytest

from baselines.interpolation import CoefficientInterpolator, NearestExample
from synthesis import LWRSynthesizer
from synthesis.goals import SPAN_CONDITION, GoalDomain, goal_span
from synthesis.timing import TimingModel, check_synthesized_timing
from tests.synthesis.helpers import affine_shape, linear_duration, make_library


def _row(noise: float, n: int = 9) -> np.ndarray:
    """``n`` goals (x, z) in a row at one height, with ``noise`` (m) on z."""
    rng = np.random.default_rng(0)
    return np.column_stack([np.linspace(1.4, 2.2, n), 1.0 + noise * rng.standard_normal(n)])


SYNTHESIZERS = [
    lambda: LWRSynthesizer(),
    lambda: LWRSynthesizer(local="linear"),
    CoefficientInterpolator,
    NearestExample,
]


@pytest.mark.parametrize("noise", [1e-8, 1e-6, 1e-4])
def test_a_row_of_goals_with_noise_across_it_is_refused_by_every_fit(noise):
    goals = _row(noise)
    library = make_library(goals, affine_shape, linear_duration, rate=200.0)
    for make in SYNTHESIZERS:
        with pytest.raises(ValueError, match="nearly collinear"):
            make().fit(library)
    with pytest.raises(ValueError, match="nearly collinear"):
        TimingModel().fit(goals, library.durations, library.release_phases)


@pytest.mark.parametrize("noise", [0.0, 1e-11])
def test_a_row_of_goals_at_one_height_is_a_line(noise):
    goals = _row(noise)
    library = make_library(goals, affine_shape, linear_duration, rate=200.0)
    for make in SYNTHESIZERS:
        synthesizer = make().fit(library)
        movement = synthesizer.synthesize(np.array([1.75, 1.0]))
        assert movement.duration == pytest.approx(linear_duration(np.array([1.75, 1.0])), abs=3e-3)
    assert GoalDomain(goals).rank == 1


def test_the_condition_threshold_is_relative_and_scale_free():
    rng = np.random.default_rng(1)
    square = rng.uniform(size=(12, 2))
    for scale in (1e-3, 1.0, 1e3):
        assert goal_span(square * scale)[1].shape == (2, 2)
    thin = square * [1.0, 2 * SPAN_CONDITION]
    assert goal_span(thin)[1].shape == (2, 2)
    with pytest.raises(ValueError, match="SPAN_CONDITION"):
        goal_span(square * [1.0, SPAN_CONDITION / 5])
    # a plane with a sliver of noise across it (3-D goals)
    plane = np.column_stack([square, 1e-7 * rng.standard_normal(12)])
    with pytest.raises(ValueError, match="nearly collinear or coplanar"):
        goal_span(plane)
    assert goal_span(np.column_stack([square, np.full(12, 0.3)]))[1].shape == (2, 3)


def test_nearly_coincident_goals_are_one_point():
    goals = np.array([[2.0, 1.0]]) + 1e-13 * np.arange(4)[:, None]
    with pytest.raises(ValueError, match="same point"):
        goal_span(goals)


def test_a_synthesized_timing_that_no_movement_has_names_the_goal():
    goals = np.array([[1.0, 2.0], [3.0, 4.0]])
    check_synthesized_timing(np.array([1.0, 0.5]), np.array([0.5, 0.2]), goals)
    with pytest.raises(ValueError, match=r"goal \[3.0, 4.0\].*T = -2 s"):
        check_synthesized_timing(np.array([1.0, -2.0]), np.array([0.5, 0.2]), goals)
    with pytest.raises(ValueError, match=r"goal \[1.0, 2.0\].*s_r = 1"):
        check_synthesized_timing(np.array([1.0, 1.0]), np.array([1.0, 0.2]), goals)
