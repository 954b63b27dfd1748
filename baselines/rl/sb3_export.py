"""A trained agent as a plain Stable-Baselines3 zip, for users of SB3 alone.

An agent's ``.pt`` weights are its policy network's; the policy acts in its
:class:`~baselines.rl.library_box.LibraryBox`, whose affine map onto the env's action box
(:meth:`throw_env.codec.ActionBox.to_env`, ``env action = c + s a`` with
``s = (high - low) / 2`` and ``c = (high + low) / 2`` per entry) :func:`baselines.rl.agent.load`
applies. SB3 alone knows nothing of the box: the same weights act in the wrong coordinates.
The export puts the box where SB3 applies it, so that ``<ALGO>.load(zip).predict(obs,
deterministic=True)`` returns the env actions ``baselines.rl.agent.load(pt).predict(obs)``
returns (up to float32 rounding):

- **PPO** (an unsquashed Gaussian, clipped by SB3 to its action space): the map is composed
  into the action net's last layer (``W' = s W``, ``b' = s b + c``) and the Gaussian's
  log-std (``log_std + log s``), and the zip's action space is the env's; a sampled action
  has the original's distribution mapped into the env's box. The original clips its
  policy's mean to [-1, 1] before the box's map, the folded policy is clipped by SB3 to the
  env's [-1, 1]: they agree wherever the original's mean lies in [-1, 1], which the export
  checks on a grid of baskets over the layout's area (an agent whose mean leaves it there
  is refused).
- **SAC and TD3** (``tanh``-squashed): no layer follows the ``tanh``, so the map cannot be
  folded into the weights; but SB3 maps a squashed action ``u`` in [-1, 1] onto its action
  space with ``unscale_action``: ``low + (u + 1) / 2 (high - low)``, the box's own map. The
  zip keeps the weights as they are and declares the box as its action space
  (``Box(box.low, box.high)``, float32): ``predict`` then returns the env's actions, a
  sampled one the original's distribution mapped into the box. The zip's action space is
  therefore not the env's (it is the sub-box of [-1, 1] the agent acts in), so
  ``SAC.load(zip, env=env)`` refuses the env ("spaces do not match"): load it without an env
  to act (``predict``), as the agent's own loader does.

A residual agent is refused: its env action is the LWR's action for the basket plus the
scaled policy output, a nonlinear function of the observation that no layer of SB3 computes.
See docs/clients.md.
"""

from __future__ import annotations

import io
from pathlib import Path

import gymnasium as gym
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


def _refuse_residual(agent: ThrowAgent) -> None:
    if agent.transform is not None and agent.box is None:
        raise ValueError(
            "a residual agent cannot be exported as a plain SB3 model: its env action is "
            "the LWR synthesizer's action for the basket plus its scaled policy output, and "
            "the LWR's action is a nonlinear function of the observation (a locally "
            "weighted regression over the example library) that no layer of SB3's policy "
            "computes; load it with baselines.rl.agent.load"
        )


def _uses_sde(agent: ThrowAgent) -> bool:
    spec = agent.metadata.get("policy") or {}
    return bool(parse_policy_kwargs(spec.get("kwargs", "dict()")).get("use_sde", False))


def fold_box(agent: ThrowAgent) -> dict[str, object]:
    """The state dict (torch tensors, float32) of ``agent``'s PPO policy with its box folded
    into the action net's last layer and the log-std (see the module).

    Raises:
        ValueError: for an agent that is not a PPO agent with a diagonal Gaussian (no
            gSDE), or a residual agent.
    """
    import torch

    _refuse_residual(agent)
    if agent.metadata.get("algo") != "ppo" or _uses_sde(agent):
        raise ValueError(
            f"only PPO agents with a diagonal Gaussian policy (no gSDE) fold their box into a "
            f"layer; this one is {agent!r}: SAC and TD3 squash the action net's output with "
            f"tanh, after which no layer is affine (export_sb3_zip gives their zip the box as "
            f"its action space instead)"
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


def _check_unsaturated(policy: object, area: Area) -> None:
    """Refuse an SB3 PPO ``policy`` (the agent's weights, unfolded) whose deterministic mean
    leaves [-1, 1] on a grid of the ``area``'s baskets: there the original saturates at
    its box's edge and the folded policy does not."""
    import torch

    axes = [np.linspace(lo, hi, CHECK_GRID) for lo, hi in zip(area.low, area.high, strict=True)]
    baskets = np.stack(np.meshgrid(*axes), axis=-1).reshape(-1, 2).astype(np.float32)
    with torch.no_grad():
        obs, _ = policy.obs_to_tensor(baskets)
        mean = policy.get_distribution(obs).distribution.mean.numpy()
    worst = float(np.abs(mean).max())
    if worst > 1.0:
        raise ValueError(
            f"the policy's mean reaches {worst:.3g} outside [-1, 1] on the area: there the "
            f"agent acts at its box's edge and a folded SB3 policy would not; not exported"
        )


class _Spaces(gym.Env):
    """An env that only declares spaces: what an SB3 algorithm is built on to be saved."""

    def __init__(self, observation_space: gym.Space, action_space: gym.spaces.Box) -> None:
        self.observation_space = observation_space
        self.action_space = action_space

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        raise RuntimeError("an exported agent's placeholder env does not step")

    def step(self, action):
        raise RuntimeError("an exported agent's placeholder env does not step")


def _sb3_model(agent: ThrowAgent, env: gym.Env, **kwargs: object) -> object:
    """An SB3 model of the agent's algorithm and recorded network on ``env``'s spaces
    (SB3's other settings: its defaults; an off-policy one with a one-transition buffer)."""
    from baselines.rl.hyperparams import algo_class

    spec = agent.metadata["policy"]
    policy_kwargs = parse_policy_kwargs(spec.get("kwargs", "dict()"))
    algo = agent.metadata["algo"]
    if algo == "ppo":
        kwargs["use_sde"] = bool(policy_kwargs.pop("use_sde", False))
    else:
        kwargs["buffer_size"] = 1
    return algo_class(algo)(
        spec["class"],
        env,
        policy_kwargs=policy_kwargs,
        seed=agent.metadata.get("seed"),
        device="cpu",
        **kwargs,
    )


def export_sb3_zip(agent_path: str | Path, out_zip: str | Path) -> Path:
    """Write the agent of ``agent_path`` (a ``.pt`` with its record, as
    :func:`baselines.rl.agent.load` reads it) as an SB3 zip at ``out_zip``, its box where
    SB3 applies it (see the module): ``<ALGO>.load(out_zip).predict(observation,
    deterministic=True)`` gives ``load(agent_path).predict(observation)``'s env actions
    (float32 rounding).

    A PPO zip's observation and action spaces are the env's (``BasketThrow-v0`` with the
    agent's knots: :meth:`ThrowAgent.make_env`), so ``PPO.load(out_zip, env=env)`` accepts
    that env. A SAC / TD3 zip's observation space is the agent's (the goal env's Dict for a
    HER agent: give ``throw_env.goal_env.goal_observation(baskets)``), its action space the
    agent's box. The algorithm's other settings are SB3's defaults (the record keeps the
    training's).

    Returns:
        The written path (``out_zip``, written atomically).

    Raises:
        ValueError: for a residual agent (its transform depends on the LWR, not a layer), a
            gSDE PPO agent (state-dependent noise), or a PPO policy whose mean leaves
            [-1, 1] on the area (see the module); and as :func:`baselines.rl.agent.load`.
    """
    agent = load(agent_path)
    _refuse_residual(agent)
    if agent.metadata.get("algo") == "ppo":
        model = _folded_ppo(agent)
    else:
        model = _squashed_in_box(agent)
    buffer = io.BytesIO()
    model.save(buffer)
    out = Path(out_zip)
    write_bytes(out, buffer.getvalue())
    return out


def _folded_ppo(agent: ThrowAgent) -> object:
    """The SB3 PPO model of ``agent`` on the env's spaces, its box folded into the policy."""
    state = fold_box(agent)
    env = agent.make_env()
    try:
        model = _sb3_model(agent, env)
    finally:
        env.close()
    if agent.box is not None:
        model.policy.load_state_dict(agent.model.state_dict(), strict=True)
        _check_unsaturated(model.policy, env.unwrapped.task.area)
    model.policy.load_state_dict(state, strict=True)
    return model


def _squashed_in_box(agent: ThrowAgent) -> object:
    """The SB3 SAC / TD3 model of ``agent`` with its weights as they are and its box (the
    env's whole box if it has none) as its action space."""
    low, high = (-1.0, 1.0) if agent.box is None else (agent.box.low, agent.box.high)
    space = gym.spaces.Box(
        np.asarray(low, np.float32) * np.ones(agent.codec.size, np.float32),
        np.asarray(high, np.float32) * np.ones(agent.codec.size, np.float32),
        dtype=np.float32,
    )
    model = _sb3_model(agent, _Spaces(agent.model.observation_space, space))
    model.policy.load_state_dict(agent.model.state_dict(), strict=True)
    return model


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
        ValueError: as :func:`export_sb3_zip`; for an agent that is not a PPO agent or
            whose record's env is not ``BasketThrow-v0``; for ``exp_id`` not a positive
            integer.
    """
    if isinstance(exp_id, bool) or not isinstance(exp_id, int) or exp_id < 1:
        raise ValueError(f"exp_id must be a positive integer, got {exp_id!r}")
    agent = load(agent_path)
    if agent.metadata.get("algo") != "ppo":
        raise ValueError(
            f"only PPO agents make an RL Zoo folder here, got {agent.metadata.get('algo')}: "
            f"a SAC / TD3 zip declares its box as its action space, not the env's, and RL "
            f"Zoo loads the model with the env (use export_sb3_zip and predict)"
        )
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
