"""Residual RL on the paper's synthesizer: the agent corrects LWR's action (TossingBot-style).

:class:`ResidualMap` is the transform (:class:`~baselines.rl.transforms.ActionTransform`)
of a :class:`~baselines.rl.residual_spec.ResidualSpec`: the base synthesizer fitted on its
examples, and the map (basket, residual) -> env action. a = 0 gives LWR's throw exactly
(the float32 base action is added 0.0 in float64 and cast back). :class:`ResidualLWR` is
it on a single env, the name RL Zoo gives it in ``env_wrapper``
(:data:`~baselines.rl.defaults.RESIDUAL_LWR`). An agent's record stores the spec; loading
refits LWR from it (the library is rebuilt from its cache): no pickle.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from baselines.policies import SynthesisPolicy
from baselines.rl.defaults import DEFAULT_GRID, ENV_ID
from baselines.rl.residual_spec import DEFAULT_ENTRIES, DEFAULT_SCALE, ResidualSpec
from baselines.rl.transforms import TransformedEnv
from baselines.synthesizers import PAPER_LWR, method_named
from throw_env.codec import SplineActionCodec
from throw_env.demos import DESIGN_VERSION

__all__ = ["ResidualLWR", "ResidualMap"]


class ResidualMap:
    """The fitted base synthesizer and the map (basket, residual) -> env action.

    Args:
        spec: the residual's settings.
        env: a ``BasketThrow-v0`` env (only its codec and spaces are used).

    Raises:
        ValueError: if this package's example design is not the one ``spec`` names.

    Attributes:
        spec, codec, indices: the settings, the env's codec, the corrected entries.
        base_policy: the fitted synthesizer as a :class:`~baselines.policies.SynthesisPolicy`.
        action_space, env_action_shape: ``Box(-1, 1, (d,), float32)`` and ``(D,)``.
    """

    def __init__(self, spec: ResidualSpec, env: gym.Env) -> None:
        from throw_env.demos import make_library

        if not isinstance(spec, ResidualSpec):
            raise TypeError(f"spec must be a ResidualSpec, got {type(spec).__name__}")
        if spec.design != DESIGN_VERSION:
            raise ValueError(
                f"the residual was learned on LWR of the example design {spec.design!r}; this "
                f"package designs {DESIGN_VERSION!r}: the base throws would differ"
            )
        self.spec = spec
        self.codec: SplineActionCodec = env.unwrapped.codec
        library = make_library(spec.grid, space="joint")
        synth = method_named(spec.method).fitted(spec.velocities, self.codec.knots, library)
        self.base_policy = SynthesisPolicy(synth, env)
        self.indices = spec.indices(self.codec)
        self.env_action_shape = (self.codec.size,)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (len(self.indices),), np.float32)

    @classmethod
    def for_codec(cls, spec: ResidualSpec, codec: SplineActionCodec) -> ResidualMap:
        """The map on the env of ``codec`` (a probe ``BasketThrow-v0`` made and closed)."""
        env = gym.make(
            ENV_ID,
            knots=np.array(codec.knots),
            duration_range=codec.duration_range,
            release_phase_range=codec.release_phase_range,
        )
        try:
            if env.unwrapped.codec != codec:
                raise ValueError(f"no BasketThrow-v0 has the codec {codec}")
            return cls(spec, env)
        finally:
            env.close()

    def base(self, observations: np.ndarray) -> np.ndarray:
        """The base synthesizer's actions (B, D) float32 for baskets (B, 2) (m)."""
        return self.base_policy.predict(np.atleast_2d(observations))[0]

    def to_env(self, base: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """Env actions (B, D) float32: ``base`` (B, D) plus ``scale`` times the residual
        (B, d), clipped to [-1, 1] (both)."""
        a = np.clip(np.asarray(residual, dtype=np.float64).reshape(len(base), -1), -1.0, 1.0)
        if a.shape[1] != len(self.indices):
            raise ValueError(f"the residual has {a.shape[1]} entries, expected {len(self.indices)}")
        out = np.asarray(base, dtype=np.float64).copy()
        out[:, self.indices] += self.spec.scale * a
        return np.clip(out, -1.0, 1.0).astype(np.float32)

    def __call__(self, observations: np.ndarray | None, actions: np.ndarray) -> np.ndarray:
        """Env actions (B, D) float32: the base synthesizer's for the baskets
        ``observations`` (B, 2) (m) plus the residuals ``actions`` (B, d)."""
        if observations is None:
            raise RuntimeError("call reset() before step(): the residual needs the basket")
        return self.to_env(self.base(observations), actions)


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
