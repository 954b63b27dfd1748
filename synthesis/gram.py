"""Per-example normal equations of spline fits, for all examples at once.

Every sample's row of a B-spline design matrix has DEGREE + 1 consecutive non-zero
entries. With all samples of all examples stacked (sorted by example, then by
phase), each example's Gram matrix ``A_i^T A_i`` and right-hand side ``A_i^T P_i``
are sums of small dense blocks, which are accumulated here with a handful of
vectorized numpy calls instead of one sparse product per example.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.interpolate import BSpline

from synthesis.bspline import DEGREE, basis_count

WIDTH = DEGREE + 1


@dataclass(frozen=True)
class StackedDesign:
    """Design matrix rows of stacked samples: ``values`` (n, WIDTH) at columns ``first + 0..5``.

    Attributes:
        values: (n, WIDTH) non-zero basis values (or derivatives) of each row.
        first: (n,) column of each row's first non-zero entry.
        owner: (n,) example index of each row (non-decreasing).
        n_examples: K.
        n_basis: N.
    """

    values: np.ndarray
    first: np.ndarray
    owner: np.ndarray
    n_examples: int
    n_basis: int

    @classmethod
    def build(
        cls,
        phases: np.ndarray,
        owner: np.ndarray,
        n_examples: int,
        knots: np.ndarray,
        derivative: int = 0,
    ) -> StackedDesign:
        """Rows of the basis (or its ``derivative``-th s-derivative) at stacked ``phases``."""
        n_basis = basis_count(knots)
        interval = np.clip(np.searchsorted(knots, phases, side="right") - 1, DEGREE, n_basis - 1)
        first = interval - DEGREE
        if derivative == 0:
            # extrapolate=True only skips scipy's (slow, Python-level) range check: callers pass
            # phases in [0, 1].
            values = BSpline.design_matrix(phases, knots, DEGREE, extrapolate=True).data
            values = values.reshape(-1, WIDTH)
        else:
            # Basis derivatives: evaluate the spline with identity coefficients, restricted to
            # each row's WIDTH active functions.
            all_values = BSpline(knots, np.eye(n_basis), DEGREE)(phases, nu=derivative)
            values = np.take_along_axis(all_values, first[:, None] + np.arange(WIDTH), axis=1)
        return cls(values, first, owner, n_examples, n_basis)

    def normal_equations(
        self, targets: np.ndarray, weights: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Per-example ``sum_j w_j a_j a_j^T`` (K, N, N) and ``sum_j w_j a_j p_j^T`` (K, N, D)."""
        vals = self.values if weights is None else self.values * weights[:, None]
        key = self.owner * self.n_basis + self.first
        starts = np.r_[0, np.flatnonzero(np.diff(key)) + 1]
        n_rows = len(vals)
        outer = np.einsum("ni,nj->nij", vals, self.values).reshape(n_rows, -1)
        outer = np.add.reduceat(outer, starts, axis=0)
        cross = np.einsum("ni,nd->nid", vals, targets).reshape(n_rows, -1)
        cross = np.add.reduceat(cross, starts, axis=0)
        owner, first = self.owner[starts], self.first[starts]
        offsets = np.arange(WIDTH)
        rows = first[:, None] + offsets  # (S, WIDTH)
        base = owner[:, None] * self.n_basis + rows
        n_k, n_b, n_d = self.n_examples, self.n_basis, targets.shape[1]
        gram_index = (base[:, :, None] * n_b + rows[:, None, :]).ravel()
        gram = np.bincount(gram_index, outer.ravel(), minlength=n_k * n_b * n_b)
        rhs_index = (base[:, :, None] * n_d + np.arange(n_d)).ravel()
        rhs = np.bincount(rhs_index, cross.ravel(), minlength=n_k * n_b * n_d)
        return gram.reshape(n_k, n_b, n_b), rhs.reshape(n_k, n_b, n_d)

    def evaluate(self, coefficients: np.ndarray) -> np.ndarray:
        """(n, D) values of each row's own example spline, coefficients (K, N, D)."""
        cols = (self.owner * self.n_basis + self.first)[:, None] + np.arange(WIDTH)
        n_rows = len(self.values)
        blocks = sp.csr_array(
            (self.values.ravel(), cols.ravel(), np.arange(0, WIDTH * n_rows + 1, WIDTH)),
            shape=(n_rows, self.n_examples * self.n_basis),
        )
        return blocks @ coefficients.reshape(self.n_examples * self.n_basis, -1)
