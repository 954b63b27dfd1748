"""Stable-Baselines3 on the native vector env: :class:`SB3VectorEnv` and :func:`make_sb3_vec_env`.

The adapter between the world (``throw_env``, which knows nothing of Stable-Baselines3) and
the RL layer:

    from baselines.rl.sb3_vec import make_sb3_vec_env
    venv = make_sb3_vec_env("BasketThrow-v0", n_envs=16, seed=0)  # VecMonitor'ed
    PPO("MlpPolicy", venv).learn(100_000)

Every ``step`` is N whole throws on every core (:class:`throw_env.vector.BasketThrowVectorEnv`);
the observations, rewards, dones and infos are those of SB3's ``DummyVecEnv`` over N
``BasketThrowEnv`` seeded the same way (every sub-env is done after each step and reset in
the same step; ``infos[i]["terminal_observation"]`` is the basket thrown at).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from baselines.rl.defaults import ENV_ID
from throw_env.vector import BasketThrowVectorEnv, throw_infos

__all__ = ["SB3VectorEnv", "make_sb3_vec_env"]


class SB3VectorEnv(VecEnv):
    """SB3's ``VecEnv`` interface over a :class:`BasketThrowVectorEnv`.

    Attributes and methods are the vector env's, shared by all sub-envs: ``get_attr(name)``
    gives its attribute once per index, ``env_method`` calls it once and repeats the result.

    Args:
        venv: the vector env (e.g. ``gym.make_vec("BasketThrow-v0", num_envs=N).unwrapped``).
    """

    def __init__(self, venv: BasketThrowVectorEnv) -> None:
        if not isinstance(venv, BasketThrowVectorEnv):
            raise TypeError(f"venv must be a BasketThrowVectorEnv, got {type(venv).__name__}")
        self.venv = venv
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        """Reset every sub-env with the seeds and options set since the last reset."""
        options = [o or None for o in self._options]
        obs, info = self.venv.reset(
            seed=list(self._seeds), options=None if not any(options) else options
        )
        self.reset_infos = [{"basket": info["basket"][i].copy()} for i in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Remember the (N, D) actions for :meth:`step_wait`."""
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        """Throw, and reset every sub-env; returns obs, rewards (float32), dones, infos."""
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        self._actions = None
        infos = throw_infos(info["final_info"])
        for i, one in enumerate(infos):
            one["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            one["terminal_observation"] = info["final_obs"][i]
        self.reset_infos = [{"basket": info["basket"][i].copy()} for i in range(self.num_envs)]
        return obs, rewards.astype(np.float32), terminated | truncated, infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        if len(list(self._get_indices(indices))) != self.num_envs:
            raise ValueError("the sub-envs share their attributes: set them for all at once")
        setattr(self.venv, attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._get_indices(indices)]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None for _ in range(self.num_envs)]


def make_sb3_vec_env(
    env_id: str = ENV_ID,
    n_envs: int = 8,
    seed: int | None = None,
    monitor: bool = True,
    **env_kwargs: Any,
) -> VecEnv:
    """N sub-envs of ``env_id`` as one SB3 ``VecEnv`` on the native vector env.

    Args:
        env_id: ``"BasketThrow-v0"`` or ``"BasketThrowFloor-v0"`` (``throw_env`` is imported).
        n_envs: throws per step.
        seed: sub-env i is seeded with seed + i at the first reset (None: random).
        monitor: wrap in SB3's ``VecMonitor`` (episode returns and lengths in the infos, for
            SB3's logger).
        env_kwargs: the env's arguments (``layout``, ``knots``, ``wn``, ...) and ``n_threads``.
    """
    import throw_env  # noqa: F401  (registers the envs)

    venv = gym.make_vec(env_id, num_envs=n_envs, **env_kwargs).unwrapped
    adapter = SB3VectorEnv(venv)
    if seed is not None:
        adapter.seed(seed)
    return VecMonitor(adapter) if monitor else adapter
