"""Libraries of designed example throws: on a grid of the paper's area, for given goals, on
the floor layout, and with the releases moved to sample instants.

:func:`make_library` and :func:`floor_library` read a built library from the on-disk cache
(:mod:`throw_env.demos.cache`) when it holds one and store what they build there; pass
``cache=False`` to always build.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from synthesis.library import MovementLibrary
from throw_env.demos.cache import cached_library
from throw_env.demos.design import (
    DESIGN_VERSION,
    ENTRY_ANGLE,
    check_rate,
    design_parameters,
    design_throw,
    goals_array,
)
from throw_env.demos.joint import joint_library
from throw_env.demos.path import SHOULDER
from throw_env.task import FLOOR, PAPER_AREA, Area

__all__ = ["SPACES", "floor_library", "library_for_goals", "make_library", "release_at_samples"]

SPACES = ("cartesian", "joint")
"""The spaces a library's trajectories can be in: ball-centre positions or joint angles."""


def _check_space(space: str) -> str:
    if space not in SPACES:
        raise ValueError(f"space must be 'cartesian' or 'joint', got {space!r}")
    return space


def make_library(
    grid: float = 0.5,
    space: str = "cartesian",
    area: Area = PAPER_AREA,
    rate: float = 500.0,
    *,
    cache: bool = True,
) -> MovementLibrary:
    """A library with one designed example throw per goal of ``area.grid(grid)``.

    Cartesian examples: trajectories are the ball-centre positions (n_i, 3) (m) with
    ``dof_names`` ("x", "y", "z"), their sample ``times`` (s) and exact ``velocities`` (m/s).

    Joint examples (``space="joint"``): the same designs turned into joint angles (n_i, 7)
    (rad) by inverse kinematics of every sample (see :func:`~throw_env.demos.joint_library`),
    with ``dof_names`` = :data:`throw_env.arm.JOINT_NAMES`, the same times, durations and
    release phases, and joint velocities (rad/s) whose task-space part is exact.

    Args:
        grid: training-grid spacing (m); the area's sides must be integer multiples of it.
        space: ``"cartesian"`` or ``"joint"``.
        area: the goal area, axes ("x", "z") in the throwing plane.
        rate: sample rate (Hz).
        cache: read the library from the on-disk cache and store it there (see
            :mod:`throw_env.demos.cache`); False always builds it.

    Raises:
        ValueError: on a bad grid, area, space or rate.
    """
    if not isinstance(area, Area):
        raise ValueError(f"area must be an Area, got {type(area).__name__}")
    if area.axes != ("x", "z"):
        raise ValueError(
            f"make_library designs throws to goals (x, z) in the throwing plane, got an area "
            f"with axes {area.axes}; floor_library builds the floor layout's examples"
        )
    area.grid_shape(grid)  # checks the spacing
    _check_space(space)
    rate = check_rate(rate)
    grid = float(grid)

    def build() -> MovementLibrary:
        meta = {
            "grid_m": grid,
            "grid_order": "first-axis-major (x slowest, z fastest)",
            "area_m": area.to_dict(),
        }
        return library_for_goals(area.grid(grid), space, rate, meta)

    if not cache:
        return build()
    arguments = {"grid_m": grid, "space": space, "area_m": area.to_dict(), "rate_hz": rate}
    return cached_library("make_library", arguments, build)


def library_for_goals(
    goals: np.ndarray, space: str = "cartesian", rate: float = 500.0, meta: dict | None = None
) -> MovementLibrary:
    """A library with one designed example throw for each goal (K, 2) (x, z) (m), e.g. the
    paper's robot experiment's five baskets along a line; see :func:`make_library`.

    Args:
        goals: (K, 2) basket rim centres (x, z) (m).
        space: ``"cartesian"`` or ``"joint"``.
        rate: sample rate (Hz).
        meta: entries added to the library's ``meta``.

    Raises:
        ValueError: on a bad space or rate, or a goal the design cannot reach.
    """
    _check_space(space)
    rate = check_rate(rate)
    goals = goals_array(goals)
    if goals.ndim != 2 or goals.shape[1] != 2:
        raise ValueError(f"goals must have shape (K, 2), got {goals.shape}")
    designs = [design_throw(goal, rate) for goal in goals]
    meta = {
        "source": "throw_env.demos",
        "version": DESIGN_VERSION,
        **(meta or {}),
        "rate_hz": rate,
        "entry_angle_rad": ENTRY_ANGLE,
        "goal": "basket rim centre (x, z) in the plane y = 0 (m)",
        "trajectory": "ball-centre position (m)",
        "design": design_parameters(),
    }
    library = MovementLibrary(
        goals=goals,
        trajectories=[d.positions for d in designs],
        durations=np.array([d.duration for d in designs]),
        release_phases=np.array([d.release_phase for d in designs]),
        space="cartesian",
        dof_names=("x", "y", "z"),
        meta=meta,
        times=[d.times for d in designs],
        velocities=[d.velocities for d in designs],
    )
    if space == "joint":
        return joint_library(library)
    return library


def release_at_samples(library: MovementLibrary) -> MovementLibrary:
    """The library as a recording at its sample rate gives it: each example's release phase
    moved to the example's sample nearest the designed release instant.

    The paper's examples were recorded at 500 Hz, so their release times (the timing model's
    targets, Eqs. 10-11) are known only to a sample period; the hand path itself is unchanged.
    """
    phases = []
    for times, duration, phase in zip(
        library.times, library.durations, library.release_phases, strict=True
    ):
        nearest = times[np.argmin(np.abs(times - phase * duration))]
        phases.append(nearest / duration)
    return dataclasses.replace(
        library,
        release_phases=np.array(phases),
        meta={**library.meta, "release": "at the sample nearest the designed release"},
    )


def _turned_towards(
    planar: MovementLibrary, offsets: np.ndarray, distances: np.ndarray
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Trajectories (m) and velocities (m/s) of the planar Cartesian examples turned about
    the vertical axis through the shoulder, each towards its basket at the horizontal offset
    (K, 2) (m) from the shoulder, ``distances`` (K,) (m) away."""
    trajectories, velocities = [], []
    for i, (dx, dy) in enumerate(offsets):
        c, s = np.array([dx, dy]) / distances[i]
        turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        trajectories.append((planar.trajectories[i] - SHOULDER) @ turn.T + SHOULDER)
        velocities.append(planar.velocities[i] @ turn.T)
    return trajectories, velocities


def floor_library(
    grid: float = 0.5, space: str = "joint", rate: float = 500.0, *, cache: bool = True
) -> MovementLibrary:
    """Example throws for baskets on the floor at (x, y) on ``FLOOR.area.grid(grid)``.

    Each is the planar design for the basket's horizontal distance from the shoulder and the
    rim height :data:`throw_env.task.FLOOR_RIM_HEIGHT`, turned about the vertical axis
    through the shoulder towards the basket: the arm aims sideways (up to 30 degrees). Goals
    are (x, y) (m).

    Args:
        grid: grid spacing (m) on the floor layout's area.
        space: ``"cartesian"`` or ``"joint"``.
        rate: sample rate (Hz).
        cache: read the library from the on-disk cache and store it there (see
            :mod:`throw_env.demos.cache`); False always builds it.

    Raises:
        ValueError: on a bad grid, space or rate.
    """
    area, rim_height = FLOOR.area, FLOOR.rim_height
    _check_space(space)
    area.grid_shape(grid)  # checks the spacing
    rate = check_rate(rate)

    def build() -> MovementLibrary:
        goals = area.grid(grid)
        offsets = goals - SHOULDER[:2]
        distances = np.hypot(offsets[:, 0], offsets[:, 1])
        planar = library_for_goals(
            np.column_stack([SHOULDER[0] + distances, np.full(len(goals), rim_height)]),
            "cartesian",
            rate,
        )
        trajectories, velocities = _turned_towards(planar, offsets, distances)
        meta = {
            **planar.meta,
            "layout": "floor",
            "grid_m": float(grid),
            "goal": "basket rim centre (x, y) on the floor (m)",
            "rim_height_m": rim_height,
        }
        library = MovementLibrary(
            goals=goals,
            trajectories=trajectories,
            durations=planar.durations,
            release_phases=planar.release_phases,
            space="cartesian",
            dof_names=("x", "y", "z"),
            meta=meta,
            times=planar.times,
            velocities=velocities,
        )
        return joint_library(library) if space == "joint" else library

    if not cache:
        return build()
    arguments = {
        "grid_m": float(grid),
        "space": space,
        "rate_hz": rate,
        "layout": FLOOR.name,
        "area_m": area.to_dict(),
        "rim_height_m": rim_height,
    }
    return cached_library("floor_library", arguments, build)
