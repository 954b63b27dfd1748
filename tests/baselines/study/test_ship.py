"""Shipping a study's agent by its rule: the median seed's final weights, the record."""

import json

import pytest

from baselines.study.tidy import run_folder, write_tidy


def test_shipping_exports_the_median_seeds_final_model_with_the_rule(tmp_path, tiny_ppo_run):
    import shutil

    from baselines.study.ship import SELECTION_RULE, ship_selected

    out = tmp_path / "study"
    finals = {0: 5.0, 1: 1.0, 2: 3.0, 3: 9.0, 4: 2.0}  # cm; the median is seed 2's 3.0
    rows = [
        {
            "method": "ppo",
            "seed": s,
            "budget": 128,
            "throws": t,
            "mean_error_cm": e * (2 if t < 128 else 1),
            "median_error_cm": e,
            "success_rate": 0.0,
        }
        for s, e in finals.items()
        for t in (64, 128)
    ]
    rows.append({**rows[-1], "seed": 7, "throws": 64})  # unfinished: not a candidate
    write_tidy(out / "study.csv", rows)
    part = {"command": "python scripts/study.py --methods ppo", "started_unix": 0.0, "wall_s": 1.0}
    (out / "study.json").write_text(json.dumps({"spec": {}, "parts": [part]}))
    with pytest.raises(FileNotFoundError, match="no finished run"):
        ship_selected(out, "ppo", "picked", tmp_path / "agents")
    shutil.copytree(tiny_ppo_run, run_folder(out / "runs", "ppo", 2))  # seed 2's finished run
    path = ship_selected(out, "ppo", "picked", tmp_path / "agents")
    assert path.read_bytes() == (run_folder(out / "runs", "ppo", 2) / "final_model.pt").read_bytes()
    record = json.loads(path.with_suffix(".json").read_text())
    assert record["selected_by"]["rule"] == SELECTION_RULE
    assert record["selected_by"]["seed"] == 2 and record["selected_by"]["budget_throws"] == 128
    assert record["selected_by"]["evaluated_at_throws"] == 128
    assert record["selected_by"]["final_mean_error_cm"] == {str(s): e for s, e in finals.items()}
    assert record["selected_by"]["commands"] == [part["command"]]
    with pytest.raises(ValueError, match="no network"):
        ship_selected(out, "learn15", "x", tmp_path / "agents")
    with pytest.raises(ValueError, match="no rows"):
        ship_selected(out, "residual", "x", tmp_path / "agents")
