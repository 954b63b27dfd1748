"""Train a Stable-Baselines3 agent on ``BasketThrow-v0``: :func:`train`.

The agent outputs the env's whole action: every B-spline coefficient, T and s_r (7 N + 2
entries: 338 with the env's default knots, 156 with :func:`coarse_knots` (16)). One
episode is one throw, so "timesteps" and "env throws" are the same count everywhere.

With ``narrow`` (the default of the packaged hyperparameters) the agent acts inside
:class:`~baselines.rl.wrappers.LibraryBox`, the region of the action box the 45 example
throws span plus a margin: prior knowledge taken from the examples, reported separately.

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
from baselines.rl.config import (
    EVAL_SEED,
    N_EVAL_BASKETS,
    TrainConfig,
    coarse_knots,
    eval_baskets,
    resolve_config,
    rollout_throws,
    target_timesteps,
)
from baselines.rl.hyperparams import algo_class, algo_kwargs
from baselines.rl.runlog import RunLog, run_record
from baselines.rl.weights import WEIGHTS_SUFFIX
from baselines.rl.wrappers import ENV_ID, VEC_ENVS, VECTOR_ENV_IDS, make_env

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


def build_envs(
    cfg: TrainConfig,
    monitor_dir: Path,
    start: int,
    vec_env: str | None = None,
    env_threads: int | None = None,
) -> tuple[VecEnv, VecEnv]:
    """(training VecEnv of the kind ``vec_env`` (None: :func:`default_vec_env`), evaluation
    VecEnv on the fixed baskets).
    The vector env simulates on ``env_threads`` threads (None: the default of
    :func:`baselines.rl.vecenv.env_threads`).

    Training env i is seeded ``seed + start + i``: a run resumed after ``start`` throws
    draws new baskets. Its Monitor logs go to ``monitor_dir`` (one folder per part). The
    evaluation env is one single env (``DummyVecEnv``) cycling through the fixed baskets.
    """
    env = make_env(
        cfg.n_envs,
        cfg.seed + start,
        box=cfg.box,
        vec_env=default_vec_env(cfg.env_id) if vec_env is None else vec_env,
        monitor_dir=str(monitor_dir),
        env_kwargs=cfg.env_kwargs,
        n_threads=env_threads,
        residual=cfg.residual,
        env_id=cfg.env_id,
    )
    eval_env = make_env(
        1,
        EVAL_SEED,
        box=cfg.box,
        vec_env="dummy",
        baskets=eval_baskets(cfg.n_eval_baskets),
        env_kwargs=cfg.env_kwargs,
        residual=cfg.residual,
        env_id=cfg.env_id,
    )
    return env, eval_env


def create_model(cfg: TrainConfig, env: VecEnv, out: Path, verbose: int) -> BaseAlgorithm:
    """A new model, seeded ``cfg.seed``."""
    kw = algo_kwargs(cfg.hyperparams, int(np.prod(env.action_space.shape)), cfg.seed)
    kw.update(cfg.overrides)
    return algo_class(cfg.algo)(
        cfg.hyperparams.get("policy", "MlpPolicy"),
        env,
        device="cpu",
        verbose=verbose,
        tensorboard_log=str(out / "tb"),
        **kw,
    )


def resume_model(
    cfg: TrainConfig, out: Path, verbose: int
) -> tuple[BaseAlgorithm, Path, Path | None] | None:
    """(model, checkpoint, its replay buffer or None) of the newest checkpoint in ``out``
    that the run wrote, unchanged, and that loads; None if there is none. Each checkpoint
    passed over is named with the reason on stdout. A model with SB3's ``HerReplayBuffer``
    is loaded with a ``DummyVecEnv`` of the run's envs (SB3 builds that buffer on
    an env); :func:`continue_model` then gives it the training env.

    Raises:
        ValueError: if the checkpoint was trained with another number of envs.
    """
    cls = algo_class(cfg.algo)
    her = "replay_buffer_class" in cfg.hyperparams
    load_env = None
    if her:
        load_env = make_env(
            cfg.n_envs,
            cfg.seed,
            box=cfg.box,
            vec_env="dummy",
            env_kwargs=cfg.env_kwargs,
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
        if model.n_envs != cfg.n_envs:
            raise ValueError(
                f"{ckpt} was trained with n_envs={model.n_envs}; resume it with the same "
                f"(got {cfg.n_envs})"
            )
        return model, ckpt, buffer
    return None


def continue_model(
    model: BaseAlgorithm, cfg: TrainConfig, env: VecEnv, buffer: Path | None, start: int
) -> None:
    """Attach a resumed ``model`` to ``env``, move its seeds on to ``seed + start`` (SB3's
    loading re-seeds with the run's first seed, which would replay the first baskets and
    samples) and read its replay buffer (SAC / TD3) when there is one."""
    model.set_env(env)
    model.set_random_seed(cfg.seed + start)
    if not cfg.off_policy:
        return
    if buffer is not None:
        try:
            model.load_replay_buffer(buffer)
        except (EOFError, OSError, ValueError, pickle.UnpicklingError) as exc:
            print(f"replay buffer {buffer} is unreadable ({exc}); resuming without it")
    if getattr(model.replay_buffer, "env", None) is not None:  # HER: rewards from this env
        model.replay_buffer.env = model.get_env()


def make_callbacks(
    cfg: TrainConfig,
    eval_env: VecEnv,
    run: RunLog,
    resumed_at: int | None,
    verbose: int,
    on_evaluation: Callable[[dict[str, float]], None] | None = None,
) -> CallbackList:
    """The evaluation (with the earlier history up to ``resumed_at`` throws when resuming;
    ``on_evaluation`` called after each, :class:`~baselines.rl.callbacks.ThrowEvalCallback`)
    and checkpoint callbacks. Checkpoints are saved between rollouts, so the evaluation at a
    checkpoint's throw count is in the history it resumes with."""
    from stable_baselines3.common.callbacks import CallbackList

    from baselines.rl.callbacks import RunCheckpointCallback, ThrowEvalCallback

    eval_cb = ThrowEvalCallback(
        eval_env,
        run,
        on_evaluation,
        n_eval_episodes=cfg.n_eval_baskets,
        eval_freq=max(1, cfg.eval_freq // cfg.n_envs),
        deterministic=True,
        verbose=verbose,
        warn=False,
    )
    if resumed_at is not None:
        eval_cb.restore(run.out / "evaluations.npz", resumed_at)
    ckpt_cb = RunCheckpointCallback(
        cfg.checkpoint_freq, run, save_replay_buffer=cfg.off_policy, verbose=verbose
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
    vec_env: str | None = None,
    env_threads: int | None = None,
    overrides: dict[str, Any] | None = None,
    verbose: int = 0,
    command: str | None = None,
    knots: np.ndarray | None = None,
    torch_threads: int = 1,
    started: float | None = None,
    env_id: str = ENV_ID,
    on_evaluation: Callable[[dict[str, float]], None] | None = None,
) -> TrainResult:
    """Train a SB3 agent on ``BasketThrow-v0`` and save it under ``out``.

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
    2 x 1024 becomes 301,056), resumed or not; the record keeps both numbers.

    Args:
        algo: ``"ppo"``, ``"sac"`` or ``"td3"``.
        total_timesteps: env throws in all (default: the YAML file's ``n_timesteps``).
        seed: seed of the agent and of the training envs (env i gets ``seed + i``; a
            resumed run ``seed + i + throws done``, and the samplers ``seed + throws
            done``). Same seed, same run (a resumed run is not bitwise the uninterrupted
            one: the optimizer's and samplers' RNG states are not in the checkpoint).
        out: output folder.
        n_envs: parallel envs (default: the YAML file's ``n_envs``).
        narrow: act inside :class:`~baselines.rl.wrappers.LibraryBox` (default: whether
            the YAML file lists it in ``env_wrapper``).
        hyperparams: another YAML file in RL Zoo's format.
        eval_freq: env throws between evaluations on the fixed baskets.
        n_eval_baskets: number of fixed evaluation baskets (:func:`eval_baskets`).
        checkpoint_freq: env throws between checkpoints (saved at the first rollout
            boundary after each multiple).
        resume: continue from the newest checkpoint in ``out/checkpoints`` that this run
            wrote (with its replay buffer and evaluation history) up to
            ``total_timesteps``. The run's folder is trusted as this run's: do not resume
            in a folder from someone else.
        progress_bar: show SB3's progress bar.
        vec_env: the training VecEnv (:func:`~baselines.rl.wrappers.make_env`):
            ``"vector"`` (default: the native vector env, ``n_envs`` throws per step on
            ``env_threads`` threads), ``"subproc"`` (SB3's ``SubprocVecEnv``, one process
            per env) or ``"dummy"`` (``DummyVecEnv``); the same seed trains the same agent
            on each. None: ``"vector"``, or ``"dummy"`` for an env without a native vector
            env (:func:`default_vec_env`).
        env_threads: threads the vector env simulates on (None:
            :func:`baselines.rl.vecenv.env_threads`: every available core, at most one per
            sub-env with numba, one per 4 without). On a machine whose cores are busy with
            other work, fewer threads can be faster.
        overrides: algorithm keyword arguments replacing the YAML file's.
        verbose: SB3 verbosity.
        command: the command line to record.
        knots: the env's knot vector, i.e. the agent's action space (default: the env's
            pinned ``throw_env.knots.DEFAULT_KNOTS``, 338 action entries); see
            :func:`coarse_knots`.
        torch_threads: torch's intra-op threads in this (the learner's) process, set with
            ``torch.set_num_threads`` after the model is built and before learning (the
            shipped agents' runs did the same), and left so when ``train`` returns. 1
            (default): the small networks gain nothing from more, the env's threads get
            the cores, and a run is reproducible bit for bit only at a fixed thread count.
        started: ``time.perf_counter()`` when this part of the run began (default: now);
            its wall time and set-up time (``setup_s`` of the record's segment: seconds
            until learning starts) count from there.
        env_id: ``"BasketThrow-v0"`` or ``"BasketThrowGoal-v0"`` (the goal-conditioned
            env, :mod:`throw_env.goal_env`: its YAML entries train SAC / TD3 with SB3's
            ``HerReplayBuffer``).
        on_evaluation: called after each evaluation, once ``evaluations.npz`` holds it,
            with ``{"throws", "mean_error_cm", "median_error_cm", "success_rate"}`` (a
            study reports these to Ray Tune, :mod:`baselines.study`).

    Raises:
        baselines.outputs.OutputLockedError: if another run holds ``out``.
        ValueError: for an unknown ``vec_env`` (or bad settings, :func:`resolve_config`).
    """
    if vec_env is not None and vec_env not in VEC_ENVS:
        raise ValueError(f"vec_env must be one of {VEC_ENVS}, got {vec_env!r}")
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
        env_id=env_id,
    )
    out = Path(out)
    with output_lock(out):
        return _train(
            cfg,
            out,
            resume,
            progress_bar,
            (vec_env, env_threads),
            verbose,
            command,
            started,
            on_evaluation,
        )


def _train(
    cfg: TrainConfig,
    out: Path,
    resume: bool,
    progress_bar: bool,
    venv: tuple[str | None, int | None],
    verbose: int,
    command: str | None,
    started: float | None,
    on_evaluation: Callable[[dict[str, float]], None] | None = None,
) -> TrainResult:
    """:func:`train` once its settings are resolved and it holds the lock of ``out``;
    ``venv`` is (``vec_env``, ``env_threads``)."""
    import torch

    t_start = time.perf_counter() if started is None else float(started)
    for folder in (out, out / "checkpoints"):
        remove_temporaries(folder)  # of a killed earlier part
    found = resume_model(cfg, out, verbose) if resume else None
    if resume and found is None:
        print(f"--resume: no checkpoint of this run under {out / 'checkpoints'}; starting afresh")
    model, resumed_from, buffer = found if found is not None else (None, None, None)
    start = 0 if model is None else int(model.num_timesteps)
    run = RunLog(out, start, resumed_from, started=t_start)
    env, eval_env = build_envs(cfg, run.monitor_dir, start, *venv)
    if model is None:
        model = create_model(cfg, env, out, verbose)
    else:
        continue_model(model, cfg, env, buffer, start)
        print(f"resuming from {resumed_from} at {start} throws")
    total = target_timesteps(cfg.total_timesteps, start, rollout_throws(model))
    if total != cfg.total_timesteps:
        print(
            f"total_timesteps {cfg.total_timesteps} rounded up to {total}: whole rollouts of "
            f"{rollout_throws(model)} throws"
        )
    torch.set_num_threads(cfg.torch_threads)
    resumed = None if resumed_from is None else str(resumed_from)
    facts = {"command": command, "resumed_from": resumed}
    facts.update(vec_env=venv[0] or default_vec_env(cfg.env_id), env_threads=venv[1])
    run.begin(run_record(cfg, model, total, complete=False, **facts))
    resumed_at = None if resumed_from is None else start
    callbacks = make_callbacks(cfg, eval_env, run, resumed_at, verbose, on_evaluation)
    run.segment["setup_s"] = run.wall_time_s
    run.write(start)
    if total > model.num_timesteps:
        model.learn(
            total - model.num_timesteps,
            callback=callbacks,
            # off-policy log_interval counts episodes (= throws), PPO's rollouts
            log_interval=1000 if cfg.off_policy else 1,
            tb_log_name=cfg.algo.upper(),
            reset_num_timesteps=resumed_from is None,
            progress_bar=progress_bar,
        )
    env.close()
    eval_env.close()
    from baselines.rl.callbacks import save_model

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
