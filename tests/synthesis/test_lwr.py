import sys

import numpy as np
import pytest

import synthesis
from synthesis.banded import dense_to_lower_band, solveh_banded_batch
from synthesis.engine import compiled_kernels
from synthesis.lwr import LWRSynthesizer, brute_force_lwr, kernel_radii, tricube

from .conftest import grid_goals, make_library, minimum_jerk


def test_tricube_support_and_shape():
    d = np.array([-1.5, -1.0, -0.5, 0.0, 0.5, 0.999, 1.0, 2.0])
    w = tricube(d)
    np.testing.assert_allclose(w, np.where(np.abs(d) < 1, (1 - np.abs(d) ** 3) ** 3, 0.0))
    assert w[3] == 1.0 and w[6] == 0.0 and w[5] > 0.0


def test_kernel_radius_rule():
    goals = np.array([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]])
    np.testing.assert_allclose(kernel_radii(goals), [2.0, 2.0, 4.0])
    np.testing.assert_allclose(kernel_radii(goals, 1.5), [1.5, 1.5, 3.0])


def test_grid_weights_reach_two_spacings(curved_library):
    lwr = LWRSynthesizer(velocities=False).fit(curved_library)
    h = 1.0  # 5 x 3 grid over 4 m x 2 m
    goal = np.array([3.2, 1.1])
    w = lwr.weights(goal)
    dist = np.linalg.norm(curved_library.goals - goal, axis=1)
    assert np.all(w[dist >= 2 * h] == 0.0)
    assert np.all(w[dist < 2 * h] > 0.0)


def test_eq6_equals_brute_force_least_squares(curved_library):
    lwr = LWRSynthesizer(velocities=False).fit(curved_library)
    for goal in ([2.33, 1.17], [1.2, 0.1], [5.1, 2.05]):
        movement = lwr.synthesize(np.array(goal))
        reference = brute_force_lwr(curved_library, lwr.knots, lwr.weights(np.array(goal)))
        rel = np.abs(movement.coefficients - reference).max() / np.abs(reference).max()
        assert rel < 1e-9


ENGINES = [
    "numpy",
    pytest.param(
        "numba",
        marks=pytest.mark.skipif(compiled_kernels() is None, reason="numba not installed"),
    ),
]


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("local", ["constant", "linear"])
@pytest.mark.parametrize("velocities", [False, True])
def test_batch_equals_single(curved_library, local, velocities, engine):
    lwr = LWRSynthesizer(local=local, velocities=velocities).fit(curved_library)
    goals = np.random.default_rng(0).uniform([1.2, 0.1], [5.2, 2.1], size=(80, 2))
    batch = lwr.synthesize_batch(goals, engine=engine)
    for i in (0, 41, 79):
        single = lwr.synthesize(goals[i])
        np.testing.assert_allclose(batch.coefficients[i], single.coefficients, rtol=0, atol=1e-10)
        assert batch.durations[i] == pytest.approx(single.duration, abs=1e-14)
    positions, velocities_ = batch.release_states()
    movement = batch.movement(41)
    np.testing.assert_allclose(positions[41], movement.release_state()[0], atol=1e-12)
    np.testing.assert_allclose(velocities_[41], movement.release_state()[1], atol=1e-10)


def _affine_library():
    """Every example is p(s, q) = A(s) + B(s) q with one common duration."""

    def shape(s, goal):
        w = minimum_jerk(s)
        return np.column_stack(
            [
                np.sin(np.pi * w) * goal[0],
                w * goal[1] - goal[0],
                np.cos(2 * w) * (goal[0] + 2 * goal[1]),
            ]
        )

    return make_library(grid_goals(5, 3), shape, lambda g: 1.0), shape


def test_locally_linear_lwr_is_exact_for_goal_affine_libraries():
    library, shape = _affine_library()
    knots = np.r_[np.zeros(6), np.linspace(0, 1, 12)[1:-1], np.ones(6)]
    goal = np.array([1.3, 0.2])  # a corner: the kernel average is biased there
    s = np.linspace(0, 1, 200)
    truth = shape(s, goal)
    errors = {}
    for local in ("constant", "linear"):
        lwr = LWRSynthesizer(local=local, velocities=False, knots=knots).fit(library)
        movement = lwr.synthesize(goal)
        errors[local] = np.abs(movement.position(s * movement.duration) - truth).max()
    fit_floor = 1e-4  # 10 interior knots fit these smooth curves to well below this
    assert errors["linear"] < fit_floor
    assert errors["constant"] > 10 * fit_floor


def test_bad_goals_raise_value_error(curved_library):
    lwr = LWRSynthesizer().fit(curved_library)
    with pytest.raises(ValueError, match="shape"):
        lwr.synthesize(np.array([1.0, 2.0, 3.0]))
    with pytest.raises(ValueError, match="finite"):
        lwr.synthesize(np.array([np.nan, 1.0]))
    with pytest.raises(ValueError, match="outside"):
        lwr.synthesize(np.array([9.0, 1.0]))
    with pytest.raises(ValueError, match="outside"):
        lwr.synthesize_batch(np.array([[2.0, 1.0], [2.0, -3.0]]))


def test_unfitted_and_wrong_arguments():
    with pytest.raises(ValueError, match="local"):
        LWRSynthesizer(local="quadratic")
    with pytest.raises(RuntimeError, match="fit"):
        LWRSynthesizer().weights(np.array([1.0, 1.0]))


def test_batched_banded_solver_matches_dense():
    rng = np.random.default_rng(1)
    n, u, q = 30, 5, 300
    x = rng.normal(size=(q, n + 5, n))
    mask = np.abs(np.subtract.outer(np.arange(n), np.arange(n))) <= u
    a = np.einsum("qki,qkj->qij", x, x) * mask + n * np.eye(n)
    b = rng.normal(size=(q, n, 3))
    solution = solveh_banded_batch(dense_to_lower_band(a, u), b, chunk=128)
    np.testing.assert_allclose(solution, np.linalg.solve(a, b), rtol=0, atol=1e-12)
    indefinite = a[:40].copy()
    indefinite[[3, 17]] *= -1.0
    with pytest.raises(ValueError, match=r"2 of 40 .* not positive definite"):
        solveh_banded_batch(dense_to_lower_band(indefinite, u), b[:40])


@pytest.mark.skipif(compiled_kernels() is None, reason="numba not installed")
@pytest.mark.parametrize("local", ["constant", "linear"])
def test_engines_agree_and_goals_are_independent(curved_library, local):
    lwr = LWRSynthesizer(local=local).fit(curved_library)
    goals = np.random.default_rng(2).uniform([1.2, 0.1], [5.2, 2.1], size=(1500, 2))
    fast = lwr.synthesize_batch(goals, engine="numba")
    slow = lwr.synthesize_batch(goals, engine="numpy")
    scale = np.abs(slow.coefficients).max()
    np.testing.assert_allclose(fast.coefficients, slow.coefficients, rtol=0, atol=1e-12 * scale)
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
    monkeypatch.delitem(sys.modules, "synthesis.compiled", raising=False)
    monkeypatch.delattr(synthesis, "compiled", raising=False)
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
