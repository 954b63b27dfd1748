"""Session fixtures: the synthetic libraries the tests share (see ``helpers``)."""

import pytest

from synthesis import MovementLibrary

from .helpers import affine_shape, curved_shape, grid_goals, linear_duration, make_library


@pytest.fixture(scope="session")
def curved_library() -> MovementLibrary:
    """5 x 3 grid of goals, shapes nonlinear in the goal, durations linear in it."""
    return make_library(grid_goals(5, 3), curved_shape, linear_duration)


@pytest.fixture(scope="session")
def affine_library() -> MovementLibrary:
    """5 x 3 grid of goals, :func:`helpers.affine_shape` paths, one common duration of 1 s."""
    return make_library(grid_goals(5, 3), affine_shape, lambda goal: 1.0)
