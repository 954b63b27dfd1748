"""Small synthetic libraries with known structure (no MuJoCo, no throw designer)."""

import numpy as np
import pytest

from synthesis import MovementLibrary


def grid_goals(nx: int = 5, nz: int = 3) -> np.ndarray:
    """Goals on a grid over the paper's area (m)."""
    xs, zs = np.linspace(1.2, 5.2, nx), np.linspace(0.1, 2.1, nz)
    return np.array([(x, z) for x in xs for z in zs])


def minimum_jerk(s: np.ndarray) -> np.ndarray:
    """Rest-to-rest phase profile 10 s^3 - 15 s^4 + 6 s^5."""
    return s**3 * (10 - 15 * s + 6 * s**2)


def make_library(goals: np.ndarray, shape_fn, duration_fn, rate: float = 500.0) -> MovementLibrary:
    """Library whose example i follows shape_fn(s, goal) (n, D) for T_i = duration_fn(goal)."""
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


@pytest.fixture(scope="session")
def curved_library() -> MovementLibrary:
    return make_library(grid_goals(5, 3), curved_shape, linear_duration)
