"""Shared test helpers: small synthetic libraries with known structure (no MuJoCo, no throw
designer), random banded systems, and the engines to test."""

from collections.abc import Callable

import numpy as np
import pytest

from synthesis import MovementLibrary
from synthesis.engine import compiled_kernels

ENGINES = [
    "numpy",
    pytest.param(
        "numba",
        marks=pytest.mark.skipif(compiled_kernels() is None, reason="numba not installed"),
    ),
]
"""The ``engine`` values of ``synthesize_batch`` to parametrize over."""

AREA_LOW, AREA_HIGH = np.array([1.2, 0.1]), np.array([5.2, 2.1])
"""Corners of the paper's area of goals (m), the extent of :func:`grid_goals`."""


def grid_goals(nx: int = 5, nz: int = 3) -> np.ndarray:
    """Goals (nx * nz, 2) on a grid over the paper's area (m)."""
    xs, zs = np.linspace(AREA_LOW[0], AREA_HIGH[0], nx), np.linspace(AREA_LOW[1], AREA_HIGH[1], nz)
    return np.array([(x, z) for x in xs for z in zs])


def uniform_goals(n: int, seed: int) -> np.ndarray:
    """``n`` goals (n, 2) drawn uniformly from the paper's area (m)."""
    return np.random.default_rng(seed).uniform(AREA_LOW, AREA_HIGH, size=(n, 2))


def minimum_jerk(s: np.ndarray) -> np.ndarray:
    """Rest-to-rest phase profile 10 s^3 - 15 s^4 + 6 s^5."""
    return s**3 * (10 - 15 * s + 6 * s**2)


def make_library(
    goals: np.ndarray,
    shape_fn: Callable[[np.ndarray, np.ndarray], np.ndarray],
    duration_fn: Callable[[np.ndarray], float],
    rate: float = 500.0,
) -> MovementLibrary:
    """Library whose example i follows shape_fn(s, goal) (n, 3) for T_i = duration_fn(goal) (s),
    sampled at ``rate`` (Hz)."""
    trajectories, durations, times = [], [], []
    for goal in goals:
        T = float(duration_fn(goal))
        t = np.linspace(0.0, T, int(np.ceil(T * rate)) + 1)
        trajectories.append(shape_fn(t / T, goal))
        durations.append(T)
        times.append(t)
    phases = [0.5 + 0.01 * g[0] for g in goals]
    return MovementLibrary(
        goals=goals,
        trajectories=trajectories,
        durations=durations,
        release_phases=phases,
        space="cartesian",
        dof_names=("x", "y", "z"),
        times=times,
    )


def curved_shape(s: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """A smooth rest-to-rest 3-D path whose shape depends nonlinearly on the goal."""
    x, z = goal
    w = minimum_jerk(s)
    return np.column_stack(
        [
            0.3 * x * np.sin(np.pi * w),
            0.05 * np.sin(2 * np.pi * w) * z**2,
            0.5 * z * np.cos(np.pi * w) + 0.1 * np.sin(3 * np.pi * w) * x,
        ]
    )


def linear_duration(goal: np.ndarray) -> float:
    """A duration linear in the goal (s)."""
    return 0.8 + 0.05 * goal[0] + 0.03 * goal[1]


def affine_shape(s: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """A path p(s, q) = A(s) + B(s) q, affine in the goal."""
    w = minimum_jerk(s)
    return np.column_stack(
        [
            np.sin(np.pi * w) * goal[0],
            w * goal[1] - goal[0],
            np.cos(2 * w) * (goal[0] + 2 * goal[1]),
        ]
    )


def random_banded_spd(
    rng: np.random.Generator, count: int, n: int, u: int, n_rhs: int
) -> tuple[np.ndarray, np.ndarray]:
    """``count`` random SPD matrices (count, n, n) of bandwidth ``u`` and right-hand sides
    (count, n, n_rhs)."""
    mask = np.abs(np.subtract.outer(np.arange(n), np.arange(n))) <= u
    x = rng.normal(size=(count, n + 5, n))
    a = np.einsum("qki,qkj->qij", x, x) * mask + n * np.eye(n)
    return a, rng.normal(size=(count, n, n_rhs))
