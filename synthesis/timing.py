"""Re-timing: duration T and release phase s_r as functions of the goal (Eqs. 10-12).

Both are tensor-product cubic B-splines over the goals' domain, fitted by least
squares to the examples' (q_i, T_i) and (q_i, s_r,i) (Eq. 10), with a small
second-difference penalty on the coefficients (a P-spline) so that the fit
stays well-posed when the basis has more functions than there are examples.
The paper used one fixed, coarse basis for every library; here the knot
spacing follows the library's goal spacing (``density`` knot intervals per
example spacing), so the basis refines with the library (``knot_spacing``
gives the paper's fixed basis).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.interpolate import NdBSpline
from scipy.sparse.linalg import splu
from scipy.spatial import cKDTree

from synthesis.goals import GoalDomain, check_goals
from synthesis.validate import finite_array, require_fitted

SPLINE_DEGREE = 3
DENSE_LIMIT = 400
"""Largest basis (functions) solved densely; larger ones (the fine bases of many scattered
examples) are solved as sparse systems, by a sparse LU factorization."""


class TimingModel:
    """Duration T (s) and release phase s_r of a movement as smooth functions of its goal.

    Args:
        density: knot intervals per example spacing along each axis of the goal domain
            (the median nearest-neighbour distance of the example goals). The default 0.5
            is one knot interval per two example spacings: a least-squares fit rather than
            an interpolation.
        smoothing: weight of the second-difference penalty on the coefficients, relative
            to the data term (dimensionless).
        knot_spacing: if given, a fixed knot spacing (m) whatever the library, like the
            paper's one basis for every grid; overrides ``density``.

    Attributes set by :meth:`fit`: ``domain`` (the goals' :class:`GoalDomain`) and
    ``basis_shape`` (the number of cubic B-splines along each axis of the domain's span).
    """

    def __init__(
        self, density: float = 0.5, smoothing: float = 1e-6, knot_spacing: float | None = None
    ) -> None:
        if not density > 0 or not smoothing >= 0:
            raise ValueError("density must be positive and smoothing non-negative")
        if knot_spacing is not None and not knot_spacing > 0:
            raise ValueError("knot_spacing must be positive (m)")
        self.density = float(density)
        self.smoothing = float(smoothing)
        self.knot_spacing = knot_spacing
        self._spline: NdBSpline | None = None

    def fit(
        self,
        goals: np.ndarray,
        durations: np.ndarray,
        release_phases: np.ndarray,
        domain: GoalDomain | None = None,
    ) -> TimingModel:
        """Fit T(q) and s_r(q) to the examples' goals (K, m) (m), durations (K,) (s) and
        release phases (K,); return self.

        Args:
            goals: (K, m) the examples' goals (m).
            durations: (K,) their durations T_i (s).
            release_phases: (K,) their release phases s_r,i.
            domain: the goals' domain, if already built (a synthesizer shares its own).

        Raises:
            TypeError: if an argument is not an array of real numbers.
            ValueError: if an argument is not a finite array of its shape, the goals are all
                one point, too few or too special to determine the smoothing penalty's null
                space (functions linear along each axis of the goals' span: 2^r of them for an
                r-dimensional span, so e.g. 3 goals of a 2-D span are too few), or (without
                ``knot_spacing``) most goals are duplicates, so that their median spacing is
                zero.
        """
        self._spline = None
        goals = finite_array(goals, "goals", ("K", "m"))
        durations = finite_array(durations, "durations", (len(goals),))
        release_phases = finite_array(release_phases, "release_phases", (len(goals),))
        domain = domain or GoalDomain(goals)
        local = domain.to_local(goals)
        _require_multilinear_fit(local, domain)
        if self.knot_spacing is None:
            spacing = float(np.median(cKDTree(local).query(local, k=2)[0][:, 1])) / self.density
            if not spacing > 0:
                raise ValueError(
                    "the examples' goals are mostly duplicates: their median nearest-neighbour "
                    "spacing is 0 m; remove the duplicates or give knot_spacing (m)"
                )
        else:
            spacing = float(self.knot_spacing)
        knots = []
        for lo, hi in zip(domain.lower, domain.upper, strict=True):
            n_int = max(1, round((hi - lo) / spacing))
            inner = np.linspace(lo, hi, n_int + 1)
            knots.append(np.r_[[lo] * SPLINE_DEGREE, inner, [hi] * SPLINE_DEGREE])
        knots = tuple(knots)
        shape = tuple(len(t) - SPLINE_DEGREE - 1 for t in knots)
        design = NdBSpline.design_matrix(local, knots, SPLINE_DEGREE)
        # scipy sizes the matrix by the last basis function the goals touch; give its width.
        design = sp.csr_array(
            (design.data, design.indices, design.indptr), shape=(len(local), int(np.prod(shape)))
        )
        penalty = _second_difference_penalty(knots)
        targets = np.column_stack([durations, release_phases])
        try:
            if design.shape[1] <= DENSE_LIMIT:
                gram = (design.T @ design).toarray()
                scale = np.trace(gram) / gram.shape[0]
                lhs = gram + self.smoothing * scale * (penalty.T @ penalty).toarray()
                coef = np.linalg.solve(lhs, design.T @ targets)
            else:
                gram = sp.csc_array(design.T @ design)
                scale = gram.diagonal().sum() / gram.shape[0]
                lhs = sp.csc_array(gram + self.smoothing * scale * (penalty.T @ penalty))
                coef = splu(lhs).solve(np.asarray(design.T @ targets))
        except (np.linalg.LinAlgError, RuntimeError):  # splu: RuntimeError if singular
            raise ValueError("the timing model's least-squares system is singular") from None
        self.domain = domain
        self._spline = NdBSpline(knots, coef.reshape(*shape, 2), SPLINE_DEGREE, extrapolate=True)
        self.basis_shape = shape
        return self

    def predict(self, goals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Durations T (s) and release phases s_r at goals (Q, m) (m); each (Q,).

        Raises:
            NotFittedError: (a RuntimeError) before :meth:`fit`.
            TypeError: if the goals are not real numbers.
            ValueError: if the goals are not a finite (m,) or (Q, m) array, or lie outside
                the convex hull of the examples' goals (the model does not extrapolate).
        """
        self._require_fitted("predict")
        q, _ = check_goals(goals, self.domain.origin.shape[0])
        local = self.domain.to_local(q)
        self.domain.require_inside(q, local)
        return self._predict_local(local)

    def predict_local(self, local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Like :meth:`predict` for goals already in the domain's span coordinates (Q, r) (m).

        Raises:
            NotFittedError: (a RuntimeError) before :meth:`fit`.
            TypeError: if ``local`` is not real numbers.
            ValueError: if ``local`` is not a finite (Q, r) array, or a point lies outside
                the convex hull of the examples' goals.
        """
        self._require_fitted("predict_local")
        local = finite_array(local, "local", ("Q", self.domain.rank))
        self.domain.require_inside_local(local)
        return self._predict_local(local)

    def _predict_local(self, local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        values = self._spline(local)
        return values[:, 0], values[:, 1]

    def _require_fitted(self, method: str) -> None:
        how = "fit it on the examples' timing (fit(goals, durations, release_phases))"
        require_fitted(self._spline is not None, self, how, method)


def check_synthesized_timing(durations: np.ndarray, phases: np.ndarray, goals: np.ndarray) -> None:
    """Refuse synthesized durations T (Q,) (s) or release phases s_r (Q,) at goals (Q, m) (m)
    that no movement can have (T <= 0, s_r outside (0, 1)), naming the first such goal.

    Raises:
        ValueError: naming the goal and the synthesized values (never reported as if the
            caller had given them).
    """
    bad = ~(durations > 0) | ~((phases > 0) & (phases < 1))
    if np.any(bad):
        i = int(np.argmax(bad))
        raise ValueError(
            f"the timing synthesized for goal {np.asarray(goals)[i].tolist()} (m) is "
            f"T = {float(durations[i]):.6g} s, s_r = {float(phases[i]):.6g}: a movement needs "
            f"T > 0 and s_r in (0, 1); the examples' timing does not determine it there (add "
            f"examples near this goal)"
        )


def _require_multilinear_fit(local: np.ndarray, domain: GoalDomain) -> None:
    """Refuse goals (span coordinates (K, r)) on which some function linear along each axis
    (1, u, v, u v, ... : what the second-difference penalty leaves free) vanishes."""
    unit = (local - domain.lower) / np.maximum(domain.upper - domain.lower, 1e-300) * 2.0 - 1.0
    rank = unit.shape[1]
    columns = [
        np.prod(unit[:, [a for a in range(rank) if m >> a & 1]], axis=1) for m in range(2**rank)
    ]
    found = np.linalg.matrix_rank(np.column_stack(columns), tol=1e-9 * len(local))
    if found < 2**rank:
        raise ValueError(
            f"the timing model needs goals that determine a function linear along each of the "
            f"{rank} axes of their span (at least {2**rank} goals, not all on one such "
            f"function's zero set); the {len(local)} examples' goals determine {found} of its "
            f"{2**rank} coefficients: add examples"
        )


def _second_difference_penalty(knots: tuple[np.ndarray, ...]) -> sp.csr_array:
    """Second divided differences of the coefficients along each axis of the coefficient grid.

    The differences are taken over the Greville abscissae, where the coefficients of a linear
    function equal its values, so the penalty vanishes on linear functions exactly (plain
    differences would not, because clamped knots are not uniform at the ends).
    """
    shape = tuple(len(t) - SPLINE_DEGREE - 1 for t in knots)
    blocks = []
    for axis, t in enumerate(knots):
        n = shape[axis]
        if n < 3:
            continue
        g = np.array([t[j + 1 : j + SPLINE_DEGREE + 1].mean() for j in range(n)])
        left, right = 1.0 / np.diff(g)[:-1], 1.0 / np.diff(g)[1:]
        span = 2.0 / (g[2:] - g[:-2])
        diff = sp.diags(
            [span * left, -span * (left + right), span * right], [0, 1, 2], shape=(n - 2, n)
        )
        factors = [sp.identity(m) for m in shape]
        factors[axis] = diff
        op = factors[0]
        for f in factors[1:]:
            op = sp.kron(op, f)
        blocks.append(op)
    if not blocks:
        return sp.csr_array((0, int(np.prod(shape))))
    return sp.csr_array(sp.vstack(blocks))
