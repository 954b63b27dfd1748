"""Active learning from throws: the next baskets where the expected error is largest.

The expected error of locally linear LWR at a basket q is modelled as c(q) h(q)^2: h(q) is
the kernel radius there (the bias of a local linear fit grows with the square of its
window) and c(q) a local error constant that the throws already made measure: throw j,
aimed at a_j with kernel radius h_j, missed by e_j, so c_j = e_j / h_j^2, and c(q) is the
median of c_j over the throws aimed nearest to q (no model of the robot is used: only the
examples' goals and the errors the throws themselves measured).

Where to put the next examples: with examples of local density lambda, h^2 ~ 1 / lambda
and the mean expected error ~ integral of c / lambda, which for a given number of
examples is smallest for lambda ~ sqrt(c). Each round draws random candidate baskets and
picks them greedily by the largest sqrt(c(q)) rho(q)^2, rho(q) being the distance from q
to the nearest example or earlier pick (its throw will land near it): the picks go first
where the error is largest and examples are fewest, and spread out with that density.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from throw_env.task import Area

__all__ = ["NEAREST_THROWS", "active_baskets", "error_constants"]

NEAREST_THROWS = 8
"""Past throws whose error constants set c(q) (their median)."""


def error_constants(
    aimed: np.ndarray, error_m: np.ndarray, radius_m: np.ndarray, candidates: np.ndarray
) -> np.ndarray:
    """c(q) (1/m) at candidates (C, 2) (m) from past throws aimed at (n, 2) (m) that missed by
    ``error_m`` (n,) (m) with kernel radii ``radius_m`` (n,) (m); ones if there are none."""
    if len(aimed) == 0:
        return np.ones(len(candidates))
    constants = np.asarray(error_m) / np.asarray(radius_m) ** 2
    k = min(NEAREST_THROWS, len(aimed))
    nearest = cKDTree(aimed).query(candidates, k=[k] if k == 1 else k)[1]
    return np.median(constants[nearest.reshape(len(candidates), -1)], axis=1)


def active_baskets(
    example_goals: np.ndarray,
    aimed: np.ndarray,
    error_m: np.ndarray,
    radius_m: np.ndarray,
    area: Area,
    rng: np.random.Generator,
    n: int,
    n_candidates: int,
) -> np.ndarray:
    """``n`` baskets (n, 2) (m), in the order they were picked (see the module docstring).

    Args:
        example_goals: (K, 2) the synthesizer's examples' goals (m).
        aimed, error_m, radius_m: the past throws (see :func:`error_constants`).
        area: where the candidates are drawn (uniformly, ``n_candidates`` from ``rng``).
        n: baskets to pick (at most ``n_candidates``).
    """
    candidates = area.sample(rng, n_candidates)
    weight = np.sqrt(error_constants(aimed, error_m, radius_m, candidates))
    rho = cKDTree(np.asarray(example_goals, dtype=float)).query(candidates)[0]
    picks = np.empty((n, 2))
    for i in range(n):
        best = int(np.argmax(weight * rho**2))
        picks[i] = candidates[best]
        rho = np.minimum(rho, np.linalg.norm(candidates - picks[i], axis=1))
    return picks
