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
_UPPER = np.triu_indices(WIDTH)
"""(a, b) with a <= b: the stored entries of each run's symmetric WIDTH x WIDTH sum."""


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

    def after_insertion(
        self, knots: np.ndarray, interval: int, phases: np.ndarray
    ) -> tuple[StackedDesign, np.ndarray, StackedDesign]:
        """Rows for ``knots`` = the current knots plus one knot inserted in (old) knot interval
        ``interval``, given the rows' ``phases``.

        Only rows whose active functions changed are re-evaluated; rows right of them keep
        their values with basis indices shifted by one. Returns the new design, the mask of
        re-evaluated rows and those rows alone.
        """
        row_interval = self.first + DEGREE
        changed = (row_interval >= interval - DEGREE) & (row_interval <= interval + DEGREE)
        part = StackedDesign.build(phases[changed], self.owner[changed], self.n_examples, knots)
        values = self.values.copy()
        values[changed] = part.values
        first = self.first + (row_interval > interval + DEGREE)
        first[changed] = part.first
        design = StackedDesign(values, first, self.owner, self.n_examples, self.n_basis + 1)
        return design, changed, part

    def segment_sums(self, targets: np.ndarray) -> SegmentSums:
        """Sums of ``a_j a_j^T`` (upper triangle) and ``a_j p_j^T`` over each run of rows that
        share an example and a knot interval (rows sorted by example, then phase); targets
        (n, D)."""
        key = self.owner * self.n_basis + self.first
        starts = np.r_[0, np.flatnonzero(np.diff(key)) + 1] if len(key) else np.zeros(0, int)
        n_rows = len(self.values)
        # Rows as the last axis: the products and the run sums (reduceat) are contiguous.
        columns = np.ascontiguousarray(self.values.T)  # (WIDTH, n)
        outer = np.empty((len(_UPPER[0]), n_rows))
        k = 0
        for a in range(WIDTH):
            np.multiply(columns[a], columns[a:], out=outer[k : k + WIDTH - a])
            k += WIDTH - a
        cross = (columns[:, None, :] * np.ascontiguousarray(targets.T)).reshape(-1, n_rows)
        if n_rows:
            outer = np.add.reduceat(outer, starts, axis=1)
            cross = np.add.reduceat(cross, starts, axis=1)
        return SegmentSums(self.owner[starts], self.first[starts], outer.T, cross.T)

    def normal_equations(self, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-example ``A_i^T A_i`` (K, N, N) and ``A_i^T P_i`` (K, N, D) for targets (n, D)."""
        return self.segment_sums(targets).assemble(self.n_examples, self.n_basis)

    def evaluate(self, coefficients: np.ndarray) -> np.ndarray:
        """(n, D) values of each row's own example spline, coefficients (K, N, D)."""
        cols = (self.owner * self.n_basis + self.first)[:, None] + np.arange(WIDTH)
        n_rows = len(self.values)
        blocks = sp.csr_array(
            (self.values.ravel(), cols.ravel(), np.arange(0, WIDTH * n_rows + 1, WIDTH)),
            shape=(n_rows, self.n_examples * self.n_basis),
        )
        return blocks @ coefficients.reshape(self.n_examples * self.n_basis, -1)


@dataclass(frozen=True)
class SegmentSums:
    """Partial normal equations of runs of rows (one example, one knot interval each).

    Attributes:
        owner: (S,) example of each run.
        first: (S,) first active basis function of each run.
        outer: (S, 21) upper triangle (``_UPPER`` order) of the rows' summed outer products.
        cross: (S, WIDTH * D) sum of the rows' products with their targets.
    """

    owner: np.ndarray
    first: np.ndarray
    outer: np.ndarray
    cross: np.ndarray

    def assemble(self, n_examples: int, n_basis: int) -> tuple[np.ndarray, np.ndarray]:
        """Per-example Gram matrices (K, N, N) and right-hand sides (K, N, D)."""
        n_dof = self.cross.shape[1] // WIDTH
        upper_a, upper_b = _UPPER
        base = (self.owner * n_basis + self.first)[:, None]  # (S, 1)
        row = base + upper_a  # (S, 21): global row of entry (a, b)
        col = self.first[:, None] + upper_b
        off = upper_a != upper_b
        gram_index = np.concatenate(
            [
                (row * n_basis + col).ravel(),  # (a, b)
                ((base + upper_b[off]) * n_basis + self.first[:, None] + upper_a[off]).ravel(),
            ]
        )
        weights = np.concatenate([self.outer.ravel(), self.outer[:, off].ravel()])
        gram = np.bincount(gram_index, weights, minlength=n_examples * n_basis**2)
        rhs_rows = base + np.arange(WIDTH)
        rhs_index = (rhs_rows[:, :, None] * n_dof + np.arange(n_dof)).ravel()
        rhs = np.bincount(rhs_index, self.cross.ravel(), minlength=n_examples * n_basis * n_dof)
        return (
            gram.reshape(n_examples, n_basis, n_basis),
            rhs.reshape(n_examples, n_basis, n_dof),
        )

    def kept_after_insertion(self, interval: int) -> SegmentSums:
        """The runs a knot inserted in knot interval ``interval`` leaves unchanged, with the
        basis indices of those right of it shifted by one (Boehm's knot insertion changes only
        the DEGREE + 1 functions active in that interval)."""
        run_interval = self.first + DEGREE
        keep = (run_interval < interval - DEGREE) | (run_interval > interval + DEGREE)
        first = self.first + (run_interval > interval + DEGREE)
        return SegmentSums(self.owner[keep], first[keep], self.outer[keep], self.cross[keep])

    def merged(self, other: SegmentSums) -> SegmentSums:
        """Both sets of runs (order is irrelevant to :meth:`assemble`)."""
        return SegmentSums(
            np.concatenate([self.owner, other.owner]),
            np.concatenate([self.first, other.first]),
            np.concatenate([self.outer, other.outer]),
            np.concatenate([self.cross, other.cross]),
        )
