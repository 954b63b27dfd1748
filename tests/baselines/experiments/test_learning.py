"""Learning from throws: exact hindsight relabeling, a learning run that learns, resume."""

import json

import numpy as np
import pytest

from baselines.experiments import learning as lr
from baselines.experiments import relabeling
from baselines.experiments.learning_active import active_baskets
from baselines.experiments.learning_run import (
    LearningRunError,
    load_learned,
    missing_data,
    pending_throws,
    run_learning,
)
from synthesis.examples import SplineExamples
from throw_env.batch import evaluate_movements
from throw_env.codec import DEFAULT_KNOTS
from throw_env.task import FLOOR, PAPER_AREA, goal_xyz, judge

TINY = lr.LearningSettings(start_grid=1.0, seed=3, round_size=25, n_held_out=60)


@pytest.fixture(scope="module")
def start_synthesizer(libraries):
    settings = lr.synthesizer_settings(lr.LearningSettings(), DEFAULT_KNOTS)
    return lr.fitted_synthesizer(settings, libraries.paper(1.0, "joint"), None)


def execute(goals, batch):
    return evaluate_movements(
        goals, batch.coefficients, batch.durations, batch.release_phases, batch.knots, n_threads=1
    )


def test_a_relabeled_throw_lands_on_its_new_goal_to_1e_9_m(start_synthesizer, libraries, tmp_path):
    aimed = PAPER_AREA.sample(np.random.default_rng(0), 12)
    batch = start_synthesizer.synthesize_batch(aimed)
    first = execute(aimed, batch)
    assert first.error_m.max() > 1e-3  # the start misses: the relabeling moves the goals
    hind = relabeling.relabel(first.release_position, first.release_velocity, aimed, first.unstable)
    assert hind.valid.all() and hind.off_plane_m.max() <= relabeling.PLANE_TOLERANCE
    np.testing.assert_array_equal(hind.goals[:, 1], aimed[:, 1])  # the aimed height
    # The examples as stored, read back and executed again, aimed at their relabeled goals.
    stored = SplineExamples(
        DEFAULT_KNOTS,
        hind.goals,
        batch.coefficients,
        batch.durations,
        batch.release_phases,
        libraries.paper(1.0, "joint").dof_names,
    )
    back = SplineExamples.load(stored.save(tmp_path / "examples.npz"))
    again = evaluate_movements(
        back.goals, back.coefficients, back.durations, back.release_phases, back.knots, n_threads=1
    )
    assert again.error_m.max() <= 1e-9
    np.testing.assert_array_equal(again.release_position, first.release_position)


def test_relabel_refuses_inexact_throws_and_handles_the_floor():
    pos = np.array([[0.5, 0.0, 1.0], [0.5, 0.0, 1.0], [0.5, 0.0, 1.0], [0.5, 0.0, 1.0]])
    vel = np.array([[4.0, 0.0, 3.0], [4.0, 1e-3, 3.0], [4.0, 0.0, 3.0], [4.0, 0.0, 0.0]])
    aimed = np.array([[2.0, 0.5], [2.0, 0.5], [2.0, 0.5], [2.0, 1.5]])
    unstable = np.array([False, False, True, False])
    hind = relabeling.relabel(pos, vel, aimed, unstable)
    # stable and in the plane / off the plane / diverged / never comes down through 1.5 m
    np.testing.assert_array_equal(hind.valid, [True, False, False, False])
    out = judge(pos[:1], vel[:1], goal_xyz(hind.goals[:1]))
    assert out.error_m[0] == 0.0
    floor = relabeling.relabel(pos, vel, aimed, unstable, layout="floor")
    out = judge(pos[:2], vel[:2], goal_xyz(floor.goals[:2], FLOOR))
    np.testing.assert_array_equal(out.error_m, [0.0, 0.0])
    assert floor.valid[1]  # sideways is a basket of the floor layout


def test_a_tiny_learning_run_learns_and_resumes_exactly(tmp_path):
    straight = run_learning(tmp_path / "straight", TINY, 100)
    curve = straight["curve"]
    assert [r["throws"] for r in curve] == [0, 25, 50, 75, 100]
    assert curve[-1]["examples"] == 15 + 100
    assert curve[-1]["mean_cm"] < 0.5 * curve[0]["mean_cm"]
    assert straight["area_check"]["synthesizable"]

    # Killed in its third round (the physics raises), then rerun: the same throws.
    calls = {"n": 0}

    def dies_in_round_three(goals, batch):
        calls["n"] += 1
        if calls["n"] == 6:  # start evaluation, then (round, evaluation) pairs
            raise KeyboardInterrupt
        return execute(goals, batch)

    resumed = tmp_path / "resumed"
    with pytest.raises(KeyboardInterrupt):
        run_learning(resumed, TINY, 100, execute=dies_in_round_three)
    assert json.loads((resumed / "state.json").read_text())["throws"] == 50
    run_learning(resumed, TINY, 60)  # continued in two steps, ending mid-round
    again = run_learning(resumed, TINY, 100)
    a = np.load(tmp_path / "straight" / "throws.npz")
    b = np.load(resumed / "throws.npz")
    for key in a.files:
        np.testing.assert_array_equal(a[key][:60], b[key][:60])
    assert len(b["round"]) == 100
    first_rows = [(r["throws"], r["mean_cm"], r["max_cm"]) for r in curve[:3]]
    assert [(r["throws"], r["mean_cm"], r["max_cm"]) for r in again["curve"][:3]] == first_rows

    # Anyone can refit the grown synthesizer from the files: it throws as the run's did.
    refit = load_learned(tmp_path / "straight")
    assert len(refit.goals) == 115
    errors = lr.evaluate(refit, held_out(TINY), execute)
    assert errors["mean_cm"] == curve[-1]["mean_cm"] and errors["max_cm"] == curve[-1]["max_cm"]
    with pytest.raises(LearningRunError, match="other settings"):
        run_learning(tmp_path / "straight", lr.LearningSettings(seed=4, round_size=25), 150)


def held_out(settings: lr.LearningSettings) -> np.ndarray:
    return PAPER_AREA.sample(np.random.default_rng(settings.seed), settings.n_held_out)


def test_active_baskets_go_where_the_examples_are_sparse():
    examples = PAPER_AREA.grid(0.5)
    examples = examples[examples[:, 0] < 3.2]  # only the left half of the area has examples
    rng = np.random.default_rng(0)
    picks = active_baskets(
        examples, np.zeros((0, 2)), np.zeros(0), np.zeros(0), PAPER_AREA, rng, 20, 500
    )
    assert picks.shape == (20, 2) and np.all(picks[:, 0] > 2.9)  # examples end at 2.7 m
    again = active_baskets(
        examples,
        np.zeros((0, 2)),
        np.zeros(0),
        np.zeros(0),
        PAPER_AREA,
        np.random.default_rng(0),
        20,
        500,
    )
    np.testing.assert_array_equal(picks, again)
    gaps = np.linalg.norm(picks[:, None] - picks[None], axis=2) + np.eye(20)
    assert gaps.min() > 0.2  # spread out, not piled on one spot


def test_the_script_writes_its_files_and_draws_runs(tmp_path, monkeypatch):
    import importlib.util
    from pathlib import Path

    script = Path(__file__).resolve().parents[3] / "scripts" / "learn_from_throws.py"
    spec = importlib.util.spec_from_file_location("learn_from_throws", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = tmp_path / "run"
    args = ["--throws", "10", "--round-size", "10", "--held-out", "10", "--out", str(out)]
    assert module.main(args) == 0
    for name in ("curve.csv", "settings.json", "examples.npz", "throws.npz", "state.json"):
        assert (out / name).is_file()
    pytest.importorskip("matplotlib")
    assert (out / "learning_curve.png").is_file()
    assert module.main(["--plot", str(out), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "learning_curves.png").is_file()


def test_a_folder_with_a_record_but_no_data_is_refused_not_read(tmp_path):
    """A checkout that keeps a run's record (state.json) without its npz files (as the
    comparison's learning runs are kept in git) gets a clear error, not a crash."""
    assert missing_data(tmp_path) == []
    (tmp_path / "state.json").write_text(json.dumps({"throws": 50, "rounds": 1, "curve": []}))
    assert missing_data(tmp_path) == ["start_library.npz", "throws.npz", "examples.npz"]
    with pytest.raises(LearningRunError, match="remove the folder"):
        run_learning(tmp_path, lr.LearningSettings(start_grid=1.0), 50)


def test_pending_throws_are_those_the_run_still_simulates(tmp_path):
    """The comparison's bar is sized by them: learning throws left and a held-out evaluation
    per curve row left (rounds end mid-round at the total; a resumed run counts its rest)."""
    settings = lr.LearningSettings(start_grid=1.0, seed=3, round_size=25, n_held_out=4)
    simulated = []

    def counted(goals, batch):
        simulated.append(len(goals))
        return execute(goals, batch)

    out = tmp_path / "run"
    assert pending_throws(out, settings, 60) == 60 + (3 + 1) * 4  # rounds of 25, 25, 10
    assert pending_throws(out, settings, 30) == 30 + (2 + 1) * 4
    run_learning(out, settings, 30, execute=counted)
    assert sum(simulated) == 30 + 3 * 4
    assert pending_throws(out, settings, 60) == 30 + 2 * 4  # rounds of 25, 5
    simulated.clear()
    run_learning(out, settings, 60, execute=counted)
    assert sum(simulated) == 30 + 2 * 4 and pending_throws(out, settings, 60) == 0
    (out / "throws.npz").unlink()  # a record without its data is made anew
    assert pending_throws(out, settings, 60) == 60 + 4 * 4
