"""scripts/compare_policies.py end to end on a handful of goals; baselines.compare logic."""

import csv
import importlib.util
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("matplotlib")

from baselines import compare, sb3

from .conftest import train_tiny_ppo

ROOT = Path(__file__).resolve().parents[2]


def _script():
    spec = importlib.util.spec_from_file_location(
        "compare_policies", ROOT / "scripts" / "compare_policies.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def agent_zip(tmp_path_factory):
    """The shipped agent if the package has one, else a tiny PPO trained here."""
    if sb3.shipped_agent_path().exists():
        return None
    out = tmp_path_factory.mktemp("tiny_agent")
    train_tiny_ppo(out)
    return out / "best_model.zip"


def test_compare_policies_runs_end_to_end(tmp_path, agent_zip):
    out = tmp_path / "cmp"
    argv = ["--n-goals", "6", "--out", str(out), "--workers", "1"]
    if agent_zip is not None:
        argv += ["--agent", str(agent_zip)]
    assert _script().main(argv) == 0
    with open(out / "compare.csv") as f:
        rows = list(csv.DictReader(f))
    names = [r["policy"] for r in rows]
    assert names[:4] == [n for n, _ in compare.synthesizers(np.zeros(12))]
    extras = [] if agent_zip is not None else sb3.shipped_extra_agent_paths()
    assert len(rows) == 5 + len(extras) and all("agent" in n for n in names[4:])
    for r in rows:
        assert set(compare.CSV_FIELDS) <= set(r)
        assert float(r["max_error_cm"]) >= float(r["median_error_cm"]) >= 0
        assert 0.0 <= float(r["success_rate"]) <= 1.0 and int(r["n_goals"]) == 6
        assert float(r["s_per_decision"]) > 0
    assert rows[0]["n_examples"] == "45" and int(rows[4]["n_env_throws"]) > 0
    text = (out / "compare.md").read_text()
    assert text.startswith("**Yes") or text.startswith("**No")
    assert "45 examples" in text
    for png in ("error_maps.png", "learning_curve.png"):
        assert (out / png).stat().st_size > 10_000


def test_goals_are_seeded_and_the_grid_is_the_papers():
    np.testing.assert_array_equal(compare.comparison_goals(5), compare.comparison_goals(5))
    assert not np.array_equal(compare.comparison_goals(5), sb3.eval_baskets(5))
    assert compare.comparison_goals(grid=True).shape == (13041, 2)
    with pytest.raises(ValueError):
        compare.comparison_goals(0)


def test_answer_line_says_whether_and_when_the_agent_matches():
    def result(name, err, n_examples=None, throws=None):
        return compare.PolicyResult(
            name, np.full(4, err), np.zeros(4, bool), "", n_examples, throws, 1.0, 1e-3
        )

    results = [result("LWR", 0.02, n_examples=45), result("agent", 0.10, throws=1000)]
    curve = [{"timesteps": 500, "mean_error_cm": 30.0}, {"timesteps": 1000, "mean_error_cm": 9.0}]
    line = compare.answer_line(results, curve, "agent")
    assert line.startswith("No") and "1,000 env throws" in line and "5.0x" in line
    results[1] = result("agent", 0.015, throws=1000)
    curve[1]["mean_error_cm"] = 1.9
    line = compare.answer_line(results, curve, "agent")
    assert line.startswith("Yes") and "after 1,000 throws" in line
