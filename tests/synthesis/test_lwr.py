import sys

import numpy as np
import pytest

import synthesis
from synthesis import NotFittedError
from synthesis.bspline import clamped_knots
from synthesis.engine import compiled_kernels
from synthesis.lwr import LWRSynthesizer, kernel_radii, release_states, tricube
from synthesis.reference import brute_force_lwr

from .helpers import ENGINES, affine_shape, grid_goals, make_library, minimum_jerk, uniform_goals


def test_tricube_support_and_shape():
    d = np.array([-1.5, -1.0, -0.5, 0.0, 0.5, 0.999, 1.0, 2.0])
    w = tricube(d)
    np.testing.assert_allclose(w, np.where(np.abs(d) < 1, (1 - np.abs(d) ** 3) ** 3, 0.0))
    assert w[3] == 1.0 and w[6] == 0.0 and w[5] > 0.0


def test_kernel_radius_rule():
    goals = np.array([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]])
    np.testing.assert_allclose(kernel_radii(goals), [2.0, 2.0, 4.0])
    np.testing.assert_allclose(kernel_radii(goals, 1.5), [1.5, 1.5, 3.0])
    with pytest.raises(ValueError, match="same goal"):
        kernel_radii(goals[[0, 1, 1]])


def test_grid_weights_reach_two_spacings(curved_library):
    lwr = LWRSynthesizer(velocities=False).fit(curved_library)
    goals = curved_library.goals
    spacing = np.sort(np.linalg.norm(goals - goals[0], axis=1))[1]  # the grid's step (m)
    goal = np.array([3.2, 1.1])
    w = lwr.weights(goal)
    dist = np.linalg.norm(goals - goal, axis=1)
    assert np.all(w[dist >= 2 * spacing] == 0.0)
    assert np.all(w[dist < 2 * spacing] > 0.0)
    np.testing.assert_array_equal(lwr.weights(goal[None, :]), w[None, :])


def test_eq6_equals_brute_force_least_squares(curved_library):
    lwr = LWRSynthesizer(velocities=False).fit(curved_library)
    for goal in ([2.33, 1.17], [1.2, 0.1], [5.1, 2.05]):
        movement = lwr.synthesize(np.array(goal))
        reference = brute_force_lwr(curved_library, lwr.knots, lwr.weights(np.array(goal)))
        rel = np.abs(movement.coefficients - reference).max() / np.abs(reference).max()
        assert rel < 1e-9


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("local", ["constant", "linear"])
@pytest.mark.parametrize("velocities", [False, True])
def test_batch_equals_single(curved_library, local, velocities, engine):
    lwr = LWRSynthesizer(local=local, velocities=velocities).fit(curved_library)
    goals = uniform_goals(80, seed=0)
    batch = lwr.synthesize_batch(goals, engine=engine)
    for i in (0, 41, 79):
        single = lwr.synthesize(goals[i])
        np.testing.assert_allclose(batch.coefficients[i], single.coefficients, rtol=0, atol=1e-10)
        assert batch.durations[i] == pytest.approx(single.duration, abs=1e-14)
    positions, velocities_ = batch.release_states()
    movement = batch.movement(41)
    np.testing.assert_allclose(positions[41], movement.release_state()[0], atol=1e-12)
    np.testing.assert_allclose(velocities_[41], movement.release_state()[1], atol=1e-10)


def test_locally_linear_lwr_is_exact_for_goal_affine_libraries(affine_library):
    knots = np.r_[np.zeros(6), np.linspace(0, 1, 12)[1:-1], np.ones(6)]
    goal = np.array([1.3, 0.2])  # a corner: the kernel average is biased there
    s = np.linspace(0, 1, 200)
    truth = affine_shape(s, goal)
    errors = {}
    for local in ("constant", "linear"):
        lwr = LWRSynthesizer(local=local, velocities=False, knots=knots).fit(affine_library)
        movement = lwr.synthesize(goal)
        errors[local] = np.abs(movement.position(s * movement.duration) - truth).max()
    fit_floor = 1e-4  # 10 interior knots fit these smooth curves to well below this
    assert errors["linear"] < fit_floor
    assert errors["constant"] > 10 * fit_floor


def test_bad_goals_raise_value_error(curved_library):
    lwr = LWRSynthesizer().fit(curved_library)
    with pytest.raises(ValueError, match=r"goal must be a finite float array of shape \(2,\)"):
        lwr.synthesize(np.array([1.0, 2.0, 3.0]))
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        lwr.synthesize(np.array([[2.0, 1.0]]))  # one goal, not a batch of one
    with pytest.raises(ValueError, match="finite"):
        lwr.synthesize(np.array([np.nan, 1.0]))
    with pytest.raises(ValueError, match="outside"):
        lwr.synthesize(np.array([9.0, 1.0]))
    with pytest.raises(ValueError, match="outside"):
        lwr.synthesize_batch(np.array([[2.0, 1.0], [2.0, -3.0]]))
    with pytest.raises(ValueError, match=r"\(Q, 2\)"):
        lwr.synthesize_batch(np.ones((4, 3)))


def test_wrong_constructor_arguments():
    with pytest.raises(ValueError, match="local"):
        LWRSynthesizer(local="quadratic")
    with pytest.raises(ValueError, match="kernel_scale"):
        LWRSynthesizer(kernel_scale=0.0)
    with pytest.raises(ValueError, match="clamped"):
        LWRSynthesizer(knots=np.linspace(0.0, 1.0, 12))
    with pytest.raises(TypeError, match="MovementLibrary"):
        LWRSynthesizer().fit({"goals": grid_goals()})


@pytest.mark.parametrize("method", ["synthesize", "synthesize_batch", "weights"])
def test_unfitted_synthesizer_raises_a_clear_runtime_error(method):
    lwr = LWRSynthesizer()
    with pytest.raises(RuntimeError, match=rf"fit the synthesizer on a MovementLibrary.*{method}"):
        getattr(lwr, method)(np.array([2.0, 1.0]))
    with pytest.raises(NotFittedError, match="LWRSynthesizer is not fitted"):
        getattr(lwr, method)(np.array([[2.0, 1.0]]))


def test_failed_fit_leaves_the_synthesizer_unfitted(curved_library):
    lwr = LWRSynthesizer(knots=clamped_knots([0.25, 0.5, 0.75])).fit(curved_library)
    goals = np.array([[1.2, 0.1], [3.0, 1.0], [1.2, 0.1]])
    twins = make_library(goals, affine_shape, lambda g: 1.0)
    with pytest.raises(ValueError, match="same goal"):
        lwr.fit(twins)
    with pytest.raises(NotFittedError):
        lwr.synthesize(np.array([2.0, 1.0]))


def test_release_states_checks_its_arrays(curved_library):
    batch = LWRSynthesizer().fit(curved_library).synthesize_batch(uniform_goals(5, seed=1))
    positions, _ = release_states(
        batch.knots, batch.coefficients, batch.durations, batch.release_phases
    )
    np.testing.assert_array_equal(positions, batch.release_states()[0])
    n_basis = batch.coefficients.shape[1]
    with pytest.raises(ValueError, match=rf"coefficients .* shape \(Q, {n_basis}, D\)"):
        release_states(batch.knots, batch.coefficients[:, 1:], batch.durations, batch.durations)
    with pytest.raises(ValueError, match=r"durations .* shape \(5,\)"):
        release_states(batch.knots, batch.coefficients, batch.durations[:4], batch.durations)


@pytest.mark.skipif(compiled_kernels() is None, reason="numba not installed")
@pytest.mark.parametrize("local", ["constant", "linear"])
def test_engines_agree_and_goals_are_independent(curved_library, local):
    lwr = LWRSynthesizer(local=local).fit(curved_library)
    goals = uniform_goals(1500, seed=2)
    fast = lwr.synthesize_batch(goals, engine="numba")
    slow = lwr.synthesize_batch(goals, engine="numpy")
    scale = np.abs(slow.coefficients).max()
    np.testing.assert_allclose(fast.coefficients, slow.coefficients, rtol=0, atol=1e-12 * scale)
    np.testing.assert_array_equal(fast.durations, slow.durations)
    # The compiled kernel solves each goal alone: a goal's movement does not depend on the
    # other goals of the batch, on how they are split over threads, or on the run.
    again = lwr.synthesize_batch(goals[7:60], engine="numba")
    assert np.array_equal(again.coefficients, fast.coefficients[7:60])
    rerun = lwr.synthesize_batch(goals, engine="numba")
    assert np.array_equal(rerun.coefficients, fast.coefficients)


@pytest.mark.parametrize("engine", ENGINES)
def test_goal_without_weight_is_a_clear_error(engine):
    # Two tight pairs far apart: the kernel radii (Eq. 8) are 0.2 m, so the middle of the
    # hull is out of every example's reach.
    goals = np.array([[1.2, 0.1], [1.3, 0.1], [5.2, 2.1], [5.1, 2.1], [1.2, 2.1], [1.3, 2.1]])
    library = make_library(
        goals, lambda s, g: np.outer(minimum_jerk(s), [g[0], 0.0, g[1]]), lambda g: 1.0
    )
    lwr = LWRSynthesizer().fit(library)
    with pytest.raises(ValueError, match="no example carries weight"):
        lwr.synthesize_batch(np.array([[1.25, 0.1], [3.0, 1.5]]), engine=engine)


def test_engine_choice_is_checked(curved_library, monkeypatch):
    lwr = LWRSynthesizer().fit(curved_library)
    with pytest.raises(ValueError, match="engine"):
        lwr.synthesize_batch(np.array([[2.0, 1.0]]), engine="fortran")
    monkeypatch.setitem(sys.modules, "numba", None)  # as if numba were not installed
    monkeypatch.delitem(sys.modules, "synthesis._compiled", raising=False)
    monkeypatch.delattr(synthesis, "_compiled", raising=False)
    assert compiled_kernels() is None
    with pytest.raises(ImportError, match=r"basket-throw\[fast\]"):
        lwr.synthesize_batch(np.array([[2.0, 1.0]]), engine="numba")
    auto = lwr.synthesize_batch(np.array([[2.0, 1.0]]))  # falls back to numpy
    np.testing.assert_allclose(
        auto.coefficients[0], lwr.synthesize([2.0, 1.0]).coefficients, atol=1e-10
    )


@pytest.mark.parametrize("engine", ENGINES)
def test_locally_linear_needs_more_weighted_examples_than_regressors(engine):
    # Goals on a line: a narrow kernel leaves a goal right at an example with that example
    # alone, and a local line through one point is undetermined (a singular system).
    goals = np.column_stack([[1.4, 1.7, 2.2, 2.4, 3.0], np.full(5, 0.1)])
    library = make_library(
        goals, lambda s, g: np.outer(minimum_jerk(s), [g[0], 0.0, 1.0]), lambda g: 1.0
    )
    lwr = LWRSynthesizer("linear", kernel_scale=1.0).fit(library)
    with pytest.raises(ValueError, match=r"1 of 2 .* not positive definite"):
        lwr.synthesize_batch(np.array([[1.4, 0.1], [2.3, 0.1]]), engine=engine)
    with pytest.raises(ValueError, match="not positive definite"):
        lwr.synthesize(np.array([1.4, 0.1]))
    assert lwr.synthesize(np.array([2.3, 0.1])).coefficients.shape[1] == 3
