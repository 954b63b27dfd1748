"""What a library of examples needs before any synthesizer can be fitted on it.

Every synthesizer's ``fit`` (:class:`synthesis.LWRSynthesizer`, and the baselines'
coefficient interpolation and nearest example) goes through
:func:`synthesis.knots.library_knots`, so a degenerate set of examples gets one refusal
(a ``ValueError`` naming the problem) from all of them:

- fewer than :data:`MIN_EXAMPLES` examples (:func:`check_examples`);
- two examples with the same goal, closer than :data:`GOAL_TOLERANCE` times the goals'
  extent (:func:`check_examples`);
- goals nearly collinear or coplanar (:func:`synthesis.goals.goal_span`, which every
  synthesizer's goal domain and the timing model use too: the smallest singular value of
  the centred goals below :data:`synthesis.goals.SPAN_CONDITION` of the largest);
- examples sampled too coarsely for the knot vector: the least-squares fit of some
  example on the knots (Section III-A, ends pinned) is singular or nearly so, because
  some basis functions have (almost) no samples of their own. Such a fit matches its
  samples and swings far off between them (metres, on a throw sampled at 100-200 Hz). Two
  tests find it (:func:`undetermined_fit`): every knot vector the common-knot selection
  tries must have Cholesky pivots above :data:`PIVOT_TOLERANCE` (a fast test of
  singularity), and the knots a synthesizer is fitted on must give normal equations whose
  smallest eigenvalue, scaled by their diagonal, is above :data:`CONDITION_TOLERANCE`.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import eig_banded
from scipy.spatial import cKDTree

from synthesis._banded import dense_to_lower_band
from synthesis.bspline import DEGREE, basis_count
from synthesis.goals import goal_span
from synthesis.library import MovementLibrary

__all__ = [
    "CONDITION_TOLERANCE",
    "GOAL_TOLERANCE",
    "MIN_EXAMPLES",
    "PIVOT_TOLERANCE",
    "check_examples",
    "coarse_sampling_error",
    "undetermined_fit",
    "weakest_pivots",
]

MIN_EXAMPLES = 2
"""A synthesizer needs at least this many examples (LWR's kernel radius is their spacing)."""
GOAL_TOLERANCE = 1e-9
"""Two goals closer than this times the goals' extent (m) count as the same goal."""
PIVOT_TOLERANCE = 1e-6
"""A knot vector the selection tries is refused when a Cholesky pivot of some example's
normal equations falls below this share of the matching diagonal entry (singular fits
reach 0 or below)."""
CONDITION_TOLERANCE = 1e-3
"""The knots a synthesizer is fitted on are refused when the smallest eigenvalue of some
example's normal equations, scaled to a unit diagonal, falls below this (how well-sampled
throws compare with it: ``docs/reliability.md``, "Degenerate example sets")."""

_REMEDY = (
    "sample the examples more densely, or fit on fewer knots (a coarser fixed knot vector, "
    "or knot_options with a larger tol or a smaller max_knots)"
)


def check_examples(library: MovementLibrary) -> None:
    """Refuse a library that no synthesizer can be fitted on.

    Raises:
        TypeError: if ``library`` is not a :class:`MovementLibrary`.
        ValueError: for fewer than :data:`MIN_EXAMPLES` examples, two examples with the
            same goal, or goals nearly collinear or coplanar; the message names them.
    """
    if not isinstance(library, MovementLibrary):
        raise TypeError(f"fit expects a MovementLibrary, got {type(library).__name__}")
    n_examples = library.n_examples
    if n_examples < MIN_EXAMPLES:
        raise ValueError(
            f"synthesis needs at least {MIN_EXAMPLES} examples with distinct goals, the "
            f"library has {n_examples}"
        )
    goals = library.goals
    tol = GOAL_TOLERANCE * float(np.ptp(goals, axis=0).max())
    distance, index = cKDTree(goals).query(goals, k=2)
    close = np.flatnonzero(distance[:, 1] <= tol)
    if close.size:
        i = int(close[0])
        j = int(index[i, 0] if index[i, 1] == i else index[i, 1])
        i, j = min(i, j), max(i, j)
        raise ValueError(
            f"examples {i} and {j} of the library have the same goal {goals[i].tolist()} (m): "
            f"synthesis needs distinct goals (remove or merge the duplicates)"
        )
    goal_span(goals)


def weakest_pivots(band: np.ndarray) -> np.ndarray:
    """Cholesky pivots of symmetric matrices relative to their diagonals.

    Pivot j of a symmetric positive-definite matrix A, divided by A_jj, is the share of
    column j's squared norm (in A's inner product) that the columns before it do not
    explain: 1 for an orthogonal column, 0 for a dependent one.

    Args:
        band: (K, u+1, M) lower banded storage of K symmetric matrices,
            ``band[k, d, j] = A_k[j + d, j]``.

    Returns:
        (M, K) relative pivots; NaN (or a value <= 0) from the first column where a
        matrix is not positive definite on.
    """
    n_matrices, width, size = band.shape
    u = width - 1
    col = np.zeros((size + u, width, n_matrices))  # col[i, d] = A[i + d, i], batch last
    col[:size] = band.transpose(2, 1, 0)
    ratios = np.empty((size, n_matrices))
    with np.errstate(invalid="ignore", divide="ignore"):
        for j in range(size):
            pivot = col[j, 0].copy()
            ratios[j] = pivot / band[:, 0, j]
            scaled = col[j, 1:] / np.sqrt(pivot)  # L[j + b, j], b = 1..u
            for b in range(1, u + 1):  # A[j+b+d, j+b] -= L[j+b+d, j] L[j+b, j]
                col[j + b, : u - b + 1] -= scaled[b - 1] * scaled[b - 1 :]
    return ratios


def undetermined_fit(grams: np.ndarray, thorough: bool = True) -> tuple[int, int] | None:
    """The first of K least-squares fits whose normal equations (K, M, M) are (nearly)
    singular.

    Args:
        grams: the fits' Gram matrices (banded, bandwidth 5).
        thorough: test the smallest eigenvalue of each Gram matrix scaled to a unit
            diagonal against :data:`CONDITION_TOLERANCE`; otherwise only the Cholesky
            pivots against :data:`PIVOT_TOLERANCE` (cheaper).

    Returns:
        (k, j): the fit and an unknown it leaves (nearly) undetermined (the first small
        pivot, or the largest entry of the smallest eigenvector); None if every fit is
        determined.
    """
    size = grams.shape[-1]
    if size == 0:
        return None
    if not thorough:
        ratios = weakest_pivots(dense_to_lower_band(grams, min(DEGREE, size - 1)))
        bad = ~(ratios > PIVOT_TOLERANCE)  # (M, K); NaN counts as bad
        fits = np.flatnonzero(bad.any(axis=0))
        return (int(fits[0]), int(np.argmax(bad[:, fits[0]]))) if fits.size else None
    scale = np.sqrt(np.einsum("kii->ki", grams))
    band = dense_to_lower_band(grams, min(DEGREE, size - 1))
    for k in range(len(grams)):
        if not np.all(scale[k] > 0):  # a basis function without any sample
            return k, int(np.argmin(scale[k]))
        # The banded LAPACK solver, one fit at a time: the dense batched one is many times
        # slower when other processes compete for the BLAS threads.
        scaled = band[k] / scale[k] / _shifted(scale[k], band.shape[1])
        value, vector = eig_banded(scaled, lower=True, select="i", select_range=(0, 0))
        if not value[0] > CONDITION_TOLERANCE:
            return k, int(np.argmax(np.abs(vector[:, 0])))
    return None


def _shifted(values: np.ndarray, width: int) -> np.ndarray:
    """(width, M) rows ``values[j + d]`` (padded with ones): the row index of each entry of
    a lower band."""
    out = np.ones((width, len(values)))
    for d in range(width):
        out[d, : len(values) - d] = values[d:]
    return out


def coarse_sampling_error(
    library: MovementLibrary, example: int, knots: np.ndarray, basis: int
) -> ValueError:
    """The refusal of an example whose samples do not determine its fit on ``knots``.

    Args:
        library: the examples.
        example: the example's index.
        knots: the knot vector of the fit.
        basis: the index of a basis function the samples leave (nearly) undetermined.
    """
    n_samples, duration = len(library.times[example]), float(library.durations[example])
    rate = (n_samples - 1) / duration
    n_basis = basis_count(knots)
    lo, hi = knots[basis], knots[basis + DEGREE + 1]
    return ValueError(
        f"example {example} of the library is sampled too coarsely for the knot vector: "
        f"{n_samples} samples over T = {duration:.4g} s ({rate:.4g} Hz) do not determine its "
        f"{n_basis} spline coefficients (the basis function on s in [{lo:.4g}, {hi:.4g}] has "
        f"(almost) no samples of its own); {_REMEDY}"
    )
