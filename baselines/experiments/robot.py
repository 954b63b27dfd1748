"""The paper's robot line on a robot model, its noise floor, and the calibration of the
``"realistic"`` preset (``docs/robot.md``).

- :func:`robot_errors` / :func:`robot_line_errors`: the paper's robot experiment (5
  joint-space examples along a line, tested every 2.5 cm from 1.4 to 2.1 m) on one robot
  instance: the examples coached on that robot (or as designed), LWR (paper) fitted on them,
  each test throw synthesized for the basket as the robot perceives it and judged at the
  true basket. The synthesizer is trained as :data:`TRAININGS` names: on the examples'
  *desired* (commanded) joint trajectories, the paper's choice; on the joint trajectories
  the robot *measured* while executing them once
  (:func:`throw_env.demos.recording.recorded_library`); or in *Cartesian* space, on their
  ball-centre paths, each synthesized path then converted to joint space by IK
  (:func:`throw_env.demos.joint.joint_movements`) and executed by the same joint controller.
- :func:`noise_floor`: what no method throwing as the commands do can beat on a robot
  instance (``docs/robot.md``: a method whose throws are less sensitive can): the mean miss of a
  perfect inverse, i.e. of a command that lands on the observed basket on average. Each
  test command is executed ``repeats`` times; its landings' spread about their mean, plus
  the landing shift that the perception noise causes (the observed basket's horizontal
  error, and its height error times cot 60 degrees, the designed entry angle; the seen basket
  kept where the examples reach, as the policy's is), is that inverse's miss
  (:func:`floor_misses`). The spread about the *sample* mean of n landings is
  sqrt((n - 1) / n) of that about the true mean (the mean is fitted to the same landings),
  so it is scaled back by sqrt(n / (n - 1)); without that, 4 repeats read the floor 13 %
  low (14.9 cm against 17.1 cm with 32 repeats, ``docs/robot.md``).
- :func:`calibrate`: the factor on the random effects of a robot model that makes the robot
  line's mean error (over instances) equal a target (the paper's 3.36 cm), by bisection.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

from baselines.experiments.tables import ROBOT_LINE_HEIGHT, ROBOT_LINE_TEST, ROBOT_LINE_X
from baselines.synthesizers import PAPER_LWR
from synthesis.knots import select_common_knots
from synthesis.library import MovementLibrary
from throw_env.batch import evaluate_movements
from throw_env.demos import library_for_goals
from throw_env.demos.coaching import coach_library
from throw_env.demos.joint import ball_library, joint_movements
from throw_env.demos.recording import recorded_library
from throw_env.robot import RobotModel, get_robot
from throw_env.task import get_layout

__all__ = [
    "ENTRY_ANGLE",
    "FLOOR_ESTIMATOR",
    "TRAININGS",
    "RobotErrors",
    "calibrate",
    "floor_misses",
    "mean_ci95",
    "noise_floor",
    "robot_errors",
    "robot_line_errors",
    "robot_line_goals",
]

TRAININGS = ("desired", "measured", "cartesian")
"""What the synthesizer is trained on (see the module)."""

FLOOR_ESTIMATOR = "spread about the mean x sqrt(n / (n - 1))"
"""How :func:`floor_misses` reads a spread (records name it: a floor measured otherwise,
e.g. before the sqrt(n / (n - 1)) scaling, is stale)."""

ENTRY_ANGLE = np.deg2rad(60.0)
"""The designed entry angle below horizontal (rad): how a height error moves a landing."""


@dataclass(frozen=True)
class RobotErrors:
    """LWR (paper)'s errors on one robot instance at a set of test baskets (SI units).

    Attributes:
        errors_m: (Q,) LWR (paper)'s miss at each test basket (m).
        noise_floor_m: (Q,) the perfect inverse's mean miss at each test basket (m).
        coaching_throws: throws spent coaching the examples (0 if designed).
    """

    errors_m: np.ndarray
    noise_floor_m: np.ndarray
    coaching_throws: int


def robot_line_goals(step: float = 0.025) -> tuple[np.ndarray, np.ndarray]:
    """The examples' goals (5, 2) and the test goals (Q, 2) of the robot line (m)."""
    examples = np.column_stack([ROBOT_LINE_X, np.full(len(ROBOT_LINE_X), ROBOT_LINE_HEIGHT)])
    first, last = ROBOT_LINE_TEST
    xs = np.arange(first, last + step / 2, step)
    return examples, np.column_stack([xs, np.full(len(xs), ROBOT_LINE_HEIGHT)])


def noise_floor(
    coefficients: np.ndarray,
    durations: np.ndarray,
    release_phases: np.ndarray,
    knots: np.ndarray,
    goals: np.ndarray,
    robot: str | RobotModel,
    robot_seed: int = 0,
    *,
    repeats: int = 16,
    seed: int = 0,
    n_threads: int = 2,
    bounds: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """(Q,) the perfect inverse's mean miss (m) at each of ``goals`` (Q, 2) (paper layout)
    on robot instance ``robot_seed``: each command (Q movements: coefficients (Q, N, 7),
    T (Q,), s_r (Q,) on ``knots``) executed ``repeats`` times (see the module). The
    perceived baskets are kept within ``bounds`` (low (2,), high (2,) m), as the policy's
    are (an inverse cannot aim where its examples do not reach)."""
    if int(repeats) < 2:
        raise ValueError(f"a floor needs repeats >= 2 executions per command, got {repeats}")
    model = get_robot(robot)
    q = len(goals)
    world = get_layout("paper").goal_xyz(goals)
    result = evaluate_movements(
        np.repeat(world, repeats, axis=0),
        np.repeat(coefficients, repeats, axis=0),
        np.repeat(durations, repeats),
        np.repeat(release_phases, repeats),
        knots,
        n_threads=n_threads,
        robot=model,
        robot_seed=robot_seed,
        seed=seed,
    )
    landing = result.crossing_point[:, :2].reshape(q, repeats, 2)
    rng = np.random.default_rng(seed)
    noise = model.perception_noise * rng.standard_normal((q, repeats, 2))
    seen = noise if bounds is None else np.clip(goals[:, None] + noise, *bounds) - goals[:, None]
    shift = np.zeros_like(landing)
    shift[..., 0] = seen[..., 0] + seen[..., 1] / np.tan(ENTRY_ANGLE)
    return floor_misses(landing, shift)


def floor_misses(landings: np.ndarray, shifts: np.ndarray) -> np.ndarray:
    """(Q,) the perfect inverse's mean miss (m) from Q commands' n >= 2 repeated landings
    (Q, n, 2) (m, in the rim plane) and the landing shift (Q, n, 2) (m) its perception
    noise causes at each: the mean norm of each landing's deviation from its command's mean,
    scaled by sqrt(n / (n - 1)) to the deviation from the true mean (exact in distribution
    for Gaussian spreads), plus its shift."""
    landings = np.asarray(landings, dtype=float)
    n = landings.shape[1]
    if landings.ndim != 3 or landings.shape[2] != 2 or n < 2:
        raise ValueError(f"landings must be (Q, n >= 2, 2), got {landings.shape}")
    spread = (landings - landings.mean(axis=1, keepdims=True)) * np.sqrt(n / (n - 1))
    return np.linalg.norm(spread + shifts, axis=2).mean(axis=1)


def robot_errors(
    robot: str | RobotModel,
    robot_seed: int,
    library: MovementLibrary,
    goals: np.ndarray,
    *,
    coached: bool = True,
    training: str = "desired",
    seed: int = 0,
    repeats: int = 16,
    n_threads: int = 2,
) -> RobotErrors:
    """LWR (paper) from ``library`` (joint space, paper layout; coached on the robot first,
    or as designed) on instance ``robot_seed`` of ``robot`` at ``goals`` (Q, 2) (m): each
    test throw synthesized for the basket as the robot perceives it (kept in the examples'
    bounding box, which the synthesizer may not leave) and judged at the true basket, with
    each command's noise floor. ``training`` is one of :data:`TRAININGS`. ``seed`` seeds
    the coaching, the recording, the perception and the throws."""
    if training not in TRAININGS:
        raise ValueError(f"training must be one of {TRAININGS}, got {training!r}")
    model = get_robot(robot)
    knots = select_common_knots(library)
    throws = 0
    if coached:
        library, report = coach_library(
            library, knots, model, robot_seed=robot_seed, seed=seed, n_threads=n_threads
        )
        throws = report.total_throws
    instance = model.instance(robot_seed)
    rng = np.random.default_rng([seed, 1])
    seen = np.array([instance.observe(g, rng) for g in goals])
    inside = np.clip(seen, library.goals.min(axis=0), library.goals.max(axis=0))
    command = _commands(library, knots, inside, training, model, robot_seed, seed)
    result = evaluate_movements(
        goals, *command, n_threads=n_threads, robot=model, robot_seed=robot_seed,
        seed=seed + 2,
    )  # fmt: skip
    floor = noise_floor(
        *command, goals, model, robot_seed, repeats=repeats, seed=seed + 3,
        n_threads=n_threads, bounds=(library.goals.min(axis=0), library.goals.max(axis=0)),
    )  # fmt: skip
    return RobotErrors(result.error_m, floor, throws)


def _commands(
    library: MovementLibrary,
    knots: np.ndarray,
    goals: np.ndarray,
    training: str,
    model: RobotModel,
    robot_seed: int,
    seed: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """LWR (paper)'s joint commands (coefficients, T, s_r, knots) for ``goals`` (Q, 2) (m),
    trained on ``library`` as ``training`` says (see the module)."""
    if training == "cartesian":
        cartesian = ball_library(library)
        batch = PAPER_LWR.fitted(True, select_common_knots(cartesian), cartesian)
        synthesized = batch.synthesize_batch(goals)
        coefficients = joint_movements(synthesized, goals, knots)
        return coefficients, synthesized.durations, synthesized.release_phases, knots
    if training == "measured":
        library = recorded_library(library, knots, model, robot_seed=robot_seed,
                                   seed=seed + 4)  # fmt: skip
    batch = PAPER_LWR.fitted(True, knots, library).synthesize_batch(goals)
    return batch.coefficients, batch.durations, batch.release_phases, knots


def robot_line_errors(
    robot: str | RobotModel,
    robot_seed: int = 0,
    *,
    coached: bool = True,
    training: str = "desired",
    seed: int = 0,
    repeats: int = 16,
    n_threads: int = 2,
) -> RobotErrors:
    """The robot line on instance ``robot_seed`` of ``robot`` (see the module and
    :func:`robot_errors`)."""
    example_goals, goals = robot_line_goals()
    return robot_errors(
        robot, robot_seed, library_for_goals(example_goals, "joint"), goals, coached=coached,
        training=training, seed=seed, repeats=repeats, n_threads=n_threads,
    )  # fmt: skip


def mean_ci95(values: Sequence[float]) -> list[float]:
    """Mean and 95 % confidence interval (Student's t over the values, e.g. instances)."""
    values = np.asarray(values, dtype=float)
    mean = float(values.mean())
    half = float(stats.t.ppf(0.975, len(values) - 1) * stats.sem(values))
    return [mean, mean - half, mean + half]


def calibrate(
    robot: str | RobotModel = "realistic",
    target_m: float = 0.0336,
    instances: Sequence[int] = (0, 1, 2, 3, 4),
    *,
    low: float = 0.0,
    high: float = 1.0,
    iterations: int = 7,
    n_threads: int = 2,
) -> tuple[float, list[tuple[float, float]]]:
    """The factor on ``robot``'s random effects (:meth:`RobotModel.scaled`) in [low, high]
    whose robot line (coached examples, mean error over ``instances``) is ``target_m`` (m),
    by bisection; returns it and the (factor, mean error m) pairs tried."""
    model = get_robot(robot)
    tried = []

    def mean_error(factor: float) -> float:
        scaled = model.scaled(factor)
        errors = [robot_line_errors(scaled, i, seed=i, n_threads=n_threads).errors_m.mean()
                  for i in instances]  # fmt: skip
        tried.append((factor, float(np.mean(errors))))
        return tried[-1][1]

    for _ in range(int(iterations)):
        middle = 0.5 * (low + high)
        if mean_error(middle) > target_m:
            high = middle
        else:
            low = middle
    return 0.5 * (low + high), tried
