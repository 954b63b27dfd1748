"""Train a Stable-Baselines3 agent on ``BasketThrow-v0``: :func:`train`.

The agent outputs the env's whole action: every B-spline coefficient, T and s_r (7 N + 2
entries: 338 with the env's default knots, 156 with :func:`coarse_knots` (16)). One
episode is one throw, so "timesteps" and "env throws" are the same count everywhere.

With ``library_box`` (the default of the packaged hyperparameters) the agent acts inside
:class:`~baselines.rl.library_box.LibraryBox`, the region of the action box the 45 example
throws span plus a margin: prior knowledge taken from the examples, reported separately.
The run's settings are one :class:`~baselines.rl.config.TrainConfig`.

Training follows RL Zoo's conventions: one YAML file per algorithm
(:mod:`baselines.rl.hyperparams`), the envs simulated on the cores (the native vector
env: ``n_envs`` throws per step; SB3's ``SubprocVecEnv`` on request), an ``EvalCallback`` on
a fixed set of baskets (:func:`eval_baskets`; ``eval/success_rate``,
``eval/mean_error_cm``, best model kept), checkpoints, TensorBoard logs, a progress bar,
and ``resume=True`` from the latest checkpoint the run wrote. The run's record
(``train_meta.json``, :mod:`baselines.rl.record`, kept by :class:`~baselines.rl.runlog.
RunLog`) holds the codec, the box and the network's description, so the run's safe weights
(``best_model.pt``, ``final_model.pt``) load with :func:`baselines.rl.agent.load`.

Resuming continues the run: it loads the newest checkpoint whose SHA-256 the record holds
(falling back to the one before, with a line saying why, for any checkpoint that is not
listed, changed, cut short or unreadable), draws new baskets (the seeds move on by the
throws done), keeps the evaluation history up to the checkpoint and every part's Monitor
logs, sums the parts' wall times, and ends at exactly the run's ``total_timesteps``.
A training run holds the lock of its output folder (:func:`baselines.outputs.output_lock`).
"""

from __future__ import annotations

import pickle
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from baselines.outputs import output_lock, remove_temporaries
from baselines.rl.callbacks import RunCheckpointCallback, ThrowEvalCallback, save_model
from baselines.rl.config import (
    EVAL_SEED,
    N_EVAL_BASKETS,
    TrainConfig,
    TrainSetup,
    coarse_knots,
    eval_baskets,
    resolve_config,
    rollout_throws,
    target_timesteps,
)
from baselines.rl.defaults import VECTOR_ENV_IDS
from baselines.rl.hyperparams import algo_class, algo_kwargs
from baselines.rl.runlog import RunLog, run_record
from baselines.rl.vecenv import make_env
from baselines.rl.weights import WEIGHTS_SUFFIX

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.vec_env import VecEnv

__all__ = [
    "EVAL_SEED",
    "N_EVAL_BASKETS",
    "TrainConfig",
    "TrainResult",
    "TrainSetup",
    "coarse_knots",
    "eval_baskets",
    "resolve_config",
    "rollout_throws",
    "target_timesteps",
    "train",
]


# ------------------------------------------------------------------ envs, model
def default_vec_env(env_id: str) -> str:
    """The training VecEnv of ``env_id`` when none is asked for: the native vector env
    (``"vector"``) where there is one, else SB3's ``"dummy"`` (the goal env: its Dict
    observations; an off-policy learner's gradient steps, not the throws, take most of a
    SAC / TD3 run's time)."""
    return "vector" if env_id in VECTOR_ENV_IDS else "dummy"


def build_envs(setup: TrainSetup, monitor_dir: Path, start: int) -> tuple[VecEnv, VecEnv]:
    """(training VecEnv of the config's ``vec_env`` kind (None: :func:`default_vec_env`) on
    its ``env_threads`` (None: the default of :func:`baselines.rl.vecenv.env_threads`),
    evaluation VecEnv on the fixed baskets).

    Training env i is seeded ``seed + start + i``: a run resumed after ``start`` throws
    draws new baskets. Its Monitor logs go to ``monitor_dir`` (one folder per part). The
    evaluation env is one single env (``DummyVecEnv``) cycling through the fixed baskets.
    """
    cfg = setup.config
    env = make_env(
        setup.n_envs,
        cfg.seed + start,
        box=setup.box,
        vec_env=default_vec_env(cfg.env_id) if cfg.vec_env is None else cfg.vec_env,
        monitor_dir=str(monitor_dir),
        env_kwargs=setup.env_kwargs,
        n_threads=cfg.env_threads,
        residual=setup.residual,
        env_id=cfg.env_id,
    )
    eval_env = make_env(
        1,
        EVAL_SEED,
        box=setup.box,
        vec_env="dummy",
        baskets=eval_baskets(cfg.n_eval_baskets),
        env_kwargs=setup.env_kwargs,
        residual=setup.residual,
        env_id=cfg.env_id,
    )
    return env, eval_env


def create_model(setup: TrainSetup, env: VecEnv, out: Path, verbose: int) -> BaseAlgorithm:
    """A new model, seeded with the config's ``seed``, logging to ``out/tb``."""
    cfg = setup.config
    kw = algo_kwargs(setup.hyperparams, int(np.prod(env.action_space.shape)), cfg.seed)
    kw.update(cfg.overrides)
    return algo_class(cfg.algo)(
        setup.hyperparams.get("policy", "MlpPolicy"),
        env,
        device="cpu",
        verbose=verbose,
        tensorboard_log=str(out / "tb"),
        **kw,
    )


def resume_model(setup: TrainSetup) -> tuple[BaseAlgorithm, Path, Path | None] | None:
    """(model, checkpoint, its replay buffer or None) of the newest checkpoint in ``out``
    that the run wrote, unchanged, and that loads; None if there is none. Each checkpoint
    passed over is named with the reason on stdout. A model with SB3's ``HerReplayBuffer``
    is loaded with a ``DummyVecEnv`` of the run's envs (SB3 builds that buffer on
    an env); :func:`continue_model` then gives it the training env.

    Raises:
        ValueError: if the checkpoint was trained with another number of envs.
    """
    cfg, out, verbose = setup.config, setup.config.out, setup.config.verbose
    cls = algo_class(cfg.algo)
    her = "replay_buffer_class" in setup.hyperparams
    load_env = None
    if her:
        load_env = make_env(
            setup.n_envs,
            cfg.seed,
            box=setup.box,
            vec_env="dummy",
            env_kwargs=setup.env_kwargs,
            env_id=cfg.env_id,
        )
    for ckpt, buffer in RunLog.verified_checkpoints(out):
        try:  # the file is the run's own (SHA-256 as recorded): SB3 may unpickle it
            model = cls.load(
                ckpt, env=load_env, device="cpu", tensorboard_log=str(out / "tb"), verbose=verbose
            )
        except Exception as exc:  # any failure: fall back to an earlier one
            print(f"checkpoint {ckpt} does not load ({exc!r}); falling back to the previous one")
            continue
        if model.n_envs != setup.n_envs:
            raise ValueError(
                f"{ckpt} was trained with n_envs={model.n_envs}; resume it with the same "
                f"(got {setup.n_envs})"
            )
        return model, ckpt, buffer
    return None


def continue_model(
    model: BaseAlgorithm, setup: TrainSetup, env: VecEnv, buffer: Path | None, start: int
) -> None:
    """Attach a resumed ``model`` to ``env``, move its seeds on to ``seed + start`` (SB3's
    loading re-seeds with the run's first seed, which would replay the first baskets and
    samples) and read its replay buffer (SAC / TD3) when there is one."""
    model.set_env(env)
    model.set_random_seed(setup.config.seed + start)
    if not setup.off_policy:
        return
    if buffer is not None:
        try:
            model.load_replay_buffer(buffer)
        except (EOFError, OSError, ValueError, pickle.UnpicklingError) as exc:
            print(f"replay buffer {buffer} is unreadable ({exc}); resuming without it")
    if getattr(model.replay_buffer, "env", None) is not None:  # HER: rewards from this env
        model.replay_buffer.env = model.get_env()


def make_callbacks(
    setup: TrainSetup,
    eval_env: VecEnv,
    run: RunLog,
    resumed_at: int | None,
    on_evaluation: Callable[[dict[str, float]], None] | None = None,
) -> CallbackList:
    """The evaluation (with the earlier history up to ``resumed_at`` throws when resuming;
    ``on_evaluation`` called after each, :class:`~baselines.rl.callbacks.ThrowEvalCallback`)
    and checkpoint callbacks. Checkpoints are saved between rollouts, so the evaluation at a
    checkpoint's throw count is in the history it resumes with."""
    from stable_baselines3.common.callbacks import CallbackList

    cfg, verbose = setup.config, setup.config.verbose
    eval_cb = ThrowEvalCallback(
        eval_env,
        run,
        on_evaluation,
        n_eval_episodes=cfg.n_eval_baskets,
        eval_freq=max(1, cfg.eval_freq // setup.n_envs),
        deterministic=True,
        verbose=verbose,
        warn=False,
    )
    if resumed_at is not None:
        eval_cb.restore(run.out / "evaluations.npz", resumed_at)
    ckpt_cb = RunCheckpointCallback(
        cfg.checkpoint_freq, run, save_replay_buffer=setup.off_policy, verbose=verbose
    )
    return CallbackList([eval_cb, ckpt_cb])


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
    config: TrainConfig,
    *,
    started: float | None = None,
    on_evaluation: Callable[[dict[str, float]], None] | None = None,
) -> TrainResult:
    """Train a SB3 agent on ``BasketThrow-v0`` as ``config`` says and save it under its
    ``out``.

    Writes ``out/final_model.pt`` and ``out/best_model.pt`` (safe weights, to share and
    load; best by the periodic evaluation: PPO's deterministic policy may collapse now and
    then), the same as SB3 zips ``out/final_model.zip``, ``out/best_model.zip`` (to go on
    training with SB3; trusted files only), ``out/evaluations.npz`` (timesteps = env
    throws, results = rewards = -error (m) per evaluation basket, successes),
    ``out/checkpoints/`` (model, and replay buffer for SAC/TD3), ``out/tb/``
    (TensorBoard), ``out/monitor/segment_<k>_from_<throws>/`` (one per part of the run)
    and the run's record ``out/train_meta.json`` (at the start, at every checkpoint and
    new best model, and complete at the end). Every file is written atomically, and the
    run holds the lock of ``out``.

    The run ends at exactly ``total_timesteps`` rounded up to whole rollouts (PPO:
    ``n_steps * n_envs`` throws, SAC / TD3: ``train_freq * n_envs``; 300,000 with PPO's
    2 x 1024 becomes 301,056), resumed or not; the record keeps both numbers. A resumed
    run is not bitwise the uninterrupted one (the optimizer's and samplers' RNG states
    are not in the checkpoint).

    Args:
        config: the run's settings (:class:`~baselines.rl.config.TrainConfig`).
        started: ``time.perf_counter()`` when this part of the run began (default: now);
            its wall time and set-up time (``setup_s`` of the record's segment: seconds
            until learning starts) count from there.
        on_evaluation: called after each evaluation, once ``evaluations.npz`` holds it,
            with ``{"throws", "mean_error_cm", "median_error_cm", "success_rate"}`` (a
            study reports these to Ray Tune, :mod:`baselines.study`).

    Raises:
        baselines.outputs.OutputLockedError: if another run holds ``out``.
        ValueError: for bad settings (:func:`resolve_config`).
    """
    setup = resolve_config(config)
    with output_lock(config.out):
        return _train(setup, started, on_evaluation)


def _train(
    setup: TrainSetup,
    started: float | None,
    on_evaluation: Callable[[dict[str, float]], None] | None,
) -> TrainResult:
    """:func:`train` once its settings are resolved and it holds the lock of ``out``."""
    import torch

    cfg = setup.config
    out = cfg.out
    t_start = time.perf_counter() if started is None else float(started)
    for folder in (out, out / "checkpoints"):
        remove_temporaries(folder)  # of a killed earlier part
    found = resume_model(setup) if cfg.resume else None
    if cfg.resume and found is None:
        print(f"--resume: no checkpoint of this run under {out / 'checkpoints'}; starting afresh")
    model, resumed_from, buffer = found if found is not None else (None, None, None)
    start = 0 if model is None else int(model.num_timesteps)
    run = RunLog(out, start, resumed_from, started=t_start)
    env, eval_env = build_envs(setup, run.monitor_dir, start)
    if model is None:
        model = create_model(setup, env, out, cfg.verbose)
    else:
        continue_model(model, setup, env, buffer, start)
        print(f"resuming from {resumed_from} at {start} throws")
    total = target_timesteps(setup.total_timesteps, start, rollout_throws(model))
    if total != setup.total_timesteps:
        print(
            f"total_timesteps {setup.total_timesteps} rounded up to {total}: whole rollouts of "
            f"{rollout_throws(model)} throws"
        )
    torch.set_num_threads(cfg.torch_threads)
    resumed = None if resumed_from is None else str(resumed_from)
    facts = {"command": cfg.command, "resumed_from": resumed}
    facts.update(vec_env=cfg.vec_env or default_vec_env(cfg.env_id), env_threads=cfg.env_threads)
    run.begin(run_record(setup, model, total, complete=False, **facts))
    resumed_at = None if resumed_from is None else start
    callbacks = make_callbacks(setup, eval_env, run, resumed_at, on_evaluation)
    run.segment["setup_s"] = run.wall_time_s
    run.write(start)
    if total > model.num_timesteps:
        model.learn(
            total - model.num_timesteps,
            callback=callbacks,
            # off-policy log_interval counts episodes (= throws), PPO's rollouts
            log_interval=1000 if setup.off_policy else 1,
            tb_log_name=cfg.algo.upper(),
            reset_num_timesteps=resumed_from is None,
            progress_bar=cfg.progress_bar,
        )
    env.close()
    eval_env.close()
    save_model(model, out, "final_model", run)
    if f"best_model{WEIGHTS_SUFFIX}" not in run.record["weights"]:  # never evaluated
        save_model(model, out, "best_model", run)
        run.record["best_model_timesteps"] = int(model.num_timesteps)
    run.segment["complete"] = True
    record = run.write(model.num_timesteps, complete=True, total_timesteps=model.num_timesteps)
    return TrainResult(
        out,
        out / f"final_model{WEIGHTS_SUFFIX}",
        out / f"best_model{WEIGHTS_SUFFIX}",
        out / "evaluations.npz",
        int(model.num_timesteps),
        run.wall_time_s,
        resumed_from,
        record,
    )
