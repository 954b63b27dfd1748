"""Training callbacks and checkpoints: evaluation on fixed baskets, checkpoints, resuming.

Both callbacks count from the run's start (``model.num_timesteps`` when training starts),
so a resumed run evaluates and checkpoints at the same throw counts as an uninterrupted
one. :class:`RunCheckpointCallback` saves between rollouts, after the previous rollout's
gradient steps: a checkpoint holds everything the run has learnt up to its throw count, and
a run resumed from it goes on with the next rollout, as the uninterrupted run did.
:class:`ThrowEvalCallback` restores its own evaluation history on resume
(:meth:`ThrowEvalCallback.restore`). Every file is written under a temporary name and moved
into place, and recorded in the run's record (:class:`~baselines.rl.runlog.RunLog`) with
its SHA-256.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

from baselines.outputs import atomic_path
from baselines.rl.curves import read_evaluations
from baselines.rl.runlog import CHECKPOINT_PREFIX, RunLog, replay_buffer_path
from baselines.rl.weights import WEIGHTS_SUFFIX, save_weights

__all__ = ["RunCheckpointCallback", "ThrowEvalCallback", "save_model"]


def save_model(model: Any, out: Path, stem: str, run: RunLog) -> None:
    """Write ``model`` as ``<stem>.zip`` (SB3, to go on training) and ``<stem>.pt`` (its safe
    weights, to share) in ``out``, each atomically, and record the weights in ``run``."""
    with atomic_path(out / f"{stem}.zip") as tmp:
        model.save(tmp)
    sha = save_weights(model.policy, out / f"{stem}{WEIGHTS_SUFFIX}")
    run.add_weights(f"{stem}{WEIGHTS_SUFFIX}", sha, model.num_timesteps)


class RunCheckpointCallback(BaseCallback):
    """Save a checkpoint (and the replay buffer, for SAC / TD3) each time the run passes a
    multiple of ``save_freq`` env throws, at the next rollout boundary or at the end.

    Args:
        save_freq: env throws between checkpoints.
        run: the run's record, to which each checkpoint's SHA-256 is added.
        save_replay_buffer: also save the replay buffer.
    """

    def __init__(
        self, save_freq: int, run: RunLog, save_replay_buffer: bool = False, verbose: int = 0
    ) -> None:
        super().__init__(verbose)
        self.save_freq = int(save_freq)
        self.run = run
        self.save_replay_buffer = save_replay_buffer
        self.folder = run.out / "checkpoints"
        self._last = 0

    def _on_training_start(self) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        self._last = self.model.num_timesteps

    def _on_step(self) -> bool:
        return True

    def _on_rollout_start(self) -> None:
        self._maybe_save()

    def _on_training_end(self) -> None:
        self._maybe_save()

    def _maybe_save(self) -> None:
        n = int(self.model.num_timesteps)
        if n // self.save_freq <= self._last // self.save_freq:
            return
        path = self.folder / f"{CHECKPOINT_PREFIX}_{n}_steps.zip"
        with atomic_path(path) as tmp:
            self.model.save(tmp)
        buffer = None
        if self.save_replay_buffer and getattr(self.model, "replay_buffer", None) is not None:
            buffer = replay_buffer_path(path)
            with atomic_path(buffer) as tmp:
                self.model.save_replay_buffer(tmp)
        self.run.add_checkpoint(path, n, buffer)
        self._last = n
        if self.verbose:
            print(f"saved checkpoint {path}")


class ThrowEvalCallback(EvalCallback):
    """SB3's ``EvalCallback``, counting from the run's start, that writes its history
    (``evaluations.npz``) and its best model (``best_model.zip`` and ``best_model.pt``)
    atomically, records the best model in the run's record, logs the mean and median error
    (cm) of each evaluation (``eval/mean_error_cm``, ``eval/median_error_cm``; rewards are
    -error (m)) and can continue an earlier run's history (:meth:`restore`).

    Args:
        eval_env: the evaluation env (fixed baskets).
        run: the run's record; the run's folder holds the outputs.
        on_evaluation: called after each evaluation (its history already on disk) with
            ``{"throws", "mean_error_cm", "median_error_cm", "success_rate"}``.
        **kwargs: ``EvalCallback``'s (``n_eval_episodes``, ``eval_freq`` in calls, ...).
    """

    def __init__(
        self,
        eval_env: Any,
        run: RunLog | None = None,
        on_evaluation: Callable[[dict[str, float]], None] | None = None,
        **kwargs: Any,
    ) -> None:
        out = None if run is None else run.out
        super().__init__(
            eval_env,
            log_path=None if out is None else str(out),
            best_model_save_path=None,
            **kwargs,
        )
        self.run = run
        self.on_evaluation = on_evaluation
        if out is not None:
            # SB3 writes the history with np.savez at log_path (".npz" added) after each
            # evaluation; it writes it to a temporary name here, moved into place after.
            self.log_path = str(out / ".evaluations.partial")
            self.evaluations_path = out / "evaluations.npz"

    def _init_callback(self) -> None:
        # the evaluation env is one single env on the fixed baskets whatever the training
        # VecEnv is (the native vector env by default): SB3's type check does not apply
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", "Training and eval env are not of the same type")
            super()._init_callback()

    def _on_training_start(self) -> None:
        super()._on_training_start()
        self.n_calls = self.model.num_timesteps // self.training_env.num_envs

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
        previous = read_evaluations(path)
        keep = previous["timesteps"] <= int(up_to_timesteps)
        self.evaluations_timesteps = [int(t) for t in previous["timesteps"][keep]]
        self.evaluations_results = [list(r) for r in previous["results"][keep]]
        self.evaluations_length = [list(r) for r in previous["ep_lengths"][keep]]
        if "successes" in previous:
            self.evaluations_successes = [list(r) for r in previous["successes"][keep]]
        if len(previous["results"]):
            self.best_mean_reward = float(np.max(previous["results"].mean(axis=1)))
        return int(keep.sum())

    def _on_training_end(self) -> None:
        self.evaluate_final()

    def evaluate_final(self) -> None:
        """Evaluate the model training ended with (called when training ends), unless the
        last evaluation was at its throw count: a run ends at whole rollouts, past the
        evaluation at its budget (PPO: 301,056 throws for 300,000), and one more update can
        move the error by cm, so the history's last row is the final model's."""
        if (
            self.evaluations_timesteps
            and self.evaluations_timesteps[-1] == self.model.num_timesteps
        ):
            return
        self.n_calls = self.eval_freq - 1  # on_step counts this call and evaluates at eval_freq
        self.on_step()

    def _on_step(self) -> bool:
        n_before = len(self.evaluations_results)
        best_before = self.best_mean_reward
        continue_training = super()._on_step()
        if len(self.evaluations_results) > n_before:
            if self.run is not None:
                os.replace(f"{self.log_path}.npz", self.evaluations_path)
                if self.best_mean_reward > best_before:
                    save_model(self.model, self.run.out, "best_model", self.run)
                    self.run.write(self.num_timesteps, best_model_timesteps=self.num_timesteps)
            rewards = np.asarray(self.evaluations_results[-1])
            self.logger.record("eval/mean_error_cm", float(-rewards.mean() * 100))
            self.logger.record("eval/median_error_cm", float(-np.median(rewards) * 100))
            if self.on_evaluation is not None:
                successes = self.evaluations_successes[-1] if self.evaluations_successes else []
                self.on_evaluation(
                    {
                        "throws": int(self.num_timesteps),
                        "mean_error_cm": float(-rewards.mean() * 100),
                        "median_error_cm": float(-np.median(rewards) * 100),
                        "success_rate": float(np.mean(successes)) if len(successes) else 0.0,
                    }
                )
        return continue_training
