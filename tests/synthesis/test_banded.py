import numpy as np
import pytest

from synthesis._banded import dense_to_lower_band, solve_banded_spd, solveh_banded_batch

from .helpers import random_banded_spd


def test_batched_banded_solver_matches_dense():
    n, u = 30, 5
    a, b = random_banded_spd(np.random.default_rng(1), 300, n, u, 3)
    solution = solveh_banded_batch(dense_to_lower_band(a, u), b, chunk=128)
    np.testing.assert_allclose(solution, np.linalg.solve(a, b), rtol=0, atol=1e-12)
    indefinite = a[:40].copy()
    indefinite[[3, 17]] *= -1.0
    with pytest.raises(ValueError, match=r"2 of 40 .* not positive definite"):
        solveh_banded_batch(dense_to_lower_band(indefinite, u), b[:40])


def test_single_banded_solve_matches_dense():
    n, u = 30, 5
    a, b = random_banded_spd(np.random.default_rng(4), 2, n, u, 3)
    band = dense_to_lower_band(a, u)
    np.testing.assert_allclose(solve_banded_spd(band[0], b[0]), np.linalg.solve(a[0], b[0]))
    with pytest.raises(ValueError, match="not positive definite"):
        solve_banded_spd(-band[1], b[1])
