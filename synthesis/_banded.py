"""Symmetric positive-definite banded systems: one at a time (scipy) or many at once.

LWR solves one N x N banded system per goal (the weighted sum of the examples'
Gram matrices is banded because B-splines have local support). LAPACK's ``pbsv``
(through scipy) solves one system per call; synthesizing thousands of goals at
once needs the same factorization vectorized over the goals, which
:func:`solveh_banded_batch` does (a banded Cholesky, loops over the N rows and
the band, numpy over the batch). When numba is installed, the compiled kernels of
:mod:`synthesis._compiled` do the same work (see :mod:`synthesis.engine`).
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import as_strided
from scipy.linalg.lapack import dpbsv


def dense_to_lower_band(matrices: np.ndarray, bandwidth: int) -> np.ndarray:
    """Lower banded storage ``ab[..., d, j] = A[..., j + d, j]`` of (..., N, N) matrices."""
    n = matrices.shape[-1]
    band = np.zeros((*matrices.shape[:-2], bandwidth + 1, n))
    for d in range(bandwidth + 1):
        band[..., d, : n - d] = np.diagonal(matrices, offset=-d, axis1=-2, axis2=-1)
    return band


def not_positive_definite(bad: int, total: int) -> ValueError:
    """The error for ``bad`` of ``total`` weighted normal equations that are not SPD."""
    return ValueError(
        f"{bad} of {total} weighted normal-equation matrices are not positive definite "
        "(too few examples carry weight at those goals)"
    )


def solve_banded_spd(band: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve one SPD system given in lower banded storage (u+1, N); rhs (N,) or (N, D).

    Raises:
        ValueError: if the matrix is not positive definite.
    """
    _, solution, info = dpbsv(band, rhs, lower=1)  # LAPACK's banded Cholesky solve
    if info != 0:
        raise ValueError(
            f"the weighted normal equations are not positive definite (LAPACK info {info}): "
            "too few examples carry weight at this goal"
        )
    return solution


def solveh_banded_batch(band: np.ndarray, rhs: np.ndarray, chunk: int = 2048) -> np.ndarray:
    """Solve Q SPD banded systems at once.

    Args:
        band: (Q, u+1, N) lower banded storage, ``band[q, d, j] = A_q[j + d, j]``.
        rhs: (Q, N, D) right-hand sides.
        chunk: systems solved together (sized for the CPU cache).

    Returns:
        (Q, N, D) solutions.

    Raises:
        ValueError: if any matrix is not positive definite (names how many).
    """
    if band.ndim != 3 or rhs.ndim != 3 or band.shape[0] != rhs.shape[0]:
        raise ValueError(
            f"expected band (Q, u+1, N) and rhs (Q, N, D), got {band.shape}, {rhs.shape}"
        )
    out = np.empty(rhs.shape)
    for start in range(0, band.shape[0], chunk):
        stop = start + chunk
        out[start:stop] = _solve_chunk(band[start:stop], rhs[start:stop])
    return out


def _solve_chunk(band: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    n_sys, width, n = band.shape
    u = width - 1
    # col[j, d] = A[j + d, j] (column j of the band), batch last; u spare rows absorb the
    # trailing updates of the last columns.
    col = np.zeros((n + u, width, n_sys))
    col[:n] = np.moveaxis(band, 0, -1).transpose(1, 0, 2)
    # Right-looking Cholesky: after column j is scaled, the trailing block is updated,
    # A[j+a, j+b] -= L[j+a, j] L[j+b, j], which in band storage is the rectangle
    # col[j+b, d] (b = 1..u, d = a - b = 0..u-b) -- a plain slice, masked to d <= u - b.
    padded = np.zeros((2 * u, n_sys))  # L[j+1..j+u, j], then zeros
    skewed = as_strided(  # skewed[b, d] = padded[b + d]: the rank-1 update without a copy
        padded, shape=(u, u, n_sys), strides=(padded.strides[0],) * 2 + (padded.strides[1],)
    )
    n_dof = rhs.shape[2]
    inverse = np.empty((n, n_sys))  # 1 / L[j, j]
    update = np.empty((u, u, n_sys))
    with np.errstate(invalid="ignore", divide="ignore"):  # checked once, after the loop
        for j in range(n):
            np.sqrt(col[j, 0], out=col[j, 0])
            np.divide(1.0, col[j, 0], out=inverse[j])
            np.multiply(col[j, 1:], inverse[j], out=padded[:u])
            col[j, 1:] = padded[:u]
            np.multiply(skewed, padded[:u, None, :], out=update)
            col[j + 1 : j + u + 1, :u] -= update
    pivots = col[:n, 0]
    if not np.all(pivots > 0.0):  # NaN (negative pivot) or zero
        raise not_positive_definite(int(np.sum(~np.all(pivots > 0.0, axis=0))), n_sys)
    b = np.zeros((n + u, n_dof, n_sys))
    b[:n] = np.moveaxis(rhs, 0, -1)
    step = np.empty((u, n_dof, n_sys))
    for j in range(n):  # forward substitution: L y = b
        b[j] *= inverse[j]
        np.multiply(col[j, 1:, None, :], b[j], out=step)
        b[j + 1 : j + u + 1] -= step
    b[n:] = 0.0
    for j in range(n - 1, -1, -1):  # back substitution: L^T x = y
        b[j] -= np.einsum("eq,edq->dq", col[j, 1:], b[j + 1 : j + u + 1])
        b[j] *= inverse[j]
    return np.moveaxis(b[:n], -1, 0)
