"""Gymnasium wrappers for one-throw episodes."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import logger
from gymnasium.utils import RecordConstructorArgs
from gymnasium.wrappers import RecordVideo

__all__ = ["GoalRewardAccess", "RecordThrowVideo", "ShowLastThrow"]


class GoalRewardAccess(gym.Wrapper, RecordConstructorArgs):
    """Exposes the goal env's ``compute_reward`` on the outermost wrapper.

    Gymnasium's wrappers do not forward attributes, so on ``gym.make("BasketThrowGoal-v0")``
    (``OrderEnforcing(PassiveEnvChecker(env))``) ``env.compute_reward`` would not exist,
    and Stable-Baselines3's ``check_env`` (which calls it on the env it is given) fails.
    ``BasketThrowGoal-v0`` is registered with this wrapper outermost; it changes nothing
    else (observations, rewards and infos pass through unchanged).
    """

    def __init__(self, env: gym.Env) -> None:
        RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)

    def compute_reward(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any = None
    ) -> np.ndarray:
        """The wrapped goal env's ``compute_reward`` (rewards of achieved goals (..., 3) for
        desired goals (..., 3), m); see ``throw_env.goal_env.BasketThrowGoalEnv``."""
        return self.env.get_wrapper_attr("compute_reward")(achieved_goal, desired_goal, info)


class RecordThrowVideo(RecordVideo):
    """Gymnasium's ``RecordVideo`` that keeps every frame of each throw.

    An episode of ``BasketThrow-v0`` is one step, and ``RecordVideo`` keeps one frame per
    ``render()`` call (the last of a list), i.e. the start pose and the landing: two frames
    per throw. With the env made with ``render_mode="rgb_array_list"``, this wrapper keeps
    the whole list instead: the throw at 50 fps (about 40-80 frames). Arguments as
    ``gymnasium.wrappers.RecordVideo``; writing the video needs ``moviepy`` (the ``plots``
    extra).
    """

    def _capture_frame(self) -> None:
        frames = self.env.render()
        if isinstance(frames, np.ndarray):
            frames = [frames]
        if not isinstance(frames, list) or not all(isinstance(f, np.ndarray) for f in frames):
            self.stop_recording()
            logger.warn(f"Recording stopped: render() returned {type(frames).__name__}, not frames")
            return
        self.recorded_frames.extend(frames)


class ShowLastThrow(gym.Wrapper, RecordConstructorArgs):
    """``render()`` shows the last throw even after the reset that follows it.

    SB3's VecEnvs (and so RL Zoo's ``record_video``, SB3's ``VecVideoRecorder``) reset a
    one-step episode inside the same ``step`` call and render afterwards: the env then
    shows the arm at rest, never a throw. With ``render_mode="rgb_array"`` this wrapper
    films each throw right after its ``step`` (the end of the throw with the ball's flight
    drawn, see :mod:`throw_env.render`) and returns that frame from ``render()`` until the
    next throw (the env's own frame before the first). In other render modes it passes
    everything through (so one RL Zoo config serves ``enjoy --no-render`` too).
    Observations, rewards and infos are unchanged; each step costs one filming.

    Args:
        env: a ``BasketThrow-v0`` env (possibly wrapped).
    """

    def __init__(self, env: gym.Env) -> None:
        RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)
        self._frame: np.ndarray | None = None

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Step, then (``"rgb_array"`` mode) film the throw for :meth:`render`."""
        result = self.env.step(action)
        if self.render_mode == "rgb_array":
            self._frame = self.env.render()
        return result

    def render(self) -> Any:
        """The last throw's frame ((H, W, 3) uint8), or the env's own render."""
        return self.env.render() if self._frame is None else self._frame.copy()
