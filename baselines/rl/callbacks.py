"""Training callbacks and checkpoints: evaluation on fixed baskets, checkpoints, resuming.

Both callbacks count their calls from the run's start (``model.num_timesteps`` when
training starts), so a resumed run evaluates and checkpoints at the same throw counts as an
uninterrupted one. :class:`ThrowEvalCallback` restores its own evaluation history on resume
(:meth:`ThrowEvalCallback.restore`).
"""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback

__all__ = [
    "CHECKPOINT_PREFIX",
    "RunCheckpointCallback",
    "ThrowEvalCallback",
    "checkpoints",
    "latest_checkpoint",
    "replay_buffer_path",
]

CHECKPOINT_PREFIX = "rl_model"
"""Checkpoints are ``checkpoints/rl_model_<throws>_steps.zip`` (SB3's naming)."""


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


def checkpoint_timesteps(checkpoint: str | Path) -> int:
    """The env throws after which ``checkpoint`` (``rl_model_<throws>_steps.zip``) was saved."""
    return int(Path(checkpoint).stem.split("_")[-2])


def replay_buffer_path(checkpoint: str | Path) -> Path:
    """The replay buffer SB3's ``CheckpointCallback`` saved beside ``checkpoint``."""
    p = Path(checkpoint)
    return p.with_name(f"{CHECKPOINT_PREFIX}_replay_buffer_{checkpoint_timesteps(p)}_steps.pkl")


class _CountFromRunStart:
    """Mixin for a ``BaseCallback``: at training start, ``n_calls`` is the number of vector
    env steps the model has already done, so ``n_calls % freq`` falls on the same throw
    counts in a resumed run as in an uninterrupted one."""

    def _on_training_start(self) -> None:
        super()._on_training_start()
        self.n_calls = self.model.num_timesteps // self.training_env.num_envs


class RunCheckpointCallback(_CountFromRunStart, CheckpointCallback):
    """SB3's ``CheckpointCallback``, counting from the run's start."""


class ThrowEvalCallback(_CountFromRunStart, EvalCallback):
    """SB3's ``EvalCallback`` (best model kept, ``evaluations.npz``), counting from the
    run's start, that also logs the mean and median error (cm) of each evaluation
    (``eval/mean_error_cm``, ``eval/median_error_cm``; rewards are -error (m)) and can
    continue an earlier run's history (:meth:`restore`)."""

    def restore(self, evaluations: str | Path, up_to_timesteps: int) -> int:
        """Continue the evaluation history of ``evaluations`` (an ``evaluations.npz`` of an
        earlier part of this run) up to ``up_to_timesteps`` env throws; return the number
        of evaluations kept (0 if the file does not exist).

        Evaluations after ``up_to_timesteps`` (done after the checkpoint a run resumes
        from) are dropped from the history; the best mean reward is the best of the whole
        file, as the best model saved on disk is.
        """
        path = Path(evaluations)
        if not path.exists():
            return 0
        with np.load(path) as d:
            previous = {k: d[k] for k in d.files}
        keep = previous["timesteps"] <= int(up_to_timesteps)
        self.evaluations_timesteps = [int(t) for t in previous["timesteps"][keep]]
        self.evaluations_results = [list(r) for r in previous["results"][keep]]
        self.evaluations_length = [list(r) for r in previous["ep_lengths"][keep]]
        if "successes" in previous:
            self.evaluations_successes = [list(r) for r in previous["successes"][keep]]
        if len(previous["results"]):
            self.best_mean_reward = float(np.max(previous["results"].mean(axis=1)))
        return int(keep.sum())

    def _on_step(self) -> bool:
        n_before = len(self.evaluations_results)
        continue_training = super()._on_step()
        if len(self.evaluations_results) > n_before:
            rewards = np.asarray(self.evaluations_results[-1])
            self.logger.record("eval/mean_error_cm", float(-rewards.mean() * 100))
            self.logger.record("eval/median_error_cm", float(-np.median(rewards) * 100))
        return continue_training
