"""``BasketThrowGoalEnv``: ``BasketThrow-v0`` as a goal-conditioned env, for hindsight relabeling."""

# ruff: noqa: E501  (the class docstring is the env's manual; its tables are wide)

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from throw_env.env import BasketThrowEnv
from throw_env.task import goal_observation, judge

__all__ = ["GOAL_BOUND", "REWARD_TYPES", "BasketThrowGoalEnv", "goal_observation"]

REWARD_TYPES = ("dense", "sparse")
"""``"dense"``: -error (m), the reward of ``BasketThrow-v0``; ``"sparse"``: 0 on success, -1
otherwise (as in Gymnasium-Robotics' Fetch envs)."""
GOAL_BOUND = 1e7
"""Bound (m) of every coordinate of the goal spaces. A stable throw's joints stay below
``MAX_JOINT_SPEED`` (500 rad/s), so the hand (within 1.5 m of the shoulder) flies slower than
7 x 500 x 1.5 m/s and the ball's apex and crossing lie within about v^2 / g < 3e6 m of it."""
NO_THROW = np.zeros(3)
"""The achieved goal before a throw and of an unstable one (m): the judge's crossing point
of a throw without a flight (``throw_env.task.judge`` reports zeros)."""


class BasketThrowGoalEnv(BasketThrowEnv):
    """``BasketThrow-v0`` with goal-conditioned observations: the same throw, judged the same.

    ## Description
    The env of :class:`throw_env.env.BasketThrowEnv` (same arm, codec, controller and judge,
    one throw per episode) with Gymnasium-Robotics' goal interface, so that Stable-Baselines3's
    ``HerReplayBuffer`` can relabel throws: every executed throw is an exact example for the
    basket its ball actually passed through. Goals are world positions (m) of a basket's rim
    centre, so that a ball that leaves the throwing plane still achieves a goal exactly. The
    achieved goal is the judge's own crossing point (``info["crossing_point"]``), the crossing
    at the aimed basket's height that ``baselines.experiments.learning.relabel`` also uses;
    that one keeps (x', z) goals of the paper's layout and drops the throws that leave the
    plane, which the synthesizer's throws do not, but an agent's throws do.

    ## Action Space
    ``BasketThrow-v0``'s: ``Box(-1, 1, (7 N + 2,), float32)`` (B-spline coefficients, T, s_r).

    ## Observation Space
    ``Dict`` of float64 boxes (float64, so that ``compute_reward`` of the stored goals equals
    the step's reward exactly):

    | Key           | Shape | Meaning                                                         | Unit |
    |---------------|-------|-----------------------------------------------------------------|------|
    | observation   | (1,)  | always 0 (in [-1, 1]): nothing but the goal is observed (the arm starts at rest at its movement's first posture) | - |
    | achieved_goal | (3,)  | after the throw: the judge's crossing point, where the ball's centre comes down through the desired basket's rim plane; the apex of the flight if it never does; (0, 0, 0) at reset and for an unstable simulation | m |
    | desired_goal  | (3,)  | the basket's rim centre in the world (``layout.goal_xyz``): (x, 0, z) on the paper's layout | m |

    Both goals lie in ``Box(-GOAL_BOUND, GOAL_BOUND, (3,))`` (1e7 m, beyond any stable
    throw's reach); ``reset`` places the desired goal in the layout's area, relabeling
    anywhere a ball passed.

    ## Rewards
    ``compute_reward(achieved_goal, desired_goal, info)``, vectorised over leading axes (SB3
    calls it with batches and an array of infos). ``"dense"`` (default): ``-error``, the
    error that :func:`throw_env.task.judge` gives a ball at rest at the achieved goal for a
    basket at the desired goal: the horizontal distance if the achieved goal lies in or above
    the basket's rim plane (the ball drops through it), else the 3-D distance, clipped at
    ``max_error``. A throw's own achieved goal is its crossing of the basket's rim plane or,
    if it never comes down through it, its apex below it, so this is exactly the judge's
    error of the throw at the desired basket: the 3-D distance ``|achieved - desired|``. An
    unstable simulation scores ``-max_error`` for every goal (a goal-independent term read
    from ``info["unstable"]``: pass the infos, e.g. with ``HerReplayBuffer(copy_info_dict=True)``).
    ``"sparse"``: 0 when the judge calls it a success (an error below ``SUCCESS_RADIUS``,
    0.085 m, and a stable simulation), else -1. The step's reward is ``compute_reward`` of its
    own observation and info; in ``"dense"`` mode it equals ``BasketThrow-v0``'s reward for
    the same throw, bit for bit.

    Relabeling: the achieved goal is a basket the throw reaches exactly (error 0 there; for
    a ball that never reaches the desired height, the apex is the top of its descending
    branch). ``HerReplayBuffer``'s strategies ``future``, ``final`` and ``episode`` all pick
    the throw's own achieved goal in a one-step episode.

    ## Starting State, Episode End, Physics
    As ``BasketThrow-v0`` (``reset(options={"basket": (a, b)})`` in the layout's coordinates);
    ``info`` holds the same entries.

    ## Arguments
    ``gym.make("BasketThrowGoal-v0", **kwargs)``: ``BasketThrow-v0``'s arguments (``layout``,
    ``knots``, ...) and ``reward_type`` (``"dense"`` or ``"sparse"``).

    ## Version History
    * v0: initial version.
    """

    def __init__(self, *args: Any, reward_type: str = "dense", **kwargs: Any) -> None:
        if reward_type not in REWARD_TYPES:
            raise ValueError(f"reward_type must be one of {REWARD_TYPES}, got {reward_type!r}")
        super().__init__(*args, **kwargs)
        EzPickle.__init__(self, *args, reward_type=reward_type, **kwargs)
        self.reward_type = reward_type
        goals = spaces.Box(-GOAL_BOUND, GOAL_BOUND, (3,), np.float64)
        self.observation_space = spaces.Dict(
            {
                "observation": spaces.Box(-1.0, 1.0, (1,), np.float64),
                "achieved_goal": goals,
                "desired_goal": goals,
            }
        )

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """``BasketThrow-v0``'s reset; the observation is :func:`goal_observation`'s."""
        _, info = super().reset(seed=seed, options=options)
        return self._goal_obs(NO_THROW), info

    def step(
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Execute the throw; the reward is :meth:`compute_reward` of its achieved goal."""
        _, _, terminated, truncated, info = super().step(action)
        obs = self._goal_obs(info["crossing_point"])  # zeros if unstable: NO_THROW
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        return obs, reward, terminated, truncated, info

    def _goal_obs(self, achieved: np.ndarray) -> dict[str, np.ndarray]:
        return {
            "observation": np.zeros(1),
            "achieved_goal": np.array(achieved, dtype=np.float64),
            "desired_goal": self.basket_position,
        }

    def compute_reward(
        self,
        achieved_goal: np.ndarray,
        desired_goal: np.ndarray,
        info: Mapping[str, Any] | Sequence[Mapping[str, Any]] | np.ndarray | None = None,
    ) -> np.ndarray:
        """Rewards (...,) of throws that achieved ``achieved_goal`` (..., 3) (m) for baskets at
        ``desired_goal`` (..., 3) (m); see Rewards. ``info``: one info dict, an array or list
        of them (one per leading entry), or None; its ``"unstable"`` entries score
        ``-max_error`` (dense) or -1 (sparse), missing entries count as stable."""
        achieved = np.asarray(achieved_goal, dtype=np.float64)
        desired = np.asarray(desired_goal, dtype=np.float64)
        if achieved.shape[-1:] != (3,) or desired.shape[-1:] != (3,):
            raise ValueError(
                f"goals must have shape (..., 3) (m), got {achieved.shape} and {desired.shape}"
            )
        # the judge of a ball at rest at the achieved goal: see Rewards
        unstable = _unstable(info, np.broadcast_shapes(achieved.shape[:-1], desired.shape[:-1]))
        outcome = judge(achieved, np.zeros_like(achieved), desired, unstable, self.max_error)
        if self.reward_type == "sparse":
            return -(~outcome.is_success).astype(np.float64)
        return -outcome.error_m


def _unstable(info: Any, shape: tuple[int, ...]) -> np.ndarray:
    """(shape) bools: the ``"unstable"`` entries of one info dict or an array of them."""
    if info is None:
        return np.zeros(shape, dtype=bool)
    if isinstance(info, Mapping):
        return np.full(shape, bool(info.get("unstable", False)))
    flags = np.array([bool(one.get("unstable", False)) for one in np.ravel(info)])
    if flags.size != int(np.prod(shape)):
        raise ValueError(f"info holds {flags.size} dicts for {int(np.prod(shape))} goals")
    return flags.reshape(shape)
