"""Compiled (numba) kernels for solving Eq. 6 at many goals at once.

Optional: this module needs numba (``pip install "basket-throw[fast]"``); without it
:mod:`synthesis.lwr` solves the same equations with the numpy code of
:mod:`synthesis.banded`. Each kernel releases the GIL, so the caller runs slices of
the goals on threads; every goal is computed alone and in a fixed order, so the
result does not depend on the number of threads.

The banded Cholesky is latency-bound when one small system is solved at a time, so
:func:`_solve_lanes` solves ``LANES`` systems side by side, the system index
innermost: the CPU overlaps their dependency chains and vectorizes across them.

Storage: a goal's matrix in lower band storage, flattened row-major from (W, N):
entry ``d * N + j`` is ``A[j + d, j]``; its right-hand side flattened from (N, D).
Status codes per goal: 0 solved, 1 no example carries weight, 2 not positive definite.
"""

from __future__ import annotations

import numpy as np
from numba import njit

LANES = 32
SOLVED, EMPTY_SUPPORT, NOT_POSITIVE_DEFINITE = 0, 1, 2


@njit(cache=True, nogil=True)
def _solve_lanes(band, rhs, n, width, n_rhs, ok):  # pragma: no cover - compiled
    """Cholesky-solve ``band.shape[1]`` banded SPD systems in place, lanes innermost.

    band (W*N, L), rhs (N*D, L); ``ok[g]`` is cleared where lane g is not positive definite.
    """
    u = width - 1
    lanes = band.shape[1]
    inverse = np.empty((n, lanes))
    for j in range(n):
        for g in range(lanes):
            pivot = band[j, g]
            if not pivot > 0.0:
                ok[g] = False
                pivot = 1.0
            pivot = np.sqrt(pivot)
            band[j, g] = pivot
            inverse[j, g] = 1.0 / pivot
        last = min(u, n - 1 - j)
        for d in range(1, last + 1):
            for g in range(lanes):
                band[d * n + j, g] *= inverse[j, g]
        # Trailing update A[j+a, j+c] -= L[j+a, j] L[j+c, j], 1 <= c <= a <= last.
        for c in range(1, last + 1):
            for a in range(c, last + 1):
                target = (a - c) * n + j + c
                for g in range(lanes):
                    band[target, g] -= band[a * n + j, g] * band[c * n + j, g]
        for k in range(n_rhs):  # forward substitution L y = b, fused with the factorization
            row = j * n_rhs + k
            for g in range(lanes):
                rhs[row, g] *= inverse[j, g]
            for d in range(1, last + 1):
                below = (j + d) * n_rhs + k
                for g in range(lanes):
                    rhs[below, g] -= band[d * n + j, g] * rhs[row, g]
    for j in range(n - 1, -1, -1):  # back substitution L^T x = y
        last = min(u, n - 1 - j)
        for k in range(n_rhs):
            row = j * n_rhs + k
            for d in range(1, last + 1):
                below = (j + d) * n_rhs + k
                for g in range(lanes):
                    rhs[row, g] -= band[d * n + j, g] * rhs[below, g]
            for g in range(lanes):
                rhs[row, g] *= inverse[j, g]


@njit(cache=True, nogil=True)
def _solve_block(band, rhs, n, width, n_rhs, out, status, start, stop):  # pragma: no cover
    """Solve lanes [start, stop) whose systems are loaded in band/rhs; write out/status."""
    ok = np.ones(band.shape[1], np.bool_)
    _solve_lanes(band, rhs, n, width, n_rhs, ok)
    for g in range(stop - start):
        if not ok[g] and status[start + g] == SOLVED:
            status[start + g] = NOT_POSITIVE_DEFINITE
        out[start + g, :] = rhs[:, g]


@njit(cache=True, nogil=True)
def solve_banded_systems(bands, rhs, n, width, out, status):  # pragma: no cover - compiled
    """Solve Q SPD systems: bands (Q, W*N), rhs (Q, N*D) -> out (Q, N*D), status (Q,)."""
    size_h = rhs.shape[1]
    for start in range(0, bands.shape[0], LANES):
        stop = min(start + LANES, bands.shape[0])
        band = np.zeros((bands.shape[1], LANES))
        lane_rhs = np.zeros((size_h, LANES))
        band[:n, stop - start :] = 1.0  # identity systems in the unused lanes
        band[:, : stop - start] = bands[start:stop].T
        lane_rhs[:, : stop - start] = rhs[start:stop].T
        _solve_block(band, lane_rhs, n, width, size_h // n, out, status, start, stop)


@njit(cache=True, nogil=True)
def constant_lwr(  # pragma: no cover - compiled
    goals, example_goals, by_first, first_sorted, radii, grams, rhs, n, width, out, status
):
    """The paper's Eq. 6 at goals (Q, m): tricube weights (Eqs. 7-9), normal equations, solve.

    Args:
        goals: (Q, m) query goals (m).
        example_goals: (K, m) the examples' goals (m).
        by_first: (K,) example indices sorted by their first goal coordinate.
        first_sorted: (K,) that coordinate, sorted (m); only examples within the largest
            kernel radius of a goal along it are visited.
        radii: (K,) the kernel radii a_i (m).
        grams: (K, W*N) the examples' banded Gram matrices; rhs: (K, N*D).
        n, width: N and W = bandwidth + 1.
        out: (Q, N*D) coefficients, written; status: (Q,) codes, written.
    """
    size_g, size_h = grams.shape[1], rhs.shape[1]
    reach = radii.max()
    goal_dim = goals.shape[1]
    for start in range(0, goals.shape[0], LANES):
        stop = min(start + LANES, goals.shape[0])
        band = np.zeros((size_g, LANES))
        lane_rhs = np.zeros((size_h, LANES))
        one_band = np.empty(size_g)
        one_rhs = np.empty(size_h)
        for g in range(LANES):
            q = start + g
            one_band[:] = 0.0
            one_rhs[:] = 0.0
            found = False
            if q < stop:
                lo = np.searchsorted(first_sorted, goals[q, 0] - reach)
                hi = np.searchsorted(first_sorted, goals[q, 0] + reach, side="right")
                for index in range(lo, hi):
                    i = by_first[index]
                    squared = 0.0
                    for c in range(goal_dim):
                        diff = goals[q, c] - example_goals[i, c]
                        squared += diff * diff
                    d = np.sqrt(squared) / radii[i]
                    if d < 1.0:
                        t = 1.0 - d * d * d
                        w = t * t * t
                        found = True
                        for r in range(size_g):
                            one_band[r] += w * grams[i, r]
                        for r in range(size_h):
                            one_rhs[r] += w * rhs[i, r]
                if not found:
                    status[q] = EMPTY_SUPPORT
            if not found:  # unused or empty lane: an identity system
                one_band[:n] = 1.0
            band[:, g] = one_band
            lane_rhs[:, g] = one_rhs
        _solve_block(band, lane_rhs, n, width, size_h // n, out, status, start, stop)
