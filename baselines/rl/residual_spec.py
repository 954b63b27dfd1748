"""What a residual agent corrects and by how much: :class:`ResidualSpec`, stored in the
agent's record as ``"residual"`` (:mod:`baselines.rl.residual` builds the transform).

The env's action is the base synthesizer's action for the basket (by default the paper's
LWR, Eq. 6, fitted on the 45-example joint-space library) plus a bounded correction on
some of its entries::

    env_action = clip(base(basket), -1, 1);  env_action[entries] += scale * clip(a, -1, 1)

clipped to [-1, 1] again, with the agent's action a in [-1, 1]^d (d = the number of
corrected entries). ``scale`` is in the env's normalized action units (1 = half the
entry's physical range: 0.65 s for T with the default ``duration_range``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from baselines.rl.defaults import DEFAULT_GRID
from baselines.synthesizers import PAPER_LWR, method_named
from throw_env.codec import SplineActionCodec
from throw_env.demos import DESIGN_VERSION

__all__ = ["DEFAULT_ENTRIES", "DEFAULT_SCALE", "ENTRIES", "ResidualSpec"]

ENTRIES = ("duration", "timing", "all")
"""Which action entries the residual corrects: T only, T and s_r, or every entry."""
DEFAULT_ENTRIES = "duration"
"""T only: LWR's miss lies along the throwing direction and T's entry moves the ball
along it (``scripts/probe_residual.py`` measures this; docs/ reports it)."""
DEFAULT_SCALE = 0.05
"""Residual bound (env action units; ±32.5 ms on T), the shipped agent's (how much of
LWR's needed correction it reaches: ``scripts/probe_residual.py``)."""


@dataclass(frozen=True)
class ResidualSpec:
    """What the residual adds to and how: stored in the agent's record as ``"residual"``.

    Attributes:
        scale: bound of the correction (env action units), > 0.
        entries: one of :data:`ENTRIES`.
        grid: training-grid side (m) of the joint-space example library LWR is fitted on
            (``throw_env.demos.make_library(grid, space="joint")``; 0.5: 45 examples).
        method: the base synthesizer, a name of ``baselines.synthesizers.METHODS``.
        velocities: whether its criterion includes the examples' velocities (Table I).
        design: the version of the example throws' design (``throw_env.demos.DESIGN_VERSION``
            when the agent was trained): LWR is refitted on them when an agent loads.
    """

    scale: float = DEFAULT_SCALE
    entries: str = DEFAULT_ENTRIES
    grid: float = DEFAULT_GRID
    method: str = PAPER_LWR.name
    velocities: bool = True
    design: str = DESIGN_VERSION

    def __post_init__(self) -> None:
        scale = float(self.scale)
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(
                f"residual scale must be a positive number (action units), got {self.scale}"
            )
        if self.entries not in ENTRIES:
            raise ValueError(f"residual entries must be one of {ENTRIES}, got {self.entries!r}")
        if not (np.isfinite(float(self.grid)) and float(self.grid) > 0):
            raise ValueError(f"grid must be a positive length (m), got {self.grid}")
        method_named(self.method)  # raises for an unknown name
        object.__setattr__(self, "scale", scale)
        object.__setattr__(self, "grid", float(self.grid))
        object.__setattr__(self, "velocities", bool(self.velocities))

    def indices(self, codec: SplineActionCodec) -> np.ndarray:
        """The corrected entries of ``codec``'s action (T is entry ``size - 2``, s_r the last)."""
        d = codec.size
        return {
            "duration": np.array([d - 2]),
            "timing": np.array([d - 2, d - 1]),
            "all": np.arange(d),
        }[self.entries]

    def to_dict(self) -> dict[str, Any]:
        """JSON-serializable record; :meth:`from_dict` rebuilds an equal spec."""
        return asdict(self)

    @classmethod
    def from_dict(cls, record: Any) -> ResidualSpec:
        """The spec of a :meth:`to_dict` record (or of a YAML ``env_wrapper`` entry's
        keyword arguments).

        Raises:
            ValueError: for a record that is not a dict of the spec's fields.
        """
        names = {f.name for f in fields(cls)}
        if not isinstance(record, dict) or not set(record) <= names:
            raise ValueError(
                f"a residual record is a dict with keys among {sorted(names)}, got {record!r}"
            )
        return cls(**record)
