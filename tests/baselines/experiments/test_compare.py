"""The comparison: goals, the physics evaluation of any policy, agents on their own action
spaces, the one-line answer, and scripts/compare_policies.py end to end."""

import csv
import importlib.util
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from baselines.experiments import compare
from baselines.policies import SynthesisPolicy
from synthesis.knots import select_common_knots
from synthesis.lwr import LWRSynthesizer
from tests.baselines.helpers import RecordedProgress
from throw_env.task import PAPER_AREA

ROOT = Path(__file__).resolve().parents[3]
GOALS = np.array([[1.5, 0.3], [2.71, 1.03], [3.9, 1.8], [5.0, 0.6]])


class SynthesisAgent:
    """An agent of the :mod:`baselines.rl.agent` interface that acts by a synthesizer on its
    own codec (no network: the comparison must treat it like any trained agent)."""

    def __init__(self, synthesizer, codec, **metadata):
        self.codec = codec
        self.metadata = {
            "algo": "fake",
            "seed": 0,
            "narrow": False,
            "total_timesteps": 1000,
            "best_model_timesteps": 900,
            "wall_time_s_total": 2.0,
            "command": "none",
            "curve": [],
            **metadata,
        }
        self._synthesizer = synthesizer

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation, dtype=np.float64)
        batch = self._synthesizer.synthesize_batch(np.atleast_2d(obs))
        actions, _ = self.codec.encode_batch(batch, clip=True)
        return (actions[0] if obs.ndim == 1 else actions), None


def _script():
    spec = importlib.util.spec_from_file_location(
        "compare_policies", ROOT / "scripts" / "compare_policies.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_goals_are_seeded_uniform_baskets_of_the_papers_area():
    a, b = compare.comparison_goals(50), compare.comparison_goals(50)
    np.testing.assert_array_equal(a, b)
    assert PAPER_AREA.contains(a).all()
    assert not np.array_equal(a, compare.comparison_goals(50, seed=compare.COMPARE_SEED + 1))
    np.testing.assert_array_equal(compare.comparison_goals(grid=True), PAPER_AREA.test_grid())
    with pytest.raises(ValueError, match="n_goals"):
        compare.comparison_goals(0)


def test_physics_evaluation_of_a_policy_is_what_env_step_returns(env, joint_library_05):
    """What the comparison does (decode + batch physics) is what env.step does."""
    codec = env.unwrapped.codec
    policy = SynthesisPolicy(LWRSynthesizer(knots=codec.knots).fit(joint_library_05), env)
    goals = GOALS.astype(np.float32).astype(np.float64)  # what the policy observes
    errors, success = compare.evaluate_policy_physics(policy, codec, goals, n_threads=1, chunk=3)
    actions, _ = policy.predict(goals)
    step = []
    for goal, action in zip(goals, actions, strict=True):
        env.reset(options={"basket": goal})
        *_, info = env.step(action)
        step.append((info["error_m"], info["is_success"]))
    np.testing.assert_allclose(errors, [e for e, _ in step], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(success, [s for _, s in step])
    assert errors.max() < 0.3


def test_agents_are_judged_like_synthesizers_on_their_own_action_space(env, joint_library_05):
    codec = env.unwrapped.codec
    same = SynthesisAgent(LWRSynthesizer(knots=codec.knots).fit(joint_library_05), codec)
    coarse_knots = select_common_knots(joint_library_05, max_knots=8)
    coarse_env = gym.make("BasketThrow-v0", knots=coarse_knots)
    coarse_codec = coarse_env.unwrapped.codec
    coarse_env.close()
    coarse = SynthesisAgent(
        LWRSynthesizer(knots=coarse_knots).fit(joint_library_05), coarse_codec, narrow=True
    )
    progress = RecordedProgress()
    agents = [("same", same), ("coarse", coarse)]
    results = compare.run_comparison(GOALS, agents, n_threads=1, progress=progress)
    names = [r.policy for r in results]
    assert names == [n for n, _ in compare.synthesizers(codec.knots)] + ["same", "coarse"]
    # the bar: a phase per policy after the library's, every row's throws counted as planned
    assert [p.split(":")[0] for p in progress.phases[1:]] == names
    assert progress.counts == [len(GOALS)] * len(names)
    assert sum(progress.counts) == compare.planned_throws(len(GOALS), len(agents))
    paper, by_name = results[0], {r.policy: r for r in results}
    # an agent acting exactly like the paper's LWR gets exactly its errors
    np.testing.assert_array_equal(by_name["same"].errors_m, paper.errors_m)
    assert by_name["same"].prior_knowledge == "none (raw action box)"
    # an agent on coarser knots is decoded by its own codec (no shape error, small misses)
    c = by_name["coarse"]
    assert c.prior_knowledge.startswith("action box narrowed")
    n_interior = len(coarse_knots) - 12
    assert f"its {n_interior} interior knots ({coarse_codec.size} action dims)" in (
        c.prior_knowledge
    )
    assert c.errors_m.shape == (len(GOALS),) and c.errors_m.max() < 0.5
    assert c.n_env_throws == 1000 and "saved after 900 throws" in c.notes
    for r in results[:4]:
        assert r.n_examples == 45 and r.learned_from == "45 examples"
        np.testing.assert_array_equal(r.example_goals, joint_library_05.goals)
    assert same.metadata.get("residual") is None and by_name["same"].example_goals is None


def test_answer_line_says_whether_and_when_the_agent_matches():
    def result(name, err, n_examples=None, throws=None):
        return compare.PolicyResult(
            name, np.full(4, err), np.zeros(4, bool), "", n_examples, throws, 1.0, 1e-3
        )

    results = [result("LWR", 0.02, n_examples=45), result("agent", 0.10, throws=1000)]
    curve = [{"timesteps": 500, "mean_error_cm": 30.0}, {"timesteps": 1000, "mean_error_cm": 9.0}]
    line = compare.answer_line(results, curve, "agent")
    assert line.startswith("No") and "1,000 env throws" in line and "5.0x" in line
    assert "9.0 cm at 1,000 throws" in line
    results[1] = result("agent", 0.015, throws=1000)
    curve[1]["mean_error_cm"] = 1.9
    line = compare.answer_line(results, curve, "agent")
    assert line.startswith("Yes") and "after 1,000 throws" in line
    assert compare.answer_line(results[:1], None, None).startswith("No agent evaluated")


def _rows(out):
    with open(out / "compare.csv") as f:
        return list(csv.DictReader(f))


def test_compare_policies_without_agents_end_to_end(tmp_path):
    out = tmp_path / "cmp"
    argv = ["--n-goals", "5", "--out", str(out), "--threads", "1", "--no-agent", "--no-learning"]
    assert _script().main(argv) == 0
    rows = _rows(out)
    assert [r["policy"] for r in rows] == [n for n, _ in compare.synthesizers(np.zeros(12))]
    for r in rows:
        assert set(compare.CSV_FIELDS) <= set(r) and int(r["n_goals"]) == 5
        assert float(r["max_error_cm"]) >= float(r["median_error_cm"]) >= 0
        assert 0.0 <= float(r["success_rate"]) <= 1.0 and float(r["s_per_decision"]) > 0
    assert (out / "compare.md").read_text().startswith("**No agent evaluated")
    for png in ("error_maps.png", "budget.png"):
        assert (out / png).stat().st_size > 10_000
    with open(out / "reach.csv") as f:  # the synthesizers' points: reached at 45 or never
        reach = list(csv.DictReader(f))
    assert [r["method"] for r in reach] == [r["policy"] for r in rows]
    for r, row in zip(reach, rows, strict=True):
        hit = float(row["mean_error_cm"]) <= 0.5
        assert r["reach_0.5cm"] == ("45" if hit else "") and r["budget"] == "45"
    # written atomically, under a lock released at the end: nothing else is left
    assert sorted(p.name for p in out.iterdir()) == [
        "budget.png",
        "compare.csv",
        "compare.json",
        "compare.md",
        "error_maps.png",
        "reach.csv",
    ]


def test_compare_policies_with_the_shipped_agents_end_to_end(tmp_path):
    pytest.importorskip("stable_baselines3")
    from baselines.rl.agent import shipped_agent_paths

    out = tmp_path / "cmp"
    argv = ["--n-goals", "6", "--out", str(out), "--threads", "1", "--no-learning"]
    assert _script().main(argv) == 0
    rows = _rows(out)
    agents = rows[4:]
    assert len(agents) == len(shipped_agent_paths())
    assert all("agent" in r["policy"] and r["policy"].endswith("(shipped)") for r in agents)
    assert all(int(r["n_env_throws"]) > 0 for r in agents)
    text = (out / "compare.md").read_text()
    assert text.startswith(("**Yes", "**No:")) and "45 examples" in text
    assert "throws to 2 cm" in text and "its fixed training-evaluation baskets" in text
    # the repository's merged study is appended, its selected seeds and intervals
    assert "## Multi-seed study" in text and "median seed (selected)" in text
    for png in ("error_maps.png", "budget.png"):
        assert (out / png).stat().st_size > 10_000


def test_a_run_folders_models_are_labelled_and_described_by_which_they_are():
    label = compare._file_label
    assert label(Path("runs/residual_dr/final_model.pt")) == "residual_dr, final model"
    assert label(Path("runs/residual_dr/best_model.pt")) == "residual_dr, best model"
    assert label(Path("agents/my_agent.pt")) == "my_agent"
    meta = {"best_model_timesteps": 60000, "command": "basket-throw train"}
    assert compare._provenance(meta).startswith("best evaluated model (saved after 60,000 throws)")
    final = compare._provenance({**meta, "run_model": "final_model"})
    assert final == "its run's final model; made by `basket-throw train`"
