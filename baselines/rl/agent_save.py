"""Writing agents in the safe format: a loaded agent (:func:`save_agent`), a training run's
model (:func:`export_agent`) and a residual agent's fitted base (:func:`store_fitted_base`).
The files are those :func:`baselines.rl.agent.load` reads (see that module).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from baselines.rl.agent import CURVE_NOTE, DEFAULT_AGENT, ThrowAgent, load, shipped_agent_path
from baselines.rl.curves import read_curve, write_curve
from baselines.rl.record import agent_record, find_record, read_record, write_record
from baselines.rl.residual_spec import ResidualSpec
from baselines.rl.weights import WEIGHTS_SUFFIX, save_weights
from throw_env.codec import SplineActionCodec

if TYPE_CHECKING:
    from baselines.rl.transforms import ActionTransform

__all__ = ["export_agent", "save_agent", "store_fitted_base"]

_RUN_ONLY = ("checkpoints", "weights", "residual_base")
"""Fields of a run's record that describe the run's files, not an exported agent."""


def save_agent(agent: ThrowAgent, path: str | Path, **facts: Any) -> Path:
    """Write ``agent`` in the safe format: its weights at ``path`` (``<name>.pt``) and its
    record ``<name>.json`` beside them (its metadata, its codec and box, the network's
    description, the weights' SHA-256, and ``facts``); return ``path``.

    ``save_agent(load(zip_path, trusted=True), "agents/x.pt")`` converts an SB3 zip.

    Raises:
        ValueError: if ``path`` does not end in ``.pt`` or the agent's network cannot be
            described safely (see :func:`~baselines.rl.weights.policy_spec`).
    """
    path = Path(path)
    if path.suffix != WEIGHTS_SUFFIX:
        raise ValueError(f"agent weights are written as <name>{WEIGHTS_SUFFIX}, got {path}")
    meta = {k: v for k, v in agent.metadata.items() if k not in _RUN_ONLY}
    if "policy" not in meta:
        raise ValueError("the agent's network has no safe description (see policy_spec)")
    timesteps = meta.pop("model_timesteps", meta.get("best_model_timesteps"))
    sha = save_weights(agent.model, path)
    record = agent_record(
        meta.pop("algo"),
        meta.pop("seed", None),
        agent.codec,
        agent.box,
        **{k: v for k, v in meta.items() if k not in ("format", "narrow", "codec", "box")},
    )
    record.update(facts)
    record["weights"] = {path.name: {"sha256": sha, "timesteps": timesteps}}
    base = _write_base(agent.transform, agent.codec, path)
    if base is not None:
        record["residual_base"] = base
    write_record(record, path.with_suffix(".json"))
    return path


def _write_base(
    transform: ActionTransform | None, codec: SplineActionCodec, path: Path
) -> dict[str, str] | None:
    """Write the base synthesizer of a residual ``transform``, fitted, as
    ``<stem>_base.npz`` beside ``path``; return its record entry (None: not a residual,
    or a base that is not an LWR)."""
    from baselines.rl.residual_map import BASE_SUFFIX, FittedBase, ResidualMap
    from synthesis.lwr import LWRSynthesizer

    if not isinstance(transform, ResidualMap):
        return None
    synthesizer = transform.base_policy.synthesizer
    if not isinstance(synthesizer, LWRSynthesizer):
        return None
    name = f"{path.stem}{BASE_SUFFIX}"
    sha = FittedBase(synthesizer, codec).write(path.with_name(name))
    return {"file": name, "sha256": sha}


def store_fitted_base(path: str | Path) -> Path:
    """Store the residual agent ``path``'s base synthesizer fitted: write
    ``<stem>_base.npz`` beside its weights (the LWR fitted on the record's example library,
    as loading fits it without that file) and name it, with its SHA-256, as
    ``"residual_base"`` in its record ``<stem>.json`` (nothing else of the record changes);
    return the base file's path. Loading the agent then builds no example library.

    ``python -c "from baselines.rl.agent_save import store_fitted_base; store_fitted_base(
    'baselines/agents/ppo_residual_basket_throw.pt')"`` made the shipped one.

    Raises:
        ValueError: for an agent that is not a residual one on an LWR, or without its own
            ``<stem>.json`` record; as :func:`load`.
    """
    p = Path(path)
    record_path = p.with_suffix(".json")
    if find_record(p) != record_path:
        raise ValueError(f"{p}: its own record {record_path.name} is needed beside it")
    record = read_record(record_path)
    record.pop("residual_base", None)  # fitted anew from the examples, not read back
    if record.get("residual") is None:
        raise ValueError(f"{p} is not a residual agent (its record has no 'residual')")
    from baselines.rl.residual_map import ResidualMap

    spec = ResidualSpec.from_dict(record["residual"])
    codec = SplineActionCodec.from_dict(record["codec"])
    base = _write_base(ResidualMap.for_agent(spec, codec), codec, p)
    if base is None:
        raise ValueError(f"{p}: its base {spec.method!r} is not an LWR: nothing to store")
    record["residual_base"] = base
    write_record(record, record_path)
    return p.with_name(base["file"])


def export_agent(
    run_dir: str | Path,
    dest_dir: str | Path | None = None,
    name: str = DEFAULT_AGENT,
    model: str = "best_model",
    **facts: Any,
) -> Path:
    """Write a training run's model into ``dest_dir`` (default: the package's agents
    folder) in the safe format: ``<name>.pt``, its record ``<name>.json`` (the run's record
    plus ``best_model_timesteps``, the learning curve and where it came from) and
    ``<name>_curve.csv``; return the weights' path.

    Args:
        run_dir: the run's output folder.
        dest_dir: where to write.
        name: the agent's file name without suffix.
        model: ``"best_model"`` or ``"final_model"`` (a suffix is ignored): its safe
            weights ``<model>.pt`` in ``run_dir`` are exported.
        facts: more JSON facts for the record (e.g. a study's ``selected_by``).

    ``total_timesteps`` in the record is the whole training budget (env throws);
    ``best_model_timesteps`` the throws after which the exported model was saved.
    """
    run_dir = Path(run_dir)
    dest = Path(dest_dir) if dest_dir is not None else shipped_agent_path().parent
    source = run_dir / f"{Path(model).stem}{WEIGHTS_SUFFIX}"
    agent = load(source)
    path = save_agent(
        agent,
        dest / f"{name}{WEIGHTS_SUFFIX}",
        best_model_timesteps=agent.metadata.get("model_timesteps"),
        exported_from=str(source),
        curve_note=CURVE_NOTE,
        curve=read_curve(run_dir / "evaluations.npz"),
        **facts,
    )
    write_curve(run_dir / "evaluations.npz", dest / f"{name}_curve.csv")
    return path
