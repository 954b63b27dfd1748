"""The study on Ray Tune (the `study` extra): a tiny 2-trial study killed with SIGKILL and
resumed on a Ray cluster given its address, and a tiny hyperparameter search on that cluster
whose YAML file loads."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("ray.tune")
pytest.importorskip("rliable")
pytest.importorskip("optuna")

ROOT = Path(__file__).resolve().parents[3]
BUDGET, ROUND = 150, 50


def _study(out: Path, *extra: str) -> list[str]:
    return [
        sys.executable,
        str(ROOT / "scripts" / "study.py"),
        "--methods",
        "learn15",
        "--seeds",
        "0",
        "1",
        "--budget",
        f"learn15={BUDGET}",
        "--option",
        "learn15:n_held_out=30",
        f"learn15:round_size={ROUND}",
        "--out",
        str(out),
        "--num-cpus",
        "2",
        "--no-figures",
        *extra,
    ]


def _curves(out: Path) -> dict[int, list[dict]]:
    curves = {}
    for seed in (0, 1):
        path = out / "runs" / "learn15" / f"seed_{seed}" / "state.json"
        if path.exists():
            curves[seed] = json.loads(path.read_text())["curve"]
    return curves


@pytest.fixture(scope="module")
def cluster():
    """A one-node Ray cluster on this machine (Ray's own test cluster), shared by the tests
    that connect to one by its address: the resumed study and the search."""
    from ray.cluster_utils import Cluster

    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 2})
    yield cluster
    cluster.shutdown()


@pytest.mark.slow
def test_killed_study_resumes_on_a_cluster_and_finishes_every_trial_without_redoing_any(
    tmp_path, cluster
):
    """A study on a Ray of its own, killed (SIGKILL) after a round, then resumed with
    `--address` on a running cluster instead of starting Ray: the resumed part connects
    there and finishes every trial, keeping the rounds done before the kill."""
    out = tmp_path / "study"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    first = subprocess.Popen(
        _study(out),
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # its own process group: the kill takes Ray's processes too
    )
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and first.poll() is None:
        done = [c[-1]["throws"] for c in _curves(out).values() if c]
        if any(t >= ROUND for t in done):
            break
        time.sleep(0.1)
    assert first.poll() is None, "the study ended before it could be killed"
    os.killpg(first.pid, signal.SIGKILL)
    first.wait()
    before = _curves(out)
    assert any(c[-1]["throws"] >= ROUND for c in before.values())
    assert not all(c[-1]["throws"] == BUDGET for c in before.values()) or len(before) < 2

    second = subprocess.run(
        _study(out, "--resume", "--address", cluster.address),
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert second.returncode == 0, second.stdout[-3000:] + second.stderr[-3000:]
    assert f"Connecting to existing Ray cluster at address: {cluster.address}" in (
        second.stdout + second.stderr
    )
    after = _curves(out)
    for seed in (0, 1):
        throws = [row["throws"] for row in after[seed]]
        assert throws == list(range(0, BUDGET + 1, ROUND))  # complete, each round once
        # the rounds done before the kill were kept, not run again: same timings
        kept = before.get(seed, [])
        assert [r["round_s"] for r in after[seed][: len(kept)]] == [r["round_s"] for r in kept]
    from ray.tune import ExperimentAnalysis

    analysis = ExperimentAnalysis(str(out / "tune" / "study"))
    assert sorted(t.status for t in analysis.trials) == ["TERMINATED", "TERMINATED"]
    from baselines.study.tidy import read_tidy

    rows = read_tidy(out / "study.csv")
    assert sorted((r["seed"], r["throws"]) for r in rows) == [
        (s, t) for s in (0, 1) for t in range(0, BUDGET + 1, ROUND)
    ]
    record = json.loads((out / "study.json").read_text())
    assert len(record["parts"]) == 2
    report = (out / "report" / "report.md").read_text()
    assert "learn15" in report and "IQM" in report


@pytest.mark.slow
def test_search_writes_a_tuned_yaml_that_loads(tmp_path, cluster):
    """On the running cluster (connected by its address, in this process)."""
    from baselines.rl.hyperparams import load_hyperparams, parse_policy_kwargs
    from baselines.study.search import SEARCH_SPACES, tune_hyperparams

    def search(resume=False):
        return tune_hyperparams(
            "ppo",
            tmp_path / "search",
            n_trials=2,
            budget=256,  # two rollouts: the evaluation at 256 follows one update
            options={
                "overrides": {"n_steps": 64, "batch_size": 64, "n_epochs": 1},
                "eval_freq": 256,
                "n_eval_baskets": 4,
            },
            address=cluster.address,
            tuned_out=tmp_path / "ppo_tuned.yml",
            resume=resume,
        )

    path = search()
    entry = load_hyperparams("ppo", path)
    packaged = load_hyperparams("ppo")
    (low, high) = SEARCH_SPACES["ppo"]["learning_rate"][1:]
    assert low <= entry["learning_rate"] <= high
    log_std = parse_policy_kwargs(entry["policy_kwargs"])["log_std_init"]
    assert (
        SEARCH_SPACES["ppo"]["log_std_init"][1]
        <= log_std
        <= SEARCH_SPACES["ppo"]["log_std_init"][2]
    )
    assert entry["learning_rate"] != packaged["learning_rate"]
    untouched = {k: v for k, v in packaged.items() if k not in ("learning_rate", "policy_kwargs")}
    assert {k: entry[k] for k in untouched} == untouched
    # the best of the trials: the one whose run's final evaluation has the smallest error
    from baselines.study.registry import get_method

    finals = []
    for folder in (tmp_path / "search" / "runs").iterdir():
        final = get_method("ppo").curve(folder / "run")[-1]
        assert final["throws"] == 256
        lr = load_hyperparams("ppo", folder / "hyperparams.yml")["learning_rate"]
        finals.append((final["mean_error_cm"], lr))
    assert len(finals) == 2 and finals[0][1] != finals[1][1]
    assert min(finals)[1] == entry["learning_rate"]
    assert "best of 2 trials" in path.read_text()
    # resuming the finished search restores it: no trial runs again, the same file results
    text = path.read_text()
    stamps = {p: p.stat().st_mtime_ns for p in (tmp_path / "search" / "runs").rglob("*.npz")}
    assert search(resume=True) == path and path.read_text() == text
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    assert len(list((tmp_path / "search" / "runs").iterdir())) == 2
