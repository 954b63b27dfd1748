"""The baselines the paper argues against: coefficient interpolation (Eq. 5), nearest example.

Both first fit every example on the library's common knots (Section III-A) and then
work with those per-example coefficients b^(i), durations T_i and release phases
s_r,i: :class:`CoefficientInterpolator` interpolates them over the goals
(piecewise bilinear on a grid library, a thin-plate RBF for scattered goals);
:class:`NearestExample` returns the nearest example's fit unchanged. They share
the synthesizers' interface: ``fit(library)``, ``synthesize(goal)``,
``synthesize_batch(goals)``.
"""

from __future__ import annotations

from typing import Self

import numpy as np
from scipy.interpolate import RBFInterpolator, RegularGridInterpolator
from scipy.spatial import cKDTree

from synthesis import MovementLibrary, NotFittedError, SplineMovement
from synthesis.bspline import validate_knots
from synthesis.goals import GoalDomain, check_goals
from synthesis.knots import fit_examples, library_knots
from synthesis.lwr import SynthesisBatch
from synthesis.timing import check_synthesized_timing


class _ExampleFitSynthesizer:
    """Shared machinery: common knots, per-example fits, goal checks."""

    def __init__(self, knots: np.ndarray | None = None, knot_options: dict | None = None) -> None:
        self._given_knots = None if knots is None else validate_knots(knots)
        self.knot_options = dict(knot_options or {})
        self.knots = self._given_knots
        self._shape: tuple[int, int] | None = None

    def fit(self, library: MovementLibrary) -> Self:
        """Fit every example on the common knots and build the interpolant; return self.

        Raises:
            TypeError: if ``library`` is not a :class:`MovementLibrary`.
            ValueError: for a degenerate set of examples (fewer than two, two with the same
                goal, goals nearly collinear or coplanar, or sampled too coarsely for the
                knots: see :mod:`synthesis.checks`).
        """
        self._shape = None
        knots = self.knots = library_knots(library, self._given_knots, self.knot_options)
        self.goal_dim = library.goal_dim
        self.domain = GoalDomain(library.goals)
        fits = fit_examples(library, knots)
        n_examples, n_basis, n_dof = fits.coefficients.shape
        # One row per example: the coefficients, then T, then s_r.
        values = np.column_stack(
            [fits.coefficients.reshape(n_examples, -1), library.durations, library.release_phases]
        )
        self._build(library.goals, values)
        self._shape = (n_basis, n_dof)
        return self

    def synthesize(self, goal: np.ndarray) -> SplineMovement:
        """The movement for one goal (m,) (m).

        Raises:
            NotFittedError: (a RuntimeError) before :meth:`fit`.
            ValueError: if the goal is not a finite (m,) array or lies outside the library's
                hull, or the timing interpolated there is not a movement's (T <= 0, s_r
                outside (0, 1)).
        """
        self._require_fitted("synthesize")
        q, single = check_goals(goal, self.goal_dim)
        if not single:
            raise ValueError(f"synthesize takes one goal of shape ({self.goal_dim},)")
        return self.synthesize_batch(q).movement(0)

    def synthesize_batch(self, goals: np.ndarray) -> SynthesisBatch:
        """Movements for goals (Q, m) (m) at once; raises as :meth:`synthesize`."""
        self._require_fitted("synthesize_batch")
        q, _ = check_goals(goals, self.goal_dim)
        self.domain.require_inside(q)
        values = self._evaluate(q)
        coef = values[:, :-2].reshape(len(q), *self._shape)
        check_synthesized_timing(values[:, -2], values[:, -1], q)
        return SynthesisBatch(self.knots, coef, values[:, -2], values[:, -1])

    def _require_fitted(self, method: str) -> None:
        if self._shape is None:
            raise NotFittedError(
                f"{type(self).__name__} is not fitted: fit the synthesizer on a "
                f"MovementLibrary (fit(library)) before {method}"
            )

    def _build(self, goals: np.ndarray, values: np.ndarray) -> None:
        raise NotImplementedError

    def _evaluate(self, goals: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class CoefficientInterpolator(_ExampleFitSynthesizer):
    """Eq. 5: interpolate the examples' own spline coefficients and timing over the goals.

    On a grid library (the goals are a full Cartesian product of coordinate values) the
    interpolation is piecewise (bi)linear; otherwise it is a thin-plate-spline RBF with a
    linear polynomial term, in the coordinates of the goals' affine span.

    Args:
        knots: a fixed knot vector; ``None`` selects common knots from the library.
        knot_options: keyword arguments of :func:`synthesis.knots.select_common_knots`.
    """

    def _build(self, goals: np.ndarray, values: np.ndarray) -> None:
        axes = [np.unique(goals[:, d]) for d in range(goals.shape[1])]
        varying = [d for d, axis in enumerate(axes) if len(axis) > 1]
        self._grid_dims = varying
        if np.prod([len(axes[d]) for d in varying]) == len(goals):
            shape = [len(axes[d]) for d in varying]
            grid = np.zeros((*shape, values.shape[1]))
            index = tuple(np.searchsorted(axes[d], goals[:, d]) for d in varying)
            grid[index] = values
            self.kind = "grid"
            self._interp = RegularGridInterpolator(
                [axes[d] for d in varying], grid, bounds_error=False, fill_value=None
            )
        else:
            self.kind = "rbf"
            self._interp = RBFInterpolator(
                self.domain.to_local(goals), values, kernel="thin_plate_spline", degree=1
            )

    def _evaluate(self, goals: np.ndarray) -> np.ndarray:
        if self.kind == "grid":
            return self._interp(goals[:, self._grid_dims])
        return self._interp(self.domain.to_local(goals))


class NearestExample(_ExampleFitSynthesizer):
    """The nearest example's own fit and timing, unchanged (the zero-effort baseline).

    Args:
        knots: a fixed knot vector; ``None`` selects common knots from the library.
        knot_options: keyword arguments of :func:`synthesis.knots.select_common_knots`.
    """

    def _build(self, goals: np.ndarray, values: np.ndarray) -> None:
        self._tree = cKDTree(goals)
        self._values = values

    def _evaluate(self, goals: np.ndarray) -> np.ndarray:
        _, index = self._tree.query(goals)
        return self._values[index]
