"""baselines.sb3: env factory, wrappers, hyperparameters, train / save / load / resume."""

import os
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
from baselines import sb3

from .conftest import train_tiny_ppo

ROOT = Path(__file__).resolve().parents[2]
TINY_PPO = {"n_steps": 64, "batch_size": 64, "n_epochs": 2}
TINY_SAC = {"learning_starts": 64, "batch_size": 32, "buffer_size": 2000}


def test_library_box_contains_every_example_and_maps_affinely():
    from baselines.interpolation import NearestExample
    from baselines.policies import encode_batch
    from throw_env.demos import make_library

    env = gym.make("BasketThrow-v0")
    library = make_library(0.5, space="joint")
    examples = NearestExample(knots=env.unwrapped.knots).fit(library)
    actions, clipped = encode_batch(env, examples.synthesize_batch(library.goals))
    assert not clipped.any()
    low, high = sb3.library_box()
    assert low.shape == high.shape == (338,)
    assert np.all(low <= actions.min(0)) and np.all(actions.max(0) <= high)
    assert np.all(high - low >= 2 * sb3.DEFAULT_MIN_HALF_WIDTH - 1e-12)
    wrapped = sb3.LibraryBox(env, low=low, high=high)
    assert wrapped.action_space == env.action_space
    np.testing.assert_allclose(wrapped.action(-np.ones(338)), low.astype(np.float32))
    np.testing.assert_allclose(wrapped.action(np.ones(338)), high.astype(np.float32))
    with pytest.raises(ValueError):
        sb3.library_box(margin=-1.0)


def test_fixed_baskets_cycle_and_make_env_is_seeded():
    baskets = sb3.eval_baskets(3)
    np.testing.assert_array_equal(baskets, sb3.eval_baskets(3))
    env = sb3.FixedBaskets(gym.make("BasketThrow-v0"), baskets)
    seen = [env.reset()[0] for _ in range(4)]
    np.testing.assert_allclose(seen[0], baskets[0].astype(np.float32))
    np.testing.assert_allclose(seen[3], seen[0])
    v1 = sb3.make_env(2, seed=7, subproc=False)
    v2 = sb3.make_env(2, seed=7, subproc=False)
    np.testing.assert_array_equal(v1.reset(), v2.reset())
    assert v1.action_space.shape == (338,) and v1.get_attr("render_mode") == [None, None]
    with pytest.raises(ValueError):
        sb3.make_env(0)


@pytest.mark.parametrize("algo", sb3.ALGOS)
def test_hyperparameter_files_are_rl_zoo_format(algo):
    hp = sb3.load_hyperparams(algo)
    assert hp["policy"] == "MlpPolicy" and float(hp["n_timesteps"]) > 0
    kwargs = sb3._algo_kwargs(hp, 338, seed=3)
    assert kwargs["seed"] == 3 and isinstance(kwargs["policy_kwargs"], dict)
    if algo == "td3":
        assert kwargs["action_noise"] is not None
    with pytest.raises(ValueError, match="algo"):
        sb3.load_hyperparams("a2c")


@pytest.mark.parametrize("algo,overrides", [("ppo", TINY_PPO), ("sac", TINY_SAC)])
def test_short_run_trains_saves_loads_and_resumes(tmp_path, algo, overrides):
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
    r1 = sb3.train(algo, 256, **settings)
    assert r1.total_timesteps == 256
    for name in ("final_model.zip", "best_model.zip", "evaluations.npz", "train_meta.json"):
        assert (out / name).exists(), name
    assert list((out / "tb").iterdir())
    curve = sb3.read_curve(out / "evaluations.npz")
    assert [c["timesteps"] for c in curve] == [128, 256]
    assert 0 <= curve[-1]["success_rate"] <= 1
    ckpt = sb3.latest_checkpoint(out)
    assert ckpt is not None and ckpt.name == "rl_model_256_steps.zip"
    if algo == "sac":
        assert (out / "checkpoints" / "rl_model_replay_buffer_256_steps.pkl").exists()

    agent = sb3.load(out / "best_model.zip")
    obs = sb3.eval_baskets(5).astype(np.float32)
    actions, state = agent.predict(obs)
    assert state is None and actions.shape == (5, 338) and np.all(np.abs(actions) <= 1)
    low, _high = agent.box
    assert np.all(actions >= low.astype(np.float32) - 1e-6)

    r2 = sb3.train(algo, 384, **settings, resume=True)
    assert r2.resumed_from == ckpt and r2.total_timesteps == 384
    assert [c["timesteps"] for c in sb3.read_curve(out / "evaluations.npz")] == [128, 256, 384]


@pytest.mark.slow
def test_killed_training_resumes_from_its_last_checkpoint(tmp_path):
    """SubprocVecEnv run of scripts/train_rl.py killed mid-run continues with --resume."""
    import yaml

    hp = sb3.load_hyperparams("ppo")
    hp.update(TINY_PPO)
    conf = tmp_path / "ppo_tiny.yml"
    conf.write_text(yaml.safe_dump({"BasketThrow-v0": {k: v for k, v in hp.items()}}))
    out = tmp_path / "run"
    cmd = [
        sys.executable,
        str(ROOT / "scripts" / "train_rl.py"),
        "--algo",
        "ppo",
        "--timesteps",
        "1280",
        "--seed",
        "2",
        "--out",
        str(out),
        "--hyperparams",
        str(conf),
        "--checkpoint-freq",
        "128",
        "--eval-freq",
        "256",
        "--n-eval-baskets",
        "4",
        "--no-progress",
    ]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    try:
        deadline = time.time() + 120
        while time.time() < deadline and proc.poll() is None:
            ck = sb3.latest_checkpoint(out)
            if ck is not None and int(ck.stem.split("_")[2]) >= 512:
                break
            time.sleep(0.2)
        assert proc.poll() is None, "training ended before it could be killed"
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    ckpt = sb3.latest_checkpoint(out)
    steps = int(ckpt.stem.split("_")[2])
    assert 512 <= steps < 1280 and not (out / "final_model.zip").exists()

    import hashlib

    from stable_baselines3 import PPO

    digest = hashlib.sha256(ckpt.read_bytes()).hexdigest()
    kept = PPO.load(ckpt, device="cpu")
    assert kept.num_timesteps == steps
    result = subprocess.run(
        [*cmd, "--resume"], env=env, capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert f"resuming from {ckpt} at {steps} throws" in result.stdout
    final = PPO.load(out / "final_model.zip", device="cpu")
    assert final.num_timesteps == 1280
    # nothing before the checkpoint was lost: it is untouched, training went on from its
    # step count, and the evaluation history up to it is kept
    assert hashlib.sha256(ckpt.read_bytes()).hexdigest() == digest
    assert (out / "checkpoints" / f"rl_model_{steps + 128}_steps.zip").exists()
    ts = [c["timesteps"] for c in sb3.read_curve(out / "evaluations.npz")]
    assert ts == list(range(256, 1281, 256))


SHIPPED = [sb3.shipped_agent_path(), *sb3.shipped_extra_agent_paths()]


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_agent_loads_and_acts_on_the_env_action_space(path):
    if not path.exists():
        pytest.skip("no shipped agent")
    agent = sb3.load(path)
    assert agent.metadata["algo"] in sb3.ALGOS and agent.metadata["total_timesteps"] > 0
    env = agent.make_env()
    obs, _ = env.reset(seed=0)
    action, _ = agent.predict(obs)
    assert env.action_space.contains(action)
    *_, info = env.step(action)
    assert np.isfinite(info["error_m"])


@pytest.mark.slow
@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_shipped_agent_performs_on_unseen_baskets_as_its_metadata_says(path):
    """Fresh baskets (a seed used nowhere else); env.step equals the batch judge."""
    if not path.exists():
        pytest.skip("no shipped agent")
    from baselines.compare import evaluate_policy_physics
    from baselines.policies import decode_actions
    from throw_env.batch import evaluate_movements

    agent = sb3.load(path)
    env = agent.make_env()
    rng = np.random.default_rng(987654)
    goals = rng.uniform([1.2, 0.1], [5.2, 2.1], size=(60, 2))
    errors, _ = evaluate_policy_physics(agent, env, goals, n_workers=1)
    # the same actions through env.step (batched and single torch forward passes differ
    # by float32 rounding, so take the batch's actions)
    actions, _ = agent.predict(goals[:3].astype(np.float32))
    step_errors = []
    for g, a in zip(goals[:3], actions, strict=True):
        env.reset(options={"basket": g})
        *_, info = env.step(a)
        step_errors.append(info["error_m"])
    coef, durations, phases = decode_actions(env, actions)
    batch = evaluate_movements(goals[:3], coef, durations, phases, env.unwrapped.knots, n_workers=1)
    np.testing.assert_allclose(batch.error_m, step_errors, rtol=0, atol=1e-10)
    # a batch of another size changes the actions by float32 rounding only
    np.testing.assert_allclose(errors[:3], step_errors, rtol=0, atol=1e-4)
    best = min(c["mean_error_cm"] for c in agent.metadata["curve"])
    assert errors.mean() * 100 < 1.5 * best + 2.0


def test_agent_on_a_coarser_action_space_trains_loads_and_is_compared(tmp_path):
    from baselines import compare

    knots = sb3.coarse_knots(8)
    assert len(knots) - 12 <= 8
    n_actions = 7 * (len(knots) - 6) + 2
    train_tiny_ppo(tmp_path, knots=knots)
    agent = sb3.load(tmp_path / "best_model.zip")
    np.testing.assert_array_equal(agent.knots, knots)
    assert agent.box[0].shape == (n_actions,)
    actions, _ = agent.predict(sb3.eval_baskets(3).astype(np.float32))
    assert actions.shape == (3, n_actions)
    goals = np.array([[2.0, 1.0], [4.5, 0.5]])
    results = compare.run_comparison(goals, [("coarse agent", agent)], n_workers=1)
    assert [r.policy for r in results][-1] == "coarse agent"
    assert "its 8 interior knots" in results[-1].prior_knowledge
    assert results[-1].errors_m.shape == (2,) and np.all(np.isfinite(results[-1].errors_m))
    with pytest.raises(ValueError, match="n_interior"):
        sb3.coarse_knots(-1)
