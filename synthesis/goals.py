"""The domain of the library's goals: its affine span, its hull, and the check of goals.

Goals may span fewer dimensions than they have coordinates (the paper's robot
experiment has its 5 examples on one line of the 2-D plane), so the domain
works in the coordinates of the goals' affine span.

The span is read from the singular values of the centred goals (m), relative to the
largest (:func:`goal_span`): a direction whose singular value is below
:data:`SPAN_TOLERANCE` of the largest is absent (the goals lie exactly in a line or a
plane, to rounding: one coordinate constant, e.g.); one between that and
:data:`SPAN_CONDITION` is refused. Such a set is a line or a plane with a sliver of
noise across it (a row of goals with 1e-8 m of noise on z); in its span's coordinates
the timing model and the locally linear fit would divide by the sliver's width and
return any number, so no synthesizer is fitted on it.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from synthesis.validate import finite_array

SPAN_TOLERANCE = 1e-9
"""A direction of the centred goals whose singular value is below this share of the largest
is not part of their span (rounding)."""
SPAN_CONDITION = 1e-3
"""The goals' span is refused when its smallest singular value, relative to the largest,
is below this (and above :data:`SPAN_TOLERANCE`): the goals are nearly collinear or
coplanar (why this value: ``docs/reliability.md``, "Nearly collinear or coplanar goals")."""


def goal_span(goals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The origin (m,) (the mean goal, m) and orthonormal basis (r, m) of the affine span of
    example goals (K, m) (m).

    Raises:
        ValueError: if the goals are all the same point (their extent is below
            :data:`SPAN_TOLERANCE` of their distance from the origin, or zero), or nearly
            collinear or coplanar (see :data:`SPAN_CONDITION`); the message gives the
            singular values.
    """
    goals = finite_array(goals, "goals", ("K", "m"))
    origin = goals.mean(axis=0)
    centred = goals - origin
    _, sing, vt = np.linalg.svd(centred, full_matrices=False)
    scale = max(float(sing[0]) if sing.size else 0.0, 1e-300)
    rank = int(np.sum(sing > SPAN_TOLERANCE * scale))
    magnitude = float(np.abs(goals).max()) * np.sqrt(len(goals)) if goals.size else 0.0
    if rank == 0 or not scale > SPAN_TOLERANCE * magnitude:
        raise ValueError("the library's goals are all the same point")
    if sing[rank - 1] < SPAN_CONDITION * scale:
        relative = ", ".join(f"{v:.3g}" for v in sing[:rank] / scale)
        raise ValueError(
            f"the library's goals are nearly collinear or coplanar: the singular values of "
            f"the centred goals relative to the largest are [{relative}], the smallest below "
            f"SPAN_CONDITION = {SPAN_CONDITION}, so the timing and the locally linear fit "
            f"would divide by the goals' width across their span; put goals that lie on a "
            f"line or a plane exactly on it (a constant coordinate), or spread them across it"
        )
    return origin, vt[:rank]


def check_goals(goals: np.ndarray, goal_dim: int) -> tuple[np.ndarray, bool]:
    """Return ``goals`` (m) as a float (Q, m) array and whether one goal (shape (m,)) was given.

    Raises:
        ValueError: if ``goals`` is not numeric, has neither shape (m,) nor (Q, m), or is not
            finite.
    """
    q = finite_array(goals, "goals", (goal_dim,), ("Q", goal_dim))
    single = q.ndim == 1
    return (q[None, :] if single else q), single


class GoalDomain:
    """Affine span and convex hull of a set of example goals.

    Args:
        goals: (K, m) example goals (m).
        rel_tol: relative tolerance (of the goals' extent) for hull membership.

    Raises:
        ValueError: for goals that are all one point, or nearly collinear or coplanar
            (:func:`goal_span`).
    """

    def __init__(self, goals: np.ndarray, rel_tol: float = 1e-9) -> None:
        goals = finite_array(goals, "goals", ("K", "m"))
        self.origin, self.basis = goal_span(goals)  # basis: (r, m) orthonormal rows
        rank = self.basis.shape[0]
        centred = goals - self.origin
        self.extent = float(np.ptp(centred @ self.basis.T, axis=0).max())
        self.tol = rel_tol * self.extent
        local = self.to_local(goals)
        self.lower, self.upper = local.min(axis=0), local.max(axis=0)
        # The hull as half-spaces n . x + c <= tol (unit normals): one product per query.
        if rank >= 2:
            facets = ConvexHull(local).equations
        else:  # an interval
            facets = np.array([[1.0, -self.upper[0]], [-1.0, self.lower[0]]])
        self._normals_t = np.ascontiguousarray(facets[:, :-1].T)
        self._bounds = self.tol - facets[:, -1]

    @property
    def rank(self) -> int:
        """Dimension r of the goals' affine span."""
        return self.basis.shape[0]

    def to_local(self, goals: np.ndarray) -> np.ndarray:
        """(Q, r) coordinates of goals (Q, m) in the span (m)."""
        return (np.asarray(goals) - self.origin) @ self.basis.T

    def contains(self, goals: np.ndarray, local: np.ndarray | None = None) -> np.ndarray:
        """(Q,) bool: goal lies in the examples' convex hull (within the tolerance).

        ``local`` may pass the goals' span coordinates if already computed.
        """
        goals = np.asarray(goals, dtype=float)
        local = self.to_local(goals) if local is None else local
        inside = self.contains_local(local)
        if self.rank < goals.shape[1]:
            off_span = np.linalg.norm(goals - self.origin - local @ self.basis, axis=1)
            inside &= off_span <= self.tol
        return inside

    def contains_local(self, local: np.ndarray) -> np.ndarray:
        """(Q,) bool: points given in the span's coordinates (Q, r) (m) lie in the hull."""
        return np.all(local @ self._normals_t <= self._bounds, axis=1)

    def require_inside(self, goals: np.ndarray, local: np.ndarray | None = None) -> None:
        """Raise ValueError naming the first goal outside the examples' hull."""
        outside = ~self.contains(goals, local)
        if np.any(outside):
            first = np.asarray(goals)[np.argmax(outside)]
            raise ValueError(
                f"{int(outside.sum())} goal(s) lie outside the convex hull of the library's "
                f"goals (first: {first.tolist()}); synthesis does not extrapolate"
            )

    def require_inside_local(self, local: np.ndarray) -> None:
        """Raise ValueError naming the first point (span coordinates (Q, r), m) outside the
        examples' hull."""
        outside = ~self.contains_local(local)
        if np.any(outside):
            first = np.asarray(local)[np.argmax(outside)]
            raise ValueError(
                f"{int(outside.sum())} point(s) lie outside the convex hull of the library's "
                f"goals (first, in the span's coordinates: {first.tolist()}); synthesis does "
                f"not extrapolate"
            )
