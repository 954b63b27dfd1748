"""baselines.rl: wrappers, hyperparameters, training and resuming, the agent record, load."""

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import throw_env  # noqa: F401
from baselines.rl import agent as rl_agent
from baselines.rl import callbacks, hyperparams, wrappers
from baselines.rl.curves import read_curve
from baselines.rl.train import coarse_knots, eval_baskets, train
from throw_env.codec import ActionBox

from .conftest import train_tiny_ppo

ROOT = Path(__file__).resolve().parents[2]
TINY_PPO = {"n_steps": 64, "batch_size": 64, "n_epochs": 2}
TINY_SAC = {"learning_starts": 64, "batch_size": 32, "buffer_size": 2000}
SHIPPED = rl_agent.shipped_agent_paths()
SHIPPED_ACTIONS = Path(__file__).with_name("shipped_agent_actions.npz")
"""Actions of the shipped agents on 10 baskets, as they acted when they were trained."""


# ----------------------------------------------------------------------- wrappers
def test_library_box_contains_every_example_and_maps_affinely(joint_library_05):
    from baselines.interpolation import NearestExample

    env = gym.make("BasketThrow-v0")
    codec = env.unwrapped.codec
    examples = NearestExample(knots=codec.knots).fit(joint_library_05)
    actions, clipped = codec.encode_batch(examples.synthesize_batch(joint_library_05.goals))
    assert not clipped.any()
    box = wrappers.library_box(codec)
    assert box.low.shape == box.high.shape == (338,)
    assert np.all(box.low <= actions.min(0)) and np.all(actions.max(0) <= box.high)
    assert np.all(box.high - box.low >= 2 * wrappers.DEFAULT_MIN_HALF_WIDTH - 1e-12)
    wrapped = wrappers.LibraryBox(env, box=box)
    assert wrapped.action_space == env.action_space and wrapped.box is box
    np.testing.assert_array_equal(wrapped.action(-np.ones(338)), box.low.astype(np.float32))
    np.testing.assert_array_equal(wrapped.action(np.ones(338)), box.high.astype(np.float32))
    with pytest.raises(ValueError, match="margin"):
        wrappers.library_box(codec, margin=-1.0)
    with pytest.raises(ValueError, match="entries"):
        wrappers.LibraryBox(env, box=ActionBox(-np.ones(3), np.ones(3)))


def test_fixed_baskets_cycle_and_make_env_is_seeded():
    baskets = eval_baskets(3)
    np.testing.assert_array_equal(baskets, eval_baskets(3))
    env = wrappers.FixedBaskets(gym.make("BasketThrow-v0"), baskets)
    seen = [env.reset()[0] for _ in range(4)]
    np.testing.assert_allclose(seen[0], baskets[0].astype(np.float32))
    np.testing.assert_allclose(seen[3], seen[0])
    v1 = wrappers.make_env(2, seed=7, subproc=False)
    v2 = wrappers.make_env(2, seed=7, subproc=False)
    np.testing.assert_array_equal(v1.reset(), v2.reset())
    assert v1.action_space.shape == (338,) and v1.get_attr("render_mode") == [None, None]
    with pytest.raises(ValueError, match="n_envs"):
        wrappers.make_env(0)


# -------------------------------------------------------------------- hyperparams
@pytest.mark.parametrize("algo", list(hyperparams.ALGOS))
def test_hyperparameter_files_load_safely_in_rl_zoo_format(algo):
    hp = hyperparams.load_hyperparams(algo)
    assert hp["policy"] == "MlpPolicy" and isinstance(hp["n_timesteps"], float)
    assert hyperparams.library_box_kwargs(hp) == {
        "grid": 0.5,
        "margin": 0.1,
        "min_half_width": 0.002,
    }
    kwargs = hyperparams.algo_kwargs(hp, 338, seed=3)
    assert kwargs["seed"] == 3 and isinstance(kwargs["policy_kwargs"], dict)
    assert isinstance(kwargs["learning_rate"], float)
    assert ("action_noise" in kwargs) == (algo == "td3")
    assert hyperparams.ALGOS[algo].__name__ == algo.upper()


def test_algorithm_table_and_unknown_names():
    assert list(hyperparams.ALGOS) == ["ppo", "sac", "td3"]
    with pytest.raises(ValueError, match="algo"):
        hyperparams.load_hyperparams("a2c")
    with pytest.raises(ValueError, match="not supported"):
        hyperparams.library_box_kwargs({"env_wrapper": ["gymnasium.wrappers.ClipAction"]})
    with pytest.raises(ValueError, match="takes grid"):
        hyperparams.library_box_kwargs({"env_wrapper": [{hyperparams.LIBRARY_BOX: {"mar": 1}}]})
    assert hyperparams.library_box_kwargs({}) is None


def test_policy_kwargs_are_parsed_without_eval():
    import torch.nn as nn

    parse = hyperparams.parse_policy_kwargs
    assert parse(
        "dict(log_std_init=-2.0, ortho_init=True, net_arch=dict(pi=[256, 256], vf=[64, 64]))"
    ) == {"log_std_init": -2.0, "ortho_init": True, "net_arch": {"pi": [256, 256], "vf": [64, 64]}}
    assert parse("dict(activation_fn=nn.ReLU, net_arch=[64])")["activation_fn"] is nn.ReLU
    assert parse("{'activation_fn': th.nn.Tanh, 'x': (1, None)}") == {
        "activation_fn": nn.Tanh,
        "x": (1, None),
    }
    for bad in (
        "__import__('os').system('true')",
        "dict(a=os.system)",
        "dict(a=nn.Module)",
        "dict(**other)",
        "dict(a=1 + 2)",
        "dict(a=lambda: 0)",
        "dict([('a', 1)])",
        "[1, 2]",
        "dict(a=",
    ):
        with pytest.raises(ValueError, match="policy_kwargs"):
            parse(bad)


# -------------------------------------------------------------------------- train
def test_evaluation_history_is_restored_up_to_the_checkpoint(tmp_path):
    from stable_baselines3.common.vec_env import DummyVecEnv

    path = tmp_path / "evaluations.npz"
    results = np.array([[-0.3, -0.1], [-0.05, -0.05], [-0.2, -0.4]])
    np.savez(
        path,
        timesteps=[100, 200, 300],
        results=results,
        ep_lengths=np.ones((3, 2), int),
        successes=results > -0.08,
    )
    cb = callbacks.ThrowEvalCallback(DummyVecEnv([lambda: gym.make("BasketThrow-v0")]))
    assert cb.restore(tmp_path / "none.npz", 200) == 0 and cb.evaluations_timesteps == []
    assert cb.restore(path, 200) == 2
    assert cb.evaluations_timesteps == [100, 200]
    assert cb.evaluations_results == [[-0.3, -0.1], [-0.05, -0.05]]
    assert cb.evaluations_successes == [[False, False], [True, True]]
    # the best model on disk may come from an evaluation after the checkpoint
    assert cb.best_mean_reward == pytest.approx(-0.05)


@pytest.mark.parametrize("algo,overrides", [("ppo", TINY_PPO), ("sac", TINY_SAC)])
def test_short_run_trains_records_loads_and_resumes(tmp_path, algo, overrides):
    out = tmp_path / algo
    settings = dict(
        seed=1,
        out=out,
        n_envs=2,
        subproc=False,
        eval_freq=128,
        n_eval_baskets=4,
        checkpoint_freq=128,
        progress_bar=False,
        overrides=overrides,
    )
    r1 = train(algo, 256, **settings)
    assert r1.total_timesteps == 256
    for name in ("final_model.zip", "best_model.zip", "evaluations.npz", "train_meta.json"):
        assert (out / name).exists(), name
    assert list((out / "tb").iterdir())
    assert [c["timesteps"] for c in read_curve(out / "evaluations.npz")] == [128, 256]
    ckpt = callbacks.latest_checkpoint(out)
    assert ckpt is not None and ckpt.name == "rl_model_256_steps.zip"
    if algo == "sac":
        assert callbacks.replay_buffer_path(ckpt).exists()

    record = rl_agent.read_record(out / "train_meta.json")
    env = gym.make("BasketThrow-v0")
    box = wrappers.library_box(env.unwrapped.codec)
    assert record["complete"] and record["algo"] == algo and record["narrow"]
    assert record["codec"] == env.unwrapped.codec.to_dict() and record["box"] == box.to_dict()
    assert record["total_timesteps"] == 256 and record["torch_threads"] == 1

    agent = rl_agent.load(out / "best_model.zip")
    assert agent.metadata["best_model_timesteps"] in (128, 256)
    actions, state = agent.predict(eval_baskets(5).astype(np.float32))
    assert state is None and actions.shape == (5, 338) and actions.dtype == np.float32
    assert np.all(actions >= box.low.astype(np.float32) - 1e-6)
    assert np.all(actions <= box.high.astype(np.float32) + 1e-6)
    assert rl_agent.load(ckpt).codec == agent.codec

    r2 = train(algo, 384, **settings, resume=True)
    assert r2.resumed_from == ckpt and r2.total_timesteps == 384
    assert [c["timesteps"] for c in read_curve(out / "evaluations.npz")] == [128, 256, 384]
    assert r2.metadata["wall_time_s_total"] > r2.metadata["wall_time_s_this_run"]


def test_agent_on_a_coarser_action_space_and_bare_zips(tmp_path):
    knots = coarse_knots(8)
    assert len(knots) - 12 <= 8
    n_actions = 7 * (len(knots) - 6) + 2
    train_tiny_ppo(tmp_path / "run", knots=knots)
    agent = rl_agent.load(tmp_path / "run" / "best_model.zip")
    np.testing.assert_array_equal(agent.codec.knots, knots)
    assert agent.box.low.shape == (n_actions,)
    actions, _ = agent.predict(eval_baskets(3).astype(np.float32))
    assert actions.shape == (3, n_actions)
    env = agent.make_env()
    assert env.unwrapped.codec == agent.codec
    with pytest.raises(ValueError, match="codec"):
        agent.make_env(knots=None)
    with pytest.raises(ValueError, match="codec"):
        rl_agent.load(tmp_path / "run" / "best_model.zip", codec=agent.codec)

    bare = tmp_path / "bare" / "model.zip"
    bare.parent.mkdir()
    shutil.copy(tmp_path / "run" / "best_model.zip", bare)
    with pytest.raises(ValueError, match="no agent record"):
        rl_agent.load(bare)
    raw = rl_agent.load(bare, codec=agent.codec)
    assert raw.box is None and raw.metadata["algo"] == "ppo" and not raw.metadata["narrow"]
    boxed = rl_agent.load(bare, codec=agent.codec, box=agent.box)
    np.testing.assert_array_equal(boxed.predict(eval_baskets(3))[0], actions)
    with pytest.raises(ValueError, match="action"):
        rl_agent.load(bare, codec=gym.make("BasketThrow-v0").unwrapped.codec)
    # a record of another format is refused, unless codec and box are given
    (bare.parent / "model.json").write_text(json.dumps({"algo": "ppo", "narrow": True}))
    with pytest.raises(ValueError, match="format"):
        rl_agent.load(bare)
    assert rl_agent.load(bare, codec=agent.codec, box=agent.box).box is agent.box
    with pytest.raises(ValueError, match="n_interior"):
        coarse_knots(-1)


def test_export_copies_the_weights_and_writes_the_record(tmp_path):
    train_tiny_ppo(tmp_path / "run")
    zip_path = rl_agent.export_agent(tmp_path / "run", tmp_path / "agents", name="tiny")
    source = (tmp_path / "run" / "best_model.zip").read_bytes()
    assert zip_path.read_bytes() == source
    record = json.loads((tmp_path / "agents" / "tiny.json").read_text())
    assert record["format"] == rl_agent.RECORD_FORMAT
    assert record["best_model_timesteps"] in (64, 128) and len(record["curve"]) == 2
    assert (tmp_path / "agents" / "tiny_curve.csv").exists()
    agent = rl_agent.load(zip_path)
    assert agent.metadata["curve"] == record["curve"] and agent.box is not None


@pytest.mark.slow
def test_killed_training_resumes_from_its_last_checkpoint(tmp_path):
    """SubprocVecEnv run of scripts/train_rl.py killed mid-run continues with --resume."""
    import yaml
    from stable_baselines3 import PPO

    hp = hyperparams.load_hyperparams("ppo")
    hp.update(TINY_PPO)
    conf = tmp_path / "ppo_tiny.yml"
    conf.write_text(yaml.safe_dump({"BasketThrow-v0": hp}))
    out = tmp_path / "run"
    cmd = [
        sys.executable,
        str(ROOT / "scripts" / "train_rl.py"),
        *("--algo", "ppo", "--timesteps", "1280", "--seed", "2", "--out", str(out)),
        *("--hyperparams", str(conf), "--checkpoint-freq", "128", "--eval-freq", "256"),
        *("--n-eval-baskets", "4", "--no-progress"),
    ]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    try:
        deadline = time.time() + 120
        while time.time() < deadline and proc.poll() is None:
            ck = callbacks.latest_checkpoint(out)
            if ck is not None and callbacks.checkpoint_timesteps(ck) >= 512:
                break
            time.sleep(0.2)
        assert proc.poll() is None, "training ended before it could be killed"
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    ckpt = callbacks.latest_checkpoint(out)
    steps = callbacks.checkpoint_timesteps(ckpt)
    assert 512 <= steps < 1280 and not (out / "final_model.zip").exists()
    # the record written at the start makes the killed run's checkpoints loadable
    assert not rl_agent.read_record(out / "train_meta.json")["complete"]
    assert rl_agent.load(ckpt).model.num_timesteps == steps

    digest = hashlib.sha256(ckpt.read_bytes()).hexdigest()
    result = subprocess.run(
        [*cmd, "--resume"], env=env, capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert f"resuming from {ckpt} at {steps} throws" in result.stdout
    assert PPO.load(out / "final_model.zip", device="cpu").num_timesteps == 1280
    # nothing before the checkpoint was lost: it is untouched, training went on from its
    # step count, and the evaluation history up to it is kept
    assert hashlib.sha256(ckpt.read_bytes()).hexdigest() == digest
    assert (out / "checkpoints" / f"rl_model_{steps + 128}_steps.zip").exists()
    ts = [c["timesteps"] for c in read_curve(out / "evaluations.npz")]
    assert ts == list(range(256, 1281, 256))


# ------------------------------------------------------------------ shipped agents
def test_the_default_agent_comes_first_and_is_the_156_dim_one():
    assert [p.stem for p in SHIPPED] == ["ppo_basket_throw", "ppo_basket_throw_338"]
    assert rl_agent.shipped_agent_path() == SHIPPED[0]


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_agent_loads_from_its_record_alone_and_acts_as_it_did(path, monkeypatch):
    """load() builds no library and no env; the actions are the ones the agent was trained
    to take (float32 rounding of another CPU's matrix products aside)."""
    import throw_env.demos

    def refuse(*args, **kwargs):
        raise AssertionError("load() must not build a library or an env")

    with monkeypatch.context() as m:
        m.setattr(throw_env.demos, "make_library", refuse)
        m.setattr(gym, "make", refuse)
        agent = rl_agent.load(path)
    meta = agent.metadata
    for key in ("seed", "total_timesteps", "best_model_timesteps", "wall_time_s_total"):
        assert meta[key] is not None, key
    assert meta["algo"] == "ppo" and meta["narrow"] and agent.box is not None
    assert agent.codec.size == {"ppo_basket_throw": 156, "ppo_basket_throw_338": 338}[path.stem]
    expected = np.load(SHIPPED_ACTIONS)
    actions, state = agent.predict(expected["observations"])
    assert state is None and actions.dtype == np.float32
    np.testing.assert_allclose(actions, expected[path.stem], rtol=0, atol=2e-6)

    env = agent.make_env()
    obs, _ = env.reset(seed=0)
    action, _ = agent.predict(obs)
    assert action.shape == (agent.codec.size,) and env.action_space.contains(action)
    *_, info = env.step(action)
    assert np.isfinite(info["error_m"])


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_stored_agent_box_equals_the_recomputed_one(path):
    record = rl_agent.read_record(path.with_suffix(".json"))
    made_by = {k: v for k, v in record["box_made_by"].items() if k != "function"}
    agent = rl_agent.load(path)
    recomputed = wrappers.library_box(agent.codec, **made_by)
    assert record["box"] == recomputed.to_dict()
    np.testing.assert_array_equal(agent.box.low, recomputed.low)
    np.testing.assert_array_equal(agent.box.high, recomputed.high)
