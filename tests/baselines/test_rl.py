"""baselines.rl: the action box, hyperparameters, training and resuming, the agent record, load."""

import json
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import throw_env  # noqa: F401
from baselines.rl import agent as rl_agent
from baselines.rl import agent_save, callbacks, hyperparams, library_box, runlog, vecenv
from baselines.rl.config import transform_settings
from baselines.rl.curves import read_curve
from baselines.rl.defaults import DEFAULT_MIN_HALF_WIDTH, LIBRARY_BOX
from baselines.rl.train import TrainConfig, coarse_knots, eval_baskets, train
from throw_env.codec import ActionBox

from .helpers import train_tiny_ppo

ROOT = Path(__file__).resolve().parents[2]
TINY_PPO = {"n_steps": 64, "batch_size": 64, "n_epochs": 2}
TINY_SAC = {"learning_starts": 64, "batch_size": 32, "buffer_size": 2000}
SHIPPED_ALL = rl_agent.shipped_agent_paths()
SHIPPED = [
    p for p in SHIPPED_ALL if not rl_agent.read_record(p.with_suffix(".json")).get("residual")
]
"""The shipped agents that act in the LibraryBox (the residual one: test_residual.py)."""
SHIPPED_ACTIONS = Path(__file__).with_name("shipped_agent_actions.npz")
"""Actions of the shipped agents on 10 baskets, as they acted when they were trained. For a
re-shipped agent, its entry is what the run's own SB3 zip (loaded trusted: our own run)
predicts: ``data = dict(np.load(path)); data[name] = load(run / "<model>.zip",
trusted=True).predict(data["observations"])[0]; np.savez(path, **data)``, where
``<model>`` is the shipped weights' stem (``selected_by`` in its record says which seed)."""
SHIPPED_KINDS = {  # (algo, action dims, goal-conditioned) of each agent in SHIPPED
    "ppo_basket_throw": ("ppo", 156, False),
    "ppo_basket_throw_338": ("ppo", 338, False),
    "sac_her_basket_throw": ("sac", 156, True),
    "td3_her_basket_throw": ("td3", 156, True),
}


# -------------------------------------------------------------------- library box
def test_library_box_contains_every_example_and_maps_affinely(joint_library_05):
    from baselines.interpolation import NearestExample

    env = gym.make("BasketThrow-v0")
    codec = env.unwrapped.codec
    examples = NearestExample(knots=codec.knots).fit(joint_library_05)
    actions, clipped = codec.encode_batch(examples.synthesize_batch(joint_library_05.goals))
    assert not clipped.any()
    box = library_box.library_box(codec)
    assert box.low.shape == box.high.shape == (338,)
    assert np.all(box.low <= actions.min(0)) and np.all(actions.max(0) <= box.high)
    assert np.all(box.high - box.low >= 2 * DEFAULT_MIN_HALF_WIDTH - 1e-12)
    wrapped = library_box.LibraryBox(env, box=box)
    assert wrapped.action_space == env.action_space and wrapped.transform.box is box
    np.testing.assert_array_equal(wrapped.action(-np.ones(338)), box.low.astype(np.float32))
    np.testing.assert_array_equal(wrapped.action(np.ones(338)), box.high.astype(np.float32))
    with pytest.raises(ValueError, match="margin"):
        library_box.library_box(codec, margin=-1.0)
    with pytest.raises(ValueError, match="shape"):
        library_box.LibraryBox(env, box=ActionBox(-np.ones(3), np.ones(3)))


def test_fixed_baskets_cycle_and_make_env_is_seeded():
    baskets = eval_baskets(3)
    np.testing.assert_array_equal(baskets, eval_baskets(3))
    env = vecenv.FixedBaskets(gym.make("BasketThrow-v0"), baskets)
    seen = [env.reset()[0] for _ in range(4)]
    np.testing.assert_allclose(seen[0], baskets[0].astype(np.float32))
    np.testing.assert_allclose(seen[3], seen[0])
    v1 = vecenv.make_env(2, seed=7)
    v2 = vecenv.make_env(2, seed=7, vec_env="dummy")
    np.testing.assert_array_equal(v1.reset(), v2.reset())
    assert v1.action_space.shape == (338,) and v1.get_attr("render_mode") == [None, None]
    with pytest.raises(ValueError, match="n_envs"):
        vecenv.make_env(0)
    with pytest.raises(ValueError, match="vec_env"):
        vecenv.make_env(2, vec_env="async")
    with pytest.raises(ValueError, match="fixed baskets"):
        vecenv.make_env(2, baskets=baskets)


# -------------------------------------------------------------------- hyperparams
@pytest.mark.parametrize("algo", list(hyperparams.ALGOS))
def test_hyperparameter_files_load_safely_in_rl_zoo_format(algo):
    hp = hyperparams.load_hyperparams(algo)
    assert hp["policy"] == "MlpPolicy" and isinstance(hp["n_timesteps"], float)
    assert transform_settings(hp) == ({"grid": 0.5, "margin": 0.1, "min_half_width": 0.002}, None)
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
        transform_settings({"env_wrapper": ["gymnasium.wrappers.ClipAction"]})
    with pytest.raises(ValueError, match="takes"):
        transform_settings({"env_wrapper": [{LIBRARY_BOX: {"mar": 1}}]})
    assert transform_settings({}) == (None, None)
    # the name the YAML files used before the box's module was named after it
    legacy = {"env_wrapper": [{"baselines.rl.wrappers.LibraryBox": {"margin": 0.2}}]}
    assert transform_settings(legacy)[0] == {"grid": 0.5, "margin": 0.2, "min_half_width": 0.002}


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
        eval_freq=128,
        n_eval_baskets=4,
        checkpoint_freq=128,
        progress_bar=False,
        overrides=overrides,
    )
    r1 = train(TrainConfig(algo, 256, **settings))
    assert r1.total_timesteps == 256
    for stem in ("final_model", "best_model"):
        assert (out / f"{stem}.zip").exists() and (out / f"{stem}.pt").exists(), stem
    assert (out / "evaluations.npz").exists() and (out / "train_meta.json").exists()
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == []
    assert list((out / "tb").iterdir())
    assert [c["timesteps"] for c in read_curve(out / "evaluations.npz")] == [128, 256]
    ckpt = runlog.latest_checkpoint(out)
    assert ckpt is not None and ckpt.name == "rl_model_256_steps.zip"
    if algo == "sac":
        assert runlog.replay_buffer_path(ckpt).exists()

    record = rl_agent.read_record(out / "train_meta.json")
    env = gym.make("BasketThrow-v0")
    box = library_box.library_box(env.unwrapped.codec)
    assert record["complete"] and record["algo"] == algo and record["narrow"]
    assert record["codec"] == env.unwrapped.codec.to_dict() and record["box"] == box.to_dict()
    assert record["total_timesteps"] == 256 and record["torch_threads"] == 1

    agent = rl_agent.load(out / "best_model.pt")
    assert agent.metadata["best_model_timesteps"] in (128, 256)
    assert agent.metadata["model_timesteps"] == agent.metadata["best_model_timesteps"]
    actions, state = agent.predict(eval_baskets(5).astype(np.float32))
    assert state is None and actions.shape == (5, 338) and actions.dtype == np.float32
    assert np.all(actions >= box.low.astype(np.float32) - 1e-6)
    assert np.all(actions <= box.high.astype(np.float32) + 1e-6)
    # the safe weights act exactly as the run's SB3 zip
    zipped = rl_agent.load(out / "best_model.zip", trusted=True)
    np.testing.assert_array_equal(zipped.predict(eval_baskets(5))[0], actions)
    assert rl_agent.load(ckpt, trusted=True).codec == agent.codec

    r2 = train(TrainConfig(algo, 384, **settings, resume=True))
    assert r2.resumed_from == ckpt and r2.total_timesteps == 384
    assert [c["timesteps"] for c in read_curve(out / "evaluations.npz")] == [128, 256, 384]
    meta = r2.metadata
    assert [s["from_timesteps"] for s in meta["segments"]] == [0, 256]
    assert meta["wall_time_s_total"] == pytest.approx(
        sum(s["wall_time_s"] for s in meta["segments"])
    )
    assert meta["wall_time_s_total"] > meta["wall_time_s_this_run"] > 0
    assert sorted(p.name for p in (out / "monitor").iterdir()) == [
        "segment_0_from_0",
        "segment_1_from_256",
    ]
    for part, n in (("segment_0_from_0", 256), ("segment_1_from_256", 128)):
        rows = (out / "monitor" / part / "monitor.csv").read_text().splitlines()
        assert rows[1] == "r,l,t,is_success,error_m" and len(rows) == 2 + n, part


def test_agent_on_a_coarser_action_space_and_bare_zips(tmp_path):
    knots = coarse_knots(8)
    assert len(knots) - 12 <= 8
    n_actions = 7 * (len(knots) - 6) + 2
    train_tiny_ppo(tmp_path / "run", knots=knots)
    agent = rl_agent.load(tmp_path / "run" / "best_model.pt")
    np.testing.assert_array_equal(agent.codec.knots, knots)
    assert agent.box.low.shape == (n_actions,)
    actions, _ = agent.predict(eval_baskets(3).astype(np.float32))
    assert actions.shape == (3, n_actions)
    env = agent.make_env()
    assert env.unwrapped.codec == agent.codec
    with pytest.raises(ValueError, match="codec"):
        agent.make_env(knots=None)
    with pytest.raises(ValueError, match="codec"):
        rl_agent.load(tmp_path / "run" / "best_model.zip", codec=agent.codec, trusted=True)
    with pytest.raises(ValueError, match="record"):
        rl_agent.load(tmp_path / "run" / "best_model.pt", codec=agent.codec)

    bare = tmp_path / "bare" / "model.zip"
    bare.parent.mkdir()
    shutil.copy(tmp_path / "run" / "best_model.zip", bare)
    with pytest.raises(rl_agent.UntrustedAgentError, match="runs code from the file"):
        rl_agent.load(bare, codec=agent.codec)
    with pytest.raises(ValueError, match="no agent record"):
        rl_agent.load(bare, trusted=True)
    raw = rl_agent.load(bare, codec=agent.codec, trusted=True)
    assert raw.box is None and raw.metadata["algo"] == "ppo" and not raw.metadata["narrow"]
    boxed = rl_agent.load(bare, codec=agent.codec, box=agent.box, trusted=True)
    np.testing.assert_array_equal(boxed.predict(eval_baskets(3))[0], actions)
    with pytest.raises(ValueError, match="action"):
        rl_agent.load(bare, codec=gym.make("BasketThrow-v0").unwrapped.codec, trusted=True)
    # a trusted zip converts to the safe format, which then needs no trust
    converted = agent_save.save_agent(boxed, tmp_path / "safe" / "model.pt")
    np.testing.assert_array_equal(rl_agent.load(converted).predict(eval_baskets(3))[0], actions)
    # a record of another format is refused, unless codec and box are given
    (bare.parent / "model.json").write_text(json.dumps({"algo": "ppo", "narrow": True}))
    with pytest.raises(ValueError, match="format"):
        rl_agent.load(bare, trusted=True)
    assert rl_agent.load(bare, codec=agent.codec, box=agent.box, trusted=True).box is agent.box
    with pytest.raises(ValueError, match="n_interior"):
        coarse_knots(-1)


def test_a_run_ending_between_two_evaluations_evaluates_its_final_model(tmp_path):
    """Whole rollouts of 64 throws end the run at 128, past the evaluations at 48 and 96:
    the last row is the final model's, so a study's final row measures what it ships."""
    from tests.baselines.helpers import TINY_PPO

    out = tmp_path / "run"
    train(TrainConfig("ppo", 100, seed=0, out=out, n_envs=1, eval_freq=48, n_eval_baskets=2,
          checkpoint_freq=128, progress_bar=False, overrides=TINY_PPO))  # fmt: skip
    assert [r["timesteps"] for r in read_curve(out / "evaluations.npz")] == [48, 96, 128]
    assert rl_agent.load(out / "final_model.pt").metadata["model_timesteps"] == 128


def test_export_copies_the_weights_and_writes_the_record(tmp_path, tiny_ppo_run):
    path = agent_save.export_agent(tiny_ppo_run, tmp_path / "agents", name="tiny")
    assert path.name == "tiny.pt"
    assert path.read_bytes() == (tiny_ppo_run / "best_model.pt").read_bytes()
    assert sorted(p.name for p in path.parent.iterdir()) == [
        "tiny.json",
        "tiny.pt",
        "tiny_curve.csv",
    ]
    record = json.loads((tmp_path / "agents" / "tiny.json").read_text())
    assert record["format"] == rl_agent.RECORD_FORMAT and record["policy"]["class"] == "MlpPolicy"
    assert record["best_model_timesteps"] in (64, 128) and len(record["curve"]) == 2
    assert list(record["weights"]) == ["tiny.pt"] and "checkpoints" not in record
    agent = rl_agent.load(path)
    assert agent.metadata["curve"] == record["curve"] and agent.box is not None
    assert agent.metadata["model_timesteps"] == record["best_model_timesteps"]


# ------------------------------------------------------------------ shipped agents
def test_the_default_agent_comes_first_and_is_the_156_dim_one():
    assert [p.stem for p in SHIPPED_ALL] == [
        "ppo_basket_throw",
        "ppo_basket_throw_338",
        "ppo_residual_basket_throw",
        "sac_her_basket_throw",
        "td3_her_basket_throw",
    ]
    assert [p.stem for p in SHIPPED] == list(SHIPPED_KINDS)
    assert rl_agent.shipped_agent_path() == SHIPPED_ALL[0]
    # shipped in the safe format only: weights and their records, no SB3 zip
    assert all(p.suffix == ".pt" for p in SHIPPED_ALL)
    assert not list(SHIPPED[0].parent.glob("*.zip"))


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
    assert meta["narrow"] and agent.box is not None
    assert (meta["algo"], agent.codec.size, agent.goal_conditioned) == SHIPPED_KINDS[path.stem]
    # every shipped agent is a study's median seed at its final evaluation, its record says
    from baselines.study.ship import SELECTION_RULE

    picked = meta["selected_by"]
    assert picked["rule"] == SELECTION_RULE and picked["seed"] == meta["seed"]
    assert meta["best_model_timesteps"] == picked["evaluated_at_throws"] >= picked["budget_throws"]
    finals = sorted(picked["final_mean_error_cm"].values())
    assert (
        len(finals) >= 5
        and picked["final_mean_error_cm"][str(meta["seed"])] == finals[(len(finals) - 1) // 2]
    )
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
    recomputed = library_box.library_box(agent.codec, **made_by)
    assert record["box"] == recomputed.to_dict()
    np.testing.assert_array_equal(agent.box.low, recomputed.low)
    np.testing.assert_array_equal(agent.box.high, recomputed.high)
