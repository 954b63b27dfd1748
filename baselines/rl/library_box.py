"""The action box the example throws span: :func:`library_box`, its transform
:class:`BoxTransform` (defined in the light :mod:`baselines.rl.box_transform`, re-exported
here) and :class:`LibraryBox` (the box on a single env, the name RL Zoo gives it in
``env_wrapper``: :data:`~baselines.rl.defaults.LIBRARY_BOX`).

Acting in the box is prior knowledge taken from the examples; say so wherever an agent
trained with it is reported.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import throw_env  # noqa: F401  (registers BasketThrow-v0)
from baselines.rl.box_transform import BoxTransform
from baselines.rl.defaults import DEFAULT_GRID, DEFAULT_MARGIN, DEFAULT_MIN_HALF_WIDTH
from baselines.rl.transforms import TransformedEnv
from throw_env.codec import ActionBox, SplineActionCodec

__all__ = ["BoxTransform", "LibraryBox", "library_box"]

_EXAMPLE_ACTIONS: dict[tuple, np.ndarray] = {}
"""Per process: the examples' actions per (codec, grid), as :func:`library_box` built them."""


def _codec_key(codec: SplineActionCodec) -> tuple:
    return (
        tuple(codec.knots.tolist()),
        tuple(codec.joint_lower.tolist()),
        tuple(codec.joint_upper.tolist()),
        codec.duration_range,
        codec.release_phase_range,
    )


def _fit_example_actions(codec: SplineActionCodec, grid: float) -> np.ndarray:
    """(K, D) float64 actions of the ``grid`` joint-space examples fitted on the codec's knots."""
    from synthesis.bspline import SplineMovement
    from synthesis.knots import fit_examples
    from throw_env.demos import make_library

    library = make_library(grid, space="joint")
    fits = fit_examples(library, codec.knots)
    movements = [
        SplineMovement(
            codec.knots,
            fits.coefficients[i],
            float(library.durations[i]),
            float(library.release_phases[i]),
        )
        for i in range(len(library.durations))
    ]
    return codec.encode_batch(movements)[0].astype(np.float64)


def _example_actions(codec: SplineActionCodec, grid: float) -> np.ndarray:
    """(K, D) float64 actions of the ``grid`` joint-space examples fitted on the codec's knots
    (per process, and on disk: :mod:`baselines.rl.setup_cache`)."""
    from baselines.rl.setup_cache import cached_arrays

    key = (_codec_key(codec), float(grid))
    if key not in _EXAMPLE_ACTIONS:
        arguments = {"codec": codec.to_dict(), "grid": float(grid)}
        actions = cached_arrays(
            "library_box_examples",
            arguments,
            lambda: {"actions": _fit_example_actions(codec, grid)},
        )["actions"]
        actions.flags.writeable = False
        _EXAMPLE_ACTIONS[key] = actions
    return _EXAMPLE_ACTIONS[key]


def library_box(
    codec: SplineActionCodec,
    grid: float = DEFAULT_GRID,
    margin: float = DEFAULT_MARGIN,
    min_half_width: float = DEFAULT_MIN_HALF_WIDTH,
) -> ActionBox:
    """The region of ``codec``'s action box that the example throws span.

    The examples of ``throw_env.demos.make_library(grid, space="joint")`` are fitted on
    ``codec.knots`` (``synthesis.knots.fit_examples``) and encoded
    (``codec.encode_batch``); the box is :meth:`ActionBox.around` those actions: per entry
    [min, max] widened by ``margin`` times its width on each side and to at least
    ``min_half_width`` (normalized action units) around its centre, clipped to [-1, 1].

    The examples' actions are cached per process and on disk
    (:mod:`baselines.rl.setup_cache`, beside the example libraries), so only the first call
    for a codec fits them. A trained agent stores its box in its record instead of calling
    this again.

    Raises:
        ValueError: for a negative ``margin`` or ``min_half_width`` outside (0, 1], or if
            an example does not fit the codec's box.
    """
    if not isinstance(codec, SplineActionCodec):
        raise TypeError(f"codec must be a SplineActionCodec, got {type(codec).__name__}")
    if not (np.isfinite(margin) and margin >= 0):
        raise ValueError(f"margin must be a non-negative fraction, got {margin}")
    if not (np.isfinite(min_half_width) and 0 < min_half_width <= 1):
        raise ValueError(f"min_half_width must lie in (0, 1] (action units), got {min_half_width}")
    return ActionBox.around(_example_actions(codec, grid), margin, min_half_width)


class LibraryBox(TransformedEnv):
    """``BasketThrow-v0`` acting in a sub-box of its action box, by default the examples'.

    The action space is again ``Box(-1, 1, (D,), float32)``; :class:`BoxTransform` maps
    its actions onto the env's.

    Args:
        env: a ``BasketThrow-v0`` env (possibly wrapped).
        margin, min_half_width, grid: see :func:`library_box`; used when ``box`` is None.
        box: an explicit sub-box of the env's action space (a stored agent's).
    """

    def __init__(
        self,
        env: gym.Env,
        margin: float = DEFAULT_MARGIN,
        min_half_width: float = DEFAULT_MIN_HALF_WIDTH,
        grid: float = DEFAULT_GRID,
        box: ActionBox | None = None,
    ) -> None:
        gym.utils.RecordConstructorArgs.__init__(
            self, margin=margin, min_half_width=min_half_width, grid=grid, box=box
        )
        if box is None:
            box = library_box(env.unwrapped.codec, grid, margin, min_half_width)
        super().__init__(env, BoxTransform(box))
