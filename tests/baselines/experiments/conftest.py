"""Fixtures of the experiments' tests (the libraries are the session's, tests/conftest.py)."""

import gymnasium as gym
import pytest

import throw_env  # noqa: F401  (registers BasketThrow-v0)


@pytest.fixture(scope="session")
def cartesian_library(libraries):
    """The 15-example Cartesian library (1.0 m grid)."""
    return libraries.paper(1.0, "cartesian")


@pytest.fixture(scope="module")
def env():
    e = gym.make("BasketThrow-v0")
    yield e
    e.close()
