"""Wrappers of ``BasketThrow-v0`` for SB3 agents, and the vectorized env they train on.

- :func:`library_box`: the sub-box of the action space that the example throws span
  (an :class:`~throw_env.codec.ActionBox`), prior knowledge taken from the examples;
- :class:`LibraryBox`: an ``ActionWrapper`` whose actions in [-1, 1] map through such a
  box onto the env's own action (RL Zoo can name it in ``env_wrapper``);
- :class:`FixedBaskets`: reset cycles through a fixed list of baskets (evaluation);
- :func:`make_env`: the training VecEnv, seeded: the native vector env with the box
  mapping applied to the action batch (default), or SB3's ``make_vec_env`` with these
  wrappers (:mod:`baselines.rl.vecenv`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

import throw_env  # noqa: F401  (registers BasketThrow-v0)
from throw_env.codec import ActionBox, SplineActionCodec

if TYPE_CHECKING:
    from stable_baselines3.common.vec_env import VecEnv

    from baselines.rl.residual import ResidualSpec

__all__ = [
    "DEFAULT_GRID",
    "DEFAULT_MARGIN",
    "DEFAULT_MIN_HALF_WIDTH",
    "ENV_ID",
    "GOAL_ENV_ID",
    "VEC_ENVS",
    "FixedBaskets",
    "LibraryBox",
    "library_box",
    "make_env",
]

ENV_ID = "BasketThrow-v0"
GOAL_ENV_ID = "BasketThrowGoal-v0"
"""The goal-conditioned variant (:mod:`throw_env.goal_env`, Dict observations, for HER)."""
VECTOR_ENV_IDS = (ENV_ID,)
"""The envs with a native vector env (``vec_env="vector"``); the others train on SB3's."""
DEFAULT_MARGIN = 0.1
"""Relative margin of :func:`library_box`: the box is widened by this fraction of the
examples' range on each side."""
DEFAULT_MIN_HALF_WIDTH = 0.002
"""Absolute margin of :func:`library_box` in the env's normalized action units (0.1 % of a
joint's range): coefficients that are equal in every example can still move a little."""
VEC_ENVS = ("vector", "subproc", "dummy")
"""The kinds of training VecEnv (:func:`make_env`): the native vector env (default), SB3's
``SubprocVecEnv`` (one process per sub-env) and ``DummyVecEnv`` (one throw at a time)."""
DEFAULT_GRID = 0.5
"""Grid spacing (m) of the joint-space example library the box is taken from (45 examples)."""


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


class LibraryBox(gym.ActionWrapper):
    """Narrow ``BasketThrow-v0``'s action box to a sub-box, by default the examples' one.

    The wrapped env's action space is again ``Box(-1, 1, (D,), float32)``; an action a maps
    onto the env's action ``box.low + (a + 1) / 2 (box.high - box.low)``
    (:meth:`ActionBox.to_env`). With the examples' box (:func:`library_box`) this is prior
    knowledge from the examples; say so wherever an agent trained with it is reported.

    Args:
        env: a ``BasketThrow-v0`` env (possibly wrapped).
        margin, min_half_width, grid: see :func:`library_box`; used when ``box`` is None.
        box: an explicit sub-box of the env's action space (a stored agent's).

    Attributes:
        box: the :class:`~throw_env.codec.ActionBox` actions map through.
    """

    def __init__(
        self,
        env: gym.Env,
        margin: float = DEFAULT_MARGIN,
        min_half_width: float = DEFAULT_MIN_HALF_WIDTH,
        grid: float = DEFAULT_GRID,
        box: ActionBox | None = None,
    ) -> None:
        super().__init__(env)
        if box is None:
            box = library_box(env.unwrapped.codec, grid, margin, min_half_width)
        if not isinstance(box, ActionBox):
            raise TypeError(f"box must be an ActionBox, got {type(box).__name__}")
        if box.low.shape != env.action_space.shape:
            raise ValueError(
                f"the box has {box.low.size} entries, the env's action {env.action_space.shape}"
            )
        self.box = box
        self.action_space = gym.spaces.Box(-1.0, 1.0, env.action_space.shape, np.float32)

    def action(self, action: np.ndarray) -> np.ndarray:
        """The env's action (float32, (D,)) for an action of the narrowed box."""
        return self.box.to_env(action)


class FixedBaskets(gym.Wrapper):
    """Reset cycles through a fixed list of baskets (K, 2) (m) (for evaluation).

    Any K consecutive episodes cover every basket once, so an ``EvalCallback`` with
    ``n_eval_episodes=K`` on one env always judges the same set of baskets.
    """

    def __init__(self, env: gym.Env, baskets: np.ndarray) -> None:
        super().__init__(env)
        self.baskets = np.asarray(baskets, dtype=np.float64)
        if self.baskets.ndim != 2 or self.baskets.shape[1] != 2 or len(self.baskets) == 0:
            raise ValueError(f"baskets must have shape (K, 2) (m), got {self.baskets.shape}")
        self._next = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset with the next basket of the list (cyclic)."""
        basket = self.baskets[self._next % len(self.baskets)]
        self._next += 1
        return self.env.reset(seed=seed, options={**(options or {}), "basket": basket})


def make_env(
    n_envs: int = 2,
    seed: int = 0,
    *,
    box: ActionBox | None = None,
    vec_env: str = "vector",
    baskets: np.ndarray | None = None,
    monitor_dir: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
    n_threads: int | None = None,
    residual: ResidualSpec | None = None,
    env_id: str = ENV_ID,
) -> VecEnv:
    """A SB3 ``VecEnv`` of ``n_envs`` copies of ``env_id`` (``BasketThrow-v0``), env i seeded
    ``seed + i``.

    The kinds (:data:`VEC_ENVS`) give the same observations, rewards
    and dones for the same seed, and their sub-envs receive the same actions:

    - ``"vector"`` (default): the native vector env (``throw_env.sb3_vec``), every step N
      throws at once on ``n_threads`` threads, actions mapped through ``box`` as a batch
      (:class:`~baselines.rl.vecenv.VecActionBox`), ``VecMonitor`` logging
      ``monitor_dir/monitor.csv``;
    - ``"subproc"``: SB3's ``SubprocVecEnv``, one process per env (needs an
      ``if __name__ == "__main__":`` guard in scripts); ``"dummy"``: ``DummyVecEnv``, one
      throw at a time in this process; each env wrapped in :class:`LibraryBox` and
      ``Monitor`` (``monitor_dir/<i>.monitor.csv``).

    Args:
        n_envs: number of envs (throws per step).
        seed: base seed of the envs' basket draws.
        box: act inside this sub-box; None: the env's own box.
        vec_env: ``"vector"``, ``"subproc"`` or ``"dummy"``.
        baskets: a fixed list (K, 2) of baskets (m) to cycle through (:class:`FixedBaskets`;
            ``"subproc"`` and ``"dummy"`` only).
        monitor_dir: where the Monitor logs go (None: not written); every log row holds
            the throw's ``is_success`` and ``error_m``.
        env_kwargs: keyword arguments of ``BasketThrowEnv`` (``render_mode`` defaults to
            None: SB3's ``make_vec_env`` would otherwise render every throw).
        n_threads: the vector env's simulating threads (None:
            :func:`baselines.rl.vecenv.env_threads`).
        residual: act as a bounded correction of LWR's action instead
            (:mod:`baselines.rl.residual`: ``VecResidual`` on the vector env,
            ``ResidualLWR`` on single envs); not with ``box``.
        env_id: ``"BasketThrow-v0"`` or :data:`GOAL_ENV_ID` (its Dict observations have no
            native vector env: ``"subproc"`` or ``"dummy"`` only).
    """
    from baselines.rl.vecenv import sb3_vec_env, vector_vec_env

    if residual is not None and box is not None:
        raise ValueError("a residual agent acts on LWR's action, not in a box: pass one of them")

    if int(n_envs) < 1:
        raise ValueError(f"n_envs must be a positive integer, got {n_envs}")
    if vec_env not in VEC_ENVS:
        raise ValueError(f"vec_env must be one of {VEC_ENVS}, got {vec_env!r}")
    kwargs = {"render_mode": None, **(env_kwargs or {})}
    if vec_env == "vector":
        if baskets is not None:
            raise ValueError("fixed baskets need single envs: vec_env='dummy' or 'subproc'")
        if env_id not in VECTOR_ENV_IDS:
            raise ValueError(
                f"{env_id} has no native vector env (only {VECTOR_ENV_IDS}): use "
                f"vec_env='dummy' or 'subproc'"
            )
        return vector_vec_env(
            env_id, int(n_envs), int(seed), box, monitor_dir, kwargs, n_threads, residual
        )
    fixed = None if baskets is None else np.asarray(baskets, dtype=float)

    def wrap(env: gym.Env) -> gym.Env:
        if fixed is not None:
            env = FixedBaskets(env, fixed)
        if box is not None:
            env = LibraryBox(env, box=box)
        if residual is not None:
            from baselines.rl.residual import ResidualLWR

            env = ResidualLWR(env, spec=residual)
        return env

    return sb3_vec_env(
        env_id, int(n_envs), int(seed), vec_env == "subproc", wrap, monitor_dir, kwargs
    )
