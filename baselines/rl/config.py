"""A training run's settings: :func:`resolve_config` turns :func:`~baselines.rl.train.train`'s
arguments and the YAML file into one :class:`TrainConfig`; the fixed evaluation baskets
(:func:`eval_baskets`), the smaller action spaces (:func:`coarse_knots`) and the run's
length in whole rollouts (:func:`rollout_throws`, :func:`target_timesteps`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from baselines.rl.hyperparams import (
    algo_class,
    check_algo,
    library_box_kwargs,
    load_hyperparams,
)
from baselines.rl.wrappers import (
    DEFAULT_GRID,
    DEFAULT_MARGIN,
    DEFAULT_MIN_HALF_WIDTH,
    ENV_ID,
    library_box,
)
from throw_env.codec import ActionBox, SplineActionCodec
from throw_env.task import PAPER_AREA

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm

    from baselines.rl.residual import ResidualSpec

__all__ = [
    "EVAL_SEED",
    "N_EVAL_BASKETS",
    "TrainConfig",
    "coarse_knots",
    "eval_baskets",
    "resolve_config",
    "rollout_throws",
    "target_timesteps",
]

N_EVAL_BASKETS = 200
"""Number of fixed evaluation baskets during training."""
EVAL_SEED = 12345
"""Seed of the fixed evaluation baskets (not the comparison's goals)."""


def eval_baskets(n: int = N_EVAL_BASKETS, seed: int = EVAL_SEED) -> np.ndarray:
    """(n, 2) baskets (x, z) (m) drawn uniformly over the paper's area from ``seed``."""
    return PAPER_AREA.sample(np.random.default_rng(seed), int(n))


def coarse_knots(n_interior: int, grid: float = DEFAULT_GRID) -> np.ndarray:
    """A knot vector with at most ``n_interior`` interior knots for a smaller action space:
    the common knots of the ``grid`` (m) joint-space examples, selected with that cap
    (Section III-A); the action then has 7 (n_interior + 6) + 2 entries.

    Read from the on-disk cache when it holds the selection
    (:mod:`baselines.rl.setup_cache`; equal to a fresh one bit for bit)."""
    from baselines.rl.setup_cache import cached_arrays

    if int(n_interior) < 0:
        raise ValueError(f"n_interior must be a non-negative integer, got {n_interior}")

    def select() -> dict[str, np.ndarray]:
        from synthesis.knots import select_common_knots
        from throw_env.demos import make_library

        library = make_library(grid, space="joint")
        return {"knots": select_common_knots(library, max_knots=int(n_interior))}

    arguments = {"n_interior": int(n_interior), "grid": float(grid)}
    return cached_arrays("coarse_knots", arguments, select)["knots"]


# ---------------------------------------------------------------------- config
@dataclass(frozen=True)
class TrainConfig:
    """A training run's settings, resolved from the arguments and the YAML file.

    Attributes:
        algo: ``"ppo"``, ``"sac"`` or ``"td3"``.
        total_timesteps: env throws in all.
        seed: seed of the agent and of the training envs.
        n_envs: parallel training envs.
        hyperparams: the YAML file's entry (:func:`load_hyperparams`).
        overrides: algorithm keyword arguments replacing the YAML file's.
        env_kwargs: keyword arguments of the env (its knots, if not the default).
        codec: the action codec of that env.
        box: the sub-box the agent acts in (``LibraryBox``), or None.
        box_made_by: the :func:`library_box` arguments the box was made with, or None.
        eval_freq, checkpoint_freq: env throws between evaluations / checkpoints.
        n_eval_baskets: number of fixed evaluation baskets.
        torch_threads: torch's intra-op threads in the learner process.
        residual: the agent acts as a correction of LWR's action
            (:mod:`baselines.rl.residual`, the YAML's ``env_wrapper``), or None.
        env_id: the env trained on (``BasketThrow-v0``, or ``BasketThrowGoal-v0`` for HER).
    """

    algo: str
    total_timesteps: int
    seed: int
    n_envs: int
    hyperparams: dict[str, Any]
    overrides: dict[str, Any]
    env_kwargs: dict[str, Any]
    codec: SplineActionCodec
    box: ActionBox | None
    box_made_by: dict[str, Any] | None
    eval_freq: int
    checkpoint_freq: int
    n_eval_baskets: int
    torch_threads: int
    residual: ResidualSpec | None = None
    env_id: str = ENV_ID

    @property
    def off_policy(self) -> bool:
        """Whether the algorithm keeps a replay buffer (SAC, TD3)."""
        from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

        return issubclass(algo_class(self.algo), OffPolicyAlgorithm)


def _positive(name: str, value: Any) -> int:
    v = int(value)
    if v < 1:
        raise ValueError(f"{name} must be a positive integer, got {value}")
    return v


def resolve_config(
    algo: str = "ppo",
    total_timesteps: int | None = None,
    seed: int = 0,
    *,
    n_envs: int | None = None,
    narrow: bool | None = None,
    hyperparams: str | Path | None = None,
    knots: np.ndarray | None = None,
    eval_freq: int = 10_000,
    checkpoint_freq: int = 20_000,
    n_eval_baskets: int = N_EVAL_BASKETS,
    overrides: dict[str, Any] | None = None,
    torch_threads: int = 1,
    env_id: str = ENV_ID,
) -> TrainConfig:
    """The :class:`TrainConfig` of :func:`train`'s arguments (see there); builds the
    example library for the ``LibraryBox`` when ``narrow``.

    Raises:
        ValueError: for a residual agent (:mod:`baselines.rl.residual`) asked to act in
            the ``LibraryBox`` too.
    """
    from baselines.rl.residual import residual_spec

    hp = load_hyperparams(algo, hyperparams, env_id)
    box_kwargs = library_box_kwargs(hp)
    narrow = box_kwargs is not None if narrow is None else bool(narrow)
    residual = residual_spec(hp)
    if residual is not None and narrow:
        raise ValueError("a residual agent corrects LWR's action: it cannot act in LibraryBox too")
    if narrow and box_kwargs is None:
        box_kwargs = {
            "grid": DEFAULT_GRID,
            "margin": DEFAULT_MARGIN,
            "min_half_width": DEFAULT_MIN_HALF_WIDTH,
        }
    env_kwargs = {} if knots is None else {"knots": np.asarray(knots, dtype=float)}
    probe = gym.make(env_id, **env_kwargs)
    codec = probe.unwrapped.codec
    probe.close()
    box = library_box(codec, **box_kwargs) if narrow else None
    return TrainConfig(
        algo=check_algo(algo),
        total_timesteps=_positive(
            "total_timesteps",
            total_timesteps if total_timesteps is not None else float(hp["n_timesteps"]),
        ),
        seed=int(seed),
        n_envs=_positive("n_envs", n_envs if n_envs is not None else hp.get("n_envs", 1)),
        hyperparams=hp,
        overrides=dict(overrides or {}),
        env_kwargs=env_kwargs,
        codec=codec,
        box=box,
        box_made_by=None if box is None else {"function": "library_box", **box_kwargs},
        eval_freq=_positive("eval_freq", eval_freq),
        checkpoint_freq=_positive("checkpoint_freq", checkpoint_freq),
        n_eval_baskets=_positive("n_eval_baskets", n_eval_baskets),
        torch_threads=_positive("torch_threads", torch_threads),
        residual=residual,
        env_id=str(env_id),
    )


# --------------------------------------------------------------------- run length
def rollout_throws(model: BaseAlgorithm) -> int:
    """Env throws per rollout of ``model``: ``n_steps * n_envs`` (PPO) or ``train_freq *
    n_envs`` (SAC / TD3). A run's total is a whole number of rollouts."""
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

    if isinstance(model, OnPolicyAlgorithm):
        return int(model.n_steps) * int(model.n_envs)
    return int(model.train_freq.frequency) * int(model.n_envs)


def target_timesteps(requested: int, start: int, per_rollout: int) -> int:
    """The throw count a run ends at: ``requested`` rounded up to whole rollouts of
    ``per_rollout`` throws counted from ``start`` (0 for a run's checkpoints, which fall
    on rollout boundaries)."""
    return start + max(0, math.ceil((requested - start) / per_rollout)) * per_rollout
