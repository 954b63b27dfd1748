import numpy as np
import pytest

from synthesis import SplineMovement
from synthesis.bspline import basis_count, clamped_knots, design_matrix, validate_knots


def quintic(s: np.ndarray, nu: int = 0) -> np.ndarray:
    coeffs = np.array([[0.3, -1.0, 2.0, 0.5, -0.7, 1.1], [1.0, 0.2, -0.4, 3.0, 0.0, -2.0]])
    polys = [np.polynomial.Polynomial(c).deriv(nu) for c in coeffs]
    return np.column_stack([p(s) for p in polys])


def test_quintic_polynomial_is_reproduced_exactly():
    knots = clamped_knots([0.2, 0.35, 0.7])
    s = np.linspace(0.0, 1.0, 400)
    basis = design_matrix(s, knots).toarray()
    coef, *_ = np.linalg.lstsq(basis, quintic(s), rcond=None)
    T = 1.7
    movement = SplineMovement(knots, coef, T, 0.4)
    t = np.linspace(0.0, T, 97)
    np.testing.assert_allclose(movement.position(t), quintic(t / T), atol=1e-11)
    np.testing.assert_allclose(movement.velocity(t), quintic(t / T, 1) / T, atol=1e-10)
    np.testing.assert_allclose(movement.acceleration(t), quintic(t / T, 2) / T**2, atol=1e-9)


def test_derivative_design_matrices_match_the_polynomial():
    knots = clamped_knots([0.5])
    s = np.linspace(0.0, 1.0, 50)
    coef, *_ = np.linalg.lstsq(design_matrix(s, knots).toarray(), quintic(s), rcond=None)
    for nu in (1, 2):
        np.testing.assert_allclose(design_matrix(s, knots, nu) @ coef, quintic(s, nu), atol=1e-9)


def test_scalar_and_array_evaluation_shapes():
    knots = clamped_knots()
    movement = SplineMovement(knots, np.ones((basis_count(knots), 3)), 1.0, 0.5)
    assert movement.position(0.3).shape == (3,)
    assert movement.velocity(np.array([0.1, 0.2])).shape == (2, 3)
    assert movement.release_time == pytest.approx(0.5)
    np.testing.assert_allclose(movement.release_state()[1], 0.0, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"coefficients": np.ones((5, 3))}, "shape"),
        ({"coefficients": np.full((6, 3), np.nan)}, "finite"),
        ({"duration": -1.0}, "duration"),
        ({"release_phase": 1.0}, "release_phase"),
    ],
)
def test_bad_movements_are_rejected(kwargs, match):
    args = {
        "knots": clamped_knots(),
        "coefficients": np.ones((6, 3)),
        "duration": 1.0,
        "release_phase": 0.5,
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        SplineMovement(**args)


def test_times_outside_the_movement_are_rejected():
    movement = SplineMovement(clamped_knots(), np.ones((6, 2)), 1.0, 0.5)
    with pytest.raises(ValueError, match="times"):
        movement.position(1.5)


def test_knot_validation():
    with pytest.raises(ValueError, match="clamped"):
        validate_knots(np.r_[np.zeros(5), 0.5, np.ones(6)])
    with pytest.raises(ValueError, match="inside"):
        clamped_knots([1.2])
