"""Common knot points for a whole library (the paper's Section III-A), and example fits.

Every example is fitted on the current knot vector by least squares with its
position, velocity and acceleration pinned at both ends (s = 0 and s = 1); the
phase s_ij of the largest error over all samples of all examples becomes a new
interior knot, unless it is closer than ``min_gap`` to an existing knot, in
which case the largest error among the admissible phases is taken. The loop
stops when the largest error is below ``tol`` or ``max_knots`` interior knots
are placed. Every knot vector tried is checked first (a fast pivot test), the one
returned thoroughly (an eigenvalue test): if some example's samples do not determine its
fit on it (the examples are sampled too coarsely for the knots), the selection stops with
a ``ValueError`` naming the example (:mod:`synthesis.checks`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline

from synthesis._gram import StackedDesign
from synthesis.bspline import DEGREE, basis_count, clamped_knots, validate_knots
from synthesis.checks import check_examples, coarse_sampling_error, undetermined_fit
from synthesis.library import MovementLibrary

END_ORDERS = (0, 1, 2)
"""Derivative orders pinned at each end of an example fit (position, velocity, acceleration)."""


@dataclass(frozen=True)
class ExampleFits:
    """Constrained least-squares fits of every example on one knot vector.

    Attributes:
        knots: the knot vector used.
        coefficients: (K, N, D) spline coefficients of each example, on normalized time.
        max_errors: (K,) largest position error ||p_ij - S_i(s_ij)|| of each example.
        worst_phases: (K,) the phase s_ij where that error occurs.
        errors: K arrays (n_i,) of position errors at every sample.
    """

    knots: np.ndarray
    coefficients: np.ndarray
    max_errors: np.ndarray
    worst_phases: np.ndarray
    errors: list[np.ndarray]


class _StackedSamples:
    """All samples of some examples, stacked, with the per-example end conditions."""

    def __init__(self, library: MovementLibrary, examples: np.ndarray) -> None:
        self.library, self.examples = library, examples
        self.n_examples = len(examples)
        self.counts = np.array([len(library.trajectories[i]) for i in examples])
        self.owner = np.repeat(np.arange(self.n_examples), self.counts)
        self.phases = np.concatenate([library.phases(i) for i in examples])
        self.positions = np.concatenate([library.trajectories[i] for i in examples])
        self.end_values = np.stack([_end_conditions(library, i) for i in examples])
        self.splits = np.cumsum(self.counts)[:-1]
        self.starts = np.r_[0, self.splits]

    def set_knots(self, knots: np.ndarray) -> None:
        """Build the design rows and their partial normal equations for ``knots``."""
        self.knots = knots
        self.design = StackedDesign.build(self.phases, self.owner, self.n_examples, knots)
        self.segments = self.design.segment_sums(self.positions)

    def insert_knot(self, knot: float) -> None:
        """Insert one interior knot, re-evaluating only the rows whose basis changed."""
        interval = int(np.searchsorted(self.knots, knot, side="right")) - 1
        knots = np.insert(self.knots, interval + 1, knot)
        self.design, changed, part = self.design.after_insertion(knots, interval, self.phases)
        fresh = part.segment_sums(self.positions[changed])
        self.segments = self.segments.kept_after_insertion(interval).merged(fresh)
        self.knots = knots

    def check(self, gram: np.ndarray | None = None, thorough: bool = True) -> None:
        """Refuse the current knots if some example's samples do not determine its fit.

        Args:
            gram: the (K, N, N) Gram matrices of the current knots, if already assembled.
            thorough: the eigenvalue test, not only the fast pivot test (see
                :func:`synthesis.checks.undetermined_fit`).

        Raises:
            ValueError: naming the first such example (see :mod:`synthesis.checks`).
        """
        n_basis = basis_count(self.knots)
        n_end = len(END_ORDERS)
        if gram is None:
            gram, _ = self.segments.assemble(self.n_examples, n_basis)
        inner = np.arange(n_end, n_basis - n_end)
        found = undetermined_fit(gram[:, inner][:, :, inner], thorough)
        if found is not None:
            example, column = found
            example = int(self.examples[example])
            raise coarse_sampling_error(self.library, example, self.knots, n_end + column)

    def fit(self, thorough: bool = True) -> ExampleFits:
        """Fit every example on the current knots with pinned end conditions.

        Args:
            thorough: check the fits with the eigenvalue test, not only the pivot test.

        Raises:
            ValueError: if the knots have too few basis functions for the end conditions,
                or some example's samples do not determine its fit on them.
        """
        knots = self.knots
        n_basis = basis_count(knots)
        n_end = len(END_ORDERS)
        if n_basis < 2 * n_end:
            raise ValueError("the knot vector has too few basis functions for the end constraints")
        gram, rhs = self.segments.assemble(self.n_examples, n_basis)
        self.check(gram, thorough)
        # End coefficients follow from the end conditions alone (a clamped quintic's value and
        # first two derivatives at an end involve only the three outermost coefficients).
        ends = np.r_[np.arange(n_end), np.arange(n_basis - n_end, n_basis)]
        inner = np.arange(n_end, n_basis - n_end)
        basis = BSpline(knots, np.eye(n_basis), DEGREE)  # basis values = identity coefficients
        constraint = np.concatenate(
            [basis(np.array([end]), nu) for end in (0.0, 1.0) for nu in END_ORDERS]
        )[:, ends]
        coef = np.zeros((self.n_examples, n_basis, self.positions.shape[1]))
        coef[:, ends] = np.linalg.solve(constraint, self.end_values)
        if inner.size:
            reduced_rhs = rhs[:, inner] - gram[:, inner][:, :, ends] @ coef[:, ends]
            coef[:, inner] = np.linalg.solve(gram[:, inner][:, :, inner], reduced_rhs)
        errors = np.linalg.norm(self.positions - self.design.evaluate(coef), axis=1)
        pieces = np.split(errors, self.splits)
        worst = np.array([int(np.argmax(e)) for e in pieces])
        return ExampleFits(
            knots=knots,
            coefficients=coef,
            max_errors=errors[self.starts + worst],
            worst_phases=self.phases[self.starts + worst],
            errors=pieces,
        )


def _require_library(library: object) -> None:
    if not isinstance(library, MovementLibrary):
        raise TypeError(f"expected a MovementLibrary, got {type(library).__name__}")


def _end_conditions(library: MovementLibrary, i: int) -> np.ndarray:
    """(6, D) position, d/ds and d2/ds2 of example ``i`` at s = 0, then at s = 1."""
    t, p = library.times[i], library.trajectories[i]
    v = library.sample_velocities(i)
    a = _end_derivative(t, v)
    T = library.durations[i]
    return np.stack([p[0], T * v[0], T**2 * a[0], p[-1], T * v[-1], T**2 * a[1]])


def _end_derivative(t: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(2, D) time derivative of ``v`` at the first and last sample (quartic one-sided fit)."""
    width = min(5, len(t))
    out = []
    for idx in (np.arange(width), np.arange(len(t) - width, len(t))):
        end = idx[0] if idx[0] == 0 else idx[-1]
        coeffs = np.polynomial.polynomial.polyfit(t[idx] - t[end], v[idx], width - 1)
        out.append(coeffs[1] if width > 1 else np.zeros(v.shape[1]))
    return np.stack(out)


def fit_examples(library: MovementLibrary, knots: np.ndarray) -> ExampleFits:
    """Fit every example of ``library`` on ``knots`` with pinned end conditions.

    Raises:
        TypeError: if ``library`` is not a :class:`MovementLibrary`.
        ValueError: for invalid knots, or examples sampled too coarsely for them.
    """
    _require_library(library)
    samples = _StackedSamples(library, np.arange(library.n_examples))
    samples.set_knots(validate_knots(knots))
    return samples.fit()


def select_common_knots(
    library: MovementLibrary,
    tol: float = 2e-5,
    max_knots: int = 60,
    min_gap: float = 0.005,
) -> np.ndarray:
    """Common knot vector of a library (Section III-A, Eq. 3).

    Args:
        library: the example movements.
        tol: stop when every sample of every example is fitted within ``tol``
            (m in Cartesian space, rad in joint space).
        max_knots: at most this many interior knots.
        min_gap: a new knot must be at least this far (in s) from every existing knot,
            0 and 1 included.

    Returns:
        The clamped quintic knot vector on [0, 1].

    Raises:
        TypeError: if ``library`` is not a :class:`MovementLibrary`.
        ValueError: for invalid options, or when the knots that ``tol`` needs outgrow the
            examples' samples (some example's fit is no longer determined by them).
    """
    _require_library(library)
    if not tol > 0 or not min_gap > 0 or max_knots < 0:
        raise ValueError("tol and min_gap must be positive and max_knots non-negative")
    samples = _StackedSamples(library, np.arange(library.n_examples))
    samples.set_knots(clamped_knots())
    n_interior = 0
    while True:
        fits = samples.fit(thorough=False)
        knots = fits.knots
        if fits.max_errors.max() <= tol or n_interior >= max_knots:
            samples.check()
            return knots
        existing = np.unique(knots)
        right = np.clip(np.searchsorted(existing, samples.phases), 1, len(existing) - 1)
        gap = np.minimum(samples.phases - existing[right - 1], existing[right] - samples.phases)
        errors = np.concatenate(fits.errors)
        errors[gap < min_gap] = -1.0
        best = int(np.argmax(errors))
        if errors[best] <= tol:
            samples.check()
            return knots  # the remaining large errors sit too close to existing knots
        samples.insert_knot(float(samples.phases[best]))
        n_interior += 1


def check_sampling(library: MovementLibrary, knots: np.ndarray) -> None:
    """Refuse ``knots`` if some example's samples do not determine its fit on them.

    Raises:
        TypeError: if ``library`` is not a :class:`MovementLibrary`.
        ValueError: for invalid knots, or naming the first example sampled too coarsely
            for them (its samples, sample rate and the knot interval left without samples).
    """
    _require_library(library)
    samples = _StackedSamples(library, np.arange(library.n_examples))
    samples.set_knots(validate_knots(knots))
    samples.check()


def library_knots(
    library: MovementLibrary, knots: np.ndarray | None, knot_options: dict
) -> np.ndarray:
    """The knots a synthesizer fits ``library`` on, after checking the library is fit for
    synthesis: the one gate of every synthesizer's ``fit``.

    Args:
        library: the examples (checked by :func:`synthesis.checks.check_examples`).
        knots: a fixed knot vector (already validated; checked by :func:`check_sampling`),
            or None for the library's common knots (:func:`select_common_knots`).
        knot_options: keyword arguments of :func:`select_common_knots`.

    Raises:
        TypeError: if ``library`` is not a :class:`MovementLibrary`.
        ValueError: for fewer than two examples, duplicated goals, or examples sampled
            too coarsely for the knots.
    """
    check_examples(library)
    if knots is None:
        return select_common_knots(library, **knot_options)
    check_sampling(library, knots)
    return knots


__all__ = [
    "ExampleFits",
    "check_sampling",
    "fit_examples",
    "library_knots",
    "select_common_knots",
]
