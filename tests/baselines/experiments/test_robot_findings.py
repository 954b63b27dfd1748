"""The robot findings job: its trainings and its resume from a partial record."""

import json

import numpy as np
import pytest

from baselines.cli.robot_findings import EXPERIMENTS, _finished_rows
from baselines.experiments.robot import FLOOR_ESTIMATOR, TRAININGS, robot_errors

SETTINGS = {"robot": "realistic", "instances": 5, "n_goals": 200, "repeats": 8}


def _row(training):
    return {"experiment": "robot line", "examples": "5 coached", "training": training,
            "mean_cm": [3.0, 2.9, 3.1]}  # fmt: skip


def test_every_row_names_a_known_training():
    assert {training for _, _, training in EXPERIMENTS} == set(TRAININGS)
    with pytest.raises(ValueError, match="training must be one of"):
        robot_errors("ideal", 0, None, np.zeros((1, 2)), training="measured joint")


def test_a_rerun_keeps_the_rows_of_a_record_with_the_same_settings(tmp_path):
    path = tmp_path / "findings.json"
    assert _finished_rows(path, SETTINGS) == {}
    path.write_text(json.dumps({**SETTINGS, "rows": [_row("desired"), _row("measured")]}))
    done = _finished_rows(path, SETTINGS)
    assert set(done) == {("robot line", "5 coached", "desired"),
                         ("robot line", "5 coached", "measured")}  # fmt: skip
    assert _finished_rows(path, {**SETTINGS, "repeats": 4}) == {}


def test_a_record_of_another_floor_estimator_is_recomputed(tmp_path):
    path = tmp_path / "findings.json"
    path.write_text(json.dumps({**SETTINGS, "rows": [_row("desired")]}))  # no estimator named
    assert _finished_rows(path, {**SETTINGS, "floor_estimator": FLOOR_ESTIMATOR}) == {}


@pytest.mark.parametrize("rows", ["not a list", [["a list"]], [{"experiment": 1}]])
def test_malformed_rows_are_recomputed_not_trusted(tmp_path, rows):
    path = tmp_path / "findings.json"
    path.write_text(json.dumps({**SETTINGS, "rows": rows}))
    assert _finished_rows(path, SETTINGS) == {}


def test_a_record_that_is_not_json_is_an_error_that_names_it(tmp_path):
    path = tmp_path / "findings.json"
    path.write_text("{")
    with pytest.raises(ValueError, match=r"findings\.json"):
        _finished_rows(path, SETTINGS)
