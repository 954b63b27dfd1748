"""A direct, slow solution of Eq. 6: the reference the fast solvers are tested against.

Not used by the synthesizers; the tests compare :class:`synthesis.LWRSynthesizer` with it,
and ``scripts/benchmark.py`` times it.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from synthesis.bspline import design_matrix
from synthesis.library import MovementLibrary


def brute_force_lwr(library: MovementLibrary, knots: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Eq. 6 (positions only) solved as one sparse weighted least-squares problem.

    Stacks the design rows of all samples of all examples with non-zero weight, each scaled
    by the square root of its example's weight, and solves the normal equations by a sparse
    LU factorization.

    Args:
        library: the examples.
        knots: the clamped quintic knot vector on [0, 1].
        weights: (K,) kernel weights w_i(q) of the examples at one goal.

    Returns:
        (N, D) spline coefficients (m, or rad in joint space).
    """
    rows, targets, row_weights = [], [], []
    for i, w in enumerate(weights):
        if w <= 0:
            continue
        rows.append(design_matrix(library.phases(i), knots))
        targets.append(library.trajectories[i])
        row_weights.append(np.full(len(library.trajectories[i]), np.sqrt(w)))
    design = sp.vstack(rows).tocsr()
    scale = np.concatenate(row_weights)
    weighted = sp.diags(scale) @ design
    lhs = (weighted.T @ weighted).tocsc()
    rhs = weighted.T @ (scale[:, None] * np.concatenate(targets))
    return splu(lhs).solve(np.asarray(rhs))
