"""Merging study folders: each method from one folder, every part kept."""

import json

import pytest

from baselines.study.tidy import read_tidy, write_tidy

from .helpers import synthetic_rows


def _study_folder(folder, method, budget, seeds, wall_s):
    rows = [{**r, "method": method, "budget": budget} for r in synthetic_rows(len(seeds), budget)]
    write_tidy(folder / "study.csv", rows)
    spec = {"methods": [method], "seeds": seeds, "budgets": {method: budget}, "options": {}}
    parts = [{"command": f"make {method}", "started_unix": 0.0, "wall_s": wall_s}]
    (folder / "study.json").write_text(json.dumps({"spec": spec, "parts": parts}))
    return rows


def test_merging_studies_gathers_their_methods_once(tmp_path):
    from baselines.study.merge import merge_studies

    a = _study_folder(tmp_path / "a", "learn15", 100, [0, 1, 2, 3, 4], 10.0)
    b = _study_folder(tmp_path / "b", "ppo", 100, [0, 1, 2], 20.0)
    rows = merge_studies([tmp_path / "a", tmp_path / "b"], tmp_path / "m")
    assert rows == a + b and read_tidy(tmp_path / "m" / "study.csv") == rows
    record = json.loads((tmp_path / "m" / "study.json").read_text())
    assert record["spec"]["methods"] == ["learn15", "ppo"]
    assert record["spec"]["budgets"] == {"learn15": 100, "ppo": 100}
    assert [(p["gave"], p["wall_s"]) for p in record["parts"]] == [
        (["learn15"], 10.0),
        (["ppo"], 20.0),
    ]
    only = merge_studies([tmp_path / "a", tmp_path / "b"], tmp_path / "o", ["ppo"])
    assert only == b
    _study_folder(tmp_path / "c", "ppo", 200, [0, 1], 5.0)  # ppo again: taken from b only
    picked = merge_studies(
        [tmp_path / "a", (tmp_path / "b", ["ppo"]), (tmp_path / "c", [])], tmp_path / "p"
    )
    assert picked == a + b
    with pytest.raises(ValueError, match="holds no"):
        merge_studies([(tmp_path / "a", ["ppo"])], tmp_path / "x")
    with pytest.raises(ValueError, match="both"):
        merge_studies([tmp_path / "a", tmp_path / "a"], tmp_path / "x")
    with pytest.raises(ValueError, match="residual"):
        merge_studies([tmp_path / "a"], tmp_path / "x", ["learn15", "residual"])
    with pytest.raises(ValueError, match="not a study folder"):
        merge_studies([tmp_path / "nothing"], tmp_path / "x")
