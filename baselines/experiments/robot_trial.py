"""Policies judged on a robot: the comparison's baskets thrown by several robot instances.

A :class:`RobotTrial` splits the comparison's baskets among instances of one robot model
(basket i to instance ``instances[i % n]``), so every instance throws at baskets spread over
the whole area. On each instance a policy acts on the baskets *as that robot perceives them*
(:func:`~baselines.experiments.learning.perceived`: the perception noise drawn from the
trial's seed and the instance), its actions are decoded by its codec and executed by that
instance (:func:`throw_env.batch.evaluate_movements`), and each throw is judged at the *true*
basket: what ``gym.make("BasketThrow-v0", robot=..., robot_seed=...)`` does, throw by throw.
A policy may depend on the instance (a synthesizer fitted on examples coached on it, a
learning run made on it): :meth:`RobotTrial.evaluate` asks for it instance by instance.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from baselines.experiments.learning import perceived
from baselines.synthesizers import PAPER_LWR
from throw_env.batch import BatchResult, evaluate_movements
from throw_env.codec import DEFAULT_KNOTS, SplineActionCodec
from throw_env.robot import get_robot
from throw_env.task import PAPER_AREA, SUCCESS_RADIUS

__all__ = [
    "FLOOR_REPEATS",
    "RobotTrial",
    "TrialResult",
    "coached_library",
    "instance_means",
    "policy_actions",
    "robot_noise_floor",
]


def policy_actions(
    policy: object, codec: SplineActionCodec, observations: np.ndarray, chunk: int = 1024
) -> np.ndarray:
    """The deterministic actions (Q, codec.size) of ``policy`` (SB3's ``predict``) for
    observations (Q, 2) (m), ``chunk`` at a time."""
    obs = np.asarray(observations, dtype=np.float32)
    return np.concatenate(
        [
            np.asarray(policy.predict(obs[s : s + chunk], deterministic=True)[0]).reshape(
                -1, codec.size
            )
            for s in range(0, len(obs), chunk)
        ]
    )


@dataclass(frozen=True)
class TrialResult:
    """A policy's throws in a trial (SI units).

    Attributes:
        error_m: (Q,) miss at each basket (m), in the baskets' order.
        is_success: (Q,) success of each throw.
        instance_mean_m: (n,) mean miss of each instance's throws (m), in the trial's order.
    """

    error_m: np.ndarray
    is_success: np.ndarray
    instance_mean_m: np.ndarray


@dataclass(frozen=True)
class RobotTrial:
    """Instances ``instances`` of robot ``robot`` share the baskets; ``seed`` seeds their
    perception and their throws' random effects."""

    robot: str = "realistic"
    instances: tuple[int, ...] = (0, 1, 2, 3, 4)
    seed: int = 0

    def __post_init__(self) -> None:
        get_robot(self.robot)  # a known preset
        if not self.instances or len(set(self.instances)) != len(self.instances):
            raise ValueError(f"instances must be distinct robot seeds, got {self.instances}")

    def shares(self, n_goals: int) -> list[tuple[int, np.ndarray]]:
        """(robot seed, indices of its baskets) for each instance, of ``n_goals`` baskets."""
        n = len(self.instances)
        return [(inst, np.arange(k, n_goals, n)) for k, inst in enumerate(self.instances)]

    def perceived(self, instance: int, goals: np.ndarray) -> np.ndarray:
        """Baskets (Q, 2) (m) as robot ``instance`` perceives them in this trial."""
        robot = get_robot(self.robot).instance(instance)
        return perceived(robot, goals, np.random.default_rng([self.seed, instance, 0]))

    def throw(
        self,
        instance: int,
        goals: np.ndarray,
        coefficients: np.ndarray,
        durations: np.ndarray,
        release_phases: np.ndarray,
        knots: np.ndarray,
        n_threads: int = 2,
    ) -> BatchResult:
        """Joint-space movements executed by robot ``instance``, judged at ``goals`` (Q, 2)."""
        return evaluate_movements(
            goals, coefficients, durations, release_phases, knots, n_threads=n_threads,
            robot=self.robot, robot_seed=instance, seed=self.seed * 7919 + instance + 1,
        )  # fmt: skip

    def evaluate(
        self,
        policy_for: Callable[[int], tuple[object, SplineActionCodec]],
        goals: np.ndarray,
        n_threads: int = 2,
    ) -> TrialResult:
        """The throws of the policy ``policy_for(instance)`` returns, with the codec of its
        actions, at ``goals`` (Q, 2) (m)."""
        goals = np.asarray(goals, dtype=np.float64)
        errors, success = np.zeros(len(goals)), np.zeros(len(goals), dtype=bool)
        means = []
        for instance, index in self.shares(len(goals)):
            policy, codec = policy_for(instance)
            actions = policy_actions(policy, codec, self.perceived(instance, goals[index]))
            batch = codec.decode_batch(actions)
            result = self.throw(instance, goals[index], batch.coefficients, batch.durations,
                                batch.release_phases, batch.knots, n_threads)  # fmt: skip
            errors[index], success[index] = result.error_m, result.is_success
            means.append(float(result.error_m.mean()))
        return TrialResult(errors, success, np.array(means))

    def describe(self, goals_desc: str) -> str:
        """The trial in words, for the report."""
        return (
            f"{goals_desc}, thrown by robot `{self.robot}` instances "
            f"{', '.join(map(str, self.instances))} (basket i by instance i mod "
            f"{len(self.instances)}), each basket perceived with the robot's noise and judged "
            f"at the true basket (seed {self.seed})"
        )


def instance_means(values: Sequence[float]) -> str:
    """``mean [low, high]`` (cm) over instances' mean errors (m), Student's 95 %."""
    from baselines.experiments.robot import mean_ci95

    mean, low, high = mean_ci95([100 * v for v in values])
    return f"{mean:.2f} [{low:.2f}, {high:.2f}] cm"


@functools.cache
def coached_library(robot: str, instance: int, grid: float, n_threads: int = 2) -> tuple[Any, int]:
    """The joint-space examples of the paper's ``grid`` (m) coached on instance ``instance``
    of ``robot`` (:func:`throw_env.demos.coaching.coach_library` on the env's knots, seeded
    by the instance) and the throws that took; made once per process."""
    from throw_env.demos import make_library
    from throw_env.demos.coaching import coach_library

    library, report = coach_library(
        make_library(grid, space="joint"), DEFAULT_KNOTS, robot, robot_seed=instance,
        seed=instance, n_threads=n_threads,
    )  # fmt: skip
    return library, report.total_throws


FLOOR_REPEATS = 4
"""Executions of each command that measure :func:`robot_noise_floor`."""


def robot_noise_floor(
    robot: RobotTrial, goals: np.ndarray, grid: float, n_threads: int = 2
) -> TrialResult:
    """The noise floor (:func:`baselines.experiments.robot.noise_floor`,
    :data:`FLOOR_REPEATS` repeats) of each instance of ``robot`` at its share of ``goals``
    (Q, 2) (m), for the commands of LWR (paper) fitted on the examples of the paper's
    ``grid`` (m) coached on it: no method that throws as they do beats it there
    (``docs/robot.md``)."""
    from baselines.experiments.robot import noise_floor

    floor = np.zeros(len(goals))
    means = []
    for instance, index in robot.shares(len(goals)):
        library, _ = coached_library(robot.robot, instance, grid, n_threads)
        knots = DEFAULT_KNOTS
        batch = PAPER_LWR.fitted(True, knots, library).synthesize_batch(goals[index])
        floor[index] = noise_floor(
            batch.coefficients, batch.durations, batch.release_phases, knots, goals[index],
            robot.robot, instance, repeats=FLOOR_REPEATS, seed=robot.seed + instance,
            n_threads=n_threads, bounds=(np.asarray(PAPER_AREA.low), np.asarray(PAPER_AREA.high)),
        )  # fmt: skip
        means.append(float(floor[index].mean()))
    return TrialResult(floor, floor < SUCCESS_RADIUS, np.array(means))
