"""Policies on a robot: the comparison's robot trial, and learning from throws on a robot."""

import json

import numpy as np
import pytest

from baselines.experiments import learning as lr
from baselines.experiments.compare import evaluate_policy_physics
from baselines.experiments.learning_run import run_learning
from baselines.experiments.robot_trial import RobotTrial, robot_noise_floor
from baselines.policies import SynthesisPolicy
from synthesis.lwr import LWRSynthesizer
from throw_env.codec import DEFAULT_KNOTS
from throw_env.task import PAPER_AREA

GOALS = PAPER_AREA.sample(np.random.default_rng(5), 9)


@pytest.fixture(scope="module")
def policy(libraries, env):
    synthesizer = LWRSynthesizer(knots=DEFAULT_KNOTS).fit(libraries.paper(1.0, "joint"))
    return SynthesisPolicy(synthesizer, env)


def test_the_instances_share_the_baskets_round_robin():
    shares = RobotTrial("realistic", (3, 7), seed=1).shares(5)
    assert [i for i, _ in shares] == [3, 7]
    assert [s.tolist() for _, s in shares] == [[0, 2, 4], [1, 3]]
    with pytest.raises(ValueError, match="distinct"):
        RobotTrial("realistic", (1, 1))
    with pytest.raises(ValueError, match="unknown robot"):
        RobotTrial("wobbly")


def test_on_the_ideal_robot_a_trial_is_the_plain_evaluation_bit_for_bit(policy):
    plain, _ = evaluate_policy_physics(policy, policy.codec, GOALS, n_threads=1)
    trial = RobotTrial("ideal", (0, 1, 2)).evaluate(lambda i: (policy, policy.codec), GOALS, 1)
    np.testing.assert_array_equal(trial.error_m, plain)
    assert trial.instance_mean_m.shape == (3,)
    floor = robot_noise_floor(RobotTrial("ideal", (0, 1)), GOALS[:4], 1.0, n_threads=1)
    np.testing.assert_array_equal(floor.error_m, 0.0)  # no spread, no perception noise


def test_a_realistic_trial_repeats_for_its_seed_and_perceives_with_noise(policy):
    asked = []

    def policy_for(instance):
        asked.append(instance)
        return policy, policy.codec

    trial = RobotTrial("realistic", (0, 1), seed=4)
    first = trial.evaluate(policy_for, GOALS, 1)
    again = trial.evaluate(policy_for, GOALS, 1)
    other = RobotTrial("realistic", (0, 1), seed=5).evaluate(policy_for, GOALS, 1)
    assert asked == [0, 1] * 3
    np.testing.assert_array_equal(first.error_m, again.error_m)
    assert not np.array_equal(first.error_m, other.error_m)
    seen = trial.perceived(0, GOALS)
    shift = np.abs(seen - GOALS)
    assert 0 < shift.max() < 0.2  # a few cm of perception noise (4.4 x 5 mm per coordinate)
    assert np.all((seen >= PAPER_AREA.low) & (seen <= PAPER_AREA.high))


ROBOT = lr.LearningSettings(start_grid=1.0, seed=2, round_size=10, n_held_out=12,
                            robot="realistic", robot_seed=1, timing_smoothing=0.1)  # fmt: skip


@pytest.mark.slow
def test_a_robot_learning_run_relabels_measured_landings_and_resumes_exactly(tmp_path):
    whole = run_learning(tmp_path / "whole", ROBOT, 20, lr.physics_executor(1, "realistic", 1))
    run_learning(tmp_path / "parts", ROBOT, 10, lr.physics_executor(1, "realistic", 1))
    parts = run_learning(tmp_path / "parts", ROBOT, 20, lr.physics_executor(1, "realistic", 1))

    def timeless(curve):
        return [{k: v for k, v in row.items() if not k.endswith("_s")} for row in curve]

    assert timeless(parts["curve"]) == timeless(whole["curve"])
    assert whole["throws"] == 20
    throws = np.load(tmp_path / "whole" / "throws.npz")
    reached, aimed = throws["reached"][:, 0], throws["aimed"]
    # the measured landing: at the aimed height plus the perception noise, not exactly at it
    assert 0 < np.abs(reached[:, 1] - aimed[:, 1]).max() < 0.2
    record = json.loads((tmp_path / "whole" / "settings.json").read_text())
    assert (
        record["coaching"]["throws"] > 0 and "coached on realistic #1" in record["start_examples"]
    )
    floor = whole["noise_floor"]
    assert floor["throws"] == 20 and 0 < floor["mean_cm"] < 100
