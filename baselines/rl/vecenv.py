"""The VecEnvs SB3 agents train on: the native vector env with the action box, or SB3's own.

- :class:`VecActionBox`: maps a batch of actions in [-1, 1] through an
  :class:`~throw_env.codec.ActionBox` onto the env's actions (:meth:`ActionBox.to_env`,
  the mapping :class:`~baselines.rl.wrappers.LibraryBox` applies to one action);
- :func:`vector_vec_env`: ``throw_env.sb3_vec.make_sb3_vec_env`` (N throws per step on
  the cores, :func:`env_threads`), boxed and monitored;
- :func:`sb3_vec_env`: SB3's ``make_vec_env`` over single envs (``SubprocVecEnv`` or
  ``DummyVecEnv``), each wrapped in ``LibraryBox`` and ``Monitor``.

Both give the same observations, rewards and dones for the same seed (sub-env i is seeded
``seed + i``), so an agent trains to the same weights on either.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper, VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn

from throw_env.codec import ActionBox

__all__ = [
    "INFO_KEYWORDS",
    "MONITOR_FILE",
    "VecActionBox",
    "env_threads",
    "sb3_vec_env",
    "vector_vec_env",
]

INFO_KEYWORDS = ("is_success", "error_m")
"""The throw's info entries every Monitor log row holds besides return, length and time."""
MONITOR_FILE = "monitor.csv"
"""The vector env's Monitor log in its folder (SB3's single envs write ``<i>.monitor.csv``)."""


class VecActionBox(VecEnvWrapper):
    """Actions in [-1, 1] mapped through ``box`` onto the wrapped VecEnv's actions.

    Each (N, D) batch goes to the wrapped VecEnv as ``box.to_env(actions)`` (float32): the
    action each sub-env receives is exactly what :class:`~baselines.rl.wrappers.LibraryBox`
    gives for that row.

    Args:
        venv: a VecEnv of ``BasketThrow-v0`` sub-envs.
        box: the sub-box of their action space the agent acts in.

    Attributes:
        box: the :class:`~throw_env.codec.ActionBox` actions map through.
    """

    def __init__(self, venv: VecEnv, box: ActionBox) -> None:
        if not isinstance(box, ActionBox):
            raise TypeError(f"box must be an ActionBox, got {type(box).__name__}")
        if box.low.shape != venv.action_space.shape:
            raise ValueError(
                f"the box has {box.low.size} entries, the env's action {venv.action_space.shape}"
            )
        space = gym.spaces.Box(-1.0, 1.0, venv.action_space.shape, np.float32)
        super().__init__(venv, action_space=space)
        self.box = box

    def step_async(self, actions: np.ndarray) -> None:
        """Send the env's actions (N, D) float32 for the box's ``actions`` (N, D)."""
        self.venv.step_async(self.box.to_env(actions))

    def step_wait(self) -> VecEnvStepReturn:
        return self.venv.step_wait()

    def reset(self) -> VecEnvObs:
        return self.venv.reset()


def env_threads(n_envs: int, n_threads: int | None = None) -> int:
    """The vector env's simulating threads: ``n_threads`` if given, else
    :func:`throw_env.executor.default_threads` of ``n_envs`` throws per step."""
    from throw_env.executor import default_threads

    return default_threads(n_envs) if n_threads is None else int(n_threads)


def _monitor_path(monitor_dir: str | Path | None) -> str | None:
    if monitor_dir is None:
        return None
    os.makedirs(monitor_dir, exist_ok=True)
    return os.path.join(monitor_dir, MONITOR_FILE)


def vector_vec_env(
    env_id: str,
    n_envs: int,
    seed: int,
    box: ActionBox | None = None,
    monitor_dir: str | Path | None = None,
    env_kwargs: dict[str, Any] | None = None,
    n_threads: int | None = None,
    residual: Any = None,
) -> VecEnv:
    """``VecMonitor(VecActionBox(make_sb3_vec_env(...)))``: N throws per step on the cores.

    Args:
        env_id: the registered env (``"BasketThrow-v0"``).
        n_envs: sub-envs, i.e. throws per step.
        seed: sub-env i is seeded ``seed + i`` at the first reset.
        box: act inside this sub-box (None: the env's own box).
        monitor_dir: folder of the Monitor log :data:`MONITOR_FILE` (None: not written).
        env_kwargs: the env's arguments (``render_mode`` must be None or absent).
        n_threads: simulating threads (None: :func:`env_threads`).
        residual: a :class:`~baselines.rl.residual.ResidualSpec`: the actions are
            corrections of LWR's (:class:`~baselines.rl.residual.VecResidual`; ``box`` is
            then not used), or None.
    """
    from throw_env.sb3_vec import make_sb3_vec_env

    kwargs = dict(env_kwargs or {})
    if kwargs.pop("render_mode", None) is not None:
        raise ValueError("the vector env does not render: train with render_mode=None")
    threads = env_threads(n_envs, n_threads)
    venv: VecEnv = make_sb3_vec_env(
        env_id, n_envs, seed, monitor=False, n_threads=threads, **kwargs
    )
    venv.spec = venv.venv.spec  # VecMonitor's log header names the env from it
    if residual is not None:
        from baselines.rl.residual import ResidualMap, VecResidual

        venv = VecResidual(venv, ResidualMap.for_codec(residual, venv.venv.codec))
    elif box is not None:
        venv = VecActionBox(venv, box)
    return VecMonitor(venv, _monitor_path(monitor_dir), info_keywords=INFO_KEYWORDS)


def sb3_vec_env(
    env_id: str,
    n_envs: int,
    seed: int,
    subproc: bool,
    wrap: Any,
    monitor_dir: str | Path | None = None,
    env_kwargs: dict[str, Any] | None = None,
) -> VecEnv:
    """SB3's ``make_vec_env`` of ``n_envs`` single envs, each ``wrap(env)`` then ``Monitor``
    (logs ``<i>.monitor.csv`` in ``monitor_dir``), env i seeded ``seed + i``; a
    ``SubprocVecEnv`` (needs an ``if __name__ == "__main__":`` guard in scripts) or a
    ``DummyVecEnv``."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    return make_vec_env(
        env_id,
        n_envs=int(n_envs),
        seed=int(seed),
        monitor_dir=None if monitor_dir is None else str(monitor_dir),
        wrapper_class=wrap,
        env_kwargs=env_kwargs,
        vec_env_cls=SubprocVecEnv if subproc else DummyVecEnv,
        monitor_kwargs={"info_keywords": INFO_KEYWORDS},
    )
