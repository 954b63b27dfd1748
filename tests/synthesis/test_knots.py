import numpy as np

from synthesis.bspline import clamped_knots, design_matrix
from synthesis.knots import _StackedSamples, fit_examples, select_common_knots


def test_knot_selection_reaches_tolerance_and_respects_min_gap(curved_library):
    tol, min_gap = 2e-5, 0.01
    knots = select_common_knots(curved_library, tol=tol, max_knots=80, min_gap=min_gap)
    fits = fit_examples(curved_library, knots)
    assert fits.max_errors.max() <= tol
    unique = np.unique(knots)
    assert np.diff(unique).min() >= min_gap


def test_max_knots_caps_the_selection(curved_library):
    knots = select_common_knots(curved_library, tol=1e-12, max_knots=4)
    assert len(knots) == 12 + 4


def test_fits_honour_the_end_conditions(curved_library):
    knots = select_common_knots(curved_library, tol=1e-3)
    fits = fit_examples(curved_library, knots)
    for i in range(curved_library.n_examples):
        p = curved_library.trajectories[i]
        ends = design_matrix([0.0, 1.0], knots).toarray() @ fits.coefficients[i]
        np.testing.assert_allclose(ends, p[[0, -1]], atol=1e-12)
        # rest-to-rest examples: zero velocity and acceleration at both ends, up to the
        # finite-difference estimates of those derivatives from 500 Hz positions
        for nu, atol in ((1, 1e-8), (2, 1e-4)):
            deriv = design_matrix([0.0, 1.0], knots, nu).toarray() @ fits.coefficients[i]
            np.testing.assert_allclose(deriv, 0.0, atol=atol)


def test_errors_shrink_as_knots_are_added(curved_library):
    coarse = fit_examples(curved_library, select_common_knots(curved_library, tol=1e-3))
    fine = fit_examples(curved_library, select_common_knots(curved_library, tol=1e-5))
    assert fine.max_errors.max() < coarse.max_errors.max()


def test_incremental_knot_insertion_equals_a_fresh_fit(curved_library):
    samples = _StackedSamples(curved_library, np.arange(curved_library.n_examples))
    samples.set_knots(clamped_knots())
    for knot in (0.5, 0.25, 0.26, 0.9, 0.01, 0.75):
        samples.insert_knot(knot)
    incremental = samples.fit()
    fresh = fit_examples(curved_library, clamped_knots([0.5, 0.25, 0.26, 0.9, 0.01, 0.75]))
    np.testing.assert_array_equal(incremental.knots, fresh.knots)
    np.testing.assert_allclose(incremental.coefficients, fresh.coefficients, atol=1e-9)
    np.testing.assert_allclose(incremental.max_errors, fresh.max_errors, atol=1e-12)
