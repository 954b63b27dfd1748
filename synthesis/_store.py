"""The examples a locally weighted regression holds once fitted, and how they grow.

:class:`ExampleStore` is the part of :class:`synthesis.lwr.LWRSynthesizer` that keeps the
fitted examples: their goals, per-example normal equations (banded Gram matrices and
right-hand sides), durations and release phases, and what depends on the goals alone
(the goal domain, the kernel radii or the neighbour tree of the ``"knn"`` rule, the
timing model). :meth:`ExampleStore.extend` adds spline examples without refitting the
ones already held.
"""

from __future__ import annotations

from typing import Self

import numpy as np
from scipy.spatial import cKDTree

from synthesis._banded import dense_to_lower_band
from synthesis.bspline import DEGREE, basis_count
from synthesis.examples import SplineExamples, spline_normal_equations
from synthesis.goals import GoalDomain
from synthesis.kernel import kernel_radii, knn_radii


class ExampleStore:
    """The fitted examples of an LWR synthesizer (a base class of it, not used alone).

    It reads the synthesizer's options ``kernel_scale``, ``radius_rule``,
    ``radius_neighbours``, ``velocities``, ``velocity_weight``, ``spline_rate`` and
    ``timing``, and sets ``goal_dim``, ``n_dof``, ``domain``, ``example_local``,
    ``radii``, ``goals`` and the private arrays of the solvers.
    """

    def extend(self, examples: SplineExamples) -> Self:
        """Add spline examples on the synthesizer's knots to the fitted ones; return self.

        Only the new examples' normal equations are computed (exactly, see
        :func:`synthesis.examples.spline_normal_equations`); the kernel radii, the goal
        domain and the timing model are refitted on all examples (cheap: they depend on
        the goals, durations and release phases alone).

        Raises:
            NotFittedError: (a RuntimeError) before :meth:`fit`.
            TypeError: if ``examples`` is not :class:`synthesis.examples.SplineExamples`.
            ValueError: if they are on other knots, of another goal or trajectory dimension.
        """
        self._require_fitted("extend")
        if not isinstance(examples, SplineExamples):
            raise TypeError(f"extend expects SplineExamples, got {type(examples).__name__}")
        if not np.array_equal(examples.knots, self.knots):
            raise ValueError("the spline examples are on other knots than the synthesizer's")
        if examples.goal_dim != self.goal_dim or examples.n_dof != self.n_dof:
            raise ValueError(
                f"the examples have goals of dimension {examples.goal_dim} and D="
                f"{examples.n_dof}; the synthesizer has {self.goal_dim} and D={self.n_dof}"
            )
        band, rhs = self._spline_equations(examples)
        n_old, n_basis = len(self.goals), basis_count(self.knots)
        self._fitted = False
        self._install(
            np.concatenate([self.goals, examples.goals]),
            np.concatenate([self._grams.reshape(n_old, DEGREE + 1, n_basis), band]),
            np.concatenate([self._rhs.reshape(n_old, n_basis, self.n_dof), rhs]),
            np.concatenate([self._durations, examples.durations]),
            np.concatenate([self._release_phases, examples.release_phases]),
        )
        return self

    def _spline_equations(self, examples: SplineExamples) -> tuple[np.ndarray, np.ndarray]:
        """Banded Gram matrices (K, W, N) and right-hand sides (K, N, D) of spline examples."""
        gram, rhs = spline_normal_equations(
            examples.knots,
            examples.coefficients,
            examples.durations,
            self.spline_rate,
            self.velocity_weight if self.velocities else None,
        )
        return dense_to_lower_band(gram, DEGREE), rhs

    def _radii(self, goals: np.ndarray) -> np.ndarray | None:
        """Eq. 8's kernel radii (K,) (m) of goals (K, m); None for the "knn" rule."""
        if self.radius_rule == "nearest":
            return kernel_radii(goals, self.kernel_scale)
        if len(goals) < 2:
            raise ValueError("LWR needs at least two examples")
        return None

    def _install(
        self,
        goals: np.ndarray,
        band: np.ndarray,
        rhs: np.ndarray,
        durations: np.ndarray,
        release_phases: np.ndarray,
    ) -> None:
        """Take the examples' goals (K, m), banded Gram matrices (K, W, N), right-hand sides
        (K, N, D) and timing (K,), (K,): kernel radii, goal domain, timing model."""
        n_examples = len(goals)
        self.goal_dim = goals.shape[1]
        self.n_dof = rhs.shape[2]
        self.domain = GoalDomain(goals)
        self.example_local = self.domain.to_local(goals)  # (K, r)
        self.radii = self._radii(goals)
        self.goals = np.ascontiguousarray(goals, dtype=float)
        self._tree = cKDTree(self.goals) if self.radii is None else None
        self._grams = band.reshape(n_examples, -1)
        self._gram_columns = np.ascontiguousarray(band.transpose(0, 2, 1)).reshape(
            n_examples, -1
        )  # (K, N*W), the compiled kernels' storage
        self._rhs = np.ascontiguousarray(rhs.reshape(n_examples, -1))
        self._durations = np.array(durations, dtype=float)
        self._release_phases = np.array(release_phases, dtype=float)
        self._by_first = np.argsort(self.goals[:, 0], kind="stable")
        self._first_sorted = np.ascontiguousarray(self.goals[self._by_first, 0])
        self.timing.fit(goals, durations, release_phases, self.domain)
        self._fitted = True

    def _query_radii(self, q: np.ndarray) -> np.ndarray:
        """The "knn" rule's kernel radii (Q,) (m) at goals q (Q, m)."""
        return knn_radii(self._tree, q, self.kernel_scale, self.radius_neighbours)
