"""Test-session set-up shared by all test folders: headless rendering and the designed
example libraries.

The libraries come from :mod:`throw_env.demos` through its on-disk cache (the folder that
``BASKET_THROW_CACHE`` names, else ``~/.cache/basket-throw``), so a test session builds the
joint-space libraries once per change of the design, not once per run. Tests of the cache
itself point it at a temporary folder.
"""

import os

# Headless rendering: MuJoCo picks its OpenGL backend when it is first imported, which may
# be in any test module, so the choice is made here, before any of them.
os.environ.setdefault("MUJOCO_GL", "egl")

import pytest

from synthesis.library import MovementLibrary


class DesignedLibraries:
    """The designed example libraries of a test session, each built or read once."""

    def __init__(self) -> None:
        self._built: dict[tuple, MovementLibrary] = {}

    def _get(self, function: str, grid: float, space: str) -> MovementLibrary:
        key = (function, float(grid), space)
        if key not in self._built:
            from throw_env import demos

            self._built[key] = getattr(demos, function)(grid, space)
        return self._built[key]

    def paper(self, grid: float = 0.5, space: str = "joint") -> MovementLibrary:
        """``make_library(grid, space)`` on the paper's area (grid in m)."""
        return self._get("make_library", grid, space)

    def floor(self, grid: float = 1.0, space: str = "joint") -> MovementLibrary:
        """``floor_library(grid, space)`` on the floor layout's area (grid in m)."""
        return self._get("floor_library", grid, space)


@pytest.fixture(scope="session")
def libraries() -> DesignedLibraries:
    """The designed example libraries, shared by the whole session (do not modify them)."""
    return DesignedLibraries()


@pytest.fixture(scope="session")
def joint_library_05(libraries: DesignedLibraries) -> MovementLibrary:
    """The paper's 45 joint-space examples (0.5 m grid)."""
    return libraries.paper(0.5, "joint")


@pytest.fixture(scope="session")
def lwr_05(joint_library_05: MovementLibrary):
    """The paper's LWR fitted on the 45 joint-space examples (default options)."""
    from synthesis.lwr import LWRSynthesizer

    return LWRSynthesizer().fit(joint_library_05)
