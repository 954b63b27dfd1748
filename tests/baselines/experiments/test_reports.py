"""The report writers: markdown tables, CSV/JSON, atomic writes."""

import csv
import json

import numpy as np
import pytest

from baselines.experiments import reports
from baselines.experiments.compare import CSV_FIELDS, PolicyResult
from baselines.experiments.tables import SUMMARY_KEYS
from baselines.synthesizers import PAPER_LWR


def _row(table, space, method, full, reduced, paper=None, physics=None, success=None):
    row = {"table": table, "space": space, "grid_m": 0.5, "n_examples": 45, "method": method}
    row.update(dict(zip(SUMMARY_KEYS, (*full, *reduced), strict=True)))
    row.update({f"paper_{k}": v for k, v in zip(SUMMARY_KEYS, paper or [None] * 4, strict=True)})
    row.update(
        {f"physics_{k}": v for k, v in zip(SUMMARY_KEYS, physics or [None] * 4, strict=True)}
    )
    row["physics_success_pct"] = success
    return row


ROWS = [
    _row("I", "joint", "A", (1.394, 12.1449), (1.19, 3.35), (2.72, 12.57, 1.75, 7.08),
         (1.39, 12.14, 1.19, 3.36), 99.7853),
    _row("I", "joint", "B", (0.5, 1.0), (None, None)),
    _row("II", "joint", "A", (1.4, 12.0), (1.2, 3.3)),
]  # fmt: skip


def test_tables_markdown_formats_cm_pairs_and_shows_physics_only_where_run():
    text = reports.tables_markdown(ROWS)
    table_1, table_2 = text.split("### Table II")
    assert table_1.startswith("### Table I (positions + velocities), joint space\n\n")
    assert (
        "| 0.5 m | 45 | A | 1.39 / 12.14 | 1.19 / 3.35 | 2.72 / 12.57 | 1.75 / 7.08 | " in table_1
    )
    assert "1.39 / 12.14 | 1.19 / 3.36 | 99.79 % |" in table_1
    # a row without a reduced area or physics leaves those cells empty
    assert "| 0.5 m | 45 | B | 0.50 / 1.00 |  |  |  |  |  |  |\n" in table_1
    assert "PHYSICS" not in table_2 and table_2.count("\n| 0.5 m") == 1
    assert reports.tables_markdown([]) == ""


def test_write_rows_round_trips_through_csv(tmp_path):
    csv_path, md_path = reports.write_rows(ROWS, tmp_path / "new", "tables_joint")
    with open(csv_path, newline="") as f:
        read = list(csv.DictReader(f))
    assert [r["method"] for r in read] == ["A", "B", "A"]
    assert float(read[0]["full_max_cm"]) == ROWS[0]["full_max_cm"]
    assert read[1]["reduced_mean_cm"] == "" and md_path.read_text() == reports.tables_markdown(ROWS)


def test_writes_are_atomic_and_leave_no_temporary_files(tmp_path):
    path = reports.write_text(tmp_path / "sub" / "table.md", "first\n")
    assert path.read_text() == "first\n"
    with pytest.raises(TypeError):
        reports.write_text(path, b"not text")  # fails while writing
    assert path.read_text() == "first\n"  # the old file is untouched
    reports.write_text(path, "second\r\n")
    assert path.read_bytes() == b"second\r\n"
    assert sorted(p.name for p in path.parent.iterdir()) == ["table.md"]
    # an ordinary file, readable as any other the user writes (not a private temp file)
    assert path.stat().st_mode & 0o777 == (tmp_path / "sub").stat().st_mode & 0o666


def test_robot_line_and_floor_markdown():
    rows = [
        {"method": PAPER_LWR.name, "ideal_mean_cm": 0.781, "ideal_max_cm": 1.38,
         "physics_mean_cm": 0.78, "physics_max_cm": 1.384, "physics_success_pct": 100.0,
         "paper_mean_cm": 3.36, "note": ""},
        {"method": "narrow", "paper_mean_cm": None, "note": "cannot synthesize: too few"},
    ]  # fmt: skip
    text = reports.robot_line_markdown(rows)
    assert "| LWR (paper, Eq. 6) | 0.78 / 1.38 | 0.78 / 1.38 | 100.0 % | 3.36 |" in text
    assert "| narrow | cannot synthesize: too few |  |  |  |" in text
    floor = reports.floor_markdown(
        [{"method": "m", "n_examples": 45, "physics_mean_cm": 4.061, "physics_max_cm": 20.5,
          "physics_success_pct": 86.04}]
    )  # fmt: skip
    assert floor.endswith("| m | 45 | 4.06 / 20.50 | 86.0 % |\n")


def _results():
    lwr = PolicyResult(
        "LWR", np.array([0.01, 0.03]), np.array([True, True]), "45 examples", 45, None, 0.04, 3e-4
    )
    agent = PolicyResult(
        "agent",
        np.array([0.02, 0.2]),
        np.array([True, False]),
        "1,000 env throws",
        None,
        1000,
        12.0,
        2e-4,
        "none",
        "PPO, seed 0",
    )
    return [lwr, agent]  # fmt: skip


def test_comparison_markdown_takes_the_success_threshold_from_the_task(monkeypatch):
    text = reports.comparison_markdown(_results(), "No: not yet.", "2 baskets", 5.4)
    assert text.startswith("**No: not yet.**\n")
    assert "| LWR | 2.00 | 2.00 | 3.00 | 100.0% | 45 examples | 0.04 | 3.00e-04 | the exam" in text
    assert "| agent | 11.00 | 11.00 | 20.00 | 50.0% |" in text
    assert "\nagent: PPO, seed 0.\n" in text and "Wall time of this comparison: 5 s." in text
    monkeypatch.setattr(reports, "SUCCESS_RADIUS", 0.05)
    text = reports.comparison_markdown(_results(), "No.", "2 baskets")
    assert "success = error < 5.0 cm" in text and "Wall time" not in text


def test_write_comparison_writes_csv_json_and_markdown(tmp_path):
    paths = reports.write_comparison(_results(), "Yes.", "2 baskets", tmp_path)
    assert [p.name for p in paths] == ["compare.csv", "compare.json", "compare.md"]
    with open(paths[0], newline="") as f:
        read = list(csv.DictReader(f))
    assert list(read[0]) == list(CSV_FIELDS) and read[1]["n_env_throws"] == "1000"
    record = json.loads(paths[1].read_text())
    assert record["answer"] == "Yes." and record["rows"][1]["success_rate"] == 0.5
