"""Train a Stable-Baselines3 agent on ``BasketThrow-v0``: :func:`train`.

The agent outputs the env's whole action: every B-spline coefficient, T and s_r (7 N + 2
entries: 338 with the env's default knots, 156 with :func:`coarse_knots` (16)). One
episode is one throw, so "timesteps" and "env throws" are the same count everywhere.

With ``narrow`` (the default of the packaged hyperparameters) the agent acts inside
:class:`~baselines.rl.wrappers.LibraryBox`, the region of the action box the 45 example
throws span plus a margin: prior knowledge taken from the examples, reported separately.

Training follows RL Zoo's conventions: one YAML file per algorithm
(:mod:`baselines.rl.hyperparams`), ``SubprocVecEnv`` over the cores, an ``EvalCallback`` on
a fixed set of baskets (:func:`eval_baskets`; ``eval/success_rate``,
``eval/mean_error_cm``, best model kept), checkpoints, TensorBoard logs, a progress bar,
and ``resume=True`` from the latest complete checkpoint. The run's record
(``train_meta.json``, :mod:`baselines.rl.agent`) holds the codec and the box, so any model
of the run loads with :func:`baselines.rl.agent.load`.
"""

from __future__ import annotations

import json
import pickle
import platform
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from baselines.rl.agent import RUN_RECORD, agent_record, write_record, zip_timesteps
from baselines.rl.config import (
    EVAL_SEED,
    N_EVAL_BASKETS,
    TrainConfig,
    coarse_knots,
    eval_baskets,
    resolve_config,
)
from baselines.rl.hyperparams import algo_class, algo_kwargs
from baselines.rl.wrappers import ENV_ID, make_env

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.vec_env import VecEnv

__all__ = [
    "EVAL_SEED",
    "N_EVAL_BASKETS",
    "TrainConfig",
    "TrainResult",
    "coarse_knots",
    "eval_baskets",
    "resolve_config",
    "train",
]


# ------------------------------------------------------------------ envs, model
def build_envs(
    cfg: TrainConfig, out: Path, start: int, subproc: bool | None
) -> tuple[VecEnv, VecEnv]:
    """(training VecEnv, evaluation VecEnv on the fixed baskets).

    Training env i is seeded ``seed + start + i``: a run resumed after ``start`` throws
    draws new baskets, and keeps the earlier Monitor logs (``monitor/from_<start>``).
    """
    env = make_env(
        cfg.n_envs,
        cfg.seed + start,
        box=cfg.box,
        subproc=subproc,
        monitor_dir=str(out / "monitor" / f"from_{start}"),
        env_kwargs=cfg.env_kwargs,
    )
    eval_env = make_env(
        1,
        EVAL_SEED,
        box=cfg.box,
        subproc=False,
        baskets=eval_baskets(cfg.n_eval_baskets),
        env_kwargs=cfg.env_kwargs,
    )
    return env, eval_env


def create_model(
    cfg: TrainConfig, env: VecEnv, out: Path, resumed_from: Path | None, verbose: int
) -> BaseAlgorithm:
    """A new model (seeded ``cfg.seed``), or the checkpoint ``resumed_from`` with its
    replay buffer (SAC / TD3) when it is readable."""
    cls = algo_class(cfg.algo)
    if resumed_from is None:
        kw = algo_kwargs(cfg.hyperparams, int(np.prod(env.action_space.shape)), cfg.seed)
        kw.update(cfg.overrides)
        return cls(
            cfg.hyperparams.get("policy", "MlpPolicy"),
            env,
            device="cpu",
            verbose=verbose,
            tensorboard_log=str(out / "tb"),
            **kw,
        )
    from baselines.rl.callbacks import replay_buffer_path

    model = cls.load(resumed_from, env=env, device="cpu", tensorboard_log=str(out / "tb"))
    buffer = replay_buffer_path(resumed_from)
    if cfg.off_policy and buffer.exists():
        try:
            model.load_replay_buffer(buffer)
        except (EOFError, OSError, ValueError, pickle.UnpicklingError) as exc:
            # killed while the buffer was written: the policy is intact, the data not
            print(f"replay buffer {buffer} is unreadable ({exc}); resuming without it")
    print(f"resuming from {resumed_from} at {model.num_timesteps} throws")
    return model


def make_callbacks(
    cfg: TrainConfig, eval_env: VecEnv, out: Path, resumed_at: int | None, verbose: int
) -> CallbackList:
    """The evaluation (with the earlier history up to ``resumed_at`` throws when resuming)
    and checkpoint callbacks, in that order: a run killed between the two resumes from the
    previous checkpoint and redoes that evaluation, so no evaluation is lost."""
    from stable_baselines3.common.callbacks import CallbackList

    from baselines.rl.callbacks import CHECKPOINT_PREFIX, RunCheckpointCallback, ThrowEvalCallback

    eval_cb = ThrowEvalCallback(
        eval_env,
        n_eval_episodes=cfg.n_eval_baskets,
        eval_freq=max(1, cfg.eval_freq // cfg.n_envs),
        log_path=str(out),
        best_model_save_path=str(out),
        deterministic=True,
        verbose=verbose,
        warn=False,
    )
    if resumed_at is not None:
        eval_cb.restore(out / "evaluations.npz", resumed_at)
    ckpt_cb = RunCheckpointCallback(
        max(1, cfg.checkpoint_freq // cfg.n_envs),
        str(out / "checkpoints"),
        name_prefix=CHECKPOINT_PREFIX,
        save_replay_buffer=cfg.off_policy,
        verbose=verbose,
    )
    return CallbackList([eval_cb, ckpt_cb])


# ---------------------------------------------------------------------- record
def _versions() -> dict[str, str]:
    import mujoco
    import stable_baselines3
    import torch

    return {
        "sb3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "mujoco": mujoco.__version__,
        "gymnasium": gym.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
    }


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return str(value)


def run_record(
    cfg: TrainConfig,
    out: Path,
    total_timesteps: int,
    wall: float,
    previous_wall: float,
    **facts: Any,
) -> dict[str, Any]:
    """The run's record (:func:`baselines.rl.agent.agent_record`) after ``wall`` seconds of
    this run and ``previous_wall`` seconds of earlier parts."""
    best = out / "best_model.zip"
    return agent_record(
        cfg.algo,
        cfg.seed,
        cfg.codec,
        cfg.box,
        box_made_by=cfg.box_made_by,
        env_id=ENV_ID,
        n_envs=cfg.n_envs,
        total_timesteps=int(total_timesteps),
        best_model_timesteps=zip_timesteps(best) if best.exists() else None,
        hyperparams=_jsonable(cfg.hyperparams),
        overrides={k: str(v) for k, v in cfg.overrides.items()},
        eval_baskets={"n": cfg.n_eval_baskets, "seed": EVAL_SEED},
        torch_threads=cfg.torch_threads,
        wall_time_s_this_run=wall,
        wall_time_s_total=previous_wall + wall,
        **facts,
        versions=_versions(),
    )


def _previous_wall(out: Path, resumed: bool) -> float:
    """Seconds the earlier parts of a resumed run took (0 for a fresh run)."""
    path = out / RUN_RECORD
    if not resumed or not path.exists():
        return 0.0
    old = json.loads(path.read_text())
    return float(old.get("wall_time_s_total") or old.get("wall_time_s_this_run") or 0.0)


# ----------------------------------------------------------------------- train
@dataclass
class TrainResult:
    """What :func:`train` produced (paths under ``out``)."""

    out: Path
    model_path: Path
    best_model_path: Path
    evaluations_path: Path
    total_timesteps: int
    wall_time_s: float
    resumed_from: Path | None = None
    metadata: dict[str, Any] = field(default_factory=dict)


def train(
    algo: str = "ppo",
    total_timesteps: int | None = None,
    seed: int = 0,
    out: str | Path = "results/train_rl",
    *,
    n_envs: int | None = None,
    narrow: bool | None = None,
    hyperparams: str | Path | None = None,
    eval_freq: int = 10_000,
    n_eval_baskets: int = N_EVAL_BASKETS,
    checkpoint_freq: int = 20_000,
    resume: bool = False,
    progress_bar: bool = True,
    subproc: bool | None = None,
    overrides: dict[str, Any] | None = None,
    verbose: int = 0,
    command: str | None = None,
    knots: np.ndarray | None = None,
    torch_threads: int = 1,
) -> TrainResult:
    """Train a SB3 agent on ``BasketThrow-v0`` and save it under ``out``.

    Writes ``out/final_model.zip``, ``out/best_model.zip`` (the best by the periodic
    evaluation: PPO's deterministic policy may collapse now and then),
    ``out/evaluations.npz`` (timesteps = env throws, results = rewards = -error (m) per
    evaluation basket, successes), ``out/checkpoints/`` (model, and replay buffer for
    SAC/TD3), ``out/tb/`` (TensorBoard), ``out/monitor/`` and the run's record
    ``out/train_meta.json`` (at the start, and complete at the end).

    Args:
        algo: ``"ppo"``, ``"sac"`` or ``"td3"``.
        total_timesteps: env throws in all (default: the YAML file's ``n_timesteps``).
        seed: seed of the agent and of the training envs (env i gets ``seed + i``; a
            resumed run ``seed + i + throws done``). Same seed, same run (a resumed run
            is not bitwise the uninterrupted one: the optimizer's and samplers' RNG
            states are not in the checkpoint).
        out: output folder.
        n_envs: parallel envs (default: the YAML file's ``n_envs``).
        narrow: act inside :class:`~baselines.rl.wrappers.LibraryBox` (default: whether
            the YAML file lists it in ``env_wrapper``).
        hyperparams: another YAML file in RL Zoo's format.
        eval_freq: env throws between evaluations on the fixed baskets.
        n_eval_baskets: number of fixed evaluation baskets (:func:`eval_baskets`).
        checkpoint_freq: env throws between checkpoints.
        resume: continue from the latest complete checkpoint in ``out/checkpoints`` (with
            its replay buffer and evaluation history) up to ``total_timesteps``.
        progress_bar: show SB3's progress bar.
        subproc: ``SubprocVecEnv`` (default when ``n_envs > 1``).
        overrides: algorithm keyword arguments replacing the YAML file's.
        verbose: SB3 verbosity.
        command: the command line to record.
        knots: the env's knot vector, i.e. the agent's action space (default: the env's
            pinned ``throw_env.knots.DEFAULT_KNOTS``, 338 action entries); see
            :func:`coarse_knots`.
        torch_threads: torch's intra-op threads in this (the learner's) process, set with
            ``torch.set_num_threads`` after the model is built and before learning (the
            shipped agents' runs did the same), and left so when ``train`` returns. 1
            (default): the small networks gain nothing from more, the env processes get
            the cores, and a run is reproducible bit for bit only at a fixed thread count.
    """
    import torch

    from baselines.rl.callbacks import checkpoint_timesteps, latest_checkpoint

    cfg = resolve_config(
        algo,
        total_timesteps,
        seed,
        n_envs=n_envs,
        narrow=narrow,
        hyperparams=hyperparams,
        knots=knots,
        eval_freq=eval_freq,
        checkpoint_freq=checkpoint_freq,
        n_eval_baskets=n_eval_baskets,
        overrides=overrides,
        torch_threads=torch_threads,
    )
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    resumed_from = latest_checkpoint(out) if resume else None
    if resume and resumed_from is None:
        print(f"--resume: no checkpoint under {out / 'checkpoints'}; starting afresh")
    start = 0 if resumed_from is None else checkpoint_timesteps(resumed_from)
    previous_wall = _previous_wall(out, resumed_from is not None)
    facts = {
        "resumed_from": None if resumed_from is None else str(resumed_from),
        "command": command,
    }

    env, eval_env = build_envs(cfg, out, start, subproc)
    model = create_model(cfg, env, out, resumed_from, verbose)
    torch.set_num_threads(cfg.torch_threads)
    record = run_record(cfg, out, cfg.total_timesteps, 0.0, previous_wall, complete=False, **facts)
    write_record(record, out / RUN_RECORD)
    callbacks = make_callbacks(cfg, eval_env, out, None if resumed_from is None else start, verbose)
    remaining = cfg.total_timesteps - model.num_timesteps
    if remaining > 0:
        model.learn(
            remaining,
            callback=callbacks,
            # off-policy log_interval counts episodes (= throws), PPO's rollouts
            log_interval=1000 if cfg.off_policy else 1,
            tb_log_name=cfg.algo.upper(),
            reset_num_timesteps=resumed_from is None,
            progress_bar=progress_bar,
        )
    model.save(out / "final_model.zip")
    if not (out / "best_model.zip").exists():
        shutil.copy(out / "final_model.zip", out / "best_model.zip")
    wall = time.perf_counter() - t_start
    env.close()
    eval_env.close()
    record = run_record(cfg, out, model.num_timesteps, wall, previous_wall, complete=True, **facts)
    write_record(record, out / RUN_RECORD)
    return TrainResult(
        out,
        out / "final_model.zip",
        out / "best_model.zip",
        out / "evaluations.npz",
        int(model.num_timesteps),
        wall,
        resumed_from,
        record,
    )
