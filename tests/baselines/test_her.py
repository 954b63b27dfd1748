"""SB3's HerReplayBuffer on BasketThrowGoal-v0: relabeling on one-step episodes, a tiny run
that learns, and its agent in the safe format acting on plain baskets."""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.vec_env import DummyVecEnv

import throw_env  # noqa: F401  (registers the envs)
from baselines.rl import agent as rl_agent
from baselines.rl.config import coarse_knots, eval_baskets
from baselines.rl.curves import read_curve
from baselines.rl.defaults import GOAL_ENV_ID
from baselines.rl.hyperparams import algo_kwargs, load_hyperparams
from baselines.rl.replay import REWARD_INFO_KEYS, RewardInfoHerReplayBuffer
from baselines.rl.train import TrainConfig, train

N_SAMPLED_GOAL = 4
TINY_HER = {
    "learning_starts": 32,
    "batch_size": 64,
    "buffer_size": 1000,
    "policy_kwargs": {"net_arch": [32, 32]},
}


def filled_buffer(
    strategy: str,
    n_throws: int = 40,
    buffer_class: type[HerReplayBuffer] = HerReplayBuffer,
    unstable_step: int | None = None,
) -> HerReplayBuffer:
    """A ``buffer_class`` holding ``n_throws`` random throws (one-step episodes) of 2 envs;
    the first env's throw of vector step ``unstable_step`` is flagged unstable."""
    venv = DummyVecEnv([lambda: gym.make(GOAL_ENV_ID) for _ in range(2)])
    venv.seed(0)
    buffer = buffer_class(
        1000,
        venv.observation_space,
        venv.action_space,
        env=venv,
        n_envs=2,
        n_sampled_goal=N_SAMPLED_GOAL,
        goal_selection_strategy=strategy,
        copy_info_dict=True,
    )
    obs = venv.reset()
    rng = np.random.default_rng(0)
    for step in range(n_throws // 2):
        actions = rng.uniform(-1, 1, (2, *venv.action_space.shape)).astype(np.float32)
        next_obs, rewards, dones, infos = venv.step(actions)
        if step == unstable_step:
            infos[0]["unstable"] = True
        assert dones.all()  # one throw, one episode: SB3 stores the terminal observation
        terminal = {k: np.stack([i["terminal_observation"][k] for i in infos]) for k in obs}
        buffer.add(obs, terminal, actions, rewards, dones, infos)
        obs = next_obs
    return buffer


@pytest.mark.parametrize("strategy", ["future", "final", "episode"])
def test_her_relabels_one_step_episodes_with_their_own_achieved_goal(strategy):
    """SB3 puts the real transitions first, then int(her_ratio * batch) relabeled ones, with
    her_ratio = 1 - 1 / (n_sampled_goal + 1) = 0.8: in a one-step episode every strategy
    picks the throw's own achieved goal, an exact example (reward 0)."""
    buffer = filled_buffer(strategy)
    batch = 500
    n_virtual = int((1 - 1 / (N_SAMPLED_GOAL + 1)) * batch)
    np.random.seed(0)  # noqa: NPY002  (SB3's HER samples from numpy's global RNG)
    s = buffer.sample(batch)
    desired = s.observations["desired_goal"].numpy().astype(np.float64)
    achieved = s.next_observations["achieved_goal"].numpy().astype(np.float64)
    rewards = s.rewards.numpy().ravel()
    real, virtual = slice(0, batch - n_virtual), slice(batch - n_virtual, batch)
    assert np.array_equal(desired[virtual], achieved[virtual])
    assert np.array_equal(s.next_observations["desired_goal"].numpy()[virtual], desired[virtual])
    assert np.all(rewards[virtual] == 0.0)
    # real transitions keep the basket thrown at: random throws miss it (by > 1 cm)
    miss = np.linalg.norm(desired[real] - achieved[real], axis=1)
    assert np.all(miss > 0.01) and np.all(rewards[real] < -0.01)
    env = gym.make(GOAL_ENV_ID).unwrapped
    np.testing.assert_array_equal(
        rewards[real], env.compute_reward(achieved[real], desired[real]).astype(np.float32)
    )


def test_lean_buffer_samples_what_sb3s_buffer_samples_bit_for_bit():
    """RewardInfoHerReplayBuffer keeps only info["unstable"], and its samples (goals,
    actions, rewards, the unstable throw's -max_error included) equal SB3's."""
    sb3, lean = (
        filled_buffer("future", 40, cls, unstable_step=2)
        for cls in (HerReplayBuffer, RewardInfoHerReplayBuffer)
    )
    assert all(set(info) <= set(REWARD_INFO_KEYS) for row in lean.infos[:20] for info in row)
    assert lean.infos[2][0] == {"unstable": True}
    max_error = -gym.make(GOAL_ENV_ID).unwrapped.compute_reward(np.zeros(3), np.full(3, 100.0))
    seen_unstable = False
    for seed in range(5):
        samples = []
        for buffer in (sb3, lean):
            np.random.seed(seed)  # noqa: NPY002  (SB3's HER samples from numpy's global RNG)
            samples.append(buffer.sample(256))
        a, b = samples
        for key in a.observations:
            assert np.array_equal(a.observations[key].numpy(), b.observations[key].numpy())
            assert np.array_equal(
                a.next_observations[key].numpy(), b.next_observations[key].numpy()
            )
        assert np.array_equal(a.actions.numpy(), b.actions.numpy())
        assert np.array_equal(a.rewards.numpy(), b.rewards.numpy())
        seen_unstable |= bool(np.any(b.rewards.numpy() == np.float32(-max_error)))
    assert seen_unstable  # the flagged throw was sampled and scored -max_error by both


def test_yaml_entries_ask_for_her_and_follow_the_action_size():
    for algo in ("sac", "td3"):
        hp = load_hyperparams(algo, env_id=GOAL_ENV_ID)
        kw = algo_kwargs(hp, 156, 0)
        assert kw["replay_buffer_class"] is RewardInfoHerReplayBuffer
        assert issubclass(kw["replay_buffer_class"], HerReplayBuffer)
        assert kw["replay_buffer_kwargs"]["copy_info_dict"] is True
        assert hp["policy"] == "MultiInputPolicy"
    assert load_hyperparams("sac", env_id=GOAL_ENV_ID)["target_entropy"] == "auto"
    assert load_hyperparams("sac")["target_entropy"] == "auto"  # SB3's -(action dims)
    with pytest.raises(ValueError, match="replay_buffer_class"):
        algo_kwargs({"replay_buffer_class": "os.system"}, 2, 0)
    with pytest.raises(ValueError, match=GOAL_ENV_ID):
        load_hyperparams("ppo", env_id=GOAL_ENV_ID)


def test_tiny_her_run_learns_loads_as_a_safe_agent_and_resumes(tmp_path):
    """TD3 + HER, 640 throws (seed 0) on the 16-knot action: the deterministic policy's mean
    error on 20 fixed baskets falls by more than 40 % from the untrained policy's (measured:
    1.82 m -> 0.78 m, seed 0, one torch thread); the safe agent acts on plain baskets as the
    model on the goal observation, and compare's physics evaluation of it is the goal env's
    judge."""
    out = tmp_path / "td3_her"
    settings = dict(
        seed=0,
        out=out,
        n_envs=2,
        eval_freq=320,
        n_eval_baskets=20,
        checkpoint_freq=320,
        progress_bar=False,
        overrides={**TINY_HER, "learning_starts": 128, "gradient_steps": 2},
        knots=coarse_knots(16),
        env_id=GOAL_ENV_ID,
    )
    first = train(TrainConfig("td3", 320, **settings))
    assert first.metadata["env_id"] == GOAL_ENV_ID and first.metadata["vec_env"] == "dummy"
    result = train(TrainConfig("td3", 640, **settings, resume=True))
    assert result.resumed_from is not None and result.total_timesteps == 640
    curve = read_curve(out / "evaluations.npz")
    assert [r["timesteps"] for r in curve] == [320, 640]

    agent = rl_agent.load(out / "final_model.pt")
    assert agent.goal_conditioned and agent.codec.size == 156
    baskets = eval_baskets(20)
    actions, _ = agent.predict(baskets)
    from throw_env.goal_env import goal_observation

    raw, _ = agent.model.predict(goal_observation(baskets), deterministic=True)
    np.testing.assert_array_equal(actions, agent.box.to_env(raw))
    env = agent.make_env()
    assert env.unwrapped.spec.id == GOAL_ENV_ID
    # the SB3 zip of the same model, loaded trusted to act (no env, no replay buffer)
    trusted = rl_agent.load(out / "final_model.zip", trusted=True)
    np.testing.assert_array_equal(trusted.predict(baskets)[0], actions)

    from baselines.experiments.compare import evaluate_policy_physics

    errors, _ = evaluate_policy_physics(agent, agent.codec, baskets[:4], n_threads=1)
    for basket, error, action in zip(baskets[:4], errors, actions[:4], strict=True):
        env.reset(options={"basket": basket})
        assert -env.step(action)[1] == pytest.approx(error, abs=1e-9)

    untrained = train(
        TrainConfig("td3", 2, **{**settings, "out": tmp_path / "untrained", "eval_freq": 2})
    )
    before = -np.load(untrained.evaluations_path)["results"][0].mean()
    after = min(r["mean_error_cm"] for r in curve) / 100
    assert after < 0.6 * before, (before, after)
