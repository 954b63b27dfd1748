"""SB3's MLP policies rebuilt for acting, without SB3 and without a random initialisation.

:func:`baselines.rl.weights.load_policy` builds a recorded policy here when the record
describes one of SB3's plain MLP policies (:func:`supported`): PPO's ``ActorCriticPolicy``,
SAC's and TD3's policies, on a float ``Box`` observation or a ``Dict`` of them
(``MultiInputPolicy``: SB3's ``CombinedExtractor`` concatenates the flattened entries in
the space's sorted key order), without gSDE. The network is made on torch's ``meta``
device (no memory, no initialisation) with SB3's module names, so that its ``state_dict``
has SB3's keys, shapes and order; the stored weights then become its parameters. Building
SB3's policy instead costs seconds: importing SB3, initialising every layer at random
and building its Adam optimizer, whose first use imports ``torch._dynamo`` (4 s of the
shipped agents' 4-9 s load).

:meth:`PolicyNet.predict` is SB3's ``BasePolicy.predict`` for these policies, operation by
operation (the observation as float32, the same layers, then clipping to the action space
(PPO) or SB3's ``unscale_action`` (SAC, TD3, after ``tanh``)), so the actions are SB3's bit
for bit, sampled ones included for the same torch generator state
(``tests/baselines/test_agent_load.py`` compares them on random networks of each kind).
This module imports torch; :mod:`baselines.rl.weights` imports it only once a file has
passed the checks that need no torch.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch
from torch import nn

__all__ = ["DEFAULT_ACTIVATIONS", "DEFAULT_NET_ARCH", "PolicyNet", "build", "supported"]

DEFAULT_NET_ARCH = {"ppo": {"pi": [64, 64], "vf": [64, 64]}, "sac": [256, 256], "td3": [400, 300]}
"""SB3's ``net_arch`` where ``policy_kwargs`` names none (``ActorCriticPolicy``,
``SACPolicy``, ``TD3Policy``)."""
DEFAULT_ACTIVATIONS = {"ppo": nn.Tanh, "sac": nn.ReLU, "td3": nn.ReLU}
"""SB3's ``activation_fn`` where ``policy_kwargs`` names none."""
_ACTING_KWARGS = frozenset(
    {
        "net_arch",
        "activation_fn",
        "n_critics",
        "use_sde",
        # settings of training only: they change no layer an action goes through
        "log_std_init",  # PPO: the initial log_std, replaced by the stored one; SAC: unused
        "ortho_init",
        "optimizer_class",
        "optimizer_kwargs",
        "share_features_extractor",  # the extractors (Flatten, CombinedExtractor) hold nothing
        "normalize_images",  # no image spaces here
    }
)
"""The ``policy_kwargs`` keys :func:`supported` accepts."""
LOG_STD_MIN, LOG_STD_MAX = -20, 2
"""SAC's clamp of its actor's log-std (``stable_baselines3.sac.policies``)."""


def _widths(value: Any) -> bool:
    return isinstance(value, list | tuple) and all(
        isinstance(w, int) and not isinstance(w, bool) and w >= 1 for w in value
    )


def _float_box(space: gym.Space, ndim: int = 1) -> bool:
    return (
        isinstance(space, gym.spaces.Box)
        and len(space.shape) == ndim
        and space.dtype in (np.float32, np.float64)
    )


def supported(
    algo: str, kwargs: dict[str, Any], obs_space: gym.Space, act_space: gym.Space
) -> bool:
    """Whether :func:`build` makes ``algo``'s policy of ``policy_kwargs`` ``kwargs`` on these
    spaces (else the loader builds SB3's own): only the keys of SB3's plain MLP policies
    (``net_arch`` of integer widths, a whitelisted ``activation_fn``, ``n_critics``, and
    settings of training only), no gSDE, a 1-D float action ``Box`` and a 1-D float ``Box``
    observation or a ``Dict`` of them."""
    if algo not in DEFAULT_NET_ARCH or not set(kwargs) <= _ACTING_KWARGS:
        return False
    if kwargs.get("use_sde", False) is not False:
        return False
    arch = kwargs.get("net_arch")
    heads = ("pi", "vf") if algo == "ppo" else ("pi", "qf")
    if isinstance(arch, dict):
        needed = () if algo == "ppo" else heads  # SB3 asserts both off-policy heads
        if not set(arch) <= set(heads) or not all(h in arch for h in needed):
            return False
        if not all(_widths(v) for v in arch.values()):
            return False
    elif arch is not None and not _widths(arch):
        return False
    activation = kwargs.get("activation_fn", DEFAULT_ACTIVATIONS[algo])
    if not (isinstance(activation, type) and issubclass(activation, nn.Module)):
        return False
    if isinstance(obs_space, gym.spaces.Dict):
        observation_ok = bool(obs_space.spaces) and all(
            _float_box(s) for s in obs_space.spaces.values()
        )
    else:
        observation_ok = _float_box(obs_space)
    return observation_ok and _float_box(act_space)


def _mlp(n_in: int, widths: list[int], n_out: int, activation: type, squash: bool) -> nn.Sequential:
    """SB3's ``create_mlp``: Linear, activation, ..., then Linear to ``n_out`` (none if
    ``n_out`` <= 0) and Tanh if ``squash``."""
    layers: list[nn.Module] = []
    last = n_in
    for width in widths:
        layers += [nn.Linear(last, width), activation()]
        last = width
    if n_out > 0:
        layers.append(nn.Linear(last, n_out))
    if squash:
        layers.append(nn.Tanh())
    return nn.Sequential(*layers)


class _Heads(nn.Module):
    """A container with SB3's attribute names (``mlp_extractor``, ``actor``, ``critic``)."""


def _critics(n_in: int, widths: list[int], activation: type, n_critics: int) -> nn.Module:
    critic = _Heads()
    for index in range(n_critics):
        critic.add_module(f"qf{index}", _mlp(n_in, widths, 1, activation, False))
    return critic


class PolicyNet(nn.Module):
    """An SB3 MLP policy for acting (see the module): SB3's layers under SB3's names, and
    SB3's ``predict``.

    PPO's has ``mlp_extractor.policy_net`` / ``value_net``, ``action_net``, ``value_net``
    and ``log_std``; SAC's ``actor.latent_pi`` / ``mu`` / ``log_std`` and ``critic``,
    ``critic_target`` (``qf0``, ...); TD3's ``actor.mu``, ``actor_target.mu``, ``critic``,
    ``critic_target``. Built by :func:`build`.

    Attributes:
        algo: ``"ppo"``, ``"sac"`` or ``"td3"``.
        observation_space, action_space: the recorded spaces.
        squash_output: whether actions go through ``tanh`` and SB3's ``unscale_action``
            (SAC, TD3) instead of clipping (PPO).
    """

    def __init__(
        self,
        algo: str,
        observation_space: gym.Space,
        action_space: gym.spaces.Box,
        kwargs: dict[str, Any],
    ) -> None:
        super().__init__()
        self.algo = algo
        self.observation_space = observation_space
        self.action_space = action_space
        self.squash_output = algo != "ppo"
        self._keys = (
            sorted(observation_space.spaces)
            if isinstance(observation_space, gym.spaces.Dict)
            else None
        )
        activation = kwargs.get("activation_fn", DEFAULT_ACTIVATIONS[algo])
        arch = kwargs.get("net_arch")
        arch = DEFAULT_NET_ARCH[algo] if arch is None else arch
        n_obs = gym.spaces.flatdim(observation_space)
        n_act = int(action_space.shape[0])
        if algo == "ppo":
            pi, vf = (
                (arch.get("pi", []), arch.get("vf", [])) if isinstance(arch, dict) else (arch,) * 2
            )
            self.log_std = nn.Parameter(torch.empty(n_act))
            self.mlp_extractor = _Heads()
            self.mlp_extractor.policy_net = _mlp(n_obs, list(pi), 0, activation, False)
            self.mlp_extractor.value_net = _mlp(n_obs, list(vf), 0, activation, False)
            self.action_net = nn.Linear(pi[-1] if pi else n_obs, n_act)
            self.value_net = nn.Linear(vf[-1] if vf else n_obs, 1)
            return
        pi, qf = (arch["pi"], arch["qf"]) if isinstance(arch, dict) else (arch,) * 2
        n_critics = int(kwargs.get("n_critics", 2))
        self.actor = _Heads()
        if algo == "sac":
            self.actor.latent_pi = _mlp(n_obs, list(pi), 0, activation, False)
            self.actor.mu = nn.Linear(pi[-1] if pi else n_obs, n_act)
            self.actor.log_std = nn.Linear(pi[-1] if pi else n_obs, n_act)
        else:
            self.actor.mu = _mlp(n_obs, list(pi), n_act, activation, True)
            self.actor_target = _Heads()
            self.actor_target.mu = _mlp(n_obs, list(pi), n_act, activation, True)
        self.critic = _critics(n_obs + n_act, list(qf), activation, n_critics)
        self.critic_target = _critics(n_obs + n_act, list(qf), activation, n_critics)

    def set_training_mode(self, mode: bool) -> None:
        """SB3's name for ``train(mode)`` (these layers act the same in both modes)."""
        self.train(mode)

    # ------------------------------------------------------------------ acting
    def obs_to_tensor(self, observation: Any) -> tuple[torch.Tensor, bool]:
        """(the observations as a (B, n) float32 tensor, whether they were a batch), as
        SB3's ``obs_to_tensor`` then ``preprocess_obs`` and its features extractor
        (``Flatten``, or ``CombinedExtractor``'s concatenation in sorted key order).

        Raises:
            ValueError: for an observation of another shape than the space's (or a batch
                of them), or a Dict observation for a Box space (or the reverse).
        """
        if self._keys is None:
            if isinstance(observation, dict):
                raise ValueError(
                    f"a Dict observation for the observation space {self.observation_space}"
                )
            obs = np.array(observation)
            batch = _is_batch(obs, self.observation_space)
            tensor = torch.as_tensor(obs.reshape((-1, *self.observation_space.shape))).float()
            return torch.flatten(tensor, 1), batch
        if not isinstance(observation, dict):
            raise ValueError(f"the observation space is {self.observation_space}: pass a dict")
        missing = [k for k in self._keys if k not in observation]
        if missing:
            raise ValueError(f"the observation lacks the entries {missing}")
        batch, parts = False, []
        for key in self._keys:
            space = self.observation_space.spaces[key]
            obs = np.array(observation[key])
            batch = _is_batch(obs, space) or batch
            parts.append(torch.flatten(torch.as_tensor(obs.reshape((-1, *space.shape))).float(), 1))
        return torch.cat(parts, dim=1), batch

    def mean_actions(self, features: torch.Tensor) -> torch.Tensor:
        """The actor's output before any squashing or sampling: PPO's and SAC's Gaussian
        mean, TD3's last linear layer (before its ``tanh``), for observations
        (:meth:`obs_to_tensor`) (B, n)."""
        if self.algo == "ppo":
            return self.action_net(self.mlp_extractor.policy_net(features))
        if self.algo == "sac":
            return self.actor.mu(self.actor.latent_pi(features))
        return self.actor.mu[:-1](features)

    def _act(self, features: torch.Tensor, deterministic: bool) -> torch.Tensor:
        """SB3's ``_predict``: the (B, d) actions before clipping or unscaling."""
        if self.algo == "td3":
            return self.actor.mu(features)
        if self.algo == "ppo":
            mean = self.action_net(self.mlp_extractor.policy_net(features))
            if deterministic:
                return mean
            std = torch.ones_like(mean) * self.log_std.exp()
            return torch.distributions.Normal(mean, std).rsample()
        latent = self.actor.latent_pi(features)
        mean = self.actor.mu(latent)
        if deterministic:
            return torch.tanh(mean)
        log_std = torch.clamp(self.actor.log_std(latent), LOG_STD_MIN, LOG_STD_MAX)
        std = torch.ones_like(mean) * log_std.exp()
        return torch.tanh(torch.distributions.Normal(mean, std).rsample())

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:
        """SB3's ``BasePolicy.predict``: (actions (d,) or (B, d) float32, ``state``).

        Raises:
            ValueError: as :meth:`obs_to_tensor`.
        """
        self.train(False)
        features, batch = self.obs_to_tensor(observation)
        with torch.no_grad():
            actions = self._act(features, deterministic)
        actions = actions.cpu().numpy().reshape((-1, *self.action_space.shape))
        low, high = self.action_space.low, self.action_space.high
        if self.squash_output:
            actions = low + (0.5 * (actions + 1.0) * (high - low))
        else:
            actions = np.clip(actions, low, high)
        return (actions if batch else actions.squeeze(axis=0)), state


def _is_batch(obs: np.ndarray, space: gym.spaces.Box) -> bool:
    """SB3's ``is_vectorized_box_observation``: False for one observation of the space's
    shape, True for a batch of them.

    Raises:
        ValueError: for any other shape.
    """
    if obs.shape == space.shape:
        return False
    if obs.shape[1:] == space.shape:
        return True
    raise ValueError(
        f"an observation of shape {obs.shape}: expected {space.shape} or (n, *{space.shape})"
    )


def build(
    algo: str,
    observation_space: gym.Space,
    action_space: gym.spaces.Box,
    kwargs: dict[str, Any],
    state: dict[str, torch.Tensor],
) -> PolicyNet:
    """The :class:`PolicyNet` of ``algo`` and ``kwargs`` (:func:`supported`) whose parameters
    are ``state``'s tensors, in evaluation mode.

    Made on the ``meta`` device, then each parameter is a new float32 tensor of its shape
    that ``state``'s tensor is copied into (as SB3's ``load_state_dict`` copies into its
    parameters: any float dtype is cast the same way).

    Raises:
        ValueError: if ``state`` lacks a tensor of the network, holds one it does not have,
            or one of another shape ("do not fit").
    """
    with torch.device("meta"):
        net = PolicyNet(algo, observation_space, action_space, kwargs)
    expected = net.state_dict()
    missing = [k for k in expected if k not in state]
    unexpected = [k for k in state if k not in expected]
    if missing or unexpected:
        raise ValueError(
            f"the weights do not fit the recorded policy: missing {missing[:5]}"
            f"{' ...' if len(missing) > 5 else ''}, unexpected {unexpected[:5]}"
            f"{' ...' if len(unexpected) > 5 else ''}"
        )
    wrong = [
        f"{k}: {tuple(state[k].shape)} for {tuple(t.shape)}"
        for k, t in expected.items()
        if tuple(state[k].shape) != tuple(t.shape)
    ]
    if wrong:
        raise ValueError(f"the weights do not fit the recorded policy: shapes {wrong[:5]}")
    values = {}
    for key, meta in expected.items():
        try:
            values[key] = torch.empty(meta.shape, dtype=meta.dtype).copy_(state[key])
        except (RuntimeError, TypeError) as exc:
            raise ValueError(f"the weights do not fit the recorded policy: {key}: {exc}") from None
    net.load_state_dict(values, strict=True, assign=True)
    net.train(False)
    return net
