"""Action transforms: what an agent's action means in the env, written once, applied anywhere.

An :class:`ActionTransform` maps a batch of the agent's actions, with the observations they
answer, onto the env's actions: ``transform(observations (B, ...), actions (B, d)) -> env
actions (B, D) float32``. Two exist: the action box the examples span
(:class:`~baselines.rl.library_box.BoxTransform`) and the residual on the paper's LWR
(:class:`~baselines.rl.residual.ResidualMap`). Each applies, through one adapter each, to

- a single env: :class:`TransformedEnv` (Gymnasium's ``TransformAction``);
- a Gymnasium vector env: :class:`TransformedVectorEnv` (``gymnasium.wrappers.vector.
  TransformAction``);
- an SB3 ``VecEnv``: :class:`VecTransform` (SB3's ``VecEnvWrapper``);

and a trained agent (:class:`~baselines.rl.agent.ThrowAgent`) calls it on its policy's
actions. Every adapter hands the transform the observations of the last reset or step, the
baskets the actions are thrown at (None before the first reset: a transform that needs them
raises ``RuntimeError``).
"""

from __future__ import annotations

from typing import Any, Protocol

import gymnasium as gym
import numpy as np
from gymnasium.vector import VectorEnv
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn

__all__ = ["ActionTransform", "TransformedEnv", "TransformedVectorEnv", "VecTransform"]


class ActionTransform(Protocol):
    """The agent's actions -> the env's actions.

    Attributes:
        action_space: the agent's action space, ``Box(-1, 1, (d,), float32)``.
        env_action_shape: the env's action shape ``(D,)`` it maps onto.
    """

    action_space: gym.spaces.Box
    env_action_shape: tuple[int, ...]

    def __call__(self, observations: Any, actions: np.ndarray) -> np.ndarray:
        """Env actions (B, D) float32 for the agent's ``actions`` (B, d) at ``observations``
        (B, ...), the baskets (m) they are thrown at (None: not known yet)."""
        ...


def _check(transform: ActionTransform, env_space: gym.Space) -> None:
    if tuple(env_space.shape) != tuple(transform.env_action_shape):
        raise ValueError(
            f"the transform maps onto actions of shape {tuple(transform.env_action_shape)}, "
            f"the env's action has {env_space.shape}"
        )


def _one(observation: Any) -> Any:
    """A batch of one observation (an array, or a Dict observation's arrays)."""
    if isinstance(observation, dict):
        return {k: np.asarray(v)[None] for k, v in observation.items()}
    return np.asarray(observation)[None]


class TransformedEnv(gym.wrappers.TransformAction):
    """A single env acting through ``transform``: its action space is the transform's.

    Args:
        env: a ``BasketThrow-v0`` env (possibly wrapped).
        transform: the :class:`ActionTransform`.
    """

    def __init__(self, env: gym.Env, transform: ActionTransform) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, transform=transform, _disable_deepcopy=True)
        _check(transform, env.action_space)
        super().__init__(env, self._env_action, transform.action_space)
        self.transform = transform
        self._observation: Any = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Reset, and keep the observation (the basket) the next action answers."""
        obs, info = self.env.reset(seed=seed, options=options)
        self._observation = obs
        return obs, info

    def _env_action(self, action: np.ndarray) -> np.ndarray:
        observations = None if self._observation is None else _one(self._observation)
        return self.transform(observations, np.asarray(action)[None])[0]


class TransformedVectorEnv(gym.wrappers.vector.TransformAction):
    """A Gymnasium vector env acting through ``transform`` (each step throws every sub-env).

    Args:
        env: a vector env of ``BasketThrow-v0``.
        transform: the :class:`ActionTransform`.
    """

    def __init__(self, env: VectorEnv, transform: ActionTransform) -> None:
        _check(transform, env.single_action_space)
        super().__init__(env, self._env_actions, single_action_space=transform.action_space)
        self.transform = transform
        self._observations: Any = None

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset, and keep the observations the next actions answer."""
        obs, info = self.env.reset(**kwargs)
        self._observations = obs
        return obs, info

    def step(self, actions: np.ndarray) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        """Step, and keep the new observations (the sub-envs are reset in the same step)."""
        obs, rewards, terminated, truncated, info = super().step(actions)
        self._observations = obs
        return obs, rewards, terminated, truncated, info

    def _env_actions(self, actions: np.ndarray) -> np.ndarray:
        return self.transform(self._observations, actions)


class VecTransform(VecEnvWrapper):
    """An SB3 ``VecEnv`` acting through ``transform``.

    Args:
        venv: a VecEnv of ``BasketThrow-v0`` sub-envs.
        transform: the :class:`ActionTransform`.
    """

    def __init__(self, venv: VecEnv, transform: ActionTransform) -> None:
        _check(transform, venv.action_space)
        super().__init__(venv, action_space=transform.action_space)
        self.transform = transform
        self._observations: Any = None

    def reset(self) -> VecEnvObs:
        """Reset, and keep the observations the next actions answer."""
        self._observations = self.venv.reset()
        return self._observations

    def step_async(self, actions: np.ndarray) -> None:
        """Send the env's actions (N, D) float32 for the agent's ``actions`` (N, d)."""
        self.venv.step_async(self.transform(self._observations, actions))

    def step_wait(self) -> VecEnvStepReturn:
        """Wait for the step, and keep the new observations."""
        obs, rewards, dones, infos = self.venv.step_wait()
        self._observations = obs
        return obs, rewards, dones, infos
