"""The compiled kernels against dense linear algebra (skipped without numba)."""

import numpy as np
import pytest

pytest.importorskip("numba")

from synthesis import compiled


@pytest.mark.parametrize(("n", "u"), [(30, 5), (99, 17)])  # the paper's and locally linear bands
def test_solve_lanes_matches_dense_and_flags_indefinite_lanes(n, u):
    rng = np.random.default_rng(3)
    lanes, n_rhs, width = compiled.LANES, 3, u + 1
    mask = np.abs(np.subtract.outer(np.arange(n), np.arange(n))) <= u
    x = rng.normal(size=(lanes, n + 5, n))
    a = np.einsum("gki,gkj->gij", x, x) * mask + n * np.eye(n)
    a[[4, 29]] *= -1.0  # two systems that are not positive definite
    b = rng.normal(size=(lanes, n, n_rhs))
    band = np.zeros((n * width, lanes))  # by columns: entry j * W + d is A[j + d, j]
    for j in range(n):
        for d in range(min(width, n - j)):
            band[j * width + d] = a[:, j + d, j]
    rhs = np.ascontiguousarray(b.reshape(lanes, -1).T)
    ok = np.ones(lanes, dtype=bool)
    compiled.solve_lanes(band, rhs, n, width, ok)
    assert np.flatnonzero(~ok).tolist() == [4, 29]
    solution = rhs.T.reshape(lanes, n, n_rhs)
    good = ok.nonzero()[0]
    np.testing.assert_allclose(
        solution[good], np.linalg.solve(a[good], b[good]), rtol=0, atol=1e-12
    )
