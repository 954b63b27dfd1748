"""Learning a synthesizer's systematic miss on a robot as a smooth aim offset.

On a robot a command lands near, not at, the basket it was synthesized for: each instance
adds a systematic miss that varies smoothly over the area (its model mismatch, its mean
release delay) and a random spread about it (18 cm on the realistic robot, ``docs/robot.md``).
Relabeling each throw with its one measured landing gives every new example that spread;
an aim model instead averages it over many throws. It fits the distance offset

    b(a) = E[measured landing x' - a_x]

of the throws synthesized for baskets ``a`` (the paper's layout: a throw is relabeled at its
aimed height, so only the distance x' moves) as the tricube-weighted mean of the offsets
within the bandwidth h (m) (LWR's weighting), shrunk towards zero by a prior of weight
:data:`PRIOR_WEIGHT` (a basket with no throws near it is aimed at itself), and then aims
each basket t at the ``a`` whose landing is t on average: ``a = t - (b(a), 0)``, solved by
fixed-point iteration. A weighted mean, not a local linear fit: with a few noisy throws in
reach a local slope can exceed 1, and the iteration then runs off to the area's edge (the
first version did, after 50 throws: a 3.9 m miss).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synthesis.kernel import tricube
from synthesis.lwr import LWRSynthesizer, SynthesisBatch
from throw_env.task import PAPER_AREA, Area

__all__ = ["AIM_ITERATIONS", "PRIOR_WEIGHT", "AimModel", "AimedSynthesizer"]

AIM_ITERATIONS = 4
"""Fixed-point steps of :meth:`AimModel.aims_for`."""
_CHUNK = 512
"""Baskets per vectorized block of :meth:`AimModel.offset` (bounds its memory)."""
PRIOR_WEIGHT = 1.0
"""Weight of the prior offset 0 in :meth:`AimModel.offset` (a throw at the basket counts 1)."""


@dataclass(frozen=True)
class AimModel:
    """The distance offset b(a) (m) of the throws synthesized for baskets ``aims`` (n, 2)
    (m), each of which landed ``offsets`` (n,) (m) beyond its aim, estimated with the
    tricube kernel of ``bandwidth`` (m)."""

    aims: np.ndarray
    offsets: np.ndarray
    bandwidth: float

    def __post_init__(self) -> None:
        aims = np.asarray(self.aims, dtype=float).reshape(-1, 2)
        offsets = np.asarray(self.offsets, dtype=float).ravel()
        if len(offsets) != len(aims):
            raise ValueError(f"{len(aims)} aims but {len(offsets)} offsets")
        if not (np.isfinite(aims).all() and np.isfinite(offsets).all()):
            raise ValueError("aims and offsets must be finite")
        if not (np.isfinite(self.bandwidth) and self.bandwidth > 0):
            raise ValueError(f"bandwidth must be a positive distance (m), got {self.bandwidth}")
        object.__setattr__(self, "aims", aims)
        object.__setattr__(self, "offsets", offsets)
        object.__setattr__(self, "bandwidth", float(self.bandwidth))

    def offset(self, baskets: np.ndarray) -> np.ndarray:
        """b at baskets (Q, 2) (m): (Q,) the weighted mean offset (m); 0 where no throw lies
        within the bandwidth (and everywhere before the first throw)."""
        baskets = np.asarray(baskets, dtype=float).reshape(-1, 2)
        out = np.zeros(len(baskets))
        if len(self.aims):
            for start in range(0, len(baskets), _CHUNK):
                out[start : start + _CHUNK] = self._weighted_mean(baskets[start : start + _CHUNK])
        return out

    def _weighted_mean(self, baskets: np.ndarray) -> np.ndarray:
        """:meth:`offset` at a chunk of baskets (q, 2) (m)."""
        r = np.linalg.norm(self.aims[None, :, :] - baskets[:, None, :], axis=2) / self.bandwidth
        weight = tricube(r)  # (q, n)
        return (weight @ self.offsets) / (weight.sum(axis=1) + PRIOR_WEIGHT)

    def aims_for(self, baskets: np.ndarray, area: Area = PAPER_AREA) -> np.ndarray:
        """The aims (Q, 2) (m), kept in ``area``, whose throws land at baskets (Q, 2) (m) on
        average: ``a = t - (b(a), 0)``, :data:`AIM_ITERATIONS` fixed-point steps from
        ``a = t`` (no throws yet: the baskets themselves)."""
        targets = np.asarray(baskets, dtype=float).reshape(-1, 2)
        aims = targets.copy()
        if not len(self.aims):
            return aims
        low, high = np.asarray(area.low), np.asarray(area.high)
        for _ in range(AIM_ITERATIONS):
            aims = targets - np.column_stack([self.offset(aims), np.zeros(len(aims))])
            aims = np.clip(aims, low, high)
        return aims


class AimedSynthesizer:
    """A fitted synthesizer that synthesizes each basket at its :class:`AimModel` aim."""

    def __init__(self, synthesizer: LWRSynthesizer, model: AimModel) -> None:
        self.synthesizer = synthesizer
        """The synthesizer of the commands (unchanged by the aim model)."""
        self.model = model
        """Where each basket is aimed."""

    @property
    def knots(self) -> np.ndarray:
        """The synthesizer's knot vector (its movements' spline knots on [0, 1])."""
        return self.synthesizer.knots

    @property
    def goals(self) -> np.ndarray:
        """The synthesizer's example baskets (n, 2) (m)."""
        return self.synthesizer.goals

    def synthesize_batch(self, baskets: np.ndarray) -> SynthesisBatch:
        """The synthesizer's movements for baskets (Q, 2) (m), each synthesized at its aim."""
        return self.synthesizer.synthesize_batch(self.model.aims_for(baskets))
