"""Synthesis by locally weighted regression (the paper's Eqs. 6-9), batched.

For a goal q, Eq. 6 is one weighted least-squares problem over all samples of
all examples. Its normal equations are ``(sum_i w_i G_i) b = sum_i w_i h_i`` with
per-example Gram matrices ``G_i = A_i^T A_i`` and right-hand sides ``h_i = A_i^T P_i``
precomputed at ``fit`` -- this is Eq. 6 exactly, not an approximation. The Gram
matrices are banded (B-splines have local support), so each goal costs one
banded Cholesky solve. ``synthesize_batch`` solves many goals at once, with compiled
kernels when numba is installed, else with numpy (:mod:`synthesis.engine`).

``local="constant"`` is the paper's method. ``local="linear"`` is classic locally
weighted (linear) regression in the goal (Atkeson, Moore and Schaal 1997, the
paper's ref. [2]): the coefficients are modelled as ``b(q') = b0 + B1 (q' - q)``
around the query and ``b0`` is returned; it removes the first-order bias of the
kernel average at the edges of the library.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from types import ModuleType

import numpy as np
from scipy.spatial.distance import cdist

from synthesis._banded import (
    dense_to_lower_band,
    not_positive_definite,
    solve_banded_spd,
    solveh_banded_batch,
)
from synthesis._gram import StackedDesign
from synthesis._store import ExampleStore
from synthesis.bspline import DEGREE, SplineMovement, basis_count, design_matrix, validate_knots
from synthesis.engine import compiled_kernels
from synthesis.examples import SplineExamples
from synthesis.goals import check_goals
from synthesis.kernel import RADIUS_RULES, check_radius_rule, kernel_radii, tricube
from synthesis.knots import library_knots
from synthesis.library import MovementLibrary
from synthesis.timing import TimingModel, check_synthesized_timing
from synthesis.validate import finite_array, require_fitted

__all__ = [
    "LOCAL_MODELS",
    "RADIUS_RULES",
    "LWRSynthesizer",
    "SynthesisBatch",
    "kernel_radii",
    "release_states",
    "tricube",
]

LOCAL_MODELS = ("constant", "linear")
_EMPTY_SUPPORT = "no example carries weight at some goal (kernel support is empty)"


@dataclass(frozen=True)
class SynthesisBatch:
    """Movements synthesized for Q goals at once.

    Attributes:
        knots: the common knot vector on [0, 1].
        coefficients: (Q, N, D) spline coefficients on normalized time.
        durations: (Q,) durations T (s).
        release_phases: (Q,) release phases s_r in (0, 1).
    """

    knots: np.ndarray
    coefficients: np.ndarray
    durations: np.ndarray
    release_phases: np.ndarray

    def __len__(self) -> int:
        return len(self.durations)

    def movement(self, index: int) -> SplineMovement:
        """The ``index``-th movement as a :class:`SplineMovement`."""
        return SplineMovement.from_checked(
            self.knots,
            self.coefficients[index],
            float(self.durations[index]),
            float(self.release_phases[index]),
        )

    def release_states(self) -> tuple[np.ndarray, np.ndarray]:
        """Positions (Q, D) and velocities (Q, D, per second) at each release instant."""
        return release_states(self.knots, self.coefficients, self.durations, self.release_phases)


def release_states(
    knots: np.ndarray, coefficients: np.ndarray, durations: np.ndarray, phases: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities of Q movements at their own phases.

    Args:
        knots: the clamped quintic knot vector on [0, 1] of all Q movements.
        coefficients: (Q, N, D) spline coefficients on normalized time.
        durations: (Q,) durations T (s).
        phases: (Q,) phases s in [0, 1] (e.g. the release phases).

    Returns:
        Positions (Q, D) and velocities (Q, D), per second, at t = s T.
    """
    knots = validate_knots(knots)
    coefficients = finite_array(coefficients, "coefficients", ("Q", basis_count(knots), "D"))
    durations = finite_array(durations, "durations", (len(coefficients),))
    phases = finite_array(phases, "phases", (len(coefficients),))
    out = []
    for nu in (0, 1):
        basis = design_matrix(phases, knots, nu).tocoo()
        values = np.zeros((len(phases), coefficients.shape[2]))
        np.add.at(values, basis.row, basis.data[:, None] * coefficients[basis.row, basis.col])
        out.append(values / durations[:, None] ** nu)
    return out[0], out[1]


class LWRSynthesizer(ExampleStore):
    """Goal-directed movement synthesis by locally weighted regression.

    Args:
        local: ``"constant"`` (the paper's Eq. 6) or ``"linear"`` (locally linear LWR).
        velocities: also fit the examples' velocities (the paper's Table I); otherwise
            positions only (Table II).
        kernel_scale: the factor of the kernel radius (Eq. 8's; the paper's 2).
        knots: a fixed clamped quintic knot vector on [0, 1]; ``None`` selects common
            knots from the library at ``fit`` (Section III-A).
        velocity_weight: weight of the phase-velocity residuals ``dS/ds - T_i v_ij``
            (m per unit phase) against the position residuals (dimensionless).
        timing: the re-timing model; ``None`` uses :class:`TimingModel` with its defaults.
        knot_options: keyword arguments of :func:`synthesis.knots.select_common_knots`.
        radius_rule: ``"nearest"``, Eq. 8 (each example's radius is ``kernel_scale`` times
            the distance to its nearest other example: the paper's rule, for grids), or
            ``"knn"`` for scattered examples (the radius at a goal is ``kernel_scale`` times
            the distance from the goal to its ``radius_neighbours``-th nearest example:
            with ``kernel_scale`` > 1 no goal is left without weighted examples; see
            :mod:`synthesis.kernel`).
        radius_neighbours: k of the ``"knn"`` rule.
        spline_rate: a spline example (:class:`synthesis.examples.SplineExamples`, given to
            :meth:`fit` or :meth:`extend`) weighs like a recording of its movement at this
            rate (Hz).

    Attributes set by :meth:`fit`: ``knots`` (the common knot vector), ``goal_dim`` (the
    goals' dimension m), ``n_dof`` (the trajectories' dimension D), ``goals`` (K, m) (the
    examples' goals, m), ``radii`` (K,) (the kernel radii a_i of Eq. 8, m; ``None`` for the
    ``"knn"`` rule) and ``domain`` (the goals' :class:`synthesis.goals.GoalDomain`).
    """

    def __init__(
        self,
        local: str = "constant",
        velocities: bool = True,
        kernel_scale: float = 2.0,
        knots: np.ndarray | None = None,
        velocity_weight: float = 1e-2,
        timing: TimingModel | None = None,
        knot_options: dict | None = None,
        radius_rule: str = "nearest",
        radius_neighbours: int = 6,
        spline_rate: float = 500.0,
    ) -> None:
        if local not in LOCAL_MODELS:
            raise ValueError(f"local must be one of {LOCAL_MODELS}, got {local!r}")
        if not kernel_scale > 0 or not velocity_weight >= 0:
            raise ValueError("kernel_scale must be positive and velocity_weight non-negative")
        check_radius_rule(radius_rule, radius_neighbours)
        if not spline_rate > 0:
            raise ValueError(f"spline_rate must be positive (Hz), got {spline_rate}")
        self.radius_rule = radius_rule
        self.radius_neighbours = int(radius_neighbours)
        self.spline_rate = float(spline_rate)
        self.local = local
        self.velocities = bool(velocities)
        self.kernel_scale = float(kernel_scale)
        self.velocity_weight = float(velocity_weight)
        self._given_knots = None if knots is None else validate_knots(knots)
        self.timing = timing or TimingModel()
        self.knot_options = dict(knot_options or {})
        self.knots: np.ndarray | None = self._given_knots
        self._fitted = False

    # ------------------------------------------------------------------ fit
    def fit(self, library: MovementLibrary | SplineExamples) -> LWRSynthesizer:
        """Precompute every example's normal equations on the common knots; return self.

        ``library`` is sampled examples (a :class:`MovementLibrary`, fitted on the knots by
        least squares) or spline examples (:class:`synthesis.examples.SplineExamples`, taken
        exactly, on their own knots, which must equal the given ``knots`` if any).

        Raises:
            TypeError: if ``library`` is neither.
            ValueError: for a degenerate set of examples (fewer than two, two with the same
                goal, or sampled too coarsely for the knots: see :mod:`synthesis.checks`), or
                spline examples on other knots than the given ones.
        """
        self._fitted = False
        if isinstance(library, SplineExamples):
            if self._given_knots is not None and not np.array_equal(
                library.knots, self._given_knots
            ):
                raise ValueError("the spline examples are on other knots than the synthesizer's")
            self.knots = library.knots
            band, rhs = self._spline_equations(library)
            self._install(library.goals, band, rhs, library.durations, library.release_phases)
            return self
        knots = self.knots = library_knots(library, self._given_knots, self.knot_options)
        self._radii(library.goals)  # refuse a bad library before the normal equations
        counts = [len(p) for p in library.trajectories]
        owner = np.repeat(np.arange(library.n_examples), counts)
        phases = np.concatenate([library.phases(i) for i in range(library.n_examples)])
        design = StackedDesign.build(phases, owner, library.n_examples, knots)
        gram, rhs = design.normal_equations(np.concatenate(library.trajectories))
        if self.velocities:
            # Velocities in normalized time: dS/ds = T_i v_ij.
            phase_velocities = np.concatenate(
                [
                    library.durations[i] * library.sample_velocities(i)
                    for i in range(library.n_examples)
                ]
            )
            derivative = StackedDesign.build(phases, owner, library.n_examples, knots, 1)
            gram_v, rhs_v = derivative.normal_equations(phase_velocities)
            gram += self.velocity_weight * gram_v
            rhs += self.velocity_weight * rhs_v
        band = dense_to_lower_band(gram, DEGREE)  # (K, W, N)
        self._install(library.goals, band, rhs, library.durations, library.release_phases)
        return self

    # ------------------------------------------------------------ weights
    def weights(self, goal: np.ndarray) -> np.ndarray:
        """Kernel weights w_i(q) (Eqs. 7-9): goal (m,) -> (K,), goals (Q, m) -> (Q, K).

        Raises:
            NotFittedError: (a RuntimeError) before :meth:`fit`.
            ValueError: if the goals have the wrong shape or are not finite.
        """
        self._require_fitted("weights")
        q, single = check_goals(goal, self.goal_dim)
        w = self._weights(q)
        return w[0] if single else w

    def _weights(self, q: np.ndarray) -> np.ndarray:
        if self.radii is None:
            return tricube(cdist(q, self.goals) / self._query_radii(q)[:, None])
        return tricube(cdist(q, self.goals) / self.radii)

    # --------------------------------------------------------- synthesis
    def synthesize(self, goal: np.ndarray) -> SplineMovement:
        """The movement for one goal (m,) (m): Eq. 6 solved, re-timed by the timing model
        (Eq. 12).

        Raises:
            NotFittedError: (a RuntimeError) before :meth:`fit`.
            ValueError: if the goal has the wrong shape, is not finite, or lies outside the
                convex hull of the library's goals, or the timing synthesized there is not a
                movement's (:func:`synthesis.timing.check_synthesized_timing`).
        """
        self._require_fitted("synthesize")
        q = finite_array(goal, "goal", (self.goal_dim,))[None, :]
        local = self._checked_local(q)
        band, rhs = self._normal_equations(q, local)
        coef = solve_banded_spd(band[0], rhs[0])
        duration, phase = self.timing.predict_local(local)
        check_synthesized_timing(duration, phase, q)
        return SplineMovement.from_checked(
            self.knots, self._extract(coef), float(duration[0]), float(phase[0])
        )

    def synthesize_batch(
        self, goals: np.ndarray, chunk: int = 2048, engine: str = "auto"
    ) -> SynthesisBatch:
        """Movements for goals (Q, m) at once; see :meth:`synthesize`.

        Args:
            goals: (Q, m) goals (m).
            chunk: goals whose normal equations are assembled together (numpy code).
            engine: "auto" (the compiled kernels if numba is installed), "numba" or
                "numpy"; they give the same movements to rounding.

        Raises:
            NotFittedError: (a RuntimeError) before :meth:`fit`.
            ValueError: as :meth:`synthesize`, or for an unknown engine.
            ImportError: for engine "numba" when numba is not installed.
        """
        self._require_fitted("synthesize_batch")
        q, _ = check_goals(goals, self.goal_dim)
        local = self._checked_local(q)
        kernels = compiled_kernels(engine)
        if kernels is None:
            coef = self._solve_in_chunks(q, local, chunk)
        else:
            coef = self._solve_compiled(kernels, q, local)
        durations, phases = self.timing.predict_local(local)
        check_synthesized_timing(durations, phases, q)
        return SynthesisBatch(self.knots, self._extract(coef), durations, phases)

    # ----------------------------------------------------------- internals
    def _require_fitted(self, method: str) -> None:
        how = "fit the synthesizer on a MovementLibrary (fit(library))"
        require_fitted(self._fitted, self, how, method)

    @property
    def _width(self) -> int:
        """Unknowns per basis function: 1 (constant) or r + 1 (linear)."""
        return 1 if self.local == "constant" else self.domain.rank + 1

    def _checked_local(self, q: np.ndarray) -> np.ndarray:
        """Span coordinates of goals q (Q, m), after checking they lie in the library's hull."""
        local = self.domain.to_local(q)
        self.domain.require_inside(q, local)
        return local

    def _solve_in_chunks(self, q: np.ndarray, local: np.ndarray, chunk: int) -> np.ndarray:
        """Solutions (Q, N', D) of the normal equations by numpy, ``chunk`` goals at a time,
        two chunks at once (numpy releases the GIL in its loops)."""
        coef = np.empty((len(q), basis_count(self.knots) * self._width, self.n_dof))

        def solve(start: int) -> None:
            part = slice(start, start + chunk)
            band, rhs = self._normal_equations(q[part], local[part])
            coef[part] = solveh_banded_batch(band, rhs, chunk=chunk)

        starts = range(0, len(q), chunk)
        if len(starts) > 1:
            with ThreadPoolExecutor(max_workers=2) as pool:
                list(pool.map(solve, starts))
        else:
            for start in starts:
                solve(start)
        return coef

    def _solve_compiled(self, kernels: ModuleType, q: np.ndarray, local: np.ndarray) -> np.ndarray:
        """Solutions (Q, N', D) of the normal equations at goals q by the fused compiled kernel."""
        big_n = basis_count(self.knots) * self._width
        out = np.empty((len(q), big_n * self.n_dof))
        status = np.zeros(len(q), np.int8)
        goals = np.ascontiguousarray(q, dtype=float)
        local = np.ascontiguousarray(local, dtype=float)
        query_radii = np.zeros(0) if self.radii is not None else self._query_radii(goals)

        def work(start: int, stop: int) -> None:
            kernels.lwr_batch(
                goals[start:stop],
                local[start:stop],
                self.goals,
                self.example_local,
                self._by_first,
                self._first_sorted,
                np.zeros(0) if self.radii is None else self.radii,
                query_radii[start:stop],
                self._gram_columns,
                self._rhs,
                basis_count(self.knots),
                self.local == "linear",
                out[start:stop],
                status[start:stop],
            )

        kernels.run_in_slices(work, len(q))
        if np.any(status == kernels.EMPTY_SUPPORT):
            raise ValueError(_EMPTY_SUPPORT)
        bad = int(np.count_nonzero(status == kernels.NOT_POSITIVE_DEFINITE))
        if bad:
            raise not_positive_definite(bad, len(q))
        return out.reshape(len(q), big_n, self.n_dof)

    def _normal_equations(self, q: np.ndarray, local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Banded matrices (Q, U+1, N') and right-hand sides (Q, N', D) of Eq. 6 at goals q."""
        w = self._weights(q)  # (Q, K)
        if not np.all(w.max(axis=1) > 0):
            raise ValueError(_EMPTY_SUPPORT)
        n_basis = basis_count(self.knots)
        if self.local == "constant":
            band = (w @ self._grams).reshape(len(q), DEGREE + 1, n_basis)
            rhs = (w @ self._rhs).reshape(len(q), n_basis, self.n_dof)
            return band, rhs
        return self._linear_normal_equations(local, w, n_basis)

    def _linear_normal_equations(
        self, local: np.ndarray, w: np.ndarray, n_basis: int
    ) -> tuple[np.ndarray, np.ndarray]:
        # Regressors z_i = [1, q_i - q] in the span's coordinates; unknowns interleaved as
        # x[k * (r+1) + l] so that sum_i w_i (G_i kron z_i z_i^T) stays banded.
        offsets = self.example_local[None, :, :] - local[:, None, :]
        z = np.concatenate([np.ones((*offsets.shape[:2], 1)), offsets], axis=2)  # (Q, K, r+1)
        width = z.shape[2]
        too_few = np.count_nonzero(w > 0, axis=1) < width  # fewer examples than regressors
        if np.any(too_few):
            raise not_positive_definite(int(np.count_nonzero(too_few)), len(local))
        n_q = len(local)
        big_n = n_basis * width
        band = np.zeros((n_q, (DEGREE + 1) * width, big_n))
        rhs = np.zeros((n_q, n_basis, width, self.n_dof))
        for l in range(width):
            wl = w * z[:, :, l]
            rhs[:, :, l] = (wl @ self._rhs).reshape(n_q, n_basis, self.n_dof)
            for lp in range(width):
                moments = ((wl * z[:, :, lp]) @ self._grams).reshape(n_q, DEGREE + 1, n_basis)
                # Entry (k + d, k) of G with l (row) and lp (column):
                # big row (k+d)*width + l, big column k*width + lp.
                for d in range(DEGREE + 1):
                    big_d = d * width + l - lp
                    if big_d < 0:
                        continue
                    cols = np.arange(n_basis - d) * width + lp
                    band[:, big_d, cols] = moments[:, d, : n_basis - d]
        return band, rhs.reshape(n_q, big_n, self.n_dof)

    def _extract(self, coef: np.ndarray) -> np.ndarray:
        """The coefficients b(q) (…, N, D) from the solution of the normal equations."""
        return coef if self._width == 1 else coef[..., :: self._width, :]
