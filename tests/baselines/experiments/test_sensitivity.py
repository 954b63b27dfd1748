"""baselines.experiments.sensitivity: the noise floor by kind of command."""

import numpy as np

from baselines.experiments.robot_trial import RobotTrial
from baselines.experiments.sensitivity import CommandKind, kind_floors, report
from baselines.synthesizers import PAPER_LWR
from throw_env.codec import DEFAULT_KNOTS
from throw_env.demos import make_library

GOALS = np.array([[2.0, 0.5], [3.0, 1.0], [4.0, 1.5], [5.0, 0.8]])


def _kinds() -> list[CommandKind]:
    """Two kinds of command: LWR (paper) on the 0.5 m and on the 1.0 m grid's examples."""

    def lwr(grid: float) -> CommandKind:
        synth = PAPER_LWR.fitted(True, DEFAULT_KNOTS, make_library(grid, space="joint"))
        return CommandKind(f"LWR {grid}", lambda instance, goals: synth.synthesize_batch(goals))

    return [lwr(0.5), lwr(1.0)]


def test_the_perception_alone_floor_does_not_depend_on_the_commands():
    trial = RobotTrial("realistic", (0, 1), seed=3)
    a, b = (kind_floors(k, trial, GOALS, ("perception_noise", "release_jitter")) for k in _kinds())
    # without a random effect of the execution every repeat lands alike: only perception is left
    np.testing.assert_allclose(a["floor_m"]["perception_noise"], b["floor_m"]["perception_noise"],
                               rtol=0, atol=1e-12)  # fmt: skip
    assert not np.allclose(a["floor_m"]["release_jitter"], b["floor_m"]["release_jitter"])
    assert np.all(a["floor_m"]["all"] > 0) and a["timing"] > 0 and 0 < a["flight"] < 3
    text = report({k.name: r for k, r in zip(_kinds(), (a, b), strict=True)}, trial, 1.0)
    assert "| LWR 0.5 |" in text and "release_jitter alone" in text


def test_on_the_ideal_robot_every_floor_is_zero():
    ideal = kind_floors(_kinds()[0], RobotTrial("ideal", (0,)), GOALS)
    np.testing.assert_array_equal(ideal["floor_m"]["all"], 0.0)
