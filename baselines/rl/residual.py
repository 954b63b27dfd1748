"""Residual RL on the paper's synthesizer: the agent corrects LWR's action (TossingBot-style).

The env's action is the base synthesizer's action for the basket (the paper's LWR, Eq. 6,
fitted on the 45-example joint-space library: :class:`ResidualSpec`) plus a bounded
correction on some of its entries::

    env_action = clip(base(basket), -1, 1);  env_action[entries] += scale * clip(a, -1, 1)

clipped to [-1, 1] again, with the agent's action a in [-1, 1]^d (d = the number of
corrected entries). ``scale`` is in the env's normalized action units (1 = half the
entry's physical range: 0.65 s for T with the default ``duration_range``). a = 0 gives
LWR's throw exactly (the float32 base action is added 0.0 in float64 and cast back).

The base action is computed when the basket is known, at reset (batched for a VecEnv:
``synthesize_batch``): :class:`ResidualLWR` (a ``gym.Wrapper``, so RL Zoo can name it in
``env_wrapper``), :class:`VecResidual` (the native vector env's batch) and
:class:`ResidualAgent` (a trained agent whose ``predict(basket)`` is the env's full action).
The spec is stored in the agent's record (``"residual"``); loading refits LWR from it (the
library is rebuilt from its cache, the fit takes ~0.05 s): no pickle.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn

from baselines import synthesizers
from baselines.policies import SynthesisPolicy
from baselines.rl.agent import ThrowAgent
from baselines.rl.hyperparams import RESIDUAL_LWR
from baselines.rl.wrappers import DEFAULT_GRID, ENV_ID
from throw_env.codec import SplineActionCodec
from throw_env.demos import DESIGN_VERSION

__all__ = [
    "DEFAULT_ENTRIES",
    "DEFAULT_SCALE",
    "ENTRIES",
    "PAPER_LWR",
    "RESIDUAL_LWR",
    "ResidualAgent",
    "ResidualLWR",
    "ResidualMap",
    "ResidualSpec",
    "VecResidual",
    "residual_spec",
]

PAPER_LWR = synthesizers.PAPER_LWR.name
"""The base synthesizer by default: the paper's LWR (Eq. 6, locally constant)."""
ENTRIES = ("duration", "timing", "all")
"""Which action entries the residual corrects: T only, T and s_r, or every entry."""
DEFAULT_ENTRIES = "duration"
"""T only. Measured by ``scripts/probe_residual.py`` (1500 random baskets, seed 0): LWR's
miss lies along the throwing direction (across it < 1e-8 m), and d(miss)/d(T's action
entry) has one sign over the whole area (-16.4 to -1.2 m per action unit), so this one
entry can cancel it: LWR plus the first-order T correction misses by 0.013 cm on average
(LWR alone: 1.36 cm)."""
DEFAULT_SCALE = 0.05
"""Residual bound (env action units; ±32.5 ms on T), the shipped agent's. The T corrections
that cancel LWR's misses on those baskets are 0.0035 action units on average (14x less)
and 0.0725 at most: 0.05 reaches the correction of 99.7 % of them (``share_within_scale``
of the probe); the rest, at the area's edges, it can only reduce."""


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
    method: str = PAPER_LWR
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
        synthesizers.method_named(self.method)  # raises for an unknown name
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
        """The spec of a :meth:`to_dict` record.

        Raises:
            ValueError: for a record that is not a dict of the spec's fields.
        """
        names = {f.name for f in fields(cls)}
        if not isinstance(record, dict) or not set(record) <= names:
            raise ValueError(
                f"a residual record is a dict with keys among {sorted(names)}, got {record!r}"
            )
        return cls(**record)


class ResidualMap:
    """The fitted base synthesizer and the map (base action, residual) -> env action.

    Args:
        spec: the residual's settings.
        env: a ``BasketThrow-v0`` env (only its codec and spaces are used).

    Raises:
        ValueError: if this package's example design is not the one ``spec`` names.

    Attributes:
        spec, codec, indices: the settings, the env's codec, the corrected entries.
        base_policy: the fitted synthesizer as a :class:`~baselines.policies.SynthesisPolicy`.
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
        synth = synthesizers.method_named(spec.method).fitted(
            spec.velocities, self.codec.knots, library
        )
        self.base_policy = SynthesisPolicy(synth, env)
        self.indices = spec.indices(self.codec)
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


class ResidualLWR(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """``BasketThrow-v0`` whose action is a bounded correction of LWR's action.

    Action space ``Box(-1, 1, (d,), float32)``; the env receives :meth:`ResidualMap.to_env`
    of LWR's action for the basket of the last reset. RL Zoo names it in ``env_wrapper``
    as :data:`RESIDUAL_LWR` with the keyword arguments below.

    Args:
        env: a ``BasketThrow-v0`` env (possibly wrapped, e.g. in ``FixedBaskets``).
        scale, entries, grid, method, velocities: see :class:`ResidualSpec`; used when
            ``spec`` is None.
        spec: the residual's settings (a stored agent's).
    """

    def __init__(
        self,
        env: gym.Env,
        scale: float = DEFAULT_SCALE,
        entries: str = DEFAULT_ENTRIES,
        grid: float = DEFAULT_GRID,
        method: str = PAPER_LWR,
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
        gym.Wrapper.__init__(self, env)
        spec = ResidualSpec(scale, entries, grid, method, velocities) if spec is None else spec
        self.residual = ResidualMap(spec, env)
        self.action_space = self.residual.action_space
        self._base: np.ndarray | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset, and synthesize LWR's action for the new basket."""
        obs, info = self.env.reset(seed=seed, options=options)
        self._base = self.residual.base(obs)
        return obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Throw LWR's action plus ``scale`` times ``action`` (d,)."""
        if self._base is None:
            raise RuntimeError("call reset() before step()")
        return self.env.step(self.residual.to_env(self._base, action)[0])


class VecResidual(VecEnvWrapper):
    """The residual on a VecEnv of ``BasketThrow-v0``: each (N, d) batch of residuals goes to
    the wrapped VecEnv as LWR's actions (N, D) for the current baskets plus the residual.
    LWR's actions are synthesized as one batch whenever new baskets arrive (reset, and every
    step: each step ends every sub-env's episode)."""

    def __init__(self, venv: VecEnv, residual: ResidualMap) -> None:
        if venv.action_space.shape != (residual.codec.size,):
            raise ValueError(
                f"the env's action {venv.action_space.shape} is not the codec's "
                f"({residual.codec.size},)"
            )
        super().__init__(venv, action_space=residual.action_space)
        self.residual = residual
        self._base: np.ndarray | None = None

    def reset(self) -> VecEnvObs:
        obs = self.venv.reset()
        self._base = self.residual.base(obs)
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Send LWR's actions plus ``scale`` times the residuals ``actions`` (N, d)."""
        if self._base is None:
            raise RuntimeError("call reset() before step_async()")
        self.venv.step_async(self.residual.to_env(self._base, actions))

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        self._base = self.residual.base(obs)
        return obs, rewards, dones, infos


class ResidualAgent(ThrowAgent):
    """A trained residual policy on LWR: ``predict(basket)`` returns the env's full action.

    Args:
        model: the SB3 policy network (outputs the residual, d entries).
        residual: the :class:`ResidualMap` its residual is added through.
        metadata: its record.
    """

    def __init__(
        self, model: Any, residual: ResidualMap, metadata: dict[str, Any] | None = None
    ) -> None:
        self.residual = residual
        super().__init__(model, residual.codec, None, metadata)

    def _policy_actions(self) -> int:
        return len(self.residual.indices)

    def __repr__(self) -> str:
        algo = self.metadata.get("algo", "rl")
        spec = self.residual.spec
        n = len(self.residual.indices)
        return (
            f"ResidualAgent({algo}, {n} residual entries ({spec.entries}), scale {spec.scale}, "
            f"on {spec.method})"
        )

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """The env's actions (D,) or (B, D) float32 for baskets (2,) or (B, 2) (m): LWR's
        plus the policy's residual (SB3's argument order; ``state`` is passed on)."""
        obs = np.asarray(observation, dtype=np.float32)
        action, state = self.model.predict(
            obs, state=state, episode_start=episode_start, deterministic=deterministic
        )
        full = self.residual.to_env(self.residual.base(obs), action)
        return (full[0] if obs.ndim == 1 else full), state


def residual_spec(hp: dict[str, Any]) -> ResidualSpec | None:
    """The :class:`ResidualSpec` of the :data:`RESIDUAL_LWR` entry in a YAML entry's
    ``env_wrapper`` (RL Zoo format), or None if it lists none.

    Raises:
        ValueError: for unknown keyword arguments or bad values.
    """
    wrappers = hp.get("env_wrapper") or []
    if isinstance(wrappers, str | dict):
        wrappers = [wrappers]
    for w in wrappers:
        name = w if isinstance(w, str) else next(iter(w))
        if name == RESIDUAL_LWR:
            kwargs = {} if isinstance(w, str) else dict(w[name] or {})
            try:
                return ResidualSpec(**kwargs)
            except TypeError as exc:
                raise ValueError(f"{RESIDUAL_LWR}: {exc}") from None
    return None
