"""The kernel of locally weighted regression: the tricube weight (Eq. 9) and kernel radii.

Two rules size the kernels (``LWRSynthesizer(radius_rule=...)``):

- ``"nearest"``, the paper's Eq. 8 (:func:`kernel_radii`): every example has its own radius
  a_i = scale * the distance from q_i to its nearest other example. Made for grids, where
  every example has the same spacing. On scattered examples it leaves holes: an example
  with a close neighbour gets a tiny kernel, and a goal between such examples finds none,
  or too few for locally linear LWR, carrying weight.
- ``"knn"``, for scattered examples (:func:`knn_radii`): the radius depends on the goal
  q, not on the example: h(q) = scale * the distance from q to its k-th nearest example,
  for every example (the nearest-neighbour bandwidth of LOESS, Cleveland and Devlin 1988).
  With scale > 1, at least k examples carry a weight of at least tricube(1 / scale) at
  every goal, wherever the examples are: no holes, edges included.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist

__all__ = [
    "RADIUS_RULES",
    "check_radius_rule",
    "kernel_radii",
    "knn_radii",
    "tricube",
]

RADIUS_RULES = ("nearest", "knn")
"""The kernel radius rules: Eq. 8 (per example) and k nearest neighbours (per goal)."""


def tricube(d: np.ndarray) -> np.ndarray:
    """Tricube kernel (Eq. 9) of distances ``d`` in kernel radii: (1 - |d|^3)^3 for |d| < 1,
    else 0; same shape as ``d``."""
    w = np.minimum(np.abs(d), 1.0)
    cube = w * w
    cube *= w
    np.subtract(1.0, cube, out=w)
    np.multiply(w, w, out=cube)
    cube *= w
    return cube


def kernel_radii(goals: np.ndarray, scale: float = 2.0) -> np.ndarray:
    """Eq. 8: a_i = scale * min_{j != i} ||q_i - q_j|| for goals (K, m) (m); (K,) in m.

    Raises:
        ValueError: for fewer than two goals or two equal goals.
    """
    if len(goals) < 2:
        raise ValueError("LWR needs at least two examples (the kernel radius is their spacing)")
    dist = cdist(goals, goals)
    np.fill_diagonal(dist, np.inf)
    nearest = dist.min(axis=1)
    if np.any(nearest <= 0):
        raise ValueError("two examples of the library have the same goal")
    return scale * nearest


def knn_radii(tree: cKDTree, queries: np.ndarray, scale: float, neighbours: int) -> np.ndarray:
    """Kernel radii at goals (Q, m) (m): scale * the distance from each goal to its
    ``neighbours``-th nearest example (the examples' goals in ``tree``); (Q,) in m.

    Raises:
        ValueError: if a goal has its ``neighbours`` nearest examples all at distance zero
            (``neighbours`` examples share that goal).
    """
    k = min(int(neighbours), tree.n)
    distances = tree.query(queries, k=[k])[0][:, 0]
    if np.any(distances <= 0):
        raise ValueError(f"{k} examples share a goal: the kernel radius there is zero")
    return scale * distances


def check_radius_rule(rule: str, neighbours: int) -> None:
    """Raise ValueError unless ``rule`` is one of :data:`RADIUS_RULES` and ``neighbours`` a
    positive integer."""
    if rule not in RADIUS_RULES:
        raise ValueError(f"radius_rule must be one of {RADIUS_RULES}, got {rule!r}")
    if isinstance(neighbours, bool) or int(neighbours) != neighbours or neighbours < 1:
        raise ValueError(f"radius_neighbours must be a positive integer, got {neighbours!r}")
