"""Trained agents as data: SB3 weights plus one JSON record, loaded without recomputing.

An agent is its SB3 zip and a record beside it, ``<name>.json`` (an exported agent) or
``train_meta.json`` (a training run's folder, for its best, final and checkpoint models).
The record holds everything needed to act (format :data:`RECORD_FORMAT`):

- ``codec``: :meth:`SplineActionCodec.to_dict` of the env the agent acts on (knots, joint
  limits, T and s_r ranges);
- ``box``: :meth:`ActionBox.to_dict` of the sub-box it acts in (``LibraryBox``), stored
  exactly, or null for the env's whole box; ``box_made_by`` says how it was computed;
- ``algo``, ``seed``, ``narrow``, ``hyperparams``, ``overrides``, ``n_envs``;
- run facts: ``total_timesteps`` (env throws of the whole run), ``best_model_timesteps``
  (throws after which the best evaluated model was saved), ``wall_time_s_this_run`` and
  ``wall_time_s_total`` (s), ``command``, ``versions``, ``eval_baskets``;
- ``curve``: the learning curve (:func:`~baselines.rl.curves.read_curve` rows), in
  exported records.

:func:`load` reads the record and the weights and builds nothing else (no example library,
no env): a fraction of a second once SB3 is imported.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import zipfile
from importlib import resources
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from baselines.rl.curves import read_curve, write_curve
from baselines.rl.hyperparams import algo_class, check_algo
from baselines.rl.wrappers import ENV_ID
from throw_env.codec import ActionBox, SplineActionCodec

__all__ = [
    "DEFAULT_AGENT",
    "RECORD_FORMAT",
    "RUN_RECORD",
    "ThrowAgent",
    "agent_record",
    "export_agent",
    "find_record",
    "load",
    "read_record",
    "shipped_agent_path",
    "shipped_agent_paths",
    "write_record",
]

RECORD_FORMAT = 1
"""Version of the agent record's layout (the ``"format"`` field)."""
RUN_RECORD = "train_meta.json"
"""Name of a training run's record in its output folder."""
DEFAULT_AGENT = "ppo_basket_throw"
"""The default shipped agent: PPO on 16 interior knots (156 action dims), in LibraryBox."""
CURVE_NOTE = (
    "mean/median/max error (cm) and success rate of the deterministic policy on the fixed "
    "training-evaluation baskets (baselines.rl.train.eval_baskets) vs env throws"
)
_REQUIRED = ("format", "algo", "narrow", "codec", "box")


# ------------------------------------------------------------------------- record
def agent_record(
    algo: str,
    seed: int | None,
    codec: SplineActionCodec,
    box: ActionBox | None,
    **facts: Any,
) -> dict[str, Any]:
    """A record (format :data:`RECORD_FORMAT`): the fields needed to act, then ``facts``."""
    return {
        "format": RECORD_FORMAT,
        "algo": check_algo(algo),
        "seed": None if seed is None else int(seed),
        "narrow": box is not None,
        "codec": codec.to_dict(),
        "box": None if box is None else box.to_dict(),
        **facts,
    }


def write_record(record: dict[str, Any], path: str | Path) -> Path:
    """Write ``record`` as JSON at ``path`` atomically (temporary file + rename)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump(record, f, indent=2)
        f.write("\n")
    os.replace(tmp, path)
    return path


def read_record(path: str | Path) -> dict[str, Any]:
    """The record at ``path``, checked: its format, the fields to act, a codec and box
    that parse and agree in size.

    Raises:
        ValueError: naming the file and what is wrong with it.
    """
    path = Path(path)
    try:
        record = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not a JSON agent record ({exc})") from None
    if not isinstance(record, dict) or record.get("format") != RECORD_FORMAT:
        found = record.get("format") if isinstance(record, dict) else None
        raise ValueError(
            f"{path}: agent record format {found!r}, expected {RECORD_FORMAT}; a record "
            f"without codec and box cannot be loaded (pass codec= and box= to load())"
        )
    missing = [k for k in _REQUIRED if k not in record]
    if missing:
        raise ValueError(f"{path}: the agent record lacks {missing}")
    try:
        codec = SplineActionCodec.from_dict(record["codec"])
        box = None if record["box"] is None else ActionBox.from_dict(record["box"])
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{path}: bad codec or box in the agent record: {exc}") from None
    if box is not None and box.low.size != codec.size:
        raise ValueError(
            f"{path}: the box has {box.low.size} entries, the codec's action {codec.size}"
        )
    if bool(record["narrow"]) != (box is not None):
        raise ValueError(f"{path}: 'narrow' is {record['narrow']} but 'box' is {record['box']}")
    return record


def _current_format(path: Path) -> bool:
    """Whether the JSON file at ``path`` is a record of format :data:`RECORD_FORMAT`."""
    try:
        record = json.loads(path.read_text())
    except json.JSONDecodeError:
        return False
    return isinstance(record, dict) and record.get("format") == RECORD_FORMAT


def find_record(model_path: str | Path) -> Path | None:
    """The record of the model zip ``model_path``: ``<stem>.json`` beside it, else the
    run's :data:`RUN_RECORD` in its folder (or the folder above, for a checkpoint)."""
    p = Path(model_path)
    candidates = [p.with_suffix(".json"), p.parent / RUN_RECORD]
    if p.parent.name == "checkpoints":
        candidates.append(p.parent.parent / RUN_RECORD)
    return next((c for c in candidates if c.exists()), None)


def zip_timesteps(model_path: str | Path) -> int:
    """``num_timesteps`` (env throws) saved in an SB3 model zip, read without loading it."""
    with zipfile.ZipFile(model_path) as z:
        return int(json.loads(z.read("data"))["num_timesteps"])


def _zip_algo(model_path: Path) -> str:
    """The algorithm of an SB3 zip, from its policy class."""
    with zipfile.ZipFile(model_path) as z:
        text = json.dumps(json.loads(z.read("data")).get("policy_class", {}))
    return "sac" if "sac.policies" in text else "td3" if "td3.policies" in text else "ppo"


# -------------------------------------------------------------------------- agent
class ThrowAgent:
    """A trained SB3 model and the codec and box that map its actions onto the env's.

    Attributes:
        model: the SB3 algorithm (PPO / SAC / TD3).
        codec: the :class:`SplineActionCodec` of the env it acts on (:meth:`make_env`).
        box: the :class:`ActionBox` its actions map through (``LibraryBox``), or None
            when it acts on the env's whole box.
        metadata: its record (algo, seed, narrow, total_timesteps, best_model_timesteps,
            wall_time_s_total, command, hyperparameters, versions, curve, ...).
    """

    def __init__(
        self,
        model: Any,
        codec: SplineActionCodec,
        box: ActionBox | None = None,
        metadata: dict[str, Any] | None = None,
    ) -> None:
        n_actions = int(np.prod(model.action_space.shape))
        if n_actions != codec.size:
            raise ValueError(
                f"the model outputs {n_actions} action entries, the codec's action has {codec.size}"
            )
        if box is not None and box.low.size != codec.size:
            raise ValueError(f"the box has {box.low.size} entries, the codec's action {codec.size}")
        self.model = model
        self.codec = codec
        self.box = box
        self.metadata = dict(metadata or {})

    def __repr__(self) -> str:
        algo = self.metadata.get("algo", type(self.model).__name__.lower())
        where = "in its LibraryBox" if self.box is not None else "on the whole box"
        return f"ThrowAgent({algo}, {self.codec.size} action dims, {where})"

    def make_env(self, **kwargs: Any) -> gym.Env:
        """``gym.make("BasketThrow-v0", knots=codec.knots, duration_range=...,
        release_phase_range=..., **kwargs)``: the env whose action space it acts on.

        Raises:
            ValueError: if ``kwargs`` give the env another codec than the agent's.
        """
        kwargs = {
            "knots": np.array(self.codec.knots),
            "duration_range": self.codec.duration_range,
            "release_phase_range": self.codec.release_phase_range,
            **kwargs,
        }
        env = gym.make(ENV_ID, **kwargs)
        if env.unwrapped.codec != self.codec:
            env.close()
            raise ValueError(
                f"the env's action codec {env.unwrapped.codec} is not the agent's {self.codec}"
            )
        return env

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Actions of the env's own box for baskets, in SB3's argument order.

        Args:
            observation: (2,) or (B, 2) basket positions (m).
            state, episode_start: passed to the model (unused by PPO / SAC / TD3).
            deterministic: the policy's mean action instead of a sample.

        Returns:
            (actions float32 (D,) or (B, D) in [-1, 1], the model's state: None).
        """
        action, state = self.model.predict(
            np.asarray(observation, dtype=np.float32),
            state=state,
            episode_start=episode_start,
            deterministic=deterministic,
        )
        if self.box is not None:
            action = self.box.to_env(action)
        return np.asarray(action, dtype=np.float32), state


# --------------------------------------------------------------------------- load
def _load_model(algo: str, path: Path) -> Any:
    """The SB3 model at ``path`` on the CPU, loaded on one torch thread.

    SB3 builds the policy (with its random initialisation, a QR decomposition per layer)
    before it reads the stored weights over it; on a busy machine torch's thread pool
    makes that ~30 times slower. The caller's thread count is restored afterwards.
    """
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        return algo_class(algo).load(path, device="cpu")
    finally:
        torch.set_num_threads(threads)


def shipped_agent_path() -> Path:
    """The default agent zip shipped in the package (``baselines/agents/``)."""
    return Path(str(resources.files("baselines") / "agents" / f"{DEFAULT_AGENT}.zip"))


def shipped_agent_paths() -> list[Path]:
    """Every agent zip shipped in the package, the default first, then by name."""
    default = shipped_agent_path()
    others = sorted(p for p in default.parent.glob("*.zip") if p.name != default.name)
    return [default, *others] if default.exists() else others


def load(
    path: str | Path | None = None,
    *,
    codec: SplineActionCodec | None = None,
    box: ActionBox | None = None,
    algo: str | None = None,
) -> ThrowAgent:
    """Load an agent: its record and its SB3 weights; nothing is recomputed.

    Args:
        path: an SB3 model zip (None: the default shipped agent). Its record is found by
            :func:`find_record`.
        codec, box: only for a zip without a record (or with a record of another format):
            the codec of the env it acts on and the box it acts in (None: the codec's
            whole box).
        algo: ``"ppo"`` / ``"sac"`` / ``"td3"`` for a zip without a record (default: read
            from the zip's policy class).

    Raises:
        FileNotFoundError: if there is no zip at ``path``.
        ValueError: for a zip without a record and no ``codec``, for ``codec`` / ``box``
            given beside a record, for a bad record, or if the model's action size is
            not the codec's.
    """
    p = shipped_agent_path() if path is None else Path(path)
    if not p.exists():
        hint = (
            " (the package ships none: train one with scripts/train_rl.py)" if path is None else ""
        )
        raise FileNotFoundError(f"no agent at {p}{hint}")
    record_path = find_record(p)
    if record_path is not None and codec is not None and not _current_format(record_path):
        record_path = None  # a record of another format: the caller's codec and box decide
    if record_path is None:
        if codec is None:
            raise ValueError(
                f"{p}: no agent record ({p.with_suffix('.json').name} or {RUN_RECORD}) beside "
                f"it, so its action codec and box are unknown; pass codec= (the env's, "
                f"env.unwrapped.codec) and box= (its ActionBox, or None for the whole box)"
            )
        a = check_algo(algo) if algo is not None else _zip_algo(p)
        steps = zip_timesteps(p)
        meta = agent_record(
            a,
            None,
            codec,
            box,
            total_timesteps=steps,
            best_model_timesteps=steps,
            wall_time_s_total=None,
            command=None,
        )
    else:
        if codec is not None or box is not None:
            raise ValueError(
                f"{p} has its record {record_path}: its codec and box come from there; do "
                f"not pass codec= or box="
            )
        meta = read_record(record_path)
        codec = SplineActionCodec.from_dict(meta["codec"])
        box = None if meta["box"] is None else ActionBox.from_dict(meta["box"])
        if not meta.get("curve") and (p.parent / "evaluations.npz").exists():
            meta["curve"] = read_curve(p.parent / "evaluations.npz")
    return ThrowAgent(_load_model(meta["algo"], p), codec, box, meta)


# ------------------------------------------------------------------------- export
def export_agent(
    run_dir: str | Path,
    dest_dir: str | Path | None = None,
    name: str = DEFAULT_AGENT,
    model: str = "best_model.zip",
) -> Path:
    """Copy a training run's model into ``dest_dir`` (default: the package's agents
    folder) as ``<name>.zip``, with its record ``<name>.json`` (the run's record plus
    ``best_model_timesteps``, the learning curve and where it came from) and
    ``<name>_curve.csv``; return the zip's path.

    ``total_timesteps`` in the record is the whole training budget (env throws);
    ``best_model_timesteps`` the throws after which the exported model was saved.
    """
    run_dir = Path(run_dir)
    dest = Path(dest_dir) if dest_dir is not None else shipped_agent_path().parent
    dest.mkdir(parents=True, exist_ok=True)
    record = read_record(run_dir / RUN_RECORD)
    source = run_dir / model
    record.update(
        {
            "best_model_timesteps": zip_timesteps(source),
            "exported_from": str(source),
            "curve_note": CURVE_NOTE,
            "curve": read_curve(run_dir / "evaluations.npz"),
        }
    )
    zip_path = dest / f"{name}.zip"
    shutil.copyfile(source, zip_path)
    write_record(record, dest / f"{name}.json")
    write_curve(run_dir / "evaluations.npz", dest / f"{name}_curve.csv")
    return zip_path
