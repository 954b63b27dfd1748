"""The VecEnvs SB3 agents train and are evaluated on: :func:`make_env`.

- :func:`make_env`: the training VecEnv, seeded: the native vector env
  (:mod:`baselines.rl.sb3_vec`, N throws per step on the cores, :func:`env_threads`) with
  the action transform applied to the action batch (:class:`~baselines.rl.transforms.
  VecTransform`), or SB3's ``make_vec_env`` over single envs, each acting through the
  transform (:class:`~baselines.rl.transforms.TransformedEnv`) and ``Monitor``'ed;
- :class:`FixedBaskets`: reset cycles through a fixed list of baskets (evaluation).

Both kinds give the same observations, rewards and dones for the same seed (sub-env i is
seeded ``seed + i``), so an agent trains to the same weights on either.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecMonitor

from baselines.rl.defaults import ENV_ID, VEC_ENVS, VECTOR_ENV_IDS
from baselines.rl.library_box import BoxTransform
from baselines.rl.residual_spec import ResidualSpec
from baselines.rl.transforms import ActionTransform, TransformedEnv, VecTransform
from throw_env.codec import ActionBox, SplineActionCodec

__all__ = ["INFO_KEYWORDS", "MONITOR_FILE", "FixedBaskets", "env_threads", "make_env"]

INFO_KEYWORDS = ("is_success", "error_m")
"""The throw's info entries every Monitor log row holds besides return, length and time."""
MONITOR_FILE = "monitor.csv"
"""The vector env's Monitor log in its folder (SB3's single envs write ``<i>.monitor.csv``)."""


class FixedBaskets(gym.Wrapper):
    """Reset cycles through a fixed list of baskets (K, 2) (m) (for evaluation).

    Any K consecutive episodes cover every basket once, so an ``EvalCallback`` with
    ``n_eval_episodes=K`` on one env always judges the same set of baskets.
    """

    def __init__(self, env: gym.Env, baskets: np.ndarray) -> None:
        super().__init__(env)
        self.baskets = np.asarray(baskets, dtype=np.float64)
        if self.baskets.ndim != 2 or self.baskets.shape[1] != 2 or len(self.baskets) == 0:
            raise ValueError(f"baskets must have shape (K, 2) (m), got {self.baskets.shape}")
        self._next = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset with the next basket of the list (cyclic)."""
        basket = self.baskets[self._next % len(self.baskets)]
        self._next += 1
        return self.env.reset(seed=seed, options={**(options or {}), "basket": basket})


def env_threads(n_envs: int, n_threads: int | None = None) -> int:
    """The vector env's simulating threads: ``n_threads`` if given, else
    :func:`throw_env.executor.default_threads` of ``n_envs`` throws per step."""
    from throw_env.executor import default_threads

    return default_threads(n_envs) if n_threads is None else int(n_threads)


def _transform(
    box: ActionBox | None, residual: ResidualSpec | None, env: gym.Env | SplineActionCodec
) -> ActionTransform | None:
    """The transform of ``box`` or ``residual`` (on ``env``, or on a probe env of the codec
    ``env``); None: neither."""
    if residual is None:
        return None if box is None else BoxTransform(box)
    from baselines.rl.residual import ResidualMap

    if isinstance(env, SplineActionCodec):
        return ResidualMap.for_codec(residual, env)
    return ResidualMap(residual, env)


def make_env(
    n_envs: int = 2,
    seed: int = 0,
    *,
    box: ActionBox | None = None,
    vec_env: str = "vector",
    baskets: np.ndarray | None = None,
    monitor_dir: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
    n_threads: int | None = None,
    residual: ResidualSpec | None = None,
    env_id: str = ENV_ID,
) -> VecEnv:
    """A SB3 ``VecEnv`` of ``n_envs`` copies of ``env_id`` (``BasketThrow-v0``), env i seeded
    ``seed + i``.

    The kinds (:data:`~baselines.rl.defaults.VEC_ENVS`) give the same observations, rewards
    and dones for the same seed, and their sub-envs receive the same actions:

    - ``"vector"`` (default): the native vector env (:mod:`baselines.rl.sb3_vec`), every
      step N throws at once on ``n_threads`` threads, the transform applied to the batch
      (:class:`~baselines.rl.transforms.VecTransform`), ``VecMonitor`` logging
      ``monitor_dir/monitor.csv``;
    - ``"subproc"``: SB3's ``SubprocVecEnv``, one process per env (needs an
      ``if __name__ == "__main__":`` guard in scripts); ``"dummy"``: ``DummyVecEnv``, one
      throw at a time in this process; each env acting through the transform
      (:class:`~baselines.rl.transforms.TransformedEnv`) and ``Monitor``'ed
      (``monitor_dir/<i>.monitor.csv``).

    Args:
        n_envs: number of envs (throws per step).
        seed: base seed of the envs' basket draws.
        box: act inside this sub-box (:class:`~baselines.rl.library_box.BoxTransform`);
            None: the env's own box.
        vec_env: ``"vector"``, ``"subproc"`` or ``"dummy"``.
        baskets: a fixed list (K, 2) of baskets (m) to cycle through (:class:`FixedBaskets`;
            ``"subproc"`` and ``"dummy"`` only).
        monitor_dir: where the Monitor logs go (None: not written); every log row holds
            the throw's ``is_success`` and ``error_m``.
        env_kwargs: keyword arguments of ``BasketThrowEnv`` (``render_mode`` defaults to
            None: SB3's ``make_vec_env`` would otherwise render every throw).
        n_threads: the vector env's simulating threads (None: :func:`env_threads`).
        residual: act as a bounded correction of LWR's action instead
            (:class:`~baselines.rl.residual.ResidualMap`); not with ``box``.
        env_id: ``"BasketThrow-v0"`` or ``"BasketThrowGoal-v0"`` (its Dict observations have
            no native vector env: ``"subproc"`` or ``"dummy"`` only).
    """
    if residual is not None and box is not None:
        raise ValueError("a residual agent acts on LWR's action, not in a box: pass one of them")
    if int(n_envs) < 1:
        raise ValueError(f"n_envs must be a positive integer, got {n_envs}")
    if vec_env not in VEC_ENVS:
        raise ValueError(f"vec_env must be one of {VEC_ENVS}, got {vec_env!r}")
    kwargs = {"render_mode": None, **(env_kwargs or {})}
    if vec_env == "vector":
        if baskets is not None:
            raise ValueError("fixed baskets need single envs: vec_env='dummy' or 'subproc'")
        if env_id not in VECTOR_ENV_IDS:
            raise ValueError(
                f"{env_id} has no native vector env (only {VECTOR_ENV_IDS}): use "
                f"vec_env='dummy' or 'subproc'"
            )
        return _vector_vec_env(
            env_id, int(n_envs), int(seed), box, residual, monitor_dir, kwargs, n_threads
        )
    fixed = None if baskets is None else np.asarray(baskets, dtype=float)

    def wrap(env: gym.Env) -> gym.Env:
        if fixed is not None:
            env = FixedBaskets(env, fixed)
        transform = _transform(box, residual, env)
        return env if transform is None else TransformedEnv(env, transform)

    return _sb3_vec_env(
        env_id, int(n_envs), int(seed), vec_env == "subproc", wrap, monitor_dir, kwargs
    )


def _monitor_path(monitor_dir: str | Path | None) -> str | None:
    if monitor_dir is None:
        return None
    os.makedirs(monitor_dir, exist_ok=True)
    return os.path.join(monitor_dir, MONITOR_FILE)


def _vector_vec_env(
    env_id: str,
    n_envs: int,
    seed: int,
    box: ActionBox | None,
    residual: ResidualSpec | None,
    monitor_dir: str | Path | None,
    env_kwargs: dict[str, Any],
    n_threads: int | None,
) -> VecEnv:
    """``VecMonitor(VecTransform(make_sb3_vec_env(...)))``: N throws per step on the cores
    (the env's arguments: ``render_mode`` must be None or absent)."""
    from baselines.rl.sb3_vec import make_sb3_vec_env

    kwargs = dict(env_kwargs)
    if kwargs.pop("render_mode", None) is not None:
        raise ValueError("the vector env does not render: train with render_mode=None")
    threads = env_threads(n_envs, n_threads)
    venv: VecEnv = make_sb3_vec_env(
        env_id, n_envs, seed, monitor=False, n_threads=threads, **kwargs
    )
    venv.spec = venv.venv.spec  # VecMonitor's log header names the env from it
    transform = _transform(box, residual, venv.venv.codec)
    if transform is not None:
        venv = VecTransform(venv, transform)
    return VecMonitor(venv, _monitor_path(monitor_dir), info_keywords=INFO_KEYWORDS)


def _sb3_vec_env(
    env_id: str,
    n_envs: int,
    seed: int,
    subproc: bool,
    wrap: Any,
    monitor_dir: str | Path | None,
    env_kwargs: dict[str, Any],
) -> VecEnv:
    """SB3's ``make_vec_env`` of ``n_envs`` single envs, each ``wrap(env)`` then ``Monitor``
    (logs ``<i>.monitor.csv`` in ``monitor_dir``), env i seeded ``seed + i``; a
    ``SubprocVecEnv`` or a ``DummyVecEnv``."""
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
