"""baselines.rl.residual: residual RL on the paper's LWR (transform, record, agent, learning)."""

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import throw_env  # noqa: F401
from baselines.experiments.compare import comparison_goals, evaluate_policy_physics
from baselines.policies import SynthesisPolicy
from baselines.rl import agent as rl_agent
from baselines.rl import agent_save
from baselines.rl.config import TrainConfig, resolve_config, transform_settings
from baselines.rl.hyperparams import hyperparams_path, load_hyperparams
from baselines.rl.residual import ResidualLWR, ResidualMap
from baselines.rl.residual_spec import DEFAULT_SCALE, ResidualSpec
from baselines.rl.train import train
from baselines.rl.transforms import TransformedVectorEnv, VecTransform
from baselines.rl.vecenv import make_env
from baselines.synthesizers import PAPER_LWR
from throw_env.codec import ActionBox

YAML = hyperparams_path("ppo").with_name("ppo_residual.yml")
BASKETS = comparison_goals(6, seed=3)


@pytest.fixture(scope="module")
def lwr_policy(joint_library_05):
    """The paper's LWR on the env's knots, fitted independently of the residual code."""
    env = gym.make("BasketThrow-v0")
    synth = PAPER_LWR.fitted(True, env.unwrapped.codec.knots, joint_library_05)
    return SynthesisPolicy(synth, env)


def _errors(env: gym.Env, actions) -> np.ndarray:
    """Errors (m) of ``actions(obs)`` thrown at :data:`BASKETS` one by one in ``env``."""
    out = []
    for basket in BASKETS:
        obs, _ = env.reset(options={"basket": basket})
        out.append(env.step(actions(obs))[4]["error_m"])
    return np.array(out)


def test_zero_residual_is_lwrs_throw_on_single_and_vector_envs(lwr_policy):
    plain = _errors(gym.make("BasketThrow-v0"), lambda obs: lwr_policy.predict(obs)[0])
    wrapped = ResidualLWR(gym.make("BasketThrow-v0"))
    assert wrapped.action_space.shape == (1,)
    np.testing.assert_allclose(
        _errors(wrapped, lambda obs: np.zeros(1, np.float32)), plain, rtol=0, atol=1e-12
    )
    # the vector env (the training path of train()): same baskets as its seeded sub-envs
    venv = make_env(4, 7, residual=ResidualSpec())
    assert isinstance(venv.venv, VecTransform) and venv.action_space.shape == (1,)
    assert isinstance(venv.venv.transform, ResidualMap)
    obs = venv.reset()
    _, _, _, infos = venv.step(np.zeros((4, 1), np.float32))
    single = gym.make("BasketThrow-v0")
    for i, info in enumerate(infos):
        o, _ = single.reset(seed=7 + i)
        np.testing.assert_array_equal(o, obs[i])
        e = single.step(lwr_policy.predict(o)[0])[4]["error_m"]
        assert abs(info["error_m"] - e) <= 1e-12
    # the same transform on Gymnasium's vector env: the same throws
    gvec = TransformedVectorEnv(
        gym.make_vec("BasketThrow-v0", num_envs=4, n_threads=1), venv.venv.transform
    )
    gobs, _ = gvec.reset(seed=7)
    np.testing.assert_array_equal(gobs, obs)
    info = gvec.step(np.zeros((4, 1), np.float32))[4]
    np.testing.assert_array_equal(info["final_info"]["error_m"], [i["error_m"] for i in infos])


def test_the_residual_moves_only_its_entries_by_at_most_scale(lwr_policy):
    codec = lwr_policy.codec
    base = lwr_policy.predict(BASKETS)[0]
    for entries, moved in (
        ("duration", [codec.size - 2]),
        ("timing", [codec.size - 2, codec.size - 1]),
    ):
        residual = ResidualMap.for_codec(ResidualSpec(0.02, entries), codec)
        np.testing.assert_array_equal(residual.base(BASKETS), base)
        a = np.linspace(-1, 1, len(BASKETS) * len(moved)).reshape(len(BASKETS), -1)
        env_actions = residual.to_env(base, a).astype(np.float64)
        delta = env_actions - base
        others = np.setdiff1d(np.arange(codec.size), moved)
        assert np.all(delta[:, others] == 0)
        # float32 rounding of the sum: half a float32 ulp of 1
        np.testing.assert_allclose(delta[:, moved], 0.02 * a, rtol=0, atol=2**-24)
        # out-of-range residuals are clipped to the scale, the sum to the action box
        big = residual.to_env(base, 5 * np.ones_like(a)).astype(np.float64) - base
        assert np.all(np.abs(big[:, moved]) <= 0.02 + 2**-24)
        with pytest.raises(ValueError, match="entries"):
            residual.to_env(base, np.zeros((len(BASKETS), len(moved) + 1)))
    assert len(ResidualSpec(entries="all").indices(codec)) == codec.size


def test_spec_yaml_and_record():
    spec = transform_settings(load_hyperparams("ppo", YAML))[1]
    assert spec == ResidualSpec() and spec.scale == DEFAULT_SCALE
    assert ResidualSpec.from_dict(spec.to_dict()) == spec
    assert transform_settings(load_hyperparams("ppo"))[1] is None  # the packaged PPO: LibraryBox
    for bad, match in (
        ({"scale": 0.0}, "scale"),
        ({"scale": float("nan")}, "scale"),
        ({"entries": "joints"}, "entries"),
        ({"method": "LWR (mine)"}, "no method"),
    ):
        with pytest.raises(ValueError, match=match):
            ResidualSpec(**bad)
    hp = {"env_wrapper": [{"baselines.rl.residual.ResidualLWR": {"scal": 0.1}}]}
    with pytest.raises(ValueError, match="scal"):
        transform_settings(hp)
    with pytest.raises(ValueError, match="keys"):
        ResidualSpec.from_dict({"scale": 0.1, "code": "rm -rf"})
    with pytest.raises(ValueError, match="LibraryBox"):
        resolve_config(TrainConfig("ppo", 1024, hyperparams=YAML, library_box=True))
    with pytest.raises(ValueError, match="box"):
        make_env(1, 0, residual=spec, box=ActionBox([-1.0], [1.0]))
    with pytest.raises(ValueError, match="design"):
        ResidualLWR(gym.make("BasketThrow-v0"), spec=ResidualSpec(design="demos-0"))
    with pytest.raises(RuntimeError, match="reset"):
        ResidualLWR(gym.make("BasketThrow-v0")).step(np.zeros(1, np.float32))


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """Residual PPO for 2048 throws (two rollouts of the YAML's 8 x 128), seed 0, the second
    one resumed from the first one's checkpoint."""
    out = tmp_path_factory.mktemp("residual") / "run"
    settings = dict(
        seed=0,
        out=out,
        hyperparams=YAML,
        eval_freq=1024,
        n_eval_baskets=20,
        checkpoint_freq=1024,
        progress_bar=False,
    )
    train(TrainConfig("ppo", 1024, **settings))
    result = train(TrainConfig("ppo", 2048, resume=True, **settings))
    assert result.resumed_from is not None and result.total_timesteps == 2048
    assert result.metadata["residual"] == ResidualSpec().to_dict()
    return out


@pytest.mark.slow  # 2048 training throws: about 20 s of CPU
def test_a_tiny_residual_run_improves_on_lwr_and_reloads(tiny_run, lwr_policy, tmp_path):
    goals = comparison_goals(100)  # the comparison's held-out baskets, not the training ones
    lwr_errors, _ = evaluate_policy_physics(lwr_policy, lwr_policy.codec, goals)
    agent = rl_agent.load(tiny_run / "final_model.pt")
    assert isinstance(agent.transform, ResidualMap) and agent.box is None
    assert agent.metadata["residual"] == ResidualSpec().to_dict()
    errors, _ = evaluate_policy_physics(agent, agent.codec, goals)
    # 2048 throws of seed 0 (1024 + 1024 resumed) take a quarter off LWR's mean miss on baskets
    # it never saw (measured: 1.39 -> 1.05 cm); an agent that learnt nothing stays at LWR's
    assert errors.mean() < 0.9 * lwr_errors.mean()
    # its action is LWR's plus a residual of at most scale, on T only
    full, _ = agent.predict(goals[:5].astype(np.float32))
    delta = full.astype(np.float64) - lwr_policy.predict(goals[:5].astype(np.float32))[0]
    assert np.all(delta[:, :-2] == 0) and np.all(delta[:, -1] == 0)
    assert np.all(np.abs(delta[:, -2]) <= DEFAULT_SCALE + 2**-24) and np.any(delta[:, -2] != 0)
    one, _ = agent.predict(goals[0].astype(np.float32))
    np.testing.assert_array_equal(one, full[0])
    # the safe format: exported, then loaded from its record alone
    path = agent_save.export_agent(tiny_run, tmp_path, name="residual", model="final_model")
    again = rl_agent.load(path)
    assert isinstance(again.transform, ResidualMap) and "residual" in repr(again).lower()
    np.testing.assert_array_equal(again.predict(goals[:5].astype(np.float32))[0], full)


def test_an_untrained_ppo_agent_throws_close_to_lwr():
    """PPO's action net starts orthogonal with gain 0.01: the residual is ~1 % of scale."""
    from stable_baselines3 import PPO

    from baselines.rl.hyperparams import algo_kwargs

    env = make_env(1, 0, residual=ResidualSpec(), vec_env="dummy")
    kw = {**algo_kwargs(load_hyperparams("ppo", YAML), 1, 0), "n_steps": 256}  # 1 env
    model = PPO("MlpPolicy", env, device="cpu", **kw)
    a, _ = model.predict(comparison_goals(200).astype(np.float32), deterministic=True)
    # measured 0.0066 at most: at most 0.02 scale = 1e-3 action units of T (<1.5 cm)
    assert np.abs(a).max() < 0.02


def test_the_shipped_residual_agent_is_lwr_plus_a_bounded_t_correction(lwr_policy):
    path = rl_agent.shipped_agent_path().with_name("ppo_residual_basket_throw.pt")
    agent = rl_agent.load(path)
    assert isinstance(agent.transform, ResidualMap) and agent.box is None
    meta = agent.metadata
    spec = ResidualSpec.from_dict(meta["residual"])
    # the residual study's selected trial: its median seed's final model, evaluated last
    assert meta["algo"] == "ppo" and meta["selected_by"]["method"] == "residual"
    assert meta["seed"] == meta["selected_by"]["seed"]
    assert meta["best_model_timesteps"] == meta["selected_by"]["evaluated_at_throws"]
    assert meta["curve"] and meta["total_timesteps"] >= 100_000
    assert agent.codec == lwr_policy.codec  # the env's own 338-entry action
    goals = comparison_goals(20).astype(np.float32)
    full, _ = agent.predict(goals)
    delta = full.astype(np.float64) - lwr_policy.predict(goals)[0]
    t = spec.indices(agent.codec)
    assert np.all(np.delete(delta, t, axis=1) == 0)
    assert np.all(np.abs(delta[:, t]) <= spec.scale + 2**-24)


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped version")
def test_the_wrapper_passes_both_env_checkers():
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = ResidualLWR(gym.make("BasketThrow-v0"), scale=0.02, entries="timing")
    sb3_check(env, warn=True)
    gym_check(env, skip_render_check=True)  # recreates it from env.spec: its arguments
    assert env.spec.make().transform.spec == env.transform.spec
