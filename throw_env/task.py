"""The task, in one place: where baskets stand and how a throw is judged.

Everything that decides what a goal is or whether a throw succeeded reads it from here: the
env, the batch evaluator, every experiment and every figure.

- :class:`Area`: an axis-aligned rectangle of basket positions with named axes, its uniform
  sampling, grids and the "reduced" (shrunk) area.
- :class:`Layout`: where the area lies in the world. ``"paper"``: the basket's rim centre at
  (x, 0, z) in the vertical throwing plane; ``"floor"``: the basket stands on the floor at
  (x, y), its rim :data:`FLOOR_RIM_HEIGHT` high.
- :func:`judge`: the error and the success of a throw from its release state (Eq. 13's free
  flight): the horizontal distance between the basket's rim centre and where the ball's
  centre comes down through the rim plane, clipped at :data:`MAX_ERROR`; an unstable
  simulation scores :data:`MAX_ERROR`; success is an error below the basket's radius minus
  the ball's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from synthesis.validate import numeric_array
from throw_env.ballistics import finite_vectors, miss_and_crossing

__all__ = [
    "BALL_RADIUS",
    "BASKET_RADIUS",
    "FLOOR",
    "FLOOR_AREA",
    "FLOOR_RIM_HEIGHT",
    "LAYOUTS",
    "MAX_ERROR",
    "PAPER",
    "PAPER_AREA",
    "SUCCESS_RADIUS",
    "TEST_GRID_SPACING",
    "Area",
    "Layout",
    "Outcome",
    "get_layout",
    "goal_observation",
    "goal_xyz",
    "judge",
]

BASKET_RADIUS = 0.12
"""Inner radius of the basket's rim (m), as in ``assets/scene.xml``."""
BALL_RADIUS = 0.035
"""Radius of the ball (m), as in ``assets/scene.xml``."""
SUCCESS_RADIUS = BASKET_RADIUS - BALL_RADIUS
"""A throw succeeds when its error is below this (m): the whole ball passes the rim."""
MAX_ERROR = 10.0
"""Errors are clipped to this (m); an unstable simulation scores exactly this."""
TEST_GRID_SPACING = 0.025
"""Spacing of the paper's test grid (m): 161 x 81 = 13041 goals on the paper's area."""


@dataclass(frozen=True)
class Area:
    """An axis-aligned rectangle of basket positions (m) with named axes.

    Attributes:
        low: (lower bound of the first axis, of the second axis) (m).
        high: the upper bounds (m).
        axes: the axes' names, e.g. ``("x", "z")`` (paper layout) or ``("x", "y")`` (floor).
    """

    low: tuple[float, float]
    high: tuple[float, float]
    axes: tuple[str, str] = ("x", "z")

    def __post_init__(self) -> None:
        low = tuple(float(v) for v in self.low)
        high = tuple(float(v) for v in self.high)
        if len(low) != 2 or len(high) != 2 or len(self.axes) != 2:
            raise ValueError("an area has two axes: low, high and axes need two entries each")
        if not all(math.isfinite(v) for v in (*low, *high)):
            raise ValueError(f"area bounds must be finite (m), got {low} .. {high}")
        if not (low[0] <= high[0] and low[1] <= high[1]):
            raise ValueError(f"area needs low <= high on both axes (m), got {low} .. {high}")
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)
        object.__setattr__(self, "axes", tuple(str(a) for a in self.axes))

    def bounds(self, axis: str) -> tuple[float, float]:
        """(low, high) (m) of the axis named ``axis``."""
        if axis not in self.axes:
            raise ValueError(f"axis must be one of {self.axes}, got {axis!r}")
        i = self.axes.index(axis)
        return self.low[i], self.high[i]

    @property
    def size(self) -> tuple[float, float]:
        """Side lengths (m) along the two axes."""
        return (self.high[0] - self.low[0], self.high[1] - self.low[1])

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(low0, high0, low1, high1) (m), as matplotlib's ``imshow(extent=...)`` wants it."""
        return (self.low[0], self.high[0], self.low[1], self.high[1])

    def contains(self, goals: np.ndarray, tol: float = 1e-12) -> np.ndarray:
        """(...,) bools: whether goals (..., 2) (m) lie in the area, edges (+ ``tol``) included."""
        g = finite_vectors("goals", goals, width=2)
        low, high = np.asarray(self.low), np.asarray(self.high)
        return np.all((g >= low - tol) & (g <= high + tol), axis=-1)

    def shrunk(self, margin: float) -> Area:
        """The area shrunk by ``margin`` (m) on every edge (the paper's "reduced" area).

        A margin of half a side leaves a line (the paper's 1 m grid on its 2 m high area).

        Raises:
            ValueError: for a negative margin or one larger than half a side.
        """
        margin = float(margin)
        if not (math.isfinite(margin) and margin >= 0.0):
            raise ValueError(f"margin must be a non-negative length (m), got {margin}")
        return Area(
            (self.low[0] + margin, self.low[1] + margin),
            (self.high[0] - margin, self.high[1] - margin),
            self.axes,
        )

    def sample(self, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
        """Baskets drawn uniformly over the area from ``rng``: (2,) if ``n`` is None, else
        (n, 2) (m)."""
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        if n is None:
            return rng.uniform(self.low, self.high)
        if int(n) < 0:
            raise ValueError(f"n must be a non-negative integer, got {n}")
        return rng.uniform(self.low, self.high, size=(int(n), 2))

    def grid(self, spacing: float) -> np.ndarray:
        """(n, 2) goals (m) on a square grid of ``spacing`` (m), edges included.

        Order: first-axis-major (the first axis varies slowest):
        ``goals[i * n_1 + j] = (a_i, b_j)``. Spacing 1.0 / 0.5 / 0.25 m gives
        15 / 45 / 153 goals on the paper's area.

        Raises:
            ValueError: if ``spacing`` is not positive or the sides are not integer
                multiples of it.
        """
        n_0, n_1 = self.grid_shape(spacing)
        first = np.linspace(self.low[0], self.high[0], n_0)
        second = np.linspace(self.low[1], self.high[1], n_1)
        aa, bb = np.meshgrid(first, second, indexing="ij")
        return np.stack([aa.ravel(), bb.ravel()], axis=-1)

    def grid_shape(self, spacing: float) -> tuple[int, int]:
        """Number of grid lines (n_0, n_1) along the two axes for ``spacing`` (m)."""
        try:
            spacing = float(spacing)
        except (TypeError, ValueError):
            raise ValueError(f"grid spacing must be a number (m), got {spacing!r}") from None
        if not (math.isfinite(spacing) and spacing > 0.0):
            raise ValueError(f"grid spacing must be positive and finite (m), got {spacing}")
        counts = []
        for side in self.size:
            steps = side / spacing
            if abs(steps - round(steps)) > 1e-9 * max(1.0, steps) or round(steps) < 1:
                raise ValueError(
                    f"area sides {self.size} m must be integer multiples of the grid "
                    f"spacing, got {spacing} m"
                )
            counts.append(round(steps) + 1)
        return counts[0], counts[1]

    def test_grid(self) -> np.ndarray:
        """The paper's 2.5 cm test grid over the area, first-axis-major (13041 goals on the
        paper's area)."""
        return self.grid(TEST_GRID_SPACING)

    def to_dict(self) -> dict[str, list]:
        """JSON-serializable form (m), e.g. for a library's ``meta``."""
        return {"low": list(self.low), "high": list(self.high), "axes": list(self.axes)}


@dataclass(frozen=True)
class Layout:
    """Where the goal area lies in the world (z up, the arm throws towards +x).

    Attributes:
        name: ``"paper"`` or ``"floor"``.
        area: the goal area in observation coordinates (m).
        rim_height: the rim's fixed height (m) when the area's axes are (x, y); None when
            the second axis is the height itself (the paper's throwing plane y = 0).
    """

    name: str
    area: Area
    rim_height: float | None

    def goal_xyz(self, goals: np.ndarray) -> np.ndarray:
        """World positions (..., 3) (m) of the rim centre for goals (..., 2) (m)."""
        g = numeric_array(goals, "goals", "a numeric array of shape (..., 2)")
        if g.ndim < 1 or g.shape[-1] != 2:
            raise ValueError(f"goals must have shape (..., 2), got {g.shape}")
        out = np.zeros((*g.shape[:-1], 3))
        out[..., 0] = g[..., 0]
        if self.rim_height is None:
            out[..., 2] = g[..., 1]
        else:
            out[..., 1], out[..., 2] = g[..., 1], self.rim_height
        return out


PAPER = Layout("paper", Area((1.2, 0.1), (5.2, 2.1), ("x", "z")), None)
"""The paper's layout: the rim centre at (x, 0, z), x in [1.2, 5.2] m (1.7 to 5.7 m from the
robot's base), z in [0.1, 2.1] m."""
FLOOR_RIM_HEIGHT = 0.15
"""Rim height (m) of the basket standing on the floor (the 0.15 m deep cup rests on it)."""
FLOOR = Layout("floor", Area((1.2, -1.0), (5.2, 1.0), ("x", "y")), FLOOR_RIM_HEIGHT)
"""The floor layout (``BasketThrowFloor-v0``): the basket at (x, y), x in [1.2, 5.2] m,
y in [-1, 1] m, rim at :data:`FLOOR_RIM_HEIGHT`."""
PAPER_AREA = PAPER.area
FLOOR_AREA = FLOOR.area
LAYOUTS: dict[str, Layout] = {PAPER.name: PAPER, FLOOR.name: FLOOR}


def get_layout(layout: str | Layout) -> Layout:
    """The :class:`Layout` named ``layout`` (a :class:`Layout` is returned as is)."""
    if isinstance(layout, Layout):
        return layout
    if layout not in LAYOUTS:
        raise ValueError(f"layout must be one of {tuple(LAYOUTS)}, got {layout!r}")
    return LAYOUTS[layout]


def goal_xyz(goals: np.ndarray, layout: str | Layout = "paper") -> np.ndarray:
    """World position (..., 3) (m) of the basket's rim centre for observations (..., 2)."""
    return get_layout(layout).goal_xyz(goals)


class Outcome(NamedTuple):
    """The judge's verdict on one throw (scalars) or Q throws (arrays (Q,) / (Q, 3)).

    Attributes:
        error_m: the error (m), clipped at ``max_error``; ``max_error`` if unstable.
        is_success: error below :data:`SUCCESS_RADIUS` and the simulation stable.
        crossing_point: (..., 3) where the ball's centre comes down through the rim plane
            (m); the flight's apex if it never does; zeros if unstable.
        reached: whether the ball comes down through the rim plane at all.
    """

    error_m: np.ndarray
    is_success: np.ndarray
    crossing_point: np.ndarray
    reached: np.ndarray


def judge(
    release_pos: np.ndarray,
    release_vel: np.ndarray,
    basket: np.ndarray,
    unstable: bool | np.ndarray = False,
    max_error: float = MAX_ERROR,
) -> Outcome:
    """Judge throws from their release states: error (m) and success.

    Args:
        release_pos: (..., 3) ball-centre position at release (m).
        release_vel: (..., 3) ball-centre velocity at release (m/s).
        basket: (..., 3) the basket's rim centre in the world (m) (see :func:`goal_xyz`).
        unstable: (...) whether the simulation diverged (its release state is then ignored).
        max_error: the clip of the error and the score of an unstable throw (m); ``inf``
            gives the paper's unclipped ideal judge.

    Returns:
        An :class:`Outcome`; arrays with the leading shape of the inputs (0-d for one throw).
    """
    max_error = float(max_error)
    if not (max_error > 0):
        raise ValueError(f"max_error must be a positive length (m), got {max_error}")
    unstable = numeric_array(unstable, "unstable", "booleans").astype(bool)
    pos = np.where(unstable[..., None], 0.0, numeric_array(release_pos, "release_pos"))
    vel = np.where(unstable[..., None], 0.0, numeric_array(release_vel, "release_vel"))
    raw, crossing = miss_and_crossing(pos, vel, basket)
    error = np.where(unstable, max_error, np.minimum(raw, max_error))
    point = np.where(unstable[..., None], 0.0, crossing.point)
    reached = crossing.reached & ~unstable
    return Outcome(
        error_m=np.asarray(error, dtype=float),
        is_success=(error < SUCCESS_RADIUS) & ~unstable,
        crossing_point=point,
        reached=np.asarray(reached, dtype=bool),
    )


def goal_observation(baskets: np.ndarray, layout: str = "paper") -> dict[str, np.ndarray]:
    """The goal env's observation at ``reset`` for baskets (2,) or (B, 2) in the layout's
    coordinates (m): ``observation`` (..., 1) zeros, ``achieved_goal`` (..., 3) zeros (no
    throw yet) and ``desired_goal`` (..., 3), the rim centres in the world (m), float64.
    A goal agent acts on this for a plain ``BasketThrow-v0`` basket."""
    desired = get_layout(layout).goal_xyz(baskets)
    lead = desired.shape[:-1]
    return {
        "observation": np.zeros((*lead, 1)),
        "achieved_goal": np.zeros((*lead, 3)),
        "desired_goal": desired,
    }
