"""The compiled kernels against dense linear algebra (skipped without numba)."""

import numpy as np
import pytest

pytest.importorskip("numba")

from synthesis import _compiled

from .helpers import random_banded_spd


@pytest.mark.parametrize(("n", "u"), [(30, 5), (99, 17)])  # the paper's and locally linear bands
def test_solve_lanes_matches_dense_and_flags_indefinite_lanes(n, u):
    lanes, n_rhs, width = _compiled.LANES, 3, u + 1
    a, b = random_banded_spd(np.random.default_rng(3), lanes, n, u, n_rhs)
    a[[4, 29]] *= -1.0  # two systems that are not positive definite
    band = np.zeros((n * width, lanes))  # by columns: entry j * W + d is A[j + d, j]
    for j in range(n):
        for d in range(min(width, n - j)):
            band[j * width + d] = a[:, j + d, j]
    rhs = np.ascontiguousarray(b.reshape(lanes, -1).T)
    ok = np.ones(lanes, dtype=bool)
    _compiled.solve_lanes(band, rhs, n, width, ok)
    assert np.flatnonzero(~ok).tolist() == [4, 29]
    solution = rhs.T.reshape(lanes, n, n_rhs)
    good = ok.nonzero()[0]
    np.testing.assert_allclose(
        solution[good], np.linalg.solve(a[good], b[good]), rtol=0, atol=1e-12
    )


@pytest.mark.parametrize("total", [0, 100, 5000])
def test_slices_cover_every_index_once(total):
    seen = np.zeros(total, int)

    def work(start: int, stop: int) -> None:
        seen[start:stop] += 1

    _compiled.run_in_slices(work, total, min_slice=512)
    np.testing.assert_array_equal(seen, 1)
