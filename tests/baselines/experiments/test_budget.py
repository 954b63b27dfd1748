"""Every method against its budget: the "throws to reach" table, and the learning runs of
the comparison."""

import numpy as np
import pytest

from baselines.experiments import budget
from baselines.experiments.compare import PolicyResult, evaluate_policy_physics
from baselines.experiments.compare_learned import (
    CURVE_HELD_OUT,
    LEARNED_RUNS,
    ROBOT_HELD_OUT,
    LearnedRun,
    learned_results,
    planned_throws,
)
from baselines.experiments.learning import LearningSettings
from baselines.experiments.learning_run import load_learned
from baselines.policies import SynthesisPolicy
from tests.baselines.helpers import RecordedProgress


def test_throws_to_reach_is_the_first_budget_at_or_below_each_level():
    curve = budget.MethodCurve("m", [10, 20, 40, 80], [6.0, 2.0, 3.0, 0.4], "baskets")
    assert budget.throws_to_reach(curve, (5.0, 2.0, 1.0, 0.5, 0.1)) == [20, 20, 80, 80, None]
    rows = budget.reach_rows([curve], (2.0, 0.1))
    assert rows == [
        {"method": "m", "measured_on": "baskets", "budget": 80, "final_mean_cm": 0.4,
         "reach_2cm": 20, "reach_0.1cm": None}
    ]  # fmt: skip
    table = budget.reach_markdown([curve], (2.0, 0.1))
    assert "| m | baskets | 20 | not reached | 80 | 0.4 |" in table
    with pytest.raises(ValueError, match="decrease"):
        budget.MethodCurve("m", [2, 1], [1.0, 1.0], "b")
    with pytest.raises(ValueError, match="equal"):
        budget.MethodCurve("m", [1, 2], [1.0], "b")


def test_budgets_count_the_examples_and_the_env_throws():
    result = PolicyResult("LWR", np.array([0.01, 0.03]), np.ones(2, bool), "45 examples", 45,
                          None, 0.1, 1e-4)  # fmt: skip
    point = budget.synthesizer_point(result)
    assert point.is_point and point.throws.tolist() == [45]
    assert point.mean_cm[0] == pytest.approx(2.0)
    rows = [{"timesteps": 1000, "mean_error_cm": 9.0}, {"timesteps": 2000, "mean_error_cm": 4.0}]
    assert budget.agent_curve("a", rows).throws.tolist() == [1000, 2000]
    assert budget.agent_curve("a", rows, n_examples=45).throws.tolist() == [1045, 2045]
    learning = [{"throws": 0, "examples": 15, "mean_cm": 2.4}, {"throws": 50, "examples": 65,
                "mean_cm": 0.6}]  # fmt: skip
    curve = budget.learning_run_curve("l", learning)
    assert curve.throws.tolist() == [15, 65] and curve.mean_cm.tolist() == [2.4, 0.6]


def test_a_learning_run_of_the_comparison_is_judged_like_every_policy(tmp_path, env):
    """A tiny run (15 examples, 2 rounds of 4 throws): its row is the physics error of the
    synthesizer refitted from its files; a second call finds the run done and repeats
    nothing."""
    settings = LearningSettings(start_grid=1.0, round_size=4, n_held_out=5, n_candidates=8)
    run = LearnedRun(settings, 8)
    goals = np.array([[2.0, 1.0], [4.0, 0.5], [3.3, 1.7]])
    planned = planned_throws([run], tmp_path, len(goals))
    assert planned == 8 + 3 * 5 + 3  # its throws, 3 curve rows of 5 held-out, its row's 3
    progress = RecordedProgress()
    results, curves = learned_results([run], tmp_path, goals, n_threads=1, progress=progress)
    assert sum(progress.counts) == planned  # the bar ends where it was told it would
    assert [d.split(":")[0] for d in progress.details] == ["0/8 throws", "4/8 throws", "8/8 throws"]
    assert progress.phases[0].startswith(run.label) and "5 held-out" in progress.phases[0]
    (row,) = results
    assert row.policy == run.label and (row.n_examples, row.n_env_throws) == (15, 8)
    assert [c["throws"] for c in curves[run.label]] == [0, 4, 8]
    synth = load_learned(tmp_path / run.folder)
    assert len(synth.goals) == 15 + 8
    np.testing.assert_array_equal(row.example_goals, synth.goals[:15])  # its map: the 15 dots
    codec = env.unwrapped.codec
    errors, _ = evaluate_policy_physics(SynthesisPolicy(synth, env), codec, goals, "paper", 1)
    np.testing.assert_array_equal(row.errors_m, errors)
    assert planned_throws([run], tmp_path, len(goals)) == len(goals)  # done: its row only
    again, curves_again = learned_results([run], tmp_path, goals, n_threads=1)
    assert curves_again == curves  # the same rows, timings included: nothing was rerun
    np.testing.assert_array_equal(again[0].errors_m, row.errors_m)
    assert "--start-grid 1.0 --throws 8" in row.notes


def test_the_comparisons_runs_measure_their_curves_on_fewer_held_out_baskets():
    """The main job's two runs: a curve row after every round on CURVE_HELD_OUT baskets (the
    rows judge them on the comparison's own 2000), and their command says so."""
    assert [(r.n_start, r.throws) for r in LEARNED_RUNS] == [(15, 500), (45, 1000)]
    for run in LEARNED_RUNS:
        assert run.settings.n_held_out == CURVE_HELD_OUT < LearningSettings().n_held_out
        assert f"--held-out {CURVE_HELD_OUT} " in run.command
        rounds = run.throws // run.settings.round_size
        assert planned_throws([run], "nowhere", 0) == run.throws + (rounds + 1) * CURVE_HELD_OUT
        robot = run.on_robot("realistic", 3)
        assert robot.settings.n_held_out == ROBOT_HELD_OUT
        assert f"--robot-seed 3 --held-out {ROBOT_HELD_OUT} --timing" in robot.command
