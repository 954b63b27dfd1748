"""``BasketThrowVectorEnv``: N basket throws per step, simulated together on all cores."""

# ruff: noqa: E501  (the class docstring is the env's manual; its tables are wide)

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from throw_env.arm import JOINT_NAMES
from throw_env.codec import DEFAULT_KNOTS, DURATION_RANGE, RELEASE_PHASE_RANGE, SplineActionCodec
from throw_env.control import DEFAULT_WN
from throw_env.executor import BatchExecutor, default_threads
from throw_env.task import MAX_ERROR, Layout, get_layout, judge

__all__ = ["BasketThrowVectorEnv", "throw_infos"]

_INFO_FLOATS = ("error_m", "release_time", "tracking_rmse")
_INFO_FLAGS = ("is_success", "crossing_reached", "torque_saturated", "unstable")
_INFO_VECTORS = ("release_position", "release_velocity", "crossing_point", "basket")


def throw_infos(final_info: dict[str, Any]) -> list[dict[str, Any]]:
    """The step's ``info["final_info"]`` as one dict per sub-env, with the types of
    ``BasketThrowEnv.step``'s info (Python floats and bools, (3,) float64 arrays)."""
    n = len(final_info["error_m"])
    out: list[dict[str, Any]] = [{} for _ in range(n)]
    for key in (*_INFO_FLOATS, *_INFO_FLAGS, *_INFO_VECTORS):
        values = final_info[key]
        for i in range(n):
            if key in _INFO_VECTORS:
                out[i][key] = values[i].copy()
            else:
                out[i][key] = bool(values[i]) if key in _INFO_FLAGS else float(values[i])
    return out


class BasketThrowVectorEnv(gym.vector.VectorEnv):
    """N copies of ``BasketThrow-v0`` (or ``BasketThrowFloor-v0``) whose throws run together.

    ## Description
    Each sub-environment is a :class:`throw_env.env.BasketThrowEnv`: one whole throw per
    episode. ``step(actions)`` decodes the N actions with the same codec, executes the N
    throws at once (:class:`throw_env.executor.BatchExecutor`: MuJoCo steps them on every
    core, the controller's law vectorized across the throws) and judges them with the same
    judge, so sub-env i returns exactly what a single env seeded the same way returns, bit
    for bit. ``gym.make_vec("BasketThrow-v0", num_envs=N)`` (after ``import throw_env``)
    returns this class: it is the registered ``vector_entry_point``. Gymnasium refuses
    ``vector_kwargs`` for a vector entry point: pass none (the autoreset mode is already
    same-step); ``vectorization_mode="sync"`` or ``"async"`` gives Gymnasium's own vector
    envs of single envs instead.

    ## Autoreset: every step is N whole throws
    Episodes last one step, so after every step each sub-env is reset in the same step
    (``metadata["autoreset_mode"] == AutoresetMode.SAME_STEP``): the returned observations
    are the next baskets, and no step is spent on resets whatever the client assumes. As
    Gymnasium's vector envs do in that mode, ``info["final_obs"]`` holds the baskets thrown
    at and ``info["final_info"]`` the throws' info; the top-level ``info["basket"]`` is the
    new basket's rim centre. ``terminated`` is all True, ``truncated`` all False.

    ## Spaces
    ``single_action_space`` and ``single_observation_space`` are the single env's
    (``Box(-1, 1, (7 N_basis + 2,), float32)``, basket ``Box((2,), float32)`` in m);
    ``action_space`` and ``observation_space`` are their batches, (N, ...).

    ## Info
    Every key is an array over the sub-envs with a boolean mask ``_key`` (Gymnasium's
    vector convention); ``final_info`` holds the single env's keys:

    | Key                 | Shape, dtype     | Meaning                                                |
    |---------------------|------------------|--------------------------------------------------------|
    | basket              | (N, 3) float64   | the new episode's rim centre (m)                        |
    | final_obs           | (N,) object      | each sub-env's observation at the throw (the basket)   |
    | final_info          | dict             | error_m, is_success, release_position, release_velocity, release_time, crossing_point, crossing_reached, tracking_rmse, torque_saturated, unstable, basket (see ``BasketThrowEnv``) |

    ## Seeding and options
    ``reset(seed=s)`` seeds sub-env i with s + i (as ``SyncVectorEnv``); a list of N seeds
    (or ``None`` entries) seeds each; every later autoreset draws from the sub-env's own
    generator, so the baskets are those of N separate envs seeded the same way.
    ``options={"basket": (a, b)}`` places every basket there, ``{"basket": (N, 2) array}``
    one per sub-env, a sequence of N option dicts (or ``None``) one per sub-env;
    ``options["reset_mask"]`` ((N,) bool) resets only those sub-envs.

    ## Arguments
    Those of ``BasketThrowEnv`` (layout, knots, duration_range, release_phase_range, wn,
    max_error) and:

    | Argument   | Default | Meaning                                                   |
    |------------|---------|-----------------------------------------------------------|
    | num_envs   | 1       | N, the throws per step                                    |
    | n_threads  | None    | threads that simulate (None: ``default_threads(N)``)      |

    The vector env does not render (``render_mode`` must be None): use a single env for
    videos.

    ## Version History
    * v0: initial version.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "autoreset_mode": AutoresetMode.SAME_STEP,
        "render_modes": [],
    }

    def __init__(
        self,
        num_envs: int = 1,
        layout: str = "paper",
        knots: np.ndarray | None = None,
        duration_range: tuple[float, float] = DURATION_RANGE,
        release_phase_range: tuple[float, float] = RELEASE_PHASE_RANGE,
        wn: float = DEFAULT_WN,
        max_error: float = MAX_ERROR,
        render_mode: str | None = None,
        n_threads: int | None = None,
    ) -> None:
        if isinstance(num_envs, bool) or int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError(
                "the vector env does not render; make a single env "
                "(gym.make('BasketThrow-v0', render_mode=...)) for frames or videos"
            )
        if not (np.isfinite(max_error) and max_error > 0):
            raise ValueError(f"max_error must be a positive length (m), got {max_error}")
        self.num_envs = int(num_envs)
        self.task: Layout = get_layout(layout)
        """The :class:`throw_env.task.Layout` of every sub-env."""
        self.layout = self.task.name
        self.max_error = float(max_error)
        self.render_mode = None
        self.executor = BatchExecutor(
            wn=wn, n_threads=default_threads(self.num_envs) if n_threads is None else n_threads
        )
        """The batched executor (:class:`throw_env.executor.BatchExecutor`)."""
        model = self.executor.controller.model
        jids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES]
        self.codec = SplineActionCodec(
            DEFAULT_KNOTS if knots is None else knots,
            model.jnt_range[jids, 0],
            model.jnt_range[jids, 1],
            duration_range,
            release_phase_range,
        )
        """The action codec, the single env's (:class:`throw_env.codec.SplineActionCodec`)."""
        area = self.task.area
        self.single_action_space = self.codec.action_space
        self.single_observation_space = spaces.Box(
            np.array(area.low, np.float32), np.array(area.high, np.float32), (2,), np.float32
        )
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._baskets = np.tile(np.array(area.low, dtype=np.float64), (self.num_envs, 1))

    @property
    def knots(self) -> np.ndarray:
        """The codec's knot vector (read-only)."""
        return self.codec.knots

    @property
    def baskets(self) -> np.ndarray:
        """(N, 3) world positions of the baskets' rim centres (m)."""
        return self.task.goal_xyz(self._baskets)

    # ------------------------------------------------------------------- gym API
    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | Sequence[dict[str, Any] | None] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Place the baskets (each sub-env's random draw, or ``options``); see the class."""
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, int | np.integer):
            seeds = [int(seed) + i for i in range(n)]
            self._np_random, self._np_random_seed = seeding.np_random(int(seed))
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(
                    f"a list of seeds must have num_envs={n} entries, got {len(seeds)}"
                )
        per_env, mask = self._options(options)
        for i in np.flatnonzero(mask):
            if seeds[i] is not None:
                self._rngs[i] = seeding.np_random(seeds[i])[0]
            self._baskets[i] = self._basket(i, per_env[i])
        info = {"basket": np.where(mask[:, None], self.baskets, 0.0), "_basket": mask.copy()}
        return self._baskets.astype(np.float32), info

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Execute the N throws, judge them, and reset every sub-env (same step)."""
        actions = np.asarray(actions)
        if actions.shape != self.action_space.shape:
            raise ValueError(
                f"actions must have shape {self.action_space.shape}, got {actions.shape}"
            )
        movements = self.codec.decode_batch(actions)
        goals = self.baskets
        run = self.executor.execute(movements)
        outcome = judge(
            run.release_position, run.release_velocity, goals, run.unstable, self.max_error
        )
        n, every = self.num_envs, np.ones(self.num_envs, dtype=bool)
        values = {
            "error_m": outcome.error_m,
            "is_success": outcome.is_success,
            "release_position": run.release_position,
            "release_velocity": run.release_velocity,
            "release_time": run.release_time,
            "crossing_point": outcome.crossing_point,
            "crossing_reached": outcome.reached,
            "tracking_rmse": run.tracking_rmse,
            "torque_saturated": run.torque_saturated,
            "unstable": run.unstable,
            "basket": goals,
        }
        final_info: dict[str, Any] = {}
        for key, value in values.items():
            dtype = bool if key in _INFO_FLAGS else np.float64
            final_info[key] = np.array(value, dtype=dtype).reshape(n, *np.shape(value)[1:])
            final_info[f"_{key}"] = every.copy()
        final_obs = np.empty(n, dtype=object)
        thrown = self._baskets.astype(np.float32)
        for i in range(n):
            final_obs[i] = thrown[i]
            self._baskets[i] = self._basket(i, None)
        info = {
            "final_obs": final_obs,
            "_final_obs": every.copy(),
            "final_info": final_info,
            "_final_info": every.copy(),
            "basket": self.baskets,
            "_basket": every.copy(),
        }
        rewards = -np.asarray(outcome.error_m, dtype=np.float64)
        return self._baskets.astype(np.float32), rewards, every.copy(), ~every, info

    def close_extras(self, **kwargs: Any) -> None:
        """Stop the executor's threads."""
        self.executor.close()

    # ---------------------------------------------------------------- helpers
    def _rng(self, i: int) -> np.random.Generator:
        if self._rngs[i] is None:
            self._rngs[i] = seeding.np_random()[0]
        return self._rngs[i]

    def _options(self, options: Any) -> tuple[list[np.ndarray | None], np.ndarray]:
        """Each sub-env's requested basket (or None) and the reset mask."""
        n = self.num_envs
        mask = np.ones(n, dtype=bool)
        if options is None:
            return [None] * n, mask
        if not isinstance(options, dict):
            options = list(options)
            if len(options) != n:
                raise ValueError(f"per-env options must have num_envs={n} entries")
            baskets = [None if o is None else o.get("basket") for o in options]
            return [None if b is None else np.asarray(b, dtype=np.float64) for b in baskets], mask
        if options.get("reset_mask") is not None:
            mask = np.asarray(options["reset_mask"])
            if mask.shape != (n,) or mask.dtype != np.bool_ or not mask.any():
                raise ValueError(
                    f"options['reset_mask'] must be a bool array of shape ({n},) with a True"
                )
        basket = options.get("basket")
        if basket is None:
            return [None] * n, mask
        basket = np.asarray(basket, dtype=np.float64)
        if basket.shape == (n, 2):
            return list(basket), mask
        return [basket] * n, mask

    def _basket(self, i: int, basket: np.ndarray | None) -> np.ndarray:
        """Sub-env i's next basket: ``basket`` checked, or a draw from its generator."""
        area = self.task.area
        if basket is None:
            return area.sample(self._rng(i))
        if basket.shape != (2,) or not np.all(np.isfinite(basket)):
            raise ValueError(f"options['basket'] must be 2 finite numbers (m), got {basket!r}")
        if not area.contains(basket, tol=1e-6):
            raise ValueError(
                f"options['basket'] {basket.tolist()} lies outside the area "
                f"{list(area.low)} .. {list(area.high)} (m)"
            )
        return basket
