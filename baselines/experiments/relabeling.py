"""Hindsight relabeling: the basket an executed throw actually reached, from its physics
release state (:func:`relabel`); the learning runs (:mod:`.learning`) make each throw an
example for it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from throw_env.ballistics import rim_crossing
from throw_env.task import get_layout

__all__ = ["PLANE_TOLERANCE", "Relabeled", "relabel"]

PLANE_TOLERANCE = 1e-9
"""Largest distance (m) of a crossing from the throwing plane for a throw to be an exact
example of the paper's layout."""


@dataclass(frozen=True)
class Relabeled:
    """Hindsight goals of Q executed throws.

    Attributes:
        goals: (Q, 2) the basket each throw reached, in the layout's coordinates (m).
        valid: (Q,) the throw is an exact example for its goal: a stable simulation whose
            ball comes down through the goal's rim plane, within :data:`PLANE_TOLERANCE` of
            the throwing plane (paper's layout).
        off_plane_m: (Q,) distance of the crossing from the throwing plane (m); 0 on the
            floor layout.
    """

    goals: np.ndarray
    valid: np.ndarray
    off_plane_m: np.ndarray


def relabel(
    release_position: np.ndarray,
    release_velocity: np.ndarray,
    aimed: np.ndarray,
    unstable: np.ndarray,
    layout: str = "paper",
    height_offset: float = 0.0,
    plane_tolerance: float = PLANE_TOLERANCE,
) -> Relabeled:
    """The goals Q throws reached, from their physics release states (Q, 3) (m, m/s).

    Paper's layout: the crossing (x', y', z) of the ball's centre coming down through the
    height z of the aimed basket (plus ``height_offset``, m) gives the goal (x', z), exact
    when |y'| <= ``plane_tolerance`` (m); other throws are marked invalid, not moved into
    the plane. Floor layout: the crossing of the rim plane gives the goal (x', y').
    :func:`throw_env.task.judge` then scores the throw at its goal exactly |y'| (paper) or
    0 (floor): the same crossing is computed.

    Args:
        release_position, release_velocity: (Q, 3) the physics release states.
        aimed: (Q, 2) the baskets the throws were aimed at (m).
        unstable: (Q,) whether each simulation diverged.
        layout: ``"paper"`` or ``"floor"``.
        height_offset: paper's layout: relabel at the aimed height plus this (m).
        plane_tolerance: paper's layout: see above (m).
    """
    world = get_layout(layout)
    aimed = np.asarray(aimed, dtype=float)
    unstable = np.asarray(unstable, dtype=bool)
    if world.rim_height is None:
        height = aimed[:, 1] + float(height_offset)
    else:
        height = np.full(len(aimed), world.rim_height)
    crossing = rim_crossing(release_position, release_velocity, height)
    valid = crossing.reached & ~unstable
    if world.rim_height is None:
        goals = np.column_stack([crossing.point[:, 0], height])
        off_plane = np.abs(crossing.point[:, 1])
        valid &= off_plane <= plane_tolerance
    else:
        goals = crossing.point[:, :2].copy()
        off_plane = np.zeros(len(aimed))
    return Relabeled(goals, valid, np.where(unstable, np.inf, off_plane))
