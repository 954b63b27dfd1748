"""Residual RL on the paper's synthesizer: the agent corrects LWR's action (TossingBot-style).

:class:`ResidualLWR` is the residual on a single env, the name RL Zoo gives it in
``env_wrapper`` (:data:`~baselines.rl.defaults.RESIDUAL_LWR`): the transform
:class:`~baselines.rl.residual_map.ResidualMap` (the base synthesizer fitted on its
examples and the map (basket, residual) -> env action; defined in the light
:mod:`baselines.rl.residual_map`, re-exported here) applied to the env's actions. An
agent's record stores the spec, and its files the base fitted (``<name>_base.npz``): no
pickle.
"""

from __future__ import annotations

import gymnasium as gym

from baselines.rl.defaults import DEFAULT_GRID
from baselines.rl.residual_map import ResidualMap
from baselines.rl.residual_spec import DEFAULT_ENTRIES, DEFAULT_SCALE, ResidualSpec
from baselines.rl.transforms import TransformedEnv
from baselines.synthesizers import PAPER_LWR

__all__ = ["ResidualLWR", "ResidualMap"]


class ResidualLWR(TransformedEnv):
    """``BasketThrow-v0`` whose action is a bounded correction of LWR's action.

    Action space ``Box(-1, 1, (d,), float32)``; the env receives the :class:`ResidualMap`
    of the basket of the last reset and the action.

    Args:
        env: a ``BasketThrow-v0`` env (possibly wrapped, e.g. in ``FixedBaskets``).
        scale, entries, grid, method, velocities: see
            :class:`~baselines.rl.residual_spec.ResidualSpec`; used when ``spec`` is None.
        spec: the residual's settings (a stored agent's).
    """

    def __init__(
        self,
        env: gym.Env,
        scale: float = DEFAULT_SCALE,
        entries: str = DEFAULT_ENTRIES,
        grid: float = DEFAULT_GRID,
        method: str = PAPER_LWR.name,
        velocities: bool = True,
        spec: ResidualSpec | None = None,
    ) -> None:
        gym.utils.RecordConstructorArgs.__init__(
            self,
            scale=scale,
            entries=entries,
            grid=grid,
            method=method,
            velocities=velocities,
            spec=spec,
        )
        spec = ResidualSpec(scale, entries, grid, method, velocities) if spec is None else spec
        super().__init__(env, ResidualMap(spec, env))
