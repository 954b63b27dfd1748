"""Trained agents as data: policy weights plus one JSON record, loaded without running code.

An agent is its weights ``<name>.pt`` (:mod:`baselines.rl.weights`: tensors only, read
with ``torch.load(weights_only=True)``) and its record (:mod:`baselines.rl.record`):
``<name>.json`` beside it (an exported agent) or ``train_meta.json`` (a training run's
folder, for its ``best_model.pt`` and ``final_model.pt``). The record holds the codec and
box it acts through and the description of its network; :func:`load` rebuilds the policy
from it with the stored weights (:func:`~baselines.rl.weights.load_policy`: SB3's MLP
policies without SB3, bit for bit), building nothing else (no example library, no env; a
residual agent's base synthesizer is read fitted from ``<name>_base.npz``). Importing this
module imports neither torch, SB3 nor MuJoCo: every check of a file that needs no torch
runs before torch is imported (``docs/reliability.md``), and a shipped agent loads in a
fraction of a second beyond ``import torch``.

SB3 zips (a training run's ``*.zip`` and checkpoints, or an agent from elsewhere) hold
cloudpickled objects: loading one runs code from the file. :func:`load` reads them only
when told the file is trusted (``trusted=True``; ``--trust-agent`` on the command line).
:func:`baselines.rl.agent_save.save_agent` writes any loaded agent in the safe format.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from baselines.rl.box_transform import BoxTransform
from baselines.rl.curves import read_curve
from baselines.rl.defaults import ENV_ID
from baselines.rl.hyperparams import algo_class, check_algo
from baselines.rl.record import (
    RECORD_FORMAT,
    RUN_RECORD,
    agent_record,
    checked_env_id,
    current_format,
    find_record,
    read_record,
    write_record,
    zip_algo,
    zip_timesteps,
)
from baselines.rl.residual_spec import ResidualSpec
from baselines.rl.weights import WEIGHTS_SUFFIX, load_policy, policy_spec
from throw_env.codec import ActionBox, SplineActionCodec
from throw_env.task import goal_observation

if TYPE_CHECKING:
    from baselines.rl.transforms import ActionTransform

__all__ = [
    "DEFAULT_AGENT",
    "RECORD_FORMAT",
    "RUN_RECORD",
    "TRUST_NOTE",
    "ThrowAgent",
    "UntrustedAgentError",
    "agent_record",
    "find_record",
    "load",
    "read_record",
    "shipped_agent_path",
    "shipped_agent_paths",
    "write_record",
    "zip_timesteps",
]

DEFAULT_AGENT = "ppo_basket_throw"
"""The default shipped agent: PPO on 16 interior knots (156 action dims), in LibraryBox."""
CURVE_NOTE = (
    "mean/median/max error (cm) and success rate of the deterministic policy on the fixed "
    "training-evaluation baskets (baselines.rl.config.eval_baskets) vs env throws"
)
TRUST_NOTE = "runs code from the file: SB3 zips hold cloudpickled objects"
"""What loading an SB3 zip with ``trusted=True`` does."""


class UntrustedAgentError(ValueError):
    """An SB3 zip was to be loaded without ``trusted=True``."""


# -------------------------------------------------------------------------- agent
class ThrowAgent:
    """A trained SB3 policy, the codec of the env it acts on and the transform its actions
    go through.

    Attributes:
        model: the policy network, in evaluation mode: SB3's layers with SB3's names,
            ``state_dict`` and ``predict`` (:class:`~baselines.rl.policy_net.PolicyNet` for
            SB3's MLP policies, as :func:`load` rebuilds them from a record), or an SB3
            policy (``stable_baselines3.common.policies.BasePolicy``: PPO's
            ``ActorCriticPolicy``, ``SACPolicy``, ``TD3Policy``; a trusted zip's, or a
            network only SB3 builds).
        codec: the :class:`SplineActionCodec` of the env it acts on (:meth:`make_env`).
        transform: the :class:`~baselines.rl.transforms.ActionTransform` that maps the
            policy's actions onto the env's: the examples' box
            (:class:`~baselines.rl.library_box.BoxTransform`), the residual on LWR
            (:class:`~baselines.rl.residual.ResidualMap`), or None for the env's own box.
        metadata: its record (algo, seed, policy, total_timesteps, best_model_timesteps,
            wall_time_s_total, command, hyperparameters, versions, curve, ...) and
            ``model_timesteps`` (env throws after which its weights were saved, when known).
    """

    def __init__(
        self,
        model: Any,
        codec: SplineActionCodec,
        transform: ActionTransform | None = None,
        metadata: dict[str, Any] | None = None,
    ) -> None:
        if transform is not None and tuple(transform.env_action_shape) != (codec.size,):
            raise ValueError(
                f"the transform maps onto {tuple(transform.env_action_shape)} actions, the "
                f"codec's action has {codec.size} entries"
            )
        n_actions = int(np.prod(model.action_space.shape))
        expected = codec.size if transform is None else int(np.prod(transform.action_space.shape))
        if n_actions != expected:
            raise ValueError(
                f"the model outputs {n_actions} action entries, the agent acts with "
                f"{expected} (its codec's action has {codec.size})"
            )
        self.model = model
        self.codec = codec
        self.transform = transform
        self.metadata = dict(metadata or {})

    @property
    def box(self) -> ActionBox | None:
        """The sub-box of the env's actions it acts in (``LibraryBox``), or None."""
        return self.transform.box if isinstance(self.transform, BoxTransform) else None

    def __repr__(self) -> str:
        algo = self.metadata.get("algo", "rl")
        spec = getattr(self.transform, "spec", None)
        if spec is not None:
            where = f"a residual on {spec.method} ({spec.entries}, scale {spec.scale})"
        else:
            where = "in its LibraryBox" if self.box is not None else "on the whole box"
        return f"ThrowAgent({algo}, {self.codec.size} action dims, {where})"

    @property
    def goal_conditioned(self) -> bool:
        """Whether the policy acts on the goal env's Dict observations (HER agents)."""
        return isinstance(self.model.observation_space, gym.spaces.Dict)

    def make_env(self, **kwargs: Any) -> gym.Env:
        """``gym.make(env_id, knots=codec.knots, duration_range=..., release_phase_range=...,
        **kwargs)``: the env whose action space it acts on; ``env_id`` is the record's
        (``"BasketThrow-v0"``, or ``"BasketThrowGoal-v0"`` for a goal-conditioned agent;
        :func:`~baselines.rl.record.read_record` admits no other).

        Raises:
            ValueError: if ``kwargs`` give the env another codec than the agent's.
        """
        kwargs = {
            "knots": np.array(self.codec.knots),
            "duration_range": self.codec.duration_range,
            "release_phase_range": self.codec.release_phase_range,
            **kwargs,
        }
        env = gym.make(checked_env_id(self.metadata.get("env_id", ENV_ID)), **kwargs)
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

        A goal-conditioned agent takes the same baskets (it is given
        :func:`throw_env.task.goal_observation` of them, on the paper's layout) or the goal
        env's own Dict observation.

        Args:
            observation: (2,) or (B, 2) basket positions (m) (``BasketThrow-v0``'s
                observation), or a goal agent's Dict observation.
            state, episode_start: passed to the model (unused by PPO / SAC / TD3).
            deterministic: the policy's mean action instead of a sample.

        Returns:
            (actions float32 (D,) or (B, D) in [-1, 1], the model's state: None).
        """
        if self.goal_conditioned and not isinstance(observation, dict):
            observation = goal_observation(np.asarray(observation, dtype=np.float64))
        elif not isinstance(observation, dict):
            observation = np.asarray(observation, dtype=np.float32)
        action, state = self.model.predict(
            observation,
            state=state,
            episode_start=episode_start,
            deterministic=deterministic,
        )
        if self.transform is not None:
            single = np.ndim(action) == 1
            batch = self.transform(observation, np.atleast_2d(action))
            action = batch[0] if single else batch
        return np.asarray(action, dtype=np.float32), state


# --------------------------------------------------------------------------- load
def _load_sb3(algo: str, path: Path) -> Any:
    """The SB3 model at ``path`` on the CPU, loaded on one torch thread (SB3 builds the
    policy, with its random initialisation, before it reads the stored weights over it; on
    a busy machine torch's thread pool makes that ~30 times slower). The caller's thread
    count is restored. An off-policy model is loaded to act: with a one-transition plain
    replay buffer (SB3 would allocate the stored one, and a ``HerReplayBuffer`` cannot be
    built without an env). Runs code from the file."""
    import torch

    acting_only = {"buffer_size": 1, "replay_buffer_class": None, "replay_buffer_kwargs": {}}
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        return algo_class(algo).load(path, device="cpu", custom_objects=acting_only)
    finally:
        torch.set_num_threads(threads)


def shipped_agent_path() -> Path:
    """The default agent's weights shipped in the package (``baselines/agents/``)."""
    name = f"{DEFAULT_AGENT}{WEIGHTS_SUFFIX}"
    return Path(str(resources.files("baselines") / "agents" / name))


def shipped_agent_paths() -> list[Path]:
    """Every agent's weights shipped in the package, the default first, then by name."""
    default = shipped_agent_path()
    others = sorted(p for p in default.parent.glob(f"*{WEIGHTS_SUFFIX}") if p.name != default.name)
    return [default, *others] if default.exists() else others


def _untrusted(p: Path) -> UntrustedAgentError:
    safe = p.with_suffix(WEIGHTS_SUFFIX)
    what = f"Load its safe weights {safe} instead, or pass" if safe.exists() else "Pass"
    return UntrustedAgentError(
        f"{p} is a Stable-Baselines3 zip: loading one {TRUST_NOTE}. {what} trusted=True "
        f"(--trust-agent) only for a file you trust (your own run's)"
    )


def _load_safe(p: Path, given: bool) -> ThrowAgent:
    """The agent of the weights file ``p`` and its record."""
    if given:
        raise ValueError(
            f"{p}: safe weights always come with their record; codec=, box= and algo= are "
            f"only for a trusted SB3 zip without one"
        )
    record_path = find_record(p)
    if record_path is None:
        raise ValueError(
            f"{p}: no agent record ({p.with_suffix('.json').name} or {RUN_RECORD}) beside "
            f"it: the network and the action codec it acts through are unknown"
        )
    meta = read_record(record_path)
    if "policy" not in meta:
        raise ValueError(f"{record_path}: the record does not describe the policy network")
    listed = meta.get("weights")
    entry = listed.get(p.name) if isinstance(listed, dict) else None
    entry = entry if isinstance(entry, dict) else {}
    if not meta.get("curve") and (p.parent / "evaluations.npz").exists():
        meta["curve"] = read_curve(p.parent / "evaluations.npz")
    codec = SplineActionCodec.from_dict(meta["codec"])
    box = None if meta["box"] is None else ActionBox.from_dict(meta["box"])
    base = _stored_base(meta, record_path, codec)  # its checks need no torch either
    policy = load_policy(meta["algo"], meta["policy"], p, entry.get("sha256"))
    if isinstance(entry.get("timesteps"), int):
        meta["model_timesteps"] = entry["timesteps"]
    return _agent(policy, codec, box, meta, base)


def _stored_base(meta: dict, record_path: Path, codec: SplineActionCodec) -> Any:
    """The residual's base read fitted from the file the record's ``"residual_base"`` names
    beside it (:class:`~baselines.rl.residual_map.FittedBase`), or None (no such entry:
    the base is fitted from the examples).

    Raises:
        ValueError: naming the record, for an entry that is not a file name ending in
            ``_base.npz`` with its SHA-256, for a record without ``"residual"``; naming the
            file, for a bad file.
    """
    entry = meta.get("residual_base")
    if entry is None:
        return None
    from baselines.rl.residual_map import BASE_SUFFIX, FittedBase

    name = entry.get("file") if isinstance(entry, dict) else None
    sha = entry.get("sha256") if isinstance(entry, dict) else None
    if (
        not isinstance(name, str)
        or Path(name).name != name
        or not name.endswith(BASE_SUFFIX)
        or not isinstance(sha, str)
        or meta.get("residual") is None
    ):
        raise ValueError(
            f"{record_path}: 'residual_base' must be {{'file': '<name>{BASE_SUFFIX}', "
            f"'sha256': ...}} (a file beside the record) in a residual agent's record, got "
            f"{entry!r}"
        )
    try:
        spec = ResidualSpec.from_dict(meta["residual"])
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{record_path}: bad 'residual': {exc}") from None
    return FittedBase.read(record_path.parent / name, spec, codec, sha)


def load(
    path: str | Path | None = None,
    *,
    codec: SplineActionCodec | None = None,
    box: ActionBox | None = None,
    algo: str | None = None,
    trusted: bool = False,
) -> ThrowAgent:
    """Load an agent: its record and its weights; nothing is recomputed.

    Args:
        path: the agent's weights file ``<name>.pt`` (None: the default shipped agent),
            with its record beside it (:func:`find_record`); or an SB3 zip with
            ``trusted=True``.
        codec, box: only for a trusted zip without a record (or with a record of another
            format): the codec of the env it acts on and the box it acts in (None: the
            codec's whole box).
        algo: ``"ppo"`` / ``"sac"`` / ``"td3"`` for a trusted zip without a record
            (default: read from the zip's policy class).
        trusted: allow an SB3 zip. Loading one **runs code from the file: SB3 zips hold
            cloudpickled objects**; say so only for files you trust (your own runs'). A
            ``.pt`` file never needs it.

    Raises:
        FileNotFoundError: if there is no file at ``path``.
        UntrustedAgentError: (a ``ValueError``) for an SB3 zip without ``trusted=True``;
            nothing in it is read.
        ValueError: for weights without a record, a zip without a record and no ``codec``,
            ``codec`` / ``box`` given beside a record, a bad record, weights that do not
            fit it, or a model whose action size is not the codec's.
    """
    p = shipped_agent_path() if path is None else Path(path)
    if not p.exists():
        hint = (
            " (the package ships none: train one with scripts/train_rl.py)" if path is None else ""
        )
        raise FileNotFoundError(f"no agent at {p}{hint}")
    if p.suffix == WEIGHTS_SUFFIX:
        return _load_safe(p, codec is not None or box is not None or algo is not None)
    if p.suffix != ".zip":
        raise ValueError(f"{p}: an agent is a {WEIGHTS_SUFFIX} weights file (or a trusted SB3 zip)")
    if not trusted:
        raise _untrusted(p)
    record_path = find_record(p)
    if record_path is not None and codec is not None and not current_format(record_path):
        record_path = None  # a record of another format: the caller's codec and box decide
    if record_path is None:
        if codec is None:
            raise ValueError(
                f"{p}: no agent record ({p.with_suffix('.json').name} or {RUN_RECORD}) beside "
                f"it, so its action codec and box are unknown; pass codec= (the env's, "
                f"env.unwrapped.codec) and box= (its ActionBox, or None for the whole box)"
            )
        a = check_algo(algo) if algo is not None else zip_algo(p)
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
    model = _load_sb3(meta["algo"], p)
    meta["model_timesteps"] = int(model.num_timesteps)
    try:
        meta["policy"] = policy_spec(model)
    except ValueError:  # a network the safe format cannot describe: save_agent refuses it
        meta.pop("policy", None)
    return _agent(model.policy, codec, box, meta)


def _agent(
    policy: Any,
    codec: SplineActionCodec,
    box: ActionBox | None,
    meta: dict,
    base: Any = None,
) -> ThrowAgent:
    """The agent of a loaded policy and its record: acting through the residual on LWR
    (of the record's ``"residual"`` settings, its base ``base`` read fitted or, if None,
    fitted from the examples) if the record has them, else through ``box`` (None: the
    env's own box)."""
    if meta.get("residual") is None:
        return ThrowAgent(policy, codec, None if box is None else BoxTransform(box), meta)
    from baselines.rl.residual_map import ResidualMap

    if box is not None:
        raise ValueError("a residual agent's record has no action box (box must be null)")
    residual = ResidualMap.for_agent(ResidualSpec.from_dict(meta["residual"]), codec, base)
    return ThrowAgent(policy, codec, residual, meta)
