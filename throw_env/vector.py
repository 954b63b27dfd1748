"""``BasketThrowVectorEnv``: N basket throws per step, simulated together on all cores."""

# ruff: noqa: E501  (the class docstring is the env's manual; its tables are wide)

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.utils import EzPickle, seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from throw_env.codec import DURATION_RANGE, RELEASE_PHASE_RANGE
from throw_env.control import DEFAULT_WN
from throw_env.core import ThrowCore, check_options, check_seed, throw_infos
from throw_env.robot import RobotInstance, RobotModel
from throw_env.task import MAX_ERROR

__all__ = ["BasketThrowVectorEnv", "autoreset_mode_of", "throw_infos"]

RESET_OPTIONS = ("basket", "reset_mask")
"""The keys of ``reset``'s options dict."""
_EPISODE = (
    "_baskets",
    "_observed",
    "_rngs",
    "_robots",
    "_pending",
    "_np_random",
    "_np_random_seed",
    "spec",
)
"""What a pickle keeps besides the constructor's arguments: the baskets (true and
perceived), the generators and the sub-envs waiting for their (next-step) reset."""


class BasketThrowVectorEnv(ThrowCore, gym.vector.VectorEnv, EzPickle):
    """N copies of ``BasketThrow-v0`` (or ``BasketThrowFloor-v0``) whose throws run together.

    ## Description
    Each sub-environment is a :class:`throw_env.env.BasketThrowEnv`: one whole throw per
    episode. ``step(actions)`` decodes the N actions with the same codec, executes the N
    throws at once (:class:`throw_env.executor.BatchExecutor`: MuJoCo steps them on every
    core, the controller's law vectorized across the throws) and judges them with the same
    judge, so sub-env i returns exactly what a single env seeded the same way returns, bit
    for bit. ``gym.make_vec("BasketThrow-v0", num_envs=N)`` (after ``import throw_env``)
    returns this class: it is the registered ``vector_entry_point``. Gymnasium refuses
    ``vector_kwargs`` for a vector entry point: pass the autoreset mode as a keyword,
    ``gym.make_vec(env_id, num_envs=N, autoreset_mode=AutoresetMode.NEXT_STEP)``;
    ``vectorization_mode="sync"`` or ``"async"`` gives Gymnasium's own vector envs of
    single envs instead.

    ## Autoreset: every step is N whole throws (the default)
    Episodes last one step, so after every step each sub-env is reset in the same step
    (``metadata["autoreset_mode"] == AutoresetMode.SAME_STEP``): the returned observations
    are the next baskets, and no step is spent on resets whatever the client assumes. As
    Gymnasium's vector envs do in that mode, ``info["final_obs"]`` holds the baskets thrown
    at and ``info["final_info"]`` the throws' info; the top-level ``info["basket"]`` is the
    new basket's rim centre. ``terminated`` is all True, ``truncated`` all False.

    The other modes are opt-in (``autoreset_mode=``), for clients that require them
    (Gymnasium's vector observation wrappers: ``NormalizeObservation``,
    ``FlattenObservation``, ``TransformObservation``, ...); each step then returns what
    ``SyncVectorEnv`` of single envs returns in that mode, bit for bit:

    * ``NEXT_STEP``: a step throws and returns the baskets thrown at, the throws' info at
      the top level (the single env's keys); the next step resets the sub-envs that threw
      (their actions are ignored; reward 0, ``terminated`` False, info ``basket``): half
      of the steps throw.
    * ``DISABLED``: a step throws, as in ``NEXT_STEP``; the client resets, e.g.
      ``reset(options={"reset_mask": terminated})``, before stepping a sub-env again
      (``gymnasium.error.ResetNeeded`` otherwise).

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
    one per sub-env, a sequence of N option dicts (or ``None``) one per sub-env (each as a
    single env's); ``options["reset_mask"]`` ((N,) bool) resets only those sub-envs. A
    basket is checked as the single env checks it (the same errors; one up to 1e-6 m
    outside the area is moved onto its edge), and so is a seed.

    ## Arguments
    Those of ``BasketThrowEnv`` (layout, knots, duration_range, release_phase_range, wn,
    max_error) and:

    | Argument   | Default | Meaning                                                   |
    |------------|---------|-----------------------------------------------------------|
    | num_envs   | 1       | N, the throws per step                                    |
    | n_threads  | None    | threads that simulate (None: ``default_threads(N)``)      |
    | robot, robot_seed | ``"ideal"``, 0 | who throws, as ``BasketThrowEnv``'s; sub-env i's random effects come from its own generator |
    | domain_randomization | False | as ``BasketThrowEnv``'s: each sub-env draws its robot at each of its resets from its own generator |
    | autoreset_mode | SAME_STEP | an ``AutoresetMode`` (or its value): see Autoreset    |

    The env pickles (its arguments, baskets and generators: a copy steps as the original).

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
        robot: str | RobotModel = "ideal",
        robot_seed: int = 0,
        domain_randomization: bool = False,
        autoreset_mode: AutoresetMode | str = AutoresetMode.SAME_STEP,
    ) -> None:
        if isinstance(num_envs, bool) or int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        mode = autoreset_mode_of(autoreset_mode)
        if render_mode is not None:
            raise ValueError(
                "the vector env does not render; make a single env "
                "(gym.make('BasketThrow-v0', render_mode=...)) for frames or videos"
            )
        self.num_envs = int(num_envs)
        world = dict(
            layout=layout,
            knots=knots,
            duration_range=duration_range,
            release_phase_range=release_phase_range,
            wn=wn,
            max_error=max_error,
            n_threads=n_threads,
            robot=robot,
            robot_seed=robot_seed,
            domain_randomization=domain_randomization,
        )
        ThrowCore.__init__(self, **world, n_throws=self.num_envs)
        EzPickle.__init__(self, num_envs=num_envs, **world, autoreset_mode=mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.render_mode = None
        self.single_action_space = self.codec.action_space
        self.single_observation_space = self.basket_space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._baskets = np.tile(np.array(self.task.area.low, dtype=np.float64), (self.num_envs, 1))
        self._observed = self._baskets
        self._robots: list[RobotInstance | None] = [None] * self.num_envs
        """Each sub-env's episode robot (domain randomization; None: the core's own)."""
        self._pending = np.zeros(self.num_envs, dtype=bool)
        """The sub-envs whose last step threw (next-step and disabled autoreset)."""

    @property
    def autoreset_mode(self) -> AutoresetMode:
        """How the sub-envs are reset after their throw (``metadata["autoreset_mode"]``)."""
        return self.metadata["autoreset_mode"]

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
        seeds = self._seeds(seed)
        per_env, mask = self._options(options)
        for i in np.flatnonzero(mask):
            if seeds[i] is not None:
                self._rngs[i] = seeding.np_random(seeds[i])[0]
            self._baskets[i] = self._draw(i) if per_env[i] is None else per_env[i]
        self._begin(np.flatnonzero(mask))
        self._pending[mask] = False
        info = {"basket": np.where(mask[:, None], self.baskets, 0.0), "_basket": mask.copy()}
        return self.observe(self._observed), info

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Execute the N throws, judge them, and reset every sub-env (same step); in the
        other autoreset modes see the class."""
        actions = np.asarray(actions)
        if actions.shape != self.action_space.shape:
            raise ValueError(
                f"actions must have shape {self.action_space.shape}, got {actions.shape}"
            )
        if self.autoreset_mode is not AutoresetMode.SAME_STEP:
            return self._step_then_reset(actions)
        rngs = [self._rng(i) for i in range(self.num_envs)]
        values = self.throw(
            self.codec.decode_batch(actions), self._baskets, rngs, self._observed, self._robots
        )
        n, every = self.num_envs, np.ones(self.num_envs, dtype=bool)
        final_info: dict[str, Any] = {}
        for key, value in values.items():
            final_info[key] = value
            final_info[f"_{key}"] = every.copy()
        final_obs = np.empty(n, dtype=object)
        thrown = self.observe(self._observed)
        for i in range(n):
            final_obs[i] = thrown[i]
            self._baskets[i] = self._draw(i)
        self._begin(range(n))
        info = {
            "final_obs": final_obs,
            "_final_obs": every.copy(),
            "final_info": final_info,
            "_final_info": every.copy(),
            "basket": self.baskets,
            "_basket": every.copy(),
        }
        return self.observe(self._observed), -values["error_m"], every.copy(), ~every, info

    def close_extras(self, **kwargs: Any) -> None:
        """Stop the executor's threads."""
        self.stop()

    # --------------------------------------------------------------- pickling
    def __getstate__(self) -> dict[str, Any]:
        """EzPickle's state (the constructor's arguments) and the episodes': the baskets,
        the generators and the pending resets, so that a copy steps as the original."""
        return {**EzPickle.__getstate__(self), **{key: getattr(self, key) for key in _EPISODE}}

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Rebuild the env from its arguments (EzPickle), then restore the episodes."""
        EzPickle.__setstate__(self, state)
        for key in _EPISODE:
            setattr(self, key, state[key])

    # ---------------------------------------------------------------- helpers
    def _step_then_reset(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """A step in ``NEXT_STEP`` or ``DISABLED`` mode: the sub-envs that threw last step
        are reset (``NEXT_STEP``; ``DISABLED`` refuses), the others throw."""
        pending, n = self._pending.copy(), self.num_envs
        if pending.any() and self.autoreset_mode is AutoresetMode.DISABLED:
            raise ResetNeeded(
                f"sub-envs {np.flatnonzero(pending).tolist()} have thrown: with "
                f"autoreset_mode DISABLED reset them first, "
                f"reset(options={{'reset_mask': terminated}})"
            )
        thrown = ~pending
        rewards, info = np.zeros(n), {}
        if thrown.any():
            rngs = [self._rng(i) for i in np.flatnonzero(thrown)]
            movements = self.codec.decode_batch(actions[thrown])
            robots = [self._robots[i] for i in np.flatnonzero(thrown)]
            values = self.throw(
                movements, self._baskets[thrown], rngs, self._observed[thrown], robots
            )
            rewards[thrown] = -values["error_m"]
            for key, value in values.items():
                info[key] = np.zeros((n, *value.shape[1:]), dtype=value.dtype)
                info[key][thrown] = value
                info[f"_{key}"] = thrown.copy()
        if pending.any():
            for i in np.flatnonzero(pending):
                self._baskets[i] = self._draw(i)
            self._begin(np.flatnonzero(pending))
            info.setdefault("basket", np.zeros((n, 3)))[pending] = self.baskets[pending]
            info["_basket"] = info.get("_basket", pending) | pending
        self._pending = thrown.copy()
        obs = self.observe(self._observed)
        return obs, rewards, thrown.copy(), np.zeros(n, dtype=bool), info

    def _rng(self, i: int) -> np.random.Generator:
        """Sub-env i's own generator (seeded at random if it has none yet)."""
        if self._rngs[i] is None:
            self._rngs[i] = seeding.np_random()[0]
        return self._rngs[i]

    def _draw(self, i: int) -> np.ndarray:
        """Sub-env i's next basket (m), drawn from its own generator."""
        return self.task.area.sample(self._rng(i))

    def _begin(self, envs: Sequence[int]) -> None:
        """The new episodes of sub-envs ``envs``, their baskets placed: the baskets as the
        robot perceives them (the ideal robot: the baskets), then each episode's robot
        (domain randomization), drawn from each sub-env's own generator as a single env's."""
        if self.robot is None or self.robot.model.perception_noise == 0:
            self._observed = self._baskets
        else:
            if self._observed is self._baskets:
                self._observed = self._baskets.copy()
            for i in envs:
                self._observed[i] = self.perceive(self._baskets[i], self._rng(i))
        for i in envs:
            self._robots[i] = self.episode_robot(self._rng(i))

    def _seeds(self, seed: Any) -> list[int | None]:
        """Each sub-env's seed: s + i for an integer s (which also seeds ``np_random``), the
        entries of a list, or None."""
        n = self.num_envs
        if isinstance(seed, list | tuple | np.ndarray):
            if len(seed) != n:
                raise ValueError(f"a list of seeds must have num_envs={n} entries, got {len(seed)}")
            return [check_seed(s) for s in seed]
        first = check_seed(seed)
        super().reset(seed=first)
        return [None] * n if first is None else [first + i for i in range(n)]

    def _options(self, options: Any) -> tuple[list[np.ndarray | None], np.ndarray]:
        """Each sub-env's requested basket (or None: draw one) and the reset mask."""
        n = self.num_envs
        mask = np.ones(n, dtype=bool)
        if isinstance(options, list | tuple):
            if len(options) != n:
                raise ValueError(f"per-env options must have num_envs={n} entries")
            return [self.basket_option(one) for one in options], mask
        options = check_options(options, RESET_OPTIONS, f"a dict, a sequence of {n} dicts or None")
        if options.get("reset_mask") is not None:
            mask = np.asarray(options["reset_mask"])
            if mask.shape != (n,) or mask.dtype != np.bool_ or not mask.any():
                raise ValueError(
                    f"options['reset_mask'] must be a bool array of shape ({n},) with a True"
                )
        if options.get("basket") is None:
            return [None] * n, mask
        baskets = self.check_basket(options["basket"], (2,), (n, 2))
        return list(np.broadcast_to(baskets, (n, 2))), mask


def autoreset_mode_of(value: Any) -> AutoresetMode:
    """``value`` (an ``AutoresetMode`` or its value, e.g. ``"NextStep"``) as an
    ``AutoresetMode``.

    Raises:
        ValueError: naming the accepted modes.
    """
    try:
        return AutoresetMode(value)
    except ValueError:
        accepted = ", ".join(f"{m.name} ({m.value!r})" for m in AutoresetMode)
        raise ValueError(f"autoreset_mode must be one of {accepted}, got {value!r}") from None
