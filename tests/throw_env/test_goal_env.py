"""BasketThrowGoal-v0: the same throw as BasketThrow-v0, judged the same, with exact goals."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

import throw_env  # noqa: F401  (registers the envs)
from throw_env.ballistics import G
from throw_env.goal_env import GOAL_BOUND, NO_THROW, BasketThrowGoalEnv, goal_observation
from throw_env.task import MAX_ERROR, PAPER, SUCCESS_RADIUS, judge

N_THROWS = 24


@pytest.fixture(scope="module")
def throws():
    """N_THROWS random throws on the whole action box, each at its own random basket, in the
    goal env and in BasketThrow-v0 from the same seeds: (obs, reward, info) pairs."""
    goal, plain = gym.make("BasketThrowGoal-v0"), gym.make("BasketThrow-v0")
    rng = np.random.default_rng(0)
    out = []
    for i in range(N_THROWS):
        action = rng.uniform(-1, 1, goal.action_space.shape).astype(np.float32)
        g_obs0, _ = goal.reset(seed=i)
        plain.reset(seed=i)
        g_obs, g_reward, *_, g_info = goal.step(action)
        _, p_reward, *_, p_info = plain.step(action)
        out.append((g_obs0, g_obs, g_reward, g_info, p_reward, p_info))
    return out


def test_reward_is_compute_reward_and_equals_basket_throw_reward(throws):
    reached = [t[3]["crossing_reached"] for t in throws]
    assert any(reached) and not all(reached)  # both kinds of throw are covered
    env = gym.make("BasketThrowGoal-v0").unwrapped
    for obs0, obs, reward, info, plain_reward, plain_info in throws:
        assert reward == plain_reward  # the same physics and judge, bit for bit
        assert reward == env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
        assert np.array_equal(obs["desired_goal"], plain_info["basket"])
        assert np.array_equal(obs0["desired_goal"], obs["desired_goal"])
        assert np.array_equal(obs0["achieved_goal"], NO_THROW)
        assert np.array_equal(obs["achieved_goal"], info["crossing_point"])
        if info["crossing_reached"]:  # the crossing lies in the basket's rim plane
            assert obs["achieved_goal"][2] == obs["desired_goal"][2]


def test_compute_reward_is_vectorised_and_sparse_is_success(throws):
    env = gym.make("BasketThrowGoal-v0").unwrapped
    sparse = gym.make("BasketThrowGoal-v0", reward_type="sparse").unwrapped
    achieved = np.stack([t[1]["achieved_goal"] for t in throws])
    desired = np.stack([t[1]["desired_goal"] for t in throws])
    infos = np.array([t[3] for t in throws])
    rewards = np.array([t[2] for t in throws])
    assert np.array_equal(env.compute_reward(achieved, desired, infos), rewards)
    assert np.array_equal(env.compute_reward(achieved, desired, None), rewards)  # all stable
    # (2, K/2) batches, as SB3's checker sends (K, ...) and a reshaped one
    half = len(throws) // 2
    grid = env.compute_reward(achieved.reshape(2, half, 3), desired.reshape(2, half, 3))
    assert np.array_equal(grid, rewards.reshape(2, half))
    success = np.array([t[3]["is_success"] for t in throws])
    sparse_rewards = sparse.compute_reward(achieved, desired, infos)
    assert np.array_equal(sparse_rewards, -(~success).astype(float))
    assert np.array_equal(success, -rewards < SUCCESS_RADIUS)


def test_the_achieved_goal_is_an_exact_example(throws):
    """A basket at the achieved goal is hit: the same crossing (error exactly 0), or for a
    ball that never reached the desired height, its apex (the top of its descending branch).
    At the apex the discriminant vz^2 - 2 G (z_apex - z0) is 0 up to rounding, eps vz^2,
    which moves the crossing time by ~sqrt(eps) vz / G and the point by |v_h| sqrt(eps) vz / G,
    below 1e-6 m for speeds under 100 m/s."""
    env = gym.make("BasketThrowGoal-v0").unwrapped
    for _, obs, _, info, _, _ in throws:
        achieved = obs["achieved_goal"]
        hit = judge(info["release_position"], info["release_velocity"], achieved)
        speed = float(np.linalg.norm(info["release_velocity"]))
        assert speed < 100.0
        tol = 0.0 if info["crossing_reached"] else speed**2 * np.sqrt(np.finfo(float).eps) / G
        assert float(hit.error_m) <= tol
        assert env.compute_reward(achieved, achieved, info) == 0.0  # relabeled: reward 0


def test_unstable_throws_score_max_error_for_every_goal():
    env = gym.make("BasketThrowGoal-v0").unwrapped
    sparse = gym.make("BasketThrowGoal-v0", reward_type="sparse").unwrapped
    goals = np.array([[2.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    infos = np.array([{"unstable": True}, {"unstable": False}])
    assert env.compute_reward(goals, goals, infos).tolist() == [-MAX_ERROR, 0.0]
    assert sparse.compute_reward(goals, goals, infos).tolist() == [-1.0, 0.0]
    below = goals - np.array([[0.0, 0.0, 2 * MAX_ERROR], [0.0, 0.0, 0.0]])
    assert env.compute_reward(below, goals, {"unstable": False}).tolist() == [-MAX_ERROR, 0.0]


def test_compute_reward_is_the_judge_of_a_ball_at_rest_at_the_achieved_goal():
    """Below the rim plane: the 3-D distance (an apex); in or above it: the ball drops
    through the plane, the horizontal distance; the sparse reward is the judge's success."""
    env = gym.make("BasketThrowGoal-v0").unwrapped
    sparse = gym.make("BasketThrowGoal-v0", reward_type="sparse").unwrapped
    basket = np.array([3.0, 0.0, 1.0])
    achieved = basket + np.array([[0.3, 0.4, -1.2], [0.3, 0.4, 0.0], [0.03, 0.04, 2.0]])
    np.testing.assert_allclose(env.compute_reward(achieved, basket), [-1.3, -0.5, -0.05])
    assert sparse.compute_reward(achieved, basket).tolist() == [-1.0, -1.0, 0.0]
    ball_at_rest = judge(achieved, np.zeros_like(achieved), basket)
    assert np.array_equal(env.compute_reward(achieved, basket), -ball_at_rest.error_m)


def test_bad_arguments_raise():
    env = gym.make("BasketThrowGoal-v0").unwrapped
    with pytest.raises(ValueError, match="shape"):
        env.compute_reward(np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="3 goals"):
        env.compute_reward(np.zeros((3, 3)), np.zeros((3, 3)), [{}, {}])
    with pytest.raises(ValueError, match="reward_type"):
        BasketThrowGoalEnv(reward_type="shaped")


def test_both_checkers_pass_without_warnings():
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    for reward_type in ("dense", "sparse"):
        env = gym.make("BasketThrowGoal-v0", reward_type=reward_type).unwrapped
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            gym_check(env, skip_render_check=True)
            sb3_check(env, warn=True)


def test_sb3_check_env_passes_through_gym_make():
    """``compute_reward`` is reachable on ``gym.make``'s outermost wrapper, and the wrapper
    survives ``gym.make(env.spec)``; the rewards are the unwrapped env's."""
    from stable_baselines3.common.env_checker import check_env as sb3_check

    env = gym.make("BasketThrowGoal-v0", reward_type="sparse")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check(env, warn=True)
    again = gym.make(env.spec)
    assert type(again) is type(env) and again.unwrapped.reward_type == "sparse"
    goals = np.array([[2.0, 0.0, 1.0], [3.0, 0.0, 1.0]])
    assert np.array_equal(
        env.compute_reward(goals, goals[::-1]), env.unwrapped.compute_reward(goals, goals[::-1])
    )
    assert np.array_equal(env.compute_reward(goals, goals), [0.0, 0.0])


def test_goal_observation_matches_reset_and_the_bound_holds():
    env = gym.make("BasketThrowGoal-v0")
    basket = np.array([3.1, 0.7])
    obs, _ = env.reset(seed=0, options={"basket": basket})
    wrapped = goal_observation(basket)
    assert obs.keys() == wrapped.keys()
    for key in obs:
        assert np.array_equal(obs[key], wrapped[key])
        assert obs[key].dtype == np.float64
    batch = goal_observation(np.array([basket, basket]))
    assert batch["desired_goal"].shape == (2, 3) and batch["observation"].shape == (2, 1)
    assert np.array_equal(batch["desired_goal"][1], PAPER.goal_xyz(basket))
    # GOAL_BOUND: 7 joints below MAX_JOINT_SPEED, within 1.5 m of the shoulder
    from throw_env.control import MAX_JOINT_SPEED

    assert (7 * MAX_JOINT_SPEED * 1.5) ** 2 / G < GOAL_BOUND / 3
    # pickling (SubprocVecEnv) keeps the reward type
    import pickle

    sparse = gym.make("BasketThrowGoal-v0", reward_type="sparse").unwrapped
    clone = pickle.loads(pickle.dumps(sparse))
    assert clone.reward_type == "sparse"
