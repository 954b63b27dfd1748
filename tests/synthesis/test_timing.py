import numpy as np
import pytest

from synthesis.timing import TimingModel

from .helpers import grid_goals


@pytest.mark.parametrize("density", [0.5, 1.0, 2.0])
def test_linear_timing_is_reproduced_exactly(density):
    goals = grid_goals(9, 5)
    durations = 0.8 + 0.05 * goals[:, 0] + 0.03 * goals[:, 1]
    phases = 0.4 + 0.01 * goals[:, 0] - 0.02 * goals[:, 1]
    model = TimingModel(density=density).fit(goals, durations, phases)
    q = np.random.default_rng(0).uniform([1.2, 0.1], [5.2, 2.1], size=(200, 2))
    T, s_r = model.predict(q)
    np.testing.assert_allclose(T, 0.8 + 0.05 * q[:, 0] + 0.03 * q[:, 1], atol=1e-10)
    np.testing.assert_allclose(s_r, 0.4 + 0.01 * q[:, 0] - 0.02 * q[:, 1], atol=1e-10)


def test_smooth_timing_is_interpolated_closely():
    goals = grid_goals(9, 5)
    f = lambda g: 0.9 + 0.1 * np.sin(g[:, 0]) * np.cos(0.5 * g[:, 1])  # noqa: E731
    # one knot interval per example spacing: more basis functions than examples, so the
    # penalized fit interpolates the examples
    model = TimingModel(density=1.0).fit(goals, f(goals), np.full(len(goals), 0.5))
    T, _ = model.predict(goals)
    np.testing.assert_allclose(T, f(goals), atol=1e-5)
    # the default is a least-squares fit with one interval per two spacings: close, not exact
    coarse = TimingModel().fit(goals, f(goals), np.full(len(goals), 0.5))
    assert coarse.basis_shape == (4 + 3, 2 + 3)
    q = np.random.default_rng(0).uniform([1.2, 0.1], [5.2, 2.1], size=(300, 2))
    assert np.abs(coarse.predict(q)[0] - f(q)).max() < 5e-3


def test_fixed_knot_spacing_ignores_the_library_density():
    goals = grid_goals(17, 9)
    model = TimingModel(knot_spacing=1.0).fit(goals, np.ones(len(goals)), np.full(len(goals), 0.5))
    assert model.basis_shape == (4 + 3, 2 + 3)


def test_collinear_goals_use_a_one_dimensional_spline():
    goals = np.column_stack([[1.37, 1.63, 1.77, 1.98, 2.18], np.full(5, 0.9)])
    durations = 1.0 + 0.1 * goals[:, 0]
    model = TimingModel().fit(goals, durations, np.full(5, 0.5))
    T, _ = model.predict(np.array([[1.5, 0.9]]))
    assert T[0] == pytest.approx(1.15, abs=1e-10)


def test_basis_functions_without_examples_are_kept():
    # Tight pairs of examples at three corners: the basis functions at the fourth corner see
    # no example (scipy's design matrix would drop them), and the penalty carries them.
    goals = np.array([[1.2, 0.1], [1.3, 0.1], [5.2, 2.1], [5.1, 2.1], [1.2, 2.1], [1.3, 2.1]])
    durations = 0.8 + 0.05 * goals[:, 0] + 0.1 * goals[:, 1]
    model = TimingModel().fit(goals, durations, np.full(6, 0.6))
    predicted, phases = model.predict(goals)
    np.testing.assert_allclose(predicted, durations, atol=1e-9)  # linear: reproduced exactly
    np.testing.assert_allclose(phases, 0.6, atol=1e-9)


@pytest.mark.parametrize("method", ["predict", "predict_local"])
def test_unfitted_model_raises_a_clear_runtime_error(method):
    with pytest.raises(RuntimeError, match=rf"TimingModel is not fitted: .*fit\(goals.* {method}"):
        getattr(TimingModel(), method)(np.ones((3, 2)))
