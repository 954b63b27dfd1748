"""The examples' box as an action transform: :class:`BoxTransform`.

Light to import (numpy, Gymnasium and the codec's :class:`~throw_env.codec.ActionBox`; no
SB3, torch or MuJoCo), so that a loaded agent acts through it without the env wrappers
of :mod:`baselines.rl.library_box` (which subclass SB3's and Gymnasium's); that module
computes the box and re-exports this class.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from throw_env.codec import ActionBox

__all__ = ["BoxTransform"]


class BoxTransform:
    """Actions in [-1, 1] mapped through ``box`` onto the env's:
    ``box.low + (a + 1) / 2 (box.high - box.low)`` (:meth:`ActionBox.to_env`), whatever
    the observation (an :class:`~baselines.rl.transforms.ActionTransform`).

    Attributes:
        box: the :class:`~throw_env.codec.ActionBox`.
        action_space, env_action_shape: ``Box(-1, 1, (D,), float32)`` and ``(D,)``.
    """

    def __init__(self, box: ActionBox) -> None:
        if not isinstance(box, ActionBox):
            raise TypeError(f"box must be an ActionBox, got {type(box).__name__}")
        self.box = box
        self.env_action_shape = box.low.shape
        self.action_space = gym.spaces.Box(-1.0, 1.0, box.low.shape, np.float32)

    def __call__(self, observations: object, actions: np.ndarray) -> np.ndarray:
        """The env's actions (B, D) float32 for ``actions`` (B, D) of the box."""
        return self.box.to_env(actions)
