"""The agent record: one JSON file that says everything needed to act with an agent's weights.

An exported agent's record is ``<name>.json`` beside its weights ``<name>.pt``; a training
run's is ``train_meta.json`` in its folder (for its best and final models, and its
checkpoints). Format :data:`RECORD_FORMAT`:

- ``codec``: :meth:`SplineActionCodec.to_dict` of the env the agent acts on (knots, joint
  limits, T and s_r ranges);
- ``box``: :meth:`ActionBox.to_dict` of the sub-box it acts in (``LibraryBox``), stored
  exactly, or null for the env's whole box; ``box_made_by`` says how it was computed;
- ``algo``, ``seed``, ``narrow`` (whether it acts in the box: the format's name for it),
  ``hyperparams``, ``overrides``, ``n_envs``;
- ``env_id``: the registered env it acts on, one of
  :data:`~baselines.rl.defaults.AGENT_ENV_IDS` (absent: ``BasketThrow-v0``); a record is
  data, so any other id is refused when it is read (Gymnasium would import the module
  named before a colon);
- ``policy``: how to rebuild the policy network without unpickling anything
  (:func:`baselines.rl.weights.policy_spec`: the policy class from a whitelist, the
  observation and action spaces, ``policy_kwargs`` in RL Zoo's string form);
- ``weights``: per weights file name, its SHA-256 and the env throws after which it was
  saved (``timesteps``);
- run facts: ``requested_timesteps`` and ``total_timesteps`` (env throws of the whole
  run), ``best_model_timesteps``, ``wall_time_s_this_run`` and ``wall_time_s_total`` (s),
  ``segments`` (one per part of a resumed run), ``command``, ``versions``, ``eval_baskets``;
  a run's record also lists its ``checkpoints`` with their SHA-256;
- ``curve``: the learning curve (:func:`~baselines.rl.curves.read_curve` rows), in
  exported records.

Records written before ``policy`` and ``weights`` existed still describe their SB3 zips,
which load only as trusted files (:func:`baselines.rl.agent.load`).
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

from baselines.outputs import write_json
from baselines.rl.defaults import AGENT_ENV_IDS
from baselines.rl.hyperparams import check_algo
from baselines.rl.json_files import MAX_JSON_BYTES, read_json
from throw_env.codec import ActionBox, SplineActionCodec

__all__ = [
    "RECORD_FORMAT",
    "RUN_RECORD",
    "agent_record",
    "checked_env_id",
    "find_record",
    "read_record",
    "write_record",
    "zip_timesteps",
]

RECORD_FORMAT = 1
"""Version of the agent record's layout (the ``"format"`` field)."""
RUN_RECORD = "train_meta.json"
"""Name of a training run's record in its output folder."""
_REQUIRED = ("format", "algo", "narrow", "codec", "box")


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


def checked_env_id(env_id: Any) -> str:
    """``env_id`` if it is one of :data:`~baselines.rl.defaults.AGENT_ENV_IDS`.

    Raises:
        ValueError: for any other value (``"module:Env-v0"`` would make Gymnasium import
            ``module``).
    """
    if not isinstance(env_id, str) or env_id not in AGENT_ENV_IDS:
        raise ValueError(
            f"env_id must be one of the registered envs {AGENT_ENV_IDS}, got {env_id!r}"
        )
    return env_id


def write_record(record: dict[str, Any], path: str | Path) -> Path:
    """Write ``record`` as JSON at ``path`` atomically (temporary file + rename)."""
    return write_json(path, record)


def read_record(path: str | Path) -> dict[str, Any]:
    """The record at ``path``, checked: its format, the fields to act, a codec and box
    that parse and agree in size.

    Raises:
        ValueError: naming the file and what is wrong with it.
    """
    path = Path(path)
    record = read_json(path)
    if not isinstance(record, dict) or record.get("format") != RECORD_FORMAT:
        found = record.get("format") if isinstance(record, dict) else None
        raise ValueError(
            f"{path}: agent record format {found!r}, expected {RECORD_FORMAT}; a record "
            f"without codec and box cannot be loaded (pass codec= and box= to load())"
        )
    missing = [k for k in _REQUIRED if k not in record]
    if missing:
        raise ValueError(f"{path}: the agent record lacks {missing}")
    if "env_id" in record:
        try:
            checked_env_id(record["env_id"])
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
    try:
        codec = SplineActionCodec.from_dict(record["codec"])
        box = None if record["box"] is None else ActionBox.from_dict(record["box"])
    except (TypeError, ValueError, KeyError) as exc:
        raise ValueError(f"{path}: bad codec or box in the agent record: {exc}") from None
    if box is not None and box.low.size != codec.size:
        raise ValueError(
            f"{path}: the box has {box.low.size} entries, the codec's action {codec.size}"
        )
    if bool(record["narrow"]) != (box is not None):
        raise ValueError(f"{path}: 'narrow' is {record['narrow']} but 'box' is {record['box']}")
    return record


def current_format(path: Path) -> bool:
    """Whether the JSON file at ``path`` is a record of format :data:`RECORD_FORMAT`."""
    try:
        record = read_json(path)
    except ValueError:
        return False
    return isinstance(record, dict) and record.get("format") == RECORD_FORMAT


def find_record(model_path: str | Path) -> Path | None:
    """The record of the model file ``model_path`` (weights or zip): ``<stem>.json`` beside
    it, else the run's :data:`RUN_RECORD` in its folder (or the folder above, for a
    checkpoint)."""
    p = Path(model_path)
    candidates = [p.with_suffix(".json"), p.parent / RUN_RECORD]
    if p.parent.name == "checkpoints":
        candidates.append(p.parent.parent / RUN_RECORD)
    return next((c for c in candidates if c.exists()), None)


def zip_timesteps(model_path: str | Path) -> int:
    """``num_timesteps`` (env throws) saved in an SB3 model zip, read from its JSON ``data``
    entry without unpickling anything."""
    return int(_zip_data(model_path)["num_timesteps"])


def zip_algo(model_path: str | Path) -> str:
    """The algorithm of an SB3 zip, from its policy class's name (read as JSON text)."""
    text = json.dumps(_zip_data(model_path).get("policy_class", {}))
    return "sac" if "sac.policies" in text else "td3" if "td3.policies" in text else "ppo"


def _zip_data(model_path: str | Path) -> dict[str, Any]:
    """The JSON ``data`` member of an SB3 zip, refused over :data:`MAX_JSON_BYTES`."""
    with zipfile.ZipFile(model_path) as z:
        info = z.getinfo("data")
        if info.file_size > MAX_JSON_BYTES:
            raise ValueError(
                f"{model_path}: its 'data' member declares {info.file_size} bytes, over the "
                f"limit of {MAX_JSON_BYTES}"
            )
        with z.open(info) as member:
            data = json.loads(member.read(MAX_JSON_BYTES + 1))
    if not isinstance(data, dict):
        raise ValueError(f"{model_path}: its 'data' member is not a JSON object")
    return data
