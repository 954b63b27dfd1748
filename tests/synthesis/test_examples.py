"""Spline examples: exact normal equations, fitting and extending a synthesizer, .npz I/O."""

import numpy as np
import pytest

from synthesis import MovementLibrary, NotFittedError
from synthesis.bspline import SplineMovement, clamped_knots
from synthesis.examples import SplineExamples, sample_count, spline_normal_equations
from synthesis.library import LibraryFormatError
from synthesis.lwr import LWRSynthesizer

from .helpers import ENGINES, curved_shape, grid_goals, linear_duration, make_library, uniform_goals

KNOTS = clamped_knots(np.linspace(0.0, 1.0, 9)[1:-1])
RATE = 500.0


def spline_examples(goals: np.ndarray) -> SplineExamples:
    """Examples on ``KNOTS`` whose coefficients, durations and phases vary smoothly with the
    goal (the fit of :func:`helpers.curved_shape` on the knots)."""
    library = make_library(goals, curved_shape, linear_duration)
    fitted = LWRSynthesizer(velocities=False, knots=KNOTS).fit(library)
    coefficients = np.stack([fitted.synthesize(g).coefficients for g in goals])
    return SplineExamples(
        KNOTS,
        goals,
        coefficients,
        library.durations,
        library.release_phases,
        ("x", "y", "z"),
        {"made_by": "test"},
    )


def sampled(examples: SplineExamples) -> MovementLibrary:
    """The same movements sampled at ``RATE`` (positions and exact velocities)."""
    trajectories, velocities, times = [], [], []
    for i in range(examples.n_examples):
        T = float(examples.durations[i])
        movement = SplineMovement(KNOTS, examples.coefficients[i], T, 0.5)
        t = np.linspace(0.0, T, sample_count(T, RATE))
        trajectories.append(movement.position(t))
        velocities.append(movement.velocity(t))
        times.append(t)
    return MovementLibrary(
        examples.goals,
        trajectories,
        examples.durations,
        examples.release_phases,
        "cartesian",
        examples.dof_names,
        times=times,
        velocities=velocities,
    )


def test_normal_equations_give_back_the_coefficients():
    ex = spline_examples(grid_goals(3, 2))
    for weight in (None, 1e-2):
        gram, rhs = spline_normal_equations(KNOTS, ex.coefficients, ex.durations, RATE, weight)
        solved = np.linalg.solve(gram, rhs)
        np.testing.assert_allclose(solved, ex.coefficients, rtol=0, atol=1e-11)


@pytest.mark.parametrize("local", ["constant", "linear"])
@pytest.mark.parametrize("velocities", [False, True])
def test_spline_examples_fit_like_their_dense_samples(local, velocities):
    ex = spline_examples(grid_goals(5, 3))
    exact = LWRSynthesizer(local, velocities, knots=KNOTS).fit(ex)
    dense = LWRSynthesizer(local, velocities, knots=KNOTS).fit(sampled(ex))
    goals = uniform_goals(30, seed=3)
    a, b = exact.synthesize_batch(goals), dense.synthesize_batch(goals)
    scale = np.abs(b.coefficients).max()
    assert np.abs(a.coefficients - b.coefficients).max() < 1e-9 * scale
    np.testing.assert_array_equal(a.durations, b.durations)


@pytest.mark.parametrize("engine", ENGINES)
def test_extend_equals_one_fit_of_all_examples(curved_library, engine):
    ex = spline_examples(uniform_goals(40, seed=5))
    base = make_library(curved_library.goals, curved_shape, linear_duration)
    options = {"local": "linear", "knots": KNOTS, "radius_rule": "knn", "kernel_scale": 1.2}
    stepwise = LWRSynthesizer(**options).fit(base).extend(ex.subset(slice(0, 25)))
    stepwise.extend(ex.subset(slice(25, None)))
    at_once = LWRSynthesizer(**options).fit(base).extend(ex)
    goals = uniform_goals(50, seed=6)
    a, b = stepwise.synthesize_batch(goals, engine=engine), at_once.synthesize_batch(goals)
    np.testing.assert_array_equal(
        a.coefficients, at_once.synthesize_batch(goals, engine=engine).coefficients
    )
    np.testing.assert_array_equal(a.durations, b.durations)
    assert len(stepwise.goals) == curved_library.n_examples + 40


def test_extend_refuses_what_does_not_fit(curved_library):
    ex = spline_examples(grid_goals(3, 2))
    with pytest.raises(NotFittedError):
        LWRSynthesizer(knots=KNOTS).extend(ex)
    fitted = LWRSynthesizer(knots=KNOTS).fit(
        make_library(grid_goals(3, 2), curved_shape, linear_duration)
    )
    with pytest.raises(TypeError):
        fitted.extend(curved_library)
    other = SplineExamples(
        clamped_knots([0.3, 0.6]),
        ex.goals,
        np.zeros((6, 8, 3)),
        ex.durations,
        ex.release_phases,
        "xyz",
    )
    with pytest.raises(ValueError, match="other knots"):
        fitted.extend(other)
    with pytest.raises(ValueError, match="other knots"):
        LWRSynthesizer(knots=KNOTS).fit(other)


def test_validation_and_npz_round_trip(tmp_path):
    ex = spline_examples(grid_goals(3, 2))
    path = ex.save(tmp_path / "examples.npz")
    back = SplineExamples.load(path)
    for name in ("knots", "goals", "coefficients", "durations", "release_phases"):
        np.testing.assert_array_equal(getattr(back, name), getattr(ex, name))
    assert back.dof_names == ex.dof_names and back.meta == ex.meta
    with pytest.raises(ValueError, match="release_phases"):
        SplineExamples(KNOTS, ex.goals, ex.coefficients, ex.durations, ex.durations * 2, "xyz")
    with pytest.raises(ValueError, match="coefficients"):
        SplineExamples(
            KNOTS, ex.goals, ex.coefficients[:, :-1], ex.durations, ex.release_phases, "xyz"
        )
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(LibraryFormatError, match=r"bad\.npz"):
        SplineExamples.load(tmp_path / "bad.npz")
