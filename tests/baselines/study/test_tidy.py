"""The study's tidy CSV: rows read back from the run folders, round trip, refusals."""

import json

import numpy as np
import pytest

from baselines.study.tidy import TIDY_FIELDS, read_tidy, run_folder, study_rows, write_tidy


def _learning_folder(folder, curve):
    folder.mkdir(parents=True)
    rows = [
        {"round": i, "throws": t, "mean_cm": m, "median_cm": m / 2, "success_rate": s}
        for i, (t, m, s) in enumerate(curve)
    ]
    (folder / "state.json").write_text(json.dumps({"curve": rows}))


def _rl_folder(folder, throws, errors_m, successes):
    folder.mkdir(parents=True)
    np.savez(
        folder / "evaluations.npz",
        timesteps=np.asarray(throws),
        results=-np.asarray(errors_m),
        ep_lengths=np.ones_like(errors_m),
        successes=np.asarray(successes),
    )


def test_tidy_rows_come_from_the_run_folders_and_round_trip(tmp_path):
    runs = tmp_path / "runs"
    _learning_folder(run_folder(runs, "learn15", 3), [(0, 2.5, 0.9), (50, 0.75, 1.0)])
    errors = [[0.10, 0.30, 0.20], [0.01, 0.02, 0.06]]  # m, 3 evaluation baskets
    _rl_folder(run_folder(runs, "ppo", 1), [10, 20], errors, [[0, 0, 0], [1, 1, 0]])
    trials = [
        {"method": "learn15", "seed": 3, "budget": 50},
        {"method": "ppo", "seed": 1, "budget": 20},
        {"method": "ppo", "seed": 2, "budget": 20},  # no folder yet: no rows
    ]
    rows = study_rows(runs, trials)
    assert [(r["method"], r["seed"], r["throws"]) for r in rows] == [
        ("learn15", 3, 0),
        ("learn15", 3, 50),
        ("ppo", 1, 10),
        ("ppo", 1, 20),
    ]
    assert rows[1]["median_error_cm"] == pytest.approx(0.375)
    assert rows[2]["mean_error_cm"] == pytest.approx(20.0)  # mean of 10, 30, 20 cm
    assert rows[2]["median_error_cm"] == pytest.approx(20.0)
    assert rows[3]["mean_error_cm"] == pytest.approx(3.0)
    assert rows[3]["success_rate"] == pytest.approx(2 / 3)
    path = write_tidy(tmp_path / "study.csv", rows)
    assert path.read_text().splitlines()[0] == ",".join(TIDY_FIELDS)
    back = read_tidy(path)
    assert back == rows  # floats written by repr: exact


def test_a_tidy_csv_with_another_header_is_refused(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("method,seed\nppo,0\n")
    with pytest.raises(ValueError, match="header"):
        read_tidy(path)
