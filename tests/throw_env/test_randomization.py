"""Domain randomization: a new robot instance for every episode, the same bits as a fixed one."""

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

import throw_env  # noqa: F401
from throw_env.codec import SplineActionCodec
from throw_env.core import ROBOT_SEEDS
from throw_env.executor import BatchExecutor
from throw_env.robot import PRESETS, RobotModel

REALISTIC = PRESETS["realistic"]
ACTION_SEED = 3


def _actions(n: int, dims: int) -> np.ndarray:
    """n small random actions (float32): throws near the middle of every range."""
    return np.random.default_rng(ACTION_SEED).uniform(-0.3, 0.3, (n, dims)).astype(np.float32)


def test_perturbing_a_reused_model_is_the_instances_own_plant_bit_for_bit():
    executor = BatchExecutor(robot="realistic")
    base = executor.controller.controller_model
    reused = copy.copy(base)
    for seed in (4, 9, 4):  # another robot in between leaves nothing behind
        robot = REALISTIC.instance(seed)
        robot.perturb(reused, base)
        own = robot.plant(base)
        for name in ("body_mass", "body_inertia", "body_ipos", "dof_damping",
                     "dof_frictionloss", "dof_armature"):  # fmt: skip
            np.testing.assert_array_equal(getattr(reused, name), getattr(own, name), name)
    assert not np.array_equal(reused.body_mass, base.body_mass)  # the base is left alone


def test_each_throw_on_its_own_robot_is_that_fixed_robots_throw():
    env = gym.make("BasketThrow-v0")
    codec: SplineActionCodec = env.unwrapped.codec
    # releases between servo cycles, so that the partial step's model copy is exercised
    movements = [codec.decode(a) for a in _actions(4, env.action_space.shape[0])]
    seeds = [5, 8, 5, 2]
    for threads in (1, 2):
        randomized = BatchExecutor(robot="realistic", n_threads=threads)
        rngs = [np.random.default_rng(100 + i) for i in range(4)]
        robots = [REALISTIC.instance(s) for s in seeds]
        got = randomized.execute(movements, rngs, robots)
        randomized.close()
        for i, seed in enumerate(seeds):
            fixed = BatchExecutor(robot="realistic", robot_seed=seed)
            one = fixed.execute([movements[i]], [np.random.default_rng(100 + i)])
            np.testing.assert_array_equal(got.release_velocity[i], one.release_velocity[0])
            np.testing.assert_array_equal(got.release_position[i], one.release_position[0])
    assert len({tuple(v) for v in got.release_velocity}) == 4  # the robots differ


def test_the_executor_refuses_robots_it_cannot_throw_with():
    movement = gym.make("BasketThrow-v0").unwrapped.codec.decode(np.zeros(338, np.float32))
    realistic = BatchExecutor(robot="realistic")
    other = RobotModel(name="other", mass_error=0.1)
    with pytest.raises(ValueError, match="instances of the executor's robot"):
        realistic.execute([movement], np.random.default_rng(0), [other.instance(1)])
    with pytest.raises(ValueError, match="one per movement"):
        realistic.execute([movement], np.random.default_rng(0), [])
    with pytest.raises(ValueError, match="ideal robot has no instances"):
        BatchExecutor().execute([movement], None, [REALISTIC.instance(1)])


def test_every_episode_draws_its_robot_repeatably_after_the_basket():
    randomized = gym.make("BasketThrow-v0", robot="realistic", domain_randomization=True)
    fixed = gym.make("BasketThrow-v0", robot="realistic")
    action = _actions(1, randomized.action_space.shape[0])[0]
    outcomes = {}
    for seed in (0, 1, 0):
        obs, _ = randomized.reset(seed=seed)
        np.testing.assert_array_equal(obs, fixed.reset(seed=seed)[0])  # the same basket
        *_, info = randomized.step(action)
        assert isinstance(info["robot_seed"], int) and 0 <= info["robot_seed"] < ROBOT_SEEDS
        outcomes.setdefault(seed, []).append((info["robot_seed"], info["error_m"]))
    assert outcomes[0][0] == outcomes[0][1]  # the same seed, the same robot and throw
    assert outcomes[0][0][0] != outcomes[1][0][0]
    assert "robot_seed" not in fixed.step(action)[-1]


def test_an_episodes_robot_rebuilt_as_a_fixed_robot_throws_the_same():
    randomized = gym.make("BasketThrow-v0", robot="realistic", domain_randomization=True)
    randomized.reset(seed=7)
    env = randomized.unwrapped
    fixed = gym.make("BasketThrow-v0", robot="realistic", robot_seed=env._robot.seed).unwrapped
    fixed.reset(seed=7)
    fixed._basket, fixed._observed = env._basket.copy(), env._observed.copy()
    fixed.np_random.bit_generator.state = env.np_random.bit_generator.state
    twin = pickle.loads(pickle.dumps(env))  # a copy keeps the episode's robot
    action = _actions(1, env.action_space.shape[0])[0]
    *_, info = randomized.step(action)
    assert info["robot_seed"] == env._robot.seed
    for other in (fixed, twin):
        np.testing.assert_array_equal(other.step(action)[-1]["crossing_point"],
                                      info["crossing_point"])  # fmt: skip


def test_the_vector_envs_sub_envs_draw_as_single_envs():
    n = 3
    vector = gym.make_vec("BasketThrow-v0", num_envs=n, robot="realistic",
                          domain_randomization=True)  # fmt: skip
    actions = _actions(2 * n, vector.single_action_space.shape[0])
    vector.reset(seed=20)
    steps = [vector.step(actions[k * n : (k + 1) * n]) for k in range(2)]
    for i in range(n):
        single = gym.make("BasketThrow-v0", robot="realistic", domain_randomization=True)
        single.reset(seed=20 + i)
        for k, (_, reward, *_, info) in enumerate(steps):
            _, one, *_, one_info = single.step(actions[k * n + i])
            single.reset()
            assert reward[i] == one
            assert info["final_info"]["robot_seed"][i] == one_info["robot_seed"]
    assert steps[0][-1]["final_info"]["robot_seed"].dtype == np.int64


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"domain_randomization": True}, ValueError, "not the ideal one"),
        ({"robot": "realistic", "robot_seed": 2, "domain_randomization": True}, ValueError,
         "pass one of them"),
        ({"robot": "realistic", "domain_randomization": "yes"}, TypeError, "must be a bool"),
    ],
)  # fmt: skip
def test_domain_randomization_that_cannot_be_is_refused(kwargs, error, match):
    with pytest.raises(error, match=match):
        gym.make("BasketThrow-v0", **kwargs)
    with pytest.raises(error, match=match):
        gym.make_vec("BasketThrow-v0", num_envs=2, **kwargs)


def test_training_on_randomized_robots_is_configured_and_checked():
    from baselines.rl.config import TrainConfig, resolve_config

    setup = resolve_config(TrainConfig(robot="realistic", domain_randomization=True))
    assert setup.env_kwargs["domain_randomization"] is True
    with pytest.raises(ValueError, match="domain_randomization"):
        TrainConfig(domain_randomization=True)
