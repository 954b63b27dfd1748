"""Compiled (numba) kernels: locally weighted regression at many goals at once.

Optional: this module needs numba (``pip install "basket-throw[fast]"``); without it
:mod:`synthesis.lwr` solves the same equations with numpy (:mod:`synthesis.engine`).
The kernels release the GIL, so the caller runs slices of the goals on threads
(:func:`run_in_slices`); each goal is computed alone and in a fixed order, so its
movement depends neither on the other goals of the batch nor on the number of threads.

The banded Cholesky is latency-bound when one small system is solved at a time, so
:func:`solve_lanes` solves ``LANES`` systems side by side, the system index innermost:
the CPU overlaps their dependency chains and vectorizes across them.

Storage of one goal's system, by columns: entry ``j * W + d`` is ``A[j + d, j]``
(W = bandwidth + 1), its right-hand side flattened from (N, D).
Status codes per goal: 0 solved, 1 no example carries weight, 2 not positive definite.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from synthesis.user_cache import njit

LANES = 32
SOLVED, EMPTY_SUPPORT, NOT_POSITIVE_DEFINITE = 0, 1, 2


def run_in_slices(work: Callable[[int, int], None], total: int, min_slice: int = 512) -> None:
    """Call ``work(start, stop)`` over [0, total) in slices, on one thread per core."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    workers = max(1, min(cores or 1, total // min_slice))
    bounds = np.linspace(0, total, workers + 1).astype(int)
    if workers == 1:
        work(0, total)
        return
    with ThreadPoolExecutor(max_workers=workers) as pool:
        list(pool.map(lambda ends: work(*ends), itertools.pairwise(bounds)))


@njit(cache=True, nogil=True)
def solve_lanes(band, rhs, n, width, ok):  # pragma: no cover - compiled
    """Cholesky-solve L banded SPD systems in place, side by side.

    Args:
        band: (N*W, L) the systems by columns (see the module docstring); overwritten by
            their Cholesky factors.
        rhs: (N*D, L) right-hand sides; overwritten by the solutions.
        n, width: N and W.
        ok: (L,) booleans; cleared where a system is not positive definite (its lane then
            holds no solution).
    """
    u = width - 1
    lanes = band.shape[1]
    n_rhs = rhs.shape[0] // n
    inverse = np.empty((n, lanes))
    for j in range(n):
        col = j * width
        for g in range(lanes):
            pivot = band[col, g]
            if not pivot > 0.0:
                ok[g] = False
                pivot = 1.0
            pivot = np.sqrt(pivot)
            band[col, g] = pivot
            inverse[j, g] = 1.0 / pivot
        last = min(u, n - 1 - j)
        for d in range(1, last + 1):
            for g in range(lanes):
                band[col + d, g] *= inverse[j, g]
        # Trailing update A[j+a, j+c] -= L[j+a, j] L[j+c, j] for 1 <= c <= a <= last.
        for c in range(1, last + 1):
            target = (j + c) * width - c
            for a in range(c, last + 1):
                for g in range(lanes):
                    band[target + a, g] -= band[col + a, g] * band[col + c, g]
        for k in range(n_rhs):  # forward substitution L y = b, fused with the factorization
            row = j * n_rhs + k
            for g in range(lanes):
                rhs[row, g] *= inverse[j, g]
            for d in range(1, last + 1):
                below = (j + d) * n_rhs + k
                for g in range(lanes):
                    rhs[below, g] -= band[col + d, g] * rhs[row, g]
    for j in range(n - 1, -1, -1):  # back substitution L^T x = y
        col = j * width
        last = min(u, n - 1 - j)
        for k in range(n_rhs):
            row = j * n_rhs + k
            for d in range(1, last + 1):
                below = (j + d) * n_rhs + k
                for g in range(lanes):
                    rhs[row, g] -= band[col + d, g] * rhs[below, g]
            for g in range(lanes):
                rhs[row, g] *= inverse[j, g]


@njit(cache=True, nogil=True)
def _kernel_weights(  # pragma: no cover - compiled
    goal, example_goals, by_first, first_sorted, radii, reach, query_radius, neighbours, weights
):
    """Eqs. 7-9 at one goal: the examples of non-zero tricube weight (``reach``: the largest
    kernel radius, m); returns their count. A positive ``query_radius`` (m) is every
    example's kernel radius at this goal, in place of ``radii``."""
    lo = np.searchsorted(first_sorted, goal[0] - reach)
    hi = np.searchsorted(first_sorted, goal[0] + reach, side="right")
    count = 0
    for index in range(lo, hi):
        i = by_first[index]
        squared = 0.0
        for c in range(goal.shape[0]):
            diff = goal[c] - example_goals[i, c]
            squared += diff * diff
        if query_radius > 0.0:
            d = np.sqrt(squared) / query_radius
        else:
            d = np.sqrt(squared) / radii[i]
        if d < 1.0:
            t = 1.0 - d * d * d
            neighbours[count] = i
            weights[count] = t * t * t
            count += 1
    return count


@njit(cache=True, nogil=True)
def _add_linear_example(w, z, gram, rhs, n, band, big_rhs):  # pragma: no cover - compiled
    """Add one example's ``w (z z^T kron G_i)`` and ``w (z kron h_i)`` to the normal equations
    of locally linear LWR (z = [1, q_i - q]).

    The unknowns are interleaved, ``x[k * p + l]`` for basis function k and regressor l of
    z (p = len(z)), so the sum stays banded with W' = W p and N' = N p.
    """
    p = z.shape[0]
    width = gram.shape[0] // n
    n_rhs = rhs.shape[0] // n
    big_width = width * p
    for l in range(p):
        wl = w * z[l]
        for k in range(n):
            for c in range(n_rhs):
                big_rhs[(k * p + l) * n_rhs + c] += wl * rhs[k * n_rhs + c]
        for lp in range(p):
            moment = wl * z[lp]
            for d in range(width):
                big_d = d * p + l - lp  # G[k + d, k] goes to A'[(k+d) p + l, k p + lp]
                if big_d < 0:
                    continue
                for k in range(n - d):
                    band[(k * p + lp) * big_width + big_d] += moment * gram[k * width + d]


@njit(cache=True, nogil=True)
def lwr_batch(  # pragma: no cover - compiled
    goals,
    local_goals,
    example_goals,
    example_local,
    by_first,
    first_sorted,
    radii,
    query_radii,
    grams,
    rhs,
    n,
    linear,
    out,
    status,
):
    """LWR at goals (Q, m): tricube weights (Eqs. 7-9), normal equations, banded solve.

    Args:
        goals: (Q, m) query goals (m); local_goals: (Q, r) the same in the goal span's
            coordinates.
        example_goals: (K, m) the examples' goals (m); example_local: (K, r).
        by_first: (K,) example indices sorted by their first goal coordinate.
        first_sorted: (K,) that coordinate, sorted (m); only examples within the largest
            kernel radius of a goal along it are visited.
        radii: (K,) the kernel radii a_i (m).
        query_radii: (Q,) one kernel radius per goal (m) for all examples, used instead of
            ``radii`` when given; (0,) to use ``radii``.
        grams: (K, N*W) the examples' banded Gram matrices by columns; rhs: (K, N*D).
        n: N, the number of basis functions.
        linear: False for the paper's Eq. 6 (regressors z = [1]), True for locally linear
            LWR (z = [1, q_i - q]).
        out: (Q, N'*D) solutions, written; status: (Q,) codes, written.
    """
    p = example_local.shape[1] + 1 if linear else 1
    big_n, big_width = n * p, (grams.shape[1] // n) * p
    n_rhs = rhs.shape[1] // n
    per_query = query_radii.shape[0] > 0
    reach = 0.0 if per_query else radii.max()
    neighbours = np.empty(example_goals.shape[0], np.int64)
    weights = np.empty(example_goals.shape[0])
    z = np.ones(p)  # the regressors [1, q_i - q] of locally linear LWR
    one_band = np.empty(big_n * big_width)
    one_rhs = np.empty(big_n * n_rhs)
    ok = np.empty(LANES, np.bool_)
    for start in range(0, goals.shape[0], LANES):
        stop = min(start + LANES, goals.shape[0])
        band = np.empty((one_band.shape[0], LANES))
        lane_rhs = np.empty((one_rhs.shape[0], LANES))
        for g in range(LANES):
            q = start + g
            one_band[:] = 0.0
            one_rhs[:] = 0.0
            count = 0
            if q < stop:
                query_radius = query_radii[q] if per_query else 0.0
                count = _kernel_weights(
                    goals[q],
                    example_goals,
                    by_first,
                    first_sorted,
                    radii,
                    query_radius if per_query else reach,
                    query_radius,
                    neighbours,
                    weights,
                )
                if count == 0:
                    status[q] = EMPTY_SUPPORT
                elif count < p:  # fewer weighted examples than regressors: singular
                    status[q] = NOT_POSITIVE_DEFINITE
                for a in range(count):
                    i, w = neighbours[a], weights[a]
                    if linear:
                        for c in range(p - 1):
                            z[c + 1] = example_local[i, c] - local_goals[q, c]
                        _add_linear_example(w, z, grams[i], rhs[i], n, one_band, one_rhs)
                    else:  # the paper's w G_i and w h_i, in loops the compiler vectorizes
                        for r in range(one_band.shape[0]):
                            one_band[r] += w * grams[i, r]
                        for r in range(one_rhs.shape[0]):
                            one_rhs[r] += w * rhs[i, r]
            if count == 0:  # unused or empty lane: an identity system
                one_band[::big_width] = 1.0
            band[:, g] = one_band
            lane_rhs[:, g] = one_rhs
        ok[:] = True
        solve_lanes(band, lane_rhs, big_n, big_width, ok)
        for g in range(stop - start):
            if not ok[g] and status[start + g] == SOLVED:
                status[start + g] = NOT_POSITIVE_DEFINITE
            out[start + g, :] = lane_rhs[:, g]
