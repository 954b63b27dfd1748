"""Shared fixtures of the environment tests: headless rendering, the joint library."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest

from synthesis.library import MovementLibrary


@pytest.fixture(scope="session")
def joint_library_05() -> MovementLibrary:
    """The paper's 45 joint-space examples (0.5 m grid)."""
    from throw_env.demos import make_library

    return make_library(grid=0.5, space="joint")


@pytest.fixture(scope="session")
def lwr_05(joint_library_05):
    """The paper's LWR fitted on the 45 joint-space examples (default options)."""
    from synthesis.lwr import LWRSynthesizer

    return LWRSynthesizer().fit(joint_library_05)
