"""Resuming continues the run: its own checkpoints only (SHA-256 in the run's record), new
baskets, every part's logs, summed wall time, and the uninterrupted run's step count and
evaluation curve even after kills."""

import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from baselines.rl import agent as rl_agent
from baselines.rl import hyperparams, runlog
from baselines.rl.curves import read_curve
from baselines.rl.record import RUN_RECORD, zip_timesteps
from baselines.rl.train import (
    TrainConfig,
    build_envs,
    continue_model,
    resolve_config,
    resume_model,
    target_timesteps,
    train,
)
from baselines.rl.vecenv import make_env

from .test_untrusted_files import _crafted_zip

ROOT = Path(__file__).resolve().parents[2]
TINY = {"n_steps": 64, "batch_size": 64, "n_epochs": 1}
"""Rollouts of 64 steps x 2 envs = 128 throws."""
SETTINGS = dict(
    seed=3,
    n_envs=2,
    eval_freq=128,
    n_eval_baskets=2,
    checkpoint_freq=128,
    progress_bar=False,
    overrides=TINY,
)


@pytest.fixture(scope="module")
def run_256(tmp_path_factory):
    """A finished 256-throw PPO run (checkpoints at 128 and 256), copied per test."""
    out = tmp_path_factory.mktemp("run") / "run"
    train(TrainConfig("ppo", 256, out=out, **SETTINGS))
    return out


@pytest.fixture
def run(run_256, tmp_path):
    import shutil

    out = tmp_path / "run"
    shutil.copytree(run_256, out)
    return out


def test_the_run_length_is_whole_rollouts():
    assert target_timesteps(300_000, 0, 2048) == 301_056
    assert target_timesteps(1280, 0, 128) == 1280 == target_timesteps(1280, 512, 128)
    assert target_timesteps(256, 384, 128) == 384  # already past it: no more throws


def test_a_resumed_run_draws_new_baskets(run):
    cfg = resolve_config(TrainConfig("ppo", 512, 3, run, n_envs=2, overrides=TINY))
    model, ckpt, _ = resume_model(cfg)
    assert ckpt.name == "rl_model_256_steps.zip"
    env, eval_env = build_envs(cfg, run / "monitor" / "probe", 256)
    continue_model(model, cfg, env, None, 256)
    first = model.env.reset()
    np.testing.assert_array_equal(first, make_env(2, 3 + 256).reset())
    np.testing.assert_array_equal(first, make_env(2, 3 + 256, vec_env="dummy").reset())
    assert not np.array_equal(first, make_env(2, 3).reset())
    env.close()
    eval_env.close()


def test_resume_loads_only_the_runs_own_unchanged_checkpoints(run, capsys):
    ckpt_dir = run / "checkpoints"
    marker = run / "marker"
    # a zip the run did not write, with more throws: never unpickled
    _crafted_zip(ckpt_dir / "rl_model_9984_steps.zip", marker)
    # the newest own checkpoint changed after it was written (still a valid zip)
    newest = ckpt_dir / "rl_model_256_steps.zip"
    with zipfile.ZipFile(newest, "a") as z:
        z.writestr("extra", "changed")
    result = train(TrainConfig("ppo", 384, out=run, resume=True, **SETTINGS))
    said = capsys.readouterr().out
    assert not marker.exists()
    assert "rl_model_9984_steps.zip is not in the run's record" in said
    assert "rl_model_256_steps.zip does not have the SHA-256" in said
    assert result.resumed_from == ckpt_dir / "rl_model_128_steps.zip"
    assert result.total_timesteps == 384
    assert [c["timesteps"] for c in read_curve(run / "evaluations.npz")] == [128, 256, 384]
    record = json.loads((run / RUN_RECORD).read_text())
    assert sorted(record["checkpoints"]) == [f"rl_model_{n}_steps.zip" for n in (128, 256, 384)]


def test_a_recorded_checkpoint_that_does_not_load_falls_back(run, capsys):
    broken = run / "checkpoints" / "rl_model_256_steps.zip"
    with zipfile.ZipFile(broken, "w") as z:
        z.writestr("data", "{not json")
    record = json.loads((run / RUN_RECORD).read_text())
    from baselines.outputs import sha256_file

    record["checkpoints"][broken.name]["sha256"] = sha256_file(broken)
    (run / RUN_RECORD).write_text(json.dumps(record))
    result = train(TrainConfig("ppo", 256, out=run, resume=True, **SETTINGS))
    assert f"checkpoint {broken} does not load" in capsys.readouterr().out
    assert result.resumed_from.name == "rl_model_128_steps.zip"
    assert result.total_timesteps == 256


def _wait_for_checkpoint(
    proc, out: Path, at_least: int, n_segments: int, timeout: float = 120
) -> int:
    """Wait until the run's record, written by its part ``n_segments``, lists a checkpoint
    of ``at_least`` throws; return the newest one's throws."""
    deadline = time.time() + timeout
    while time.time() < deadline and proc.poll() is None:
        try:
            record = json.loads((out / RUN_RECORD).read_text())
        except (OSError, ValueError):
            record = {}
        listed = record.get("checkpoints") or {}
        newest = max((e["timesteps"] for e in listed.values()), default=0)
        if len(record.get("segments") or []) == n_segments and newest >= at_least:
            return newest
        time.sleep(0.05)
    raise AssertionError(f"no checkpoint of {at_least} throws before the run ended")


def _kill(proc) -> None:
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)


@pytest.mark.slow
def test_a_run_killed_twice_finishes_like_an_uninterrupted_one(tmp_path):
    """scripts/train_rl.py (on the native vector env) killed (SIGKILL) in its first and in
    its resumed part, then resumed again: the step count, the evaluation timesteps and the
    files are those of an uninterrupted run."""
    import yaml

    hp = hyperparams.load_hyperparams("ppo")
    hp.update(TINY)
    conf = tmp_path / "ppo_tiny.yml"
    conf.write_text(yaml.safe_dump({"BasketThrow-v0": hp}))
    out = tmp_path / "run"
    cmd = [
        sys.executable,
        str(ROOT / "scripts" / "train_rl.py"),
        *("--algo", "ppo", "--timesteps", "768", "--seed", "2", "--out", str(out)),
        *("--hyperparams", str(conf), "--checkpoint-freq", "128", "--eval-freq", "256"),
        *("--n-eval-baskets", "2", "--no-progress"),
    ]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    kill_points, procs = [], []
    try:
        for part, (extra, at_least) in enumerate((([], 256), (["--resume"], 512))):
            proc = subprocess.Popen(
                cmd + extra,
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
            )
            procs.append(proc)
            kill_points.append(_wait_for_checkpoint(proc, out, at_least, part + 1))
            _kill(proc)
    finally:
        for proc in procs:
            if proc.poll() is None:
                _kill(proc)
    assert not (out / "final_model.pt").exists()
    assert not json.loads((out / RUN_RECORD).read_text())["complete"]
    assert (out / ".lock").exists()  # left by the killed run, taken over below

    result = subprocess.run(
        [*cmd, "--resume"], env=env, capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert "taking over the lock" in result.stderr

    straight = train(
        TrainConfig(
            "ppo",
            768,
            seed=2,
            out=tmp_path / "straight",
            n_envs=2,
            eval_freq=256,
            n_eval_baskets=2,
            checkpoint_freq=128,
            progress_bar=False,
            hyperparams=conf,
        )
    )
    record = json.loads((out / RUN_RECORD).read_text())
    assert zip_timesteps(out / "final_model.zip") == 768 == straight.total_timesteps
    assert record["total_timesteps"] == 768 == record["segments"][-1]["to_timesteps"]
    curve = [c["timesteps"] for c in read_curve(out / "evaluations.npz")]
    assert curve == [c["timesteps"] for c in read_curve(straight.evaluations_path)]
    assert curve == [256, 512, 768]
    starts = [s["from_timesteps"] for s in record["segments"]]
    assert len(starts) == 3 and starts[0] == 0 and starts[1] < starts[2]
    assert starts[1] >= kill_points[0] >= 256 and starts[2] >= kill_points[1] >= 512
    assert [s["complete"] for s in record["segments"]] == [False, False, True]
    # every part's logs are kept, and the wall time is the parts' sum
    for s in record["segments"]:
        assert (out / s["monitor"]).is_dir() and list((out / s["monitor"]).glob("*.csv"))
    assert record["wall_time_s_total"] == pytest.approx(
        sum(s["wall_time_s"] for s in record["segments"])
    )
    assert record["wall_time_s_total"] > record["wall_time_s_this_run"] > 0
    assert (
        sorted(record["checkpoints"])
        == sorted(p.name for p in runlog.checkpoints(out))
        == sorted(f"rl_model_{n}_steps.zip" for n in range(128, 769, 128))
    )
    assert rl_agent.load(out / "final_model.pt").metadata["model_timesteps"] == 768
    assert not (out / ".lock").exists() and not list(out.glob(".*.tmp*"))
    assert not list((out / "checkpoints").glob(".*"))
