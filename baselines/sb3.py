"""Stable-Baselines3 agents on ``BasketThrow-v0``: ``make_env``, ``train``, ``load``.

The agent acts on the env's own action space: all 7 N + 2 B-spline coefficients, T and
s_r (338 dimensions with the default knots). One episode is one throw, so "timesteps" and
"env throws" are the same count everywhere here.

Optionally (``narrow=True``, the default of the shipped hyperparameters) the documented
:class:`LibraryBox` wrapper narrows the action box to the region of the example library's
encoded actions plus a margin. That box is *prior knowledge taken from the 45 examples*
(the agent still outputs every coefficient, but inside a box the examples span), so
results with and without it are reported separately.

Training follows RL Zoo conventions: one YAML file of hyperparameters per algorithm in
``baselines/hyperparams/`` (readable by ``python -m rl_zoo3.train --gym-packages throw_env
--conf-file baselines/hyperparams/ppo.yml``), ``SubprocVecEnv`` over the cores, an
``EvalCallback`` on a fixed set of evaluation baskets (``eval/success_rate``,
``eval/mean_error_cm``, best model kept), ``CheckpointCallback``, TensorBoard logs, a
progress bar, and ``resume=True`` from the last checkpoint.

The shipped agent (``load()``; ``baselines/agents/ppo_basket_throw.{zip,json}`` and
``_curve.csv``) is PPO inside :class:`LibraryBox`, made on a 2-core CPU machine in 1583 s by
``python scripts/train_rl.py --algo ppo --timesteps 300000 --seed 0
--out results/agents/ppo_narrow_s0`` and exported (its best evaluated model, after
290,000 of the 301,056 throws) with :func:`export_agent`.
"""

from __future__ import annotations

import json
import pickle
import platform
import re
import shutil
import time
import zipfile
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import throw_env  # noqa: F401  (registers BasketThrow-v0)

__all__ = [
    "ALGOS",
    "ENV_ID",
    "FixedBaskets",
    "LibraryBox",
    "ThrowAgent",
    "coarse_knots",
    "eval_baskets",
    "export_agent",
    "library_box",
    "load",
    "load_hyperparams",
    "make_env",
    "read_curve",
    "shipped_agent_path",
    "shipped_extra_agent_paths",
    "train",
    "write_curve",
]

ENV_ID = "BasketThrow-v0"
ALGOS = ("ppo", "sac", "td3")
CHECKPOINT_PREFIX = "rl_model"
DEFAULT_MARGIN = 0.1
"""Relative margin of :class:`LibraryBox`: the box is widened by this fraction of the
library's range on each side."""
DEFAULT_MIN_HALF_WIDTH = 0.002
"""Absolute margin of :class:`LibraryBox` in the env's normalized action units (0.1 % of a
joint's range): coefficients that are equal in every example can still move a little."""
N_EVAL_BASKETS = 200
EVAL_SEED = 12345
"""Seed of the fixed evaluation baskets used during training (not the comparison's goals)."""


# --------------------------------------------------------------------------- wrappers
@lru_cache(maxsize=8)
def _library_box_cached(
    knots_key: tuple[float, ...], grid: float, margin: float, min_half_width: float
) -> tuple[np.ndarray, np.ndarray]:
    from synthesis.bspline import SplineMovement
    from synthesis.knots import fit_examples
    from throw_env.demos import make_library

    env = gym.make(ENV_ID, knots=np.array(knots_key)).unwrapped
    library = make_library(grid, space="joint")
    fits = fit_examples(library, env.knots)
    actions = np.stack(
        [
            env.encode(
                SplineMovement(
                    env.knots,
                    fits.coefficients[i],
                    float(library.durations[i]),
                    float(library.release_phases[i]),
                )
            )
            for i in range(len(library.durations))
        ]
    ).astype(np.float64)
    lo, hi = actions.min(axis=0), actions.max(axis=0)
    half = np.maximum(0.5 * (hi - lo) * (1.0 + 2.0 * margin), min_half_width)
    mid = 0.5 * (lo + hi)
    return np.clip(mid - half, -1.0, 1.0), np.clip(mid + half, -1.0, 1.0)


def library_box(
    knots: np.ndarray | None = None,
    grid: float = 0.5,
    margin: float = DEFAULT_MARGIN,
    min_half_width: float = DEFAULT_MIN_HALF_WIDTH,
) -> tuple[np.ndarray, np.ndarray]:
    """The region (low, high), each (7N+2,), of the env's action box the examples span.

    The examples of ``make_library(grid, "joint")`` are fitted on the env's knots and
    encoded (:meth:`BasketThrowEnv.encode`); per dimension the box is [min, max] over the
    examples, widened by ``margin`` times its width on each side and to at least
    ``min_half_width`` (normalized action units) around its centre, clipped to [-1, 1].
    """
    from throw_env.knots import DEFAULT_KNOTS

    if not (np.isfinite(margin) and margin >= 0):
        raise ValueError(f"margin must be a non-negative fraction, got {margin}")
    if not (np.isfinite(min_half_width) and 0 < min_half_width <= 1):
        raise ValueError(f"min_half_width must lie in (0, 1] (action units), got {min_half_width}")
    k = DEFAULT_KNOTS if knots is None else np.asarray(knots, dtype=float)
    lo, hi = _library_box_cached(
        tuple(float(v) for v in k), float(grid), float(margin), float(min_half_width)
    )
    return lo.copy(), hi.copy()


def box_to_env(action: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Map actions (..., D) in [-1, 1] of the narrowed box onto the env's action (float32)."""
    a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
    return np.clip(low + 0.5 * (a + 1.0) * (high - low), -1.0, 1.0).astype(np.float32)


class LibraryBox(gym.ActionWrapper):
    """Narrow ``BasketThrow-v0``'s action box to the region of the library's coefficients.

    The wrapped env's action space is again ``Box(-1, 1, (7N+2,), float32)``; an action a
    is mapped affinely onto the env's action ``low + (a + 1) / 2 (high - low)`` with
    (low, high) from :func:`library_box` (or given). This is prior knowledge from the
    examples; say so wherever an agent trained with it is reported.

    Args:
        env: a ``BasketThrow-v0`` env.
        margin, min_half_width, grid: see :func:`library_box`.
        low, high: an explicit box (env action units); overrides the library's.
    """

    def __init__(
        self,
        env: gym.Env,
        margin: float = DEFAULT_MARGIN,
        min_half_width: float = DEFAULT_MIN_HALF_WIDTH,
        grid: float = 0.5,
        low: np.ndarray | None = None,
        high: np.ndarray | None = None,
    ) -> None:
        super().__init__(env)
        if low is None or high is None:
            low, high = library_box(env.unwrapped.knots, grid, margin, min_half_width)
        self.low = np.asarray(low, dtype=np.float64)
        self.high = np.asarray(high, dtype=np.float64)
        if self.low.shape != env.action_space.shape or self.high.shape != env.action_space.shape:
            raise ValueError(f"low/high must have shape {env.action_space.shape}")
        self.action_space = gym.spaces.Box(-1.0, 1.0, env.action_space.shape, np.float32)

    def action(self, action: np.ndarray) -> np.ndarray:
        """The env's action (float32) for an action of the narrowed box."""
        return box_to_env(action, self.low, self.high)


class FixedBaskets(gym.Wrapper):
    """Reset cycles through a fixed list of baskets (K, 2) (m) (for evaluation).

    Any K consecutive episodes cover every basket once, so an ``EvalCallback`` with
    ``n_eval_episodes=K`` on one env always judges the same set of baskets.
    """

    def __init__(self, env: gym.Env, baskets: np.ndarray) -> None:
        super().__init__(env)
        self.baskets = np.asarray(baskets, dtype=np.float64)
        if self.baskets.ndim != 2 or self.baskets.shape[1] != 2 or len(self.baskets) == 0:
            raise ValueError(f"baskets must have shape (K, 2), got {self.baskets.shape}")
        self._next = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Reset with the next basket of the list (cyclic)."""
        basket = self.baskets[self._next % len(self.baskets)]
        self._next += 1
        options = {**(options or {}), "basket": basket}
        return self.env.reset(seed=seed, options=options)


def eval_baskets(n: int = N_EVAL_BASKETS, seed: int = EVAL_SEED) -> np.ndarray:
    """(n, 2) baskets (x, z) (m) drawn uniformly over the paper's area from ``seed``."""
    from throw_env.demos import PAPER_AREA as A

    rng = np.random.default_rng(seed)
    return rng.uniform([A.x_min, A.z_min], [A.x_max, A.z_max], size=(int(n), 2))


def coarse_knots(n_interior: int, grid: float = 0.5) -> np.ndarray:
    """A knot vector with at most ``n_interior`` interior knots for a smaller action space:
    the common knots of the ``grid`` joint-space examples, selected with that cap
    (Section III-A); the action then has 7 (n_interior + 6) + 2 dimensions."""
    from synthesis.knots import select_common_knots
    from throw_env.demos import make_library

    if int(n_interior) < 0:
        raise ValueError(f"n_interior must be a non-negative integer, got {n_interior}")
    return select_common_knots(make_library(grid, space="joint"), max_knots=int(n_interior))


def _wrapper_for(narrow: bool, box: tuple[np.ndarray, np.ndarray] | None):
    if not narrow:
        return None, None
    low, high = box if box is not None else library_box()
    return LibraryBox, {"low": low, "high": high}


def make_env(
    n_envs: int = 2,
    seed: int = 0,
    narrow: bool = True,
    subproc: bool | None = None,
    baskets: np.ndarray | None = None,
    monitor_dir: str | None = None,
    env_kwargs: dict | None = None,
    box: tuple[np.ndarray, np.ndarray] | None = None,
):
    """A SB3 VecEnv of ``n_envs`` copies of ``BasketThrow-v0``, seeded ``seed + i``.

    Args:
        n_envs: number of envs (processes when ``subproc``).
        seed: base seed of the envs' basket draws.
        narrow: wrap each env in :class:`LibraryBox` (prior knowledge from the examples).
        subproc: ``SubprocVecEnv`` (default when ``n_envs > 1``; needs an
            ``if __name__ == "__main__":`` guard in scripts) or ``DummyVecEnv``.
        baskets: a fixed list (K, 2) of baskets (m) to cycle through (:class:`FixedBaskets`).
        monitor_dir: where SB3's ``Monitor`` writes its CSVs (None: not written).
        env_kwargs: keyword arguments of ``BasketThrowEnv``.
        box: an explicit (low, high) for :class:`LibraryBox`.
    """
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if int(n_envs) < 1:
        raise ValueError(f"n_envs must be a positive integer, got {n_envs}")
    if subproc is None:
        subproc = n_envs > 1
    wrapper_cls, wrapper_kwargs = _wrapper_for(narrow, box)
    fixed = None if baskets is None else np.asarray(baskets, dtype=float)
    # SB3's make_vec_env defaults to render_mode="rgb_array", which would render every throw.
    kwargs = {"render_mode": None, **(env_kwargs or {})}

    def wrap(env: gym.Env) -> gym.Env:
        if fixed is not None:
            env = FixedBaskets(env, fixed)
        if wrapper_cls is not None:
            env = wrapper_cls(env, **wrapper_kwargs)
        return env

    return make_vec_env(
        ENV_ID,
        n_envs=int(n_envs),
        seed=int(seed),
        monitor_dir=monitor_dir,
        wrapper_class=wrap,
        env_kwargs=kwargs,
        vec_env_cls=SubprocVecEnv if subproc else DummyVecEnv,
        monitor_kwargs={"info_keywords": ("is_success", "error_m")},
    )


# ---------------------------------------------------------------------- hyperparams
def hyperparams_path(algo: str) -> Path:
    """The packaged RL-Zoo-format YAML file of ``algo`` (``ppo``, ``sac``, ``td3``)."""
    algo = _check_algo(algo)
    return Path(str(resources.files("baselines") / "hyperparams" / f"{algo}.yml"))


def _check_algo(algo: str) -> str:
    a = str(algo).lower()
    if a not in ALGOS:
        raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")
    return a


def load_hyperparams(algo: str, path: str | Path | None = None) -> dict[str, Any]:
    """The hyperparameters of ``algo`` for ``BasketThrow-v0`` from its YAML file (RL Zoo format).

    Returns the raw entry (``n_envs``, ``n_timesteps``, ``policy``, ``env_wrapper``,
    algorithm keyword arguments, ``policy_kwargs`` as a string, ...).
    """
    import yaml

    p = hyperparams_path(algo) if path is None else Path(path)
    with open(p) as f:
        data = yaml.load(f, Loader=yaml.UnsafeLoader)  # RL Zoo's files use !!float tags
    if not isinstance(data, dict) or ENV_ID not in data:
        raise ValueError(f"{p}: no {ENV_ID!r} entry in the hyperparameter file")
    return dict(data[ENV_ID])


def _algo_kwargs(hp: dict[str, Any], n_actions: int, seed: int) -> dict[str, Any]:
    import torch.nn as nn
    from stable_baselines3.common.noise import NormalActionNoise

    kw = {
        k: v
        for k, v in hp.items()
        if k
        not in (
            "n_envs",
            "n_timesteps",
            "policy",
            "env_wrapper",
            "normalize",
            "frame_stack",
            "callback",
            "vec_env_wrapper",
            "noise_type",
            "noise_std",
            "eval_freq",
            "checkpoint_freq",
            "log_interval",
        )
    }
    if isinstance(kw.get("policy_kwargs"), str):
        kw["policy_kwargs"] = eval(kw["policy_kwargs"], {"dict": dict, "nn": nn})  # as RL Zoo
    if hp.get("noise_type"):
        if hp["noise_type"] != "normal":
            raise ValueError(f"noise_type {hp['noise_type']!r} not supported (use 'normal')")
        sigma = float(hp.get("noise_std", 0.1))
        kw["action_noise"] = NormalActionNoise(np.zeros(n_actions), sigma * np.ones(n_actions))
    for k in ("learning_rate", "clip_range"):
        if isinstance(kw.get(k), str):
            if kw[k].startswith("lin_"):
                v0 = float(kw[k][4:])
                kw[k] = lambda progress, v0=v0: progress * v0
            else:
                kw[k] = float(kw[k])
    kw["seed"] = int(seed)
    return kw


def _box_kwargs_from_hp(hp: dict[str, Any]) -> dict[str, Any] | None:
    """The LibraryBox keyword arguments listed in the YAML's ``env_wrapper`` (None: no box)."""
    wrappers = hp.get("env_wrapper") or []
    if isinstance(wrappers, (str, dict)):
        wrappers = [wrappers]
    for w in wrappers:
        name = w if isinstance(w, str) else next(iter(w))
        if name.endswith("LibraryBox"):
            kwargs = {} if isinstance(w, str) else dict(w[name] or {})
            return {
                "margin": float(kwargs.get("margin", DEFAULT_MARGIN)),
                "min_half_width": float(kwargs.get("min_half_width", DEFAULT_MIN_HALF_WIDTH)),
                "grid": float(kwargs.get("grid", 0.5)),
            }
    return None


# --------------------------------------------------------------------------- training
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


def checkpoints(out: str | Path) -> list[Path]:
    """Complete model checkpoints in ``out/checkpoints``, most timesteps first (a file cut
    short by a kill while it was being written is not a readable zip and is left out)."""
    found = []
    for p in (Path(out) / "checkpoints").glob(f"{CHECKPOINT_PREFIX}_*_steps.zip"):
        m = re.fullmatch(rf"{CHECKPOINT_PREFIX}_(\d+)_steps\.zip", p.name)
        if m and zipfile.is_zipfile(p):
            found.append((int(m.group(1)), p))
    return [p for _, p in sorted(found, reverse=True)]


def latest_checkpoint(out: str | Path) -> Path | None:
    """The complete checkpoint with most timesteps in ``out/checkpoints`` (None if none)."""
    found = checkpoints(out)
    return found[0] if found else None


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
) -> TrainResult:
    """Train a SB3 agent on ``BasketThrow-v0`` and save it under ``out``.

    Writes ``out/final_model.zip``, ``out/best_model.zip`` (the best by the periodic
    evaluation: PPO's deterministic policy may collapse now and then),
    ``out/evaluations.npz`` (timesteps = env throws, results = rewards = -error (m) per
    evaluation basket, successes), ``out/checkpoints/`` (model, and replay buffer for
    SAC/TD3), ``out/tb/`` (TensorBoard), ``out/monitor/`` and ``out/train_meta.json``.

    Args:
        algo: ``"ppo"``, ``"sac"`` or ``"td3"``.
        total_timesteps: env throws in all (default: the YAML file's ``n_timesteps``).
        seed: seed of the agent and of the training envs (env i gets ``seed + i``; a
            resumed run ``seed + i + throws done``). Same seed, same run (a resumed run
            is not bitwise the uninterrupted one: the optimizer's and samplers' RNG
            states are not in the checkpoint).
        out: output folder.
        n_envs: parallel envs (default: the YAML file's ``n_envs``).
        narrow: use :class:`LibraryBox` (default: whether the YAML lists it in ``env_wrapper``).
        hyperparams: another YAML file in RL Zoo format.
        eval_freq: env throws between evaluations on the fixed baskets.
        n_eval_baskets: number of fixed evaluation baskets (:func:`eval_baskets`).
        checkpoint_freq: env throws between checkpoints.
        resume: continue from the last checkpoint in ``out/checkpoints`` (with its replay
            buffer and evaluation history) up to ``total_timesteps``.
        progress_bar: show SB3's progress bar.
        subproc: ``SubprocVecEnv`` (default when ``n_envs > 1``).
        overrides: algorithm keyword arguments replacing the YAML file's.
        verbose: SB3 verbosity.
        command: the command line to record in the metadata.
        knots: the env's knot vector, i.e. the agent's action space (default: the env's
            pinned :data:`throw_env.knots.DEFAULT_KNOTS`, 338 action dimensions); see
            :func:`coarse_knots`.
    """
    import stable_baselines3 as sb3
    import torch
    from stable_baselines3.common.callbacks import (
        BaseCallback,
        CallbackList,
        CheckpointCallback,
        EvalCallback,
    )

    algo = _check_algo(algo)
    hp = load_hyperparams(algo, hyperparams)
    total = int(total_timesteps if total_timesteps is not None else float(hp["n_timesteps"]))
    n_envs = int(n_envs if n_envs is not None else hp.get("n_envs", 1))
    box_kwargs = _box_kwargs_from_hp(hp)
    if narrow is None:
        narrow = box_kwargs is not None
    narrow = bool(narrow)
    if narrow and box_kwargs is None:
        box_kwargs = {
            "margin": DEFAULT_MARGIN,
            "min_half_width": DEFAULT_MIN_HALF_WIDTH,
            "grid": 0.5,
        }
    if total < 1:
        raise ValueError(f"total_timesteps must be positive, got {total}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    knots = None if knots is None else np.asarray(knots, dtype=float)
    env_kwargs = None if knots is None else {"knots": knots}
    box = (
        library_box(knots, box_kwargs["grid"], box_kwargs["margin"], box_kwargs["min_half_width"])
        if narrow
        else None
    )
    t_start = time.perf_counter()

    resumed_from = latest_checkpoint(out) if resume else None
    if resume and resumed_from is None:
        print(f"--resume: no checkpoint under {out / 'checkpoints'}; starting afresh")
    start = 0 if resumed_from is None else int(resumed_from.stem.split("_")[-2])
    # A resumed run draws new baskets (env seeds shifted by the throws done) and keeps the
    # earlier Monitor logs (one folder per start).
    env = make_env(
        n_envs,
        seed + start,
        narrow=narrow,
        subproc=subproc,
        box=box,
        monitor_dir=str(out / "monitor" / f"from_{start}"),
        env_kwargs=env_kwargs,
    )
    baskets = eval_baskets(n_eval_baskets)
    eval_env = make_env(
        1, EVAL_SEED, narrow=narrow, subproc=False, baskets=baskets, box=box, env_kwargs=env_kwargs
    )
    cls = {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]
    kw = _algo_kwargs(hp, int(np.prod(env.action_space.shape)), seed)
    kw.update(overrides or {})
    off_policy = algo in ("sac", "td3")

    prev_eval: dict[str, np.ndarray] | None = None
    if resumed_from is not None:
        model = cls.load(resumed_from, env=env, device="cpu", tensorboard_log=str(out / "tb"))
        buffer = resumed_from.with_name(
            resumed_from.name.replace("_steps.zip", "_steps.pkl").replace(
                CHECKPOINT_PREFIX, f"{CHECKPOINT_PREFIX}_replay_buffer"
            )
        )
        if off_policy and buffer.exists():
            try:
                model.load_replay_buffer(buffer)
            except (EOFError, OSError, ValueError, pickle.UnpicklingError) as exc:
                # killed while the buffer was written: the policy is intact, the data not
                print(f"replay buffer {buffer} is unreadable ({exc}); resuming without it")
        if (out / "evaluations.npz").exists():
            prev_eval = dict(np.load(out / "evaluations.npz"))
        print(f"resuming from {resumed_from} at {model.num_timesteps} throws")
    else:
        model = cls(
            hp.get("policy", "MlpPolicy"),
            env,
            device="cpu",
            verbose=verbose,
            tensorboard_log=str(out / "tb"),
            **kw,
        )
    # Saved inside every zip (checkpoints, best and final model): how to map the model's
    # actions onto the env's own action box, even where agent.json is not installed.
    model.basket_throw = {
        "algo": algo,
        "seed": int(seed),
        "narrow": narrow,
        "box": box_kwargs if narrow else None,
        "knots": None if knots is None else knots.tolist(),
    }
    torch.set_num_threads(1)

    class ErrorLogger(BaseCallback):
        """After each evaluation, log the mean/median error (cm) of the fixed baskets."""

        def _on_step(self) -> bool:
            res = np.asarray(self.parent.evaluations_results[-1])
            self.logger.record("eval/mean_error_cm", float(-res.mean() * 100))
            self.logger.record("eval/median_error_cm", float(-np.median(res) * 100))
            return True

    per_env = max(1, eval_freq // n_envs)
    eval_cb = EvalCallback(
        eval_env,
        n_eval_episodes=len(baskets),
        eval_freq=per_env,
        log_path=str(out),
        best_model_save_path=str(out),
        deterministic=True,
        verbose=verbose,
        warn=False,
        callback_after_eval=ErrorLogger(),
    )
    if prev_eval is not None:
        keep = prev_eval["timesteps"] <= model.num_timesteps
        eval_cb.evaluations_timesteps = [int(t) for t in prev_eval["timesteps"][keep]]
        eval_cb.evaluations_results = [list(r) for r in prev_eval["results"][keep]]
        eval_cb.evaluations_length = [list(r) for r in prev_eval["ep_lengths"][keep]]
        if "successes" in prev_eval:
            eval_cb.evaluations_successes = [list(r) for r in prev_eval["successes"][keep]]
        if len(prev_eval["results"]):
            eval_cb.best_mean_reward = float(np.max(prev_eval["results"].mean(axis=1)))
    ckpt_cb = CheckpointCallback(
        max(1, checkpoint_freq // n_envs),
        str(out / "checkpoints"),
        name_prefix=CHECKPOINT_PREFIX,
        save_replay_buffer=off_policy,
        verbose=verbose,
    )
    # Count callback calls from the run's start, so that evaluations and checkpoints of a
    # resumed run fall on the same throw counts as an uninterrupted one.
    eval_cb.n_calls = ckpt_cb.n_calls = model.num_timesteps // n_envs
    # Log by throws: off-policy log_interval counts episodes (= throws), PPO's rollouts.
    if off_policy:
        log_interval = 1000  # episodes = throws
    else:
        log_interval = 1
    remaining = total - model.num_timesteps
    if remaining > 0:
        model.learn(
            remaining,
            # Evaluate before checkpointing: a run killed in between resumes from the
            # previous checkpoint and redoes that evaluation, so no evaluation is lost.
            callback=CallbackList([eval_cb, ckpt_cb]),
            log_interval=log_interval,
            tb_log_name=algo.upper(),
            reset_num_timesteps=resumed_from is None,
            progress_bar=progress_bar,
        )
    model.save(out / "final_model.zip")
    if not (out / "best_model.zip").exists():
        shutil.copy(out / "final_model.zip", out / "best_model.zip")
    wall = time.perf_counter() - t_start
    env.close()
    eval_env.close()

    meta = {
        "algo": algo,
        "seed": int(seed),
        "total_timesteps": int(model.num_timesteps),
        "n_envs": n_envs,
        "narrow": narrow,
        "box": box_kwargs if narrow else None,
        "knots": None if knots is None else knots.tolist(),
        "hyperparams": {
            k: (v if isinstance(v, (int, float, str, bool, list, dict)) or v is None else str(v))
            for k, v in hp.items()
        },
        "overrides": {k: str(v) for k, v in (overrides or {}).items()},
        "eval_baskets": {"n": int(n_eval_baskets), "seed": EVAL_SEED},
        "wall_time_s_this_run": wall,
        "resumed_from": str(resumed_from) if resumed_from else None,
        "command": command,
        "sb3": sb3.__version__,
        "torch": torch.__version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
    }
    prev_meta = out / "train_meta.json"
    if resumed_from is not None and prev_meta.exists():
        old = json.loads(prev_meta.read_text())
        meta["wall_time_s_total"] = (
            float(old.get("wall_time_s_total", old.get("wall_time_s_this_run", 0.0))) + wall
        )
    else:
        meta["wall_time_s_total"] = wall
    prev_meta.write_text(json.dumps(meta, indent=2))
    return TrainResult(
        out,
        out / "final_model.zip",
        out / "best_model.zip",
        out / "evaluations.npz",
        int(model.num_timesteps),
        wall,
        resumed_from,
        meta,
    )


# ------------------------------------------------------------------------------ load
class ThrowAgent:
    """A trained SB3 model with the mapping onto ``BasketThrow-v0``'s own action space.

    ``predict(obs, deterministic=True) -> (action, None)`` returns actions of the env's
    own box (7N+2 coefficients), batched over a leading dimension of observations; when the
    agent was trained inside :class:`LibraryBox` its actions are mapped through that box.

    Attributes:
        model: the SB3 algorithm (PPO / SAC / TD3).
        metadata: how it was made (``agent.json`` beside the zip).
        box: (low, high) of its :class:`LibraryBox`, or None.
        knots: the knot vector of the env it acts on (``gym.make(ENV_ID, knots=knots)``),
            or None for the env's default.
    """

    def __init__(
        self,
        model: Any,
        metadata: dict[str, Any] | None = None,
        box: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        self.model = model
        self.metadata = dict(metadata or {})
        self.box = box
        knots = self.metadata.get("knots")
        self.knots = None if knots is None else np.asarray(knots, dtype=float)

    def make_env(self, **kwargs: Any) -> gym.Env:
        """``gym.make("BasketThrow-v0", **kwargs)`` with the knots (action space) it acts on."""
        if self.knots is not None:
            kwargs = {"knots": self.knots, **kwargs}
        return gym.make(ENV_ID, **kwargs)

    def predict(
        self,
        observation: np.ndarray,
        deterministic: bool = True,
        state: Any = None,
        episode_start: Any = None,
    ) -> tuple[np.ndarray, None]:
        """Actions (B, 7N+2) (or (7N+2,)) of the env's own box for observations (B, 2)."""
        action, _ = self.model.predict(
            np.asarray(observation, dtype=np.float32), deterministic=deterministic
        )
        if self.box is not None:
            action = box_to_env(action, *self.box)
        return np.asarray(action, dtype=np.float32), None


def shipped_agent_path() -> Path:
    """Path of the agent zip shipped in the package (``baselines/agents/``)."""
    return Path(str(resources.files("baselines") / "agents" / "ppo_basket_throw.zip"))


def shipped_extra_agent_paths() -> list[Path]:
    """The package's other agent zips (``baselines/agents/*.zip`` but the main one), sorted."""
    main = shipped_agent_path()
    return sorted(p for p in main.parent.glob("*.zip") if p.name != main.name)


def load(path: str | Path | None = None, algo: str | None = None) -> ThrowAgent:
    """Load an agent; ``load()`` returns the one shipped in the package.

    Args:
        path: a model zip written by :func:`train` (or the shipped one when None). Its
            metadata is read from ``agent.json`` / ``train_meta.json`` beside it if present.
        algo: ``"ppo"`` / ``"sac"`` / ``"td3"`` when the metadata does not say.
    """
    import stable_baselines3 as sb3

    p = shipped_agent_path() if path is None else Path(path)
    if not p.exists():
        raise FileNotFoundError(
            f"no agent at {p}"
            + (
                " (the package ships none: train one with scripts/train_rl.py)"
                if path is None
                else ""
            )
        )
    meta: dict[str, Any] = {}
    candidates = [p.with_suffix(".json"), p.parent / "agent.json", p.parent / "train_meta.json"]
    if p.parent.name == "checkpoints":
        candidates.append(p.parent.parent / "train_meta.json")
    for c in candidates:
        if c.exists():
            meta = json.loads(c.read_text())
            break
    if not meta.get("curve") and (p.parent / "evaluations.npz").exists():
        meta["curve"] = read_curve(p.parent / "evaluations.npz")
    if algo is None and "algo" not in meta:
        import zipfile

        with zipfile.ZipFile(p) as z:
            policy_class = json.loads(z.read("data")).get("policy_class", {})
        text = json.dumps(policy_class)
        algo = "sac" if "sac.policies" in text else "td3" if "td3.policies" in text else "ppo"
    a = _check_algo(algo or meta.get("algo", "ppo"))
    cls = {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[a]
    model = cls.load(p, device="cpu")
    inside = getattr(model, "basket_throw", None)
    if isinstance(inside, dict):
        meta = {**inside, **meta} if meta else dict(inside)
    if "narrow" not in meta:
        import warnings

        warnings.warn(
            f"{p}: no metadata (train_meta.json / agent json / saved attribute) "
            f"says whether the agent acted inside LibraryBox; assuming the raw "
            f"action box",
            stacklevel=2,
        )
    box = None
    if meta.get("narrow"):
        b = meta.get("box") or {}
        box = library_box(
            meta.get("knots"),
            b.get("grid", 0.5),
            b.get("margin", DEFAULT_MARGIN),
            b.get("min_half_width", DEFAULT_MIN_HALF_WIDTH),
        )
    return ThrowAgent(model, meta, box)


def read_curve(evaluations: str | Path) -> list[dict[str, float]]:
    """Rows (timesteps = env throws, mean/median/max error (cm), success rate) of an
    ``evaluations.npz`` written by :func:`train`'s ``EvalCallback`` ([] if there is none)."""
    if not Path(evaluations).exists():
        return []
    d = np.load(evaluations)
    rows = []
    for i, ts in enumerate(d["timesteps"]):
        err = -np.asarray(d["results"][i], dtype=float) * 100.0
        succ = d["successes"][i] if "successes" in d and len(d["successes"]) > i else []
        rows.append(
            {
                "timesteps": int(ts),
                "mean_error_cm": float(err.mean()),
                "median_error_cm": float(np.median(err)),
                "max_error_cm": float(err.max()),
                "success_rate": float(np.mean(succ)) if len(succ) else float("nan"),
            }
        )
    return rows


def write_curve(evaluations: str | Path, path: str | Path) -> list[dict[str, float]]:
    """Write :func:`read_curve`'s rows as a CSV at ``path``; return them."""
    import csv

    rows = read_curve(evaluations) if Path(evaluations).exists() else []
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(
            f,
            fieldnames=[
                "timesteps",
                "mean_error_cm",
                "median_error_cm",
                "max_error_cm",
                "success_rate",
            ],
        )
        w.writeheader()
        w.writerows(rows)
    return rows


def export_agent(
    run_dir: str | Path,
    dest_dir: str | Path | None = None,
    name: str = "ppo_basket_throw",
    model: str = "best_model.zip",
) -> Path:
    """Copy a training run's model into ``dest_dir`` (default: the package's agents folder)
    as ``<name>.zip`` with ``<name>.json`` (how it was made, its learning curve) and
    ``<name>_curve.csv``; return the zip's path.

    ``total_timesteps`` in the JSON is the whole training budget (env throws);
    ``best_model_timesteps`` the throws after which the exported (best evaluated) model
    was saved.
    """
    import stable_baselines3 as sb3

    run_dir = Path(run_dir)
    dest = Path(dest_dir) if dest_dir is not None else shipped_agent_path().parent
    dest.mkdir(parents=True, exist_ok=True)
    meta = json.loads((run_dir / "train_meta.json").read_text())
    cls = {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[_check_algo(meta["algo"])]
    loaded = cls.load(run_dir / model, device="cpu")
    curve = read_curve(run_dir / "evaluations.npz")
    meta.update(
        {
            "best_model_timesteps": int(loaded.num_timesteps),
            "curve": curve,
            "exported_from": str(run_dir / model),
            "curve_note": (
                "mean/median/max error (cm) and success rate of the "
                "deterministic policy on the fixed training-evaluation "
                "baskets (baselines.sb3.eval_baskets) vs env throws"
            ),
        }
    )
    zip_path = dest / f"{name}.zip"
    loaded.basket_throw = {
        "algo": meta["algo"],
        "seed": meta["seed"],
        "narrow": meta["narrow"],
        "box": meta.get("box"),
        "knots": meta.get("knots"),
        "total_timesteps": meta["total_timesteps"],
        "best_model_timesteps": int(loaded.num_timesteps),
        "command": meta.get("command"),
    }
    loaded.save(zip_path)
    (dest / f"{name}.json").write_text(json.dumps(meta, indent=2))
    write_curve(run_dir / "evaluations.npz", dest / f"{name}_curve.csv")
    return zip_path
