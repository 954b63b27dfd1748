"""Hindsight relabeling that copies only what the reward reads.

SB3's ``HerReplayBuffer(copy_info_dict=True)`` deep-copies every sampled transition's whole
info dict (the throw's facts, SB3's ``terminal_observation`` and the Monitor's ``episode``)
to hand it to ``compute_reward``; on ``BasketThrowGoal-v0`` that copy was about 55 % of a
TD3 + HER update. :class:`RewardInfoHerReplayBuffer` stores, of each info dict, only the keys
``compute_reward`` reads (:data:`REWARD_INFO_KEYS`), so every sample, reward and update is
the same as SB3's buffer gives, bit for bit (``tests/baselines/test_her.py``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3 import HerReplayBuffer

__all__ = ["REWARD_INFO_KEYS", "RewardInfoHerReplayBuffer"]

REWARD_INFO_KEYS = ("unstable",)
"""The info keys ``BasketThrowGoal-v0``'s ``compute_reward`` reads."""


class RewardInfoHerReplayBuffer(HerReplayBuffer):
    """SB3's ``HerReplayBuffer`` keeping, with ``copy_info_dict=True``, only the info keys
    of :data:`REWARD_INFO_KEYS` (the rest of each info dict is still seen by ``add``:
    SB3's time-limit handling reads it before it is dropped)."""

    def add(  # type: ignore[override]
        self,
        obs: dict[str, np.ndarray],
        next_obs: dict[str, np.ndarray],
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        """Store one vector step of transitions (SB3's ``add``), with lean info dicts."""
        pos = self.pos
        super().add(obs, next_obs, action, reward, done, infos)
        if self.copy_info_dict:
            self.infos[pos] = [
                {k: info[k] for k in REWARD_INFO_KEYS if k in info} for info in infos
            ]
