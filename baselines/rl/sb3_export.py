"""A trained agent as a plain Stable-Baselines3 zip, for users of SB3 alone.

An agent's ``.pt`` weights are its policy network's; the policy acts in its
:class:`~baselines.rl.library_box.LibraryBox`, whose affine map onto the env's action box
(:meth:`throw_env.codec.ActionBox.to_env`) :func:`baselines.rl.agent.load` applies. SB3
alone knows nothing of the box: the same weights act in the wrong coordinates. The export
folds the box into the policy: ``env action = c + s a`` with ``s = (high - low) / 2`` and
``c = (high + low) / 2`` per entry, composed into the action net's last layer (``W' = s W``,
``b' = s b + c``) and the Gaussian's log-std (``log_std + log s``), so that
``PPO.load(zip).predict(obs, deterministic=True)`` returns the env actions that
``baselines.rl.agent.load(pt).predict(obs)`` returns (up to float32 rounding), and a
sampled action has the original's distribution mapped into the env's box.

The original clips its policy's mean to [-1, 1] before the box's map (SB3 clips to the
action space), so the folded policy, clipped by SB3 to the env's [-1, 1], agrees wherever
the original's mean lies in [-1, 1]; :func:`export_sb3_zip` checks this on a grid of
baskets over the layout's area and refuses an agent whose mean leaves it there. See
docs/clients.md.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import yaml

from baselines.outputs import write_bytes
from baselines.rl.agent import ThrowAgent, load
from baselines.rl.hyperparams import parse_policy_kwargs
from throw_env.task import Area

__all__ = ["CHECK_GRID", "ZOO_WRAPPER", "export_sb3_zip", "export_zoo_folder", "fold_box"]

CHECK_GRID = 41
"""Baskets per axis of the layout's area on which the export checks the policy's mean
stays in [-1, 1] (41 x 41)."""
ZOO_WRAPPER = "throw_env.wrappers.ShowLastThrow"
"""The env wrapper an RL Zoo folder names, so that ``record_video`` films the throws."""


def fold_box(agent: ThrowAgent) -> dict[str, object]:
    """The state dict (torch tensors, float32) of ``agent``'s PPO policy with its box folded
    into the action net's last layer and the log-std (see the module).

    Raises:
        ValueError: for an agent that is not a PPO agent in a box (see
            :func:`export_sb3_zip`).
    """
    import torch
    from stable_baselines3.common.distributions import DiagGaussianDistribution
    from stable_baselines3.common.policies import ActorCriticPolicy

    if agent.transform is not None and agent.box is None:
        raise ValueError(
            "a residual agent cannot be exported as a plain SB3 model: its env action is "
            "the LWR synthesizer's action for the basket plus its scaled policy output, and "
            "the LWR's action is a nonlinear function of the observation (a locally "
            "weighted regression over the example library) that no layer of SB3's policy "
            "computes; load it with baselines.rl.agent.load"
        )
    if not isinstance(agent.model, ActorCriticPolicy) or not isinstance(
        agent.model.action_dist, DiagGaussianDistribution
    ):
        raise ValueError(
            f"only PPO agents with a diagonal Gaussian policy (no gSDE) fold their box into a "
            f"layer; this one is {agent!r} ({type(agent.model).__name__}): SAC and TD3 "
            f"squash the action net's output with tanh, after which no layer is affine"
        )
    state = {k: v.detach().clone() for k, v in agent.model.state_dict().items()}
    if agent.box is None:
        return state
    low, high = agent.box.low, agent.box.high
    scale, shift = torch.from_numpy(0.5 * (high - low)), torch.from_numpy(0.5 * (high + low))
    weight, bias = state["action_net.weight"].double(), state["action_net.bias"].double()
    state["action_net.weight"] = (scale[:, None] * weight).float()
    state["action_net.bias"] = (scale * bias + shift).float()
    state["log_std"] = (state["log_std"].double() + torch.log(scale)).float()
    return state


def _check_unsaturated(agent: ThrowAgent, area: Area) -> None:
    """Refuse an agent whose deterministic mean leaves [-1, 1] on a grid of the ``area``'s
    baskets: there the original saturates at its box's edge and the folded policy does not."""
    import torch

    axes = [np.linspace(lo, hi, CHECK_GRID) for lo, hi in zip(area.low, area.high, strict=True)]
    baskets = np.stack(np.meshgrid(*axes), axis=-1).reshape(-1, 2).astype(np.float32)
    with torch.no_grad():
        obs, _ = agent.model.obs_to_tensor(baskets)
        mean = agent.model.get_distribution(obs).distribution.mean.numpy()
    worst = float(np.abs(mean).max())
    if worst > 1.0:
        raise ValueError(
            f"the policy's mean reaches {worst:.3g} outside [-1, 1] on the area: there the "
            f"agent acts at its box's edge and a folded SB3 policy would not; not exported"
        )


def export_sb3_zip(agent_path: str | Path, out_zip: str | Path) -> Path:
    """Write the PPO agent of ``agent_path`` (a ``.pt`` with its record, as
    :func:`baselines.rl.agent.load` reads it) as an SB3 zip at ``out_zip``, its box folded
    into the policy (see the module): ``PPO.load(out_zip).predict(basket,
    deterministic=True)`` gives ``load(agent_path).predict(basket)``'s env actions.

    The zip's observation and action spaces are the env's (``BasketThrow-v0`` with the
    agent's knots: :meth:`ThrowAgent.make_env`), so ``PPO.load(out_zip, env=env)`` accepts
    that env; PPO's other settings are SB3's defaults (the record keeps the training's).

    Returns:
        The written path (``out_zip``, written atomically).

    Raises:
        ValueError: for a residual agent (its transform depends on the LWR, not a layer),
            a SAC / TD3 / gSDE agent (tanh-squashed or state-dependent noise), or a policy
            whose mean leaves [-1, 1] on the area (see the module); and as
            :func:`baselines.rl.agent.load`.
    """
    from stable_baselines3 import PPO

    agent = load(agent_path)
    state = fold_box(agent)
    spec = agent.metadata["policy"]
    kwargs = parse_policy_kwargs(spec.get("kwargs", "dict()"))
    use_sde = bool(kwargs.pop("use_sde", False))
    env = agent.make_env()
    try:
        if agent.box is not None:
            _check_unsaturated(agent, env.unwrapped.task.area)
        model = PPO(
            spec["class"],
            env,
            use_sde=use_sde,
            policy_kwargs=kwargs,
            seed=agent.metadata.get("seed"),
            device="cpu",
        )
    finally:
        env.close()
    model.policy.load_state_dict(state, strict=True)
    buffer = io.BytesIO()
    model.save(buffer)
    out = Path(out_zip)
    write_bytes(out, buffer.getvalue())
    return out


def export_zoo_folder(agent_path: str | Path, folder: str | Path, exp_id: int = 1) -> Path:
    """Write the PPO agent of ``agent_path`` as an RL Zoo experiment under ``folder``:
    ``ppo/BasketThrow-v0_<exp_id>/BasketThrow-v0.zip`` (:func:`export_sb3_zip`) and, in
    its ``BasketThrow-v0/`` folder, ``config.yml`` (``env_wrapper``: :data:`ZOO_WRAPPER`,
    so ``record_video`` shows the throws) and ``args.yml`` (``env_kwargs``: the agent's
    codec: knots, duration and release-phase ranges). Then ``python -m rl_zoo3.enjoy
    --algo ppo --env BasketThrow-v0 --gym-packages throw_env -f folder --no-render`` and
    ``record_video`` (see docs/clients.md) run it.

    Returns:
        The experiment's folder.

    Raises:
        ValueError: as :func:`export_sb3_zip`; for an agent whose record's env is not
            ``BasketThrow-v0``; for ``exp_id`` not a positive integer.
    """
    if isinstance(exp_id, bool) or not isinstance(exp_id, int) or exp_id < 1:
        raise ValueError(f"exp_id must be a positive integer, got {exp_id!r}")
    agent = load(agent_path)
    env_id = agent.metadata.get("env_id", "BasketThrow-v0")
    if env_id != "BasketThrow-v0":
        raise ValueError(f"only BasketThrow-v0 agents make an RL Zoo folder here, got {env_id}")
    run = Path(folder) / "ppo" / f"{env_id}_{exp_id}"
    export_sb3_zip(agent_path, run / f"{env_id}.zip")
    codec = agent.codec
    env_kwargs = {
        "knots": codec.knots.tolist(),
        "duration_range": list(codec.duration_range),
        "release_phase_range": list(codec.release_phase_range),
    }
    config = yaml.safe_dump({"env_wrapper": ZOO_WRAPPER, "normalize": False})
    write_bytes(run / env_id / "config.yml", config.encode())
    write_bytes(run / env_id / "args.yml", yaml.safe_dump({"env_kwargs": env_kwargs}).encode())
    return run
