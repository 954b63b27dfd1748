import numpy as np
import pytest

from baselines.interpolation import CoefficientInterpolator, NearestExample
from synthesis import NotFittedError
from synthesis.knots import fit_examples, select_common_knots
from tests.synthesis.helpers import grid_goals, make_library, minimum_jerk


def _affine_shape(s, goal):
    w = minimum_jerk(s)
    return np.column_stack([np.sin(np.pi * w) * goal[0], w * goal[1] - goal[0], w**2 * goal[1]])


def _affine_duration(goal):
    return 0.9 + 0.1 * goal[0] - 0.05 * goal[1]


@pytest.fixture(scope="module")
def affine_library():
    return make_library(grid_goals(5, 3), _affine_shape, _affine_duration)


def test_interpolator_reproduces_examples_and_is_exact_for_affine_libraries(affine_library):
    knots = select_common_knots(affine_library, tol=1e-6)
    interp = CoefficientInterpolator(knots=knots).fit(affine_library)
    assert interp.kind == "grid"
    fits = fit_examples(affine_library, knots)
    batch = interp.synthesize_batch(affine_library.goals)
    np.testing.assert_allclose(batch.coefficients, fits.coefficients, atol=1e-12)
    np.testing.assert_allclose(batch.durations, affine_library.durations, atol=1e-12)
    goal = np.array([2.7, 1.45])
    movement = interp.synthesize(goal)
    assert movement.duration == pytest.approx(_affine_duration(goal), abs=1e-12)
    # with a common duration the sampled phases are shared, so the fits are affine in the goal
    same_t = make_library(grid_goals(5, 3), _affine_shape, lambda g: 1.0)
    movement = CoefficientInterpolator(knots=knots).fit(same_t).synthesize(goal)
    s = np.linspace(0, 1, 50)
    np.testing.assert_allclose(movement.position(s), _affine_shape(s, goal), atol=1e-5)


def test_scattered_goals_use_rbf(affine_library):
    rng = np.random.default_rng(3)
    goals = np.vstack([grid_goals(2, 2), rng.uniform([1.5, 0.3], [5.0, 2.0], size=(10, 2))])
    library = make_library(goals, _affine_shape, lambda g: 1.0)
    interp = CoefficientInterpolator().fit(library)
    assert interp.kind == "rbf"
    np.testing.assert_allclose(
        interp.synthesize_batch(goals).coefficients,
        fit_examples(library, interp.knots).coefficients,
        atol=1e-8,
    )


def test_nearest_example(affine_library):
    nearest = NearestExample().fit(affine_library)
    goal = np.array([2.1, 0.2])  # nearest grid goal: (2.2, 0.1)
    index = int(np.argmin(np.linalg.norm(affine_library.goals - goal, axis=1)))
    movement = nearest.synthesize(goal)
    assert movement.duration == affine_library.durations[index]
    with pytest.raises(ValueError, match="outside"):
        nearest.synthesize(np.array([0.0, 0.0]))


@pytest.mark.parametrize("cls", [CoefficientInterpolator, NearestExample])
@pytest.mark.parametrize("method", ["synthesize", "synthesize_batch"])
def test_unfitted_baselines_raise_a_clear_runtime_error(cls, method):
    with pytest.raises(RuntimeError, match=rf"fit the synthesizer on a MovementLibrary.*{method}"):
        getattr(cls(), method)(np.array([2.0, 1.0]))
    with pytest.raises(NotFittedError, match=f"{cls.__name__} is not fitted"):
        getattr(cls(), method)(np.array([[2.0, 1.0]]))
