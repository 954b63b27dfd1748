"""Gymnasium wrappers for one-throw episodes."""

from __future__ import annotations

import numpy as np
from gymnasium import logger
from gymnasium.wrappers import RecordVideo

__all__ = ["RecordThrowVideo"]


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
