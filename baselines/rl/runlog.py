"""A training run's record kept up to date while it trains, and what it knows about the run's
own files: :class:`RunLog`.

The run's record (``train_meta.json``, :mod:`baselines.rl.record`) is rewritten atomically
whenever the run saves something. Besides the agent record's fields it holds

- ``checkpoints``: per checkpoint file name, the env throws it was saved after, its SHA-256
  and its replay buffer's (SAC / TD3), written right after the file is in place. Resuming
  loads only a checkpoint listed there whose bytes still have that hash
  (:meth:`RunLog.verified_checkpoints`): the checkpoints this run wrote, unchanged. An SB3
  zip dropped into ``checkpoints/`` by anything else, a file cut short or changed, is
  never unpickled.
- ``weights``: the same for the safe weights of the best and the final model;
- ``segments``: one entry per part of the run (the first, then one per resume): the
  throws it started from and reached, its wall time (s; updated at every record write, so
  a killed part counts up to its last checkpoint), its set-up time ``setup_s`` (s from the
  part's start to learning), its Monitor folder and the checkpoint it resumed from.
  ``wall_time_s_total`` is their sum; the run also records its ``vec_env`` and
  ``env_threads``.
"""

from __future__ import annotations

import platform
import re
import time
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from baselines.outputs import sha256_file
from baselines.rl.config import EVAL_SEED, rollout_throws
from baselines.rl.json_files import read_json
from baselines.rl.record import RUN_RECORD, agent_record, write_record
from baselines.rl.weights import policy_spec

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm

    from baselines.rl.config import TrainConfig, TrainSetup

__all__ = [
    "CHECKPOINT_PREFIX",
    "RunLog",
    "checkpoint_timesteps",
    "checkpoints",
    "latest_checkpoint",
    "monitor_folder",
    "replay_buffer_path",
    "run_record",
]

CHECKPOINT_PREFIX = "rl_model"
"""Checkpoints are ``checkpoints/rl_model_<throws>_steps.zip`` (SB3's naming)."""


def checkpoints(out: str | Path, complete_only: bool = True) -> list[Path]:
    """Model checkpoints in ``out/checkpoints``, most timesteps first; with
    ``complete_only``, only files that are readable zips."""
    found = []
    for p in (Path(out) / "checkpoints").glob(f"{CHECKPOINT_PREFIX}_*_steps.zip"):
        m = re.fullmatch(rf"{CHECKPOINT_PREFIX}_(\d+)_steps\.zip", p.name)
        if m and (not complete_only or zipfile.is_zipfile(p)):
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
    """The replay buffer saved beside ``checkpoint``."""
    p = Path(checkpoint)
    return p.with_name(f"{CHECKPOINT_PREFIX}_replay_buffer_{checkpoint_timesteps(p)}_steps.pkl")


def monitor_folder(segment: int, start: int) -> str:
    """Monitor folder of the run's part ``segment`` (0, 1, ...) that started after ``start``
    env throws, relative to the run's folder."""
    return f"monitor/segment_{segment}_from_{start}"


def _robot_record(cfg: TrainConfig) -> dict[str, Any]:
    """Who threw in a run on a robot: the preset and its instance, or that every episode
    drew its own (domain randomization)."""
    if cfg.domain_randomization:
        return {"robot": cfg.robot, "domain_randomization": True}
    return {"robot": cfg.robot, "robot_seed": cfg.robot_seed}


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


def run_record(setup: TrainSetup, model: BaseAlgorithm, total: int, **facts: Any) -> dict[str, Any]:
    """The run's record (:func:`baselines.rl.record.agent_record`) at the start of a part:
    the settings, the network's description and ``facts``; ``total`` is the run's target
    (env throws, whole rollouts)."""
    try:
        policy = {"policy": policy_spec(model)}
    except ValueError as exc:  # overrides with classes the safe format cannot name
        print(f"the run's weights cannot be described safely ({exc}); only its zips load")
        policy = {}
    cfg = setup.config
    return agent_record(
        cfg.algo,
        cfg.seed,
        setup.codec,
        setup.box,
        box_made_by=setup.box_made_by,
        residual=None if setup.residual is None else setup.residual.to_dict(),
        env_id=cfg.env_id,
        n_envs=setup.n_envs,
        requested_timesteps=setup.total_timesteps,
        total_timesteps=int(total),
        rollout_throws=rollout_throws(model),
        hyperparams=_jsonable(setup.hyperparams),
        overrides={k: str(v) for k, v in cfg.overrides.items()},
        eval_baskets={"n": cfg.n_eval_baskets, "seed": EVAL_SEED},
        torch_threads=cfg.torch_threads,
        **({} if cfg.robot == "ideal" else {"robot": _robot_record(cfg)}),
        **policy,
        **facts,
        versions=_versions(),
    )


def _read(path: Path) -> dict[str, Any]:
    """The JSON record at ``path``, or {} if there is none or it is unreadable."""
    try:
        record = read_json(path)
    except (OSError, ValueError):
        return {}
    return record if isinstance(record, dict) else {}


class RunLog:
    """The record of the training run in ``out``, and its current part (segment).

    Args:
        out: the run's folder.
        start: env throws done before this part (0 for a fresh run).
        resumed_from: the checkpoint this part resumes from (None: a fresh run, whose
            folder's earlier record, if any, is discarded).
        started: ``time.perf_counter()`` when this part started (default: now).
    """

    def __init__(
        self, out: Path, start: int, resumed_from: Path | None, started: float | None = None
    ) -> None:
        self.out = Path(out)
        self.path = self.out / RUN_RECORD
        previous = _read(self.path) if resumed_from is not None else {}
        self.record: dict[str, Any] = {}
        self._carried = {
            "best_model_timesteps": previous.get("best_model_timesteps"),
            "checkpoints": {
                name: entry
                for name, entry in (previous.get("checkpoints") or {}).items()
                if isinstance(entry, dict) and int(entry.get("timesteps", -1)) <= start
            },
            "weights": dict(previous.get("weights") or {}),
        }
        self.segments: list[dict[str, Any]] = list(previous.get("segments") or [])
        self.segment = {
            "from_timesteps": int(start),
            "to_timesteps": int(start),
            "wall_time_s": 0.0,
            "monitor": monitor_folder(len(self.segments), start),
            "resumed_from": None if resumed_from is None else resumed_from.name,
            "complete": False,
        }
        self.segments.append(self.segment)
        self._t0 = time.perf_counter() if started is None else float(started)

    def begin(self, fields: dict[str, Any]) -> None:
        """Set the record's fields for this part (:func:`run_record`); what the run's
        earlier parts recorded of their files and best model is kept."""
        self.record = {**fields, **self._carried}

    # ----------------------------------------------------------------- writing
    @property
    def monitor_dir(self) -> Path:
        """This part's Monitor folder."""
        return self.out / self.segment["monitor"]

    @property
    def wall_time_s(self) -> float:
        """Seconds since this part started."""
        return time.perf_counter() - self._t0

    def write(self, timesteps: int | None = None, **facts: Any) -> dict[str, Any]:
        """Update this part (throws reached, wall time) and ``facts``, write the record
        atomically and return it."""
        if timesteps is not None:
            self.segment["to_timesteps"] = int(timesteps)
        self.segment["wall_time_s"] = self.wall_time_s
        self.record.update(facts)
        self.record["segments"] = self.segments
        self.record["wall_time_s_this_run"] = self.segment["wall_time_s"]
        self.record["wall_time_s_total"] = sum(float(s["wall_time_s"]) for s in self.segments)
        write_record(self.record, self.path)
        return self.record

    def add_checkpoint(self, path: Path, timesteps: int, replay_buffer: Path | None) -> None:
        """Record the checkpoint just saved at ``path`` (and its replay buffer)."""
        entry: dict[str, Any] = {"timesteps": int(timesteps), "sha256": sha256_file(path)}
        if replay_buffer is not None:
            entry["replay_buffer"] = {
                "name": replay_buffer.name,
                "sha256": sha256_file(replay_buffer),
            }
        self.record["checkpoints"][path.name] = entry
        self.write(timesteps)

    def add_weights(self, name: str, sha256: str, timesteps: int) -> None:
        """Record the safe weights file ``name`` just written (its SHA-256 and throws)."""
        self.record["weights"][name] = {"sha256": sha256, "timesteps": int(timesteps)}

    # ---------------------------------------------------------------- reading
    @staticmethod
    def verified_checkpoints(out: Path) -> Iterator[tuple[Path, Path | None]]:
        """(checkpoint, replay buffer or None) that the run in ``out`` wrote and that are
        unchanged (SHA-256 as recorded), most throws first; says on stdout why each other
        checkpoint file there is passed over."""
        listed = _read(out / RUN_RECORD).get("checkpoints") or {}
        for path in checkpoints(out, complete_only=False):
            entry = listed.get(path.name)
            if not isinstance(entry, dict):
                why = "is not in the run's record (not written by this run)"
            elif sha256_file(path) != entry.get("sha256"):
                why = "does not have the SHA-256 the run recorded for it (changed or cut short)"
            else:
                buffer = _verified_buffer(path, entry.get("replay_buffer"))
                yield path, buffer
                continue
            print(f"checkpoint {path} {why}; falling back to the previous one")


def _verified_buffer(checkpoint: Path, entry: Any) -> Path | None:
    """The replay buffer recorded with ``checkpoint`` if it is unchanged, else None (said)."""
    if not isinstance(entry, dict):
        return None
    name = str(entry.get("name"))
    if Path(name).name != name or name in ("", ".", ".."):
        print(f"replay buffer of {checkpoint}: bad name {name!r}; resuming without it")
        return None
    buffer = checkpoint.with_name(name)
    if not buffer.exists():
        print(f"replay buffer of {checkpoint} is missing; resuming without it")
        return None
    if sha256_file(buffer) != entry.get("sha256"):
        print(f"replay buffer {buffer} does not have its recorded SHA-256; resuming without it")
        return None
    return buffer
