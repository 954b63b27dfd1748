"""The native vector env: the contract of Gymnasium's vector envs, and N separate envs' results."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import throw_env  # noqa: F401  (registers the envs)
from throw_env.env import BasketThrowEnv
from throw_env.vector import BasketThrowVectorEnv, throw_infos

N = 3


def _actions(vec: BasketThrowVectorEnv, rng: np.random.Generator) -> np.ndarray:
    """Small random perturbations of the mid-box posture: ragged throw lengths."""
    a = np.clip(rng.normal(0.0, 0.05, vec.action_space.shape), -1, 1)
    a[:, -2:] = rng.uniform(-0.9, 0.9, (vec.num_envs, 2))
    return a.astype(np.float32)


def _assert_same(a, b, path: str = "") -> None:
    """Equal structure, shapes, dtypes and values, bit for bit (object arrays item by item)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), (path, set(a) ^ set(b))
        for key in a:
            _assert_same(a[key], b[key], f"{path}/{key}")
        return
    if isinstance(a, tuple):
        assert isinstance(b, tuple) and len(a) == len(b), path
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_same(x, y, f"{path}[{k}]")
        return
    a, b = np.asarray(a), np.asarray(b)
    assert (a.dtype, a.shape) == (b.dtype, b.shape), (path, a.dtype, b.dtype, a.shape, b.shape)
    if a.dtype == object:
        for x, y in zip(a, b, strict=True):
            _assert_same(x, y, path)
    else:
        np.testing.assert_array_equal(a, b, err_msg=path)


@pytest.mark.parametrize("env_id", ["BasketThrow-v0", "BasketThrowFloor-v0"])
def test_make_vec_returns_the_native_vector_env(env_id) -> None:
    vec = gym.make_vec(env_id, num_envs=N)
    assert isinstance(vec, BasketThrowVectorEnv) and vec.num_envs == N
    assert vec.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    assert vec.spec.id == env_id and vec.task.name == ("floor" if "Floor" in env_id else "paper")
    single = gym.make(env_id).unwrapped
    assert vec.codec == single.codec
    assert vec.single_action_space == single.action_space
    assert vec.single_observation_space == single.observation_space
    assert vec.action_space.shape == (N, *single.action_space.shape)
    assert vec.observation_space.shape == (N, 2) and vec.observation_space.dtype == np.float32
    vec.close()


@pytest.mark.parametrize("layout", ["paper", "floor"])
def test_equals_sync_vector_env_of_single_envs_bit_for_bit(layout) -> None:
    """Same seeds, same actions: the observations, rewards, flags and infos (keys, masks,
    dtypes, values) of Gymnasium's SyncVectorEnv in same-step autoreset."""
    vec = BasketThrowVectorEnv(N, layout=layout, n_threads=2)
    sync = SyncVectorEnv(
        [lambda: BasketThrowEnv(layout=layout) for _ in range(N)],
        autoreset_mode=AutoresetMode.SAME_STEP,
    )
    _assert_same(vec.reset(seed=7), sync.reset(seed=7), "reset")
    rng = np.random.default_rng(0)
    previous = None
    for k in range(2):
        actions = _actions(vec, rng)
        got, want = vec.step(actions), sync.step(actions)
        for name, a, b in zip(("obs", "reward", "term", "trunc", "info"), got, want, strict=True):
            _assert_same(a, b, f"step {k} {name}")
        assert got[2].all() and not got[3].any()
        if previous is not None:  # fresh arrays every step
            pairs = zip(got[:4], previous[:4], strict=True)
            assert not any(np.shares_memory(x, y) for x, y in pairs)
        previous = got
    _assert_same(vec.reset(seed=[1, None, 3])[1]["_basket"], np.ones(N, bool))
    vec.close()
    sync.close()


def test_seeding_gives_the_baskets_of_separate_envs() -> None:
    vec = BasketThrowVectorEnv(N)
    seeds = [5, 11, 2]
    obs, _ = vec.reset(seed=seeds)
    after = vec.step(_actions(vec, np.random.default_rng(3)))[0]
    for i, seed in enumerate(seeds):
        env = BasketThrowEnv()
        np.testing.assert_array_equal(obs[i], env.reset(seed=seed)[0])
        # the same-step reset draws sub-env i's next basket from its own generator
        np.testing.assert_array_equal(after[i], env.reset()[0])
    assert vec.observation_space.contains(after)
    with pytest.raises(ValueError, match="num_envs"):
        vec.reset(seed=[1, 2])


def test_options_per_env_and_reset_mask() -> None:
    vec = BasketThrowVectorEnv(N)
    obs, info = vec.reset(seed=0, options={"basket": (2.0, 1.0)})
    np.testing.assert_allclose(obs, [[2.0, 1.0]] * N)
    np.testing.assert_allclose(info["basket"], [[2.0, 0.0, 1.0]] * N)
    baskets = np.array([[1.5, 0.5], [3.0, 1.5], [4.5, 2.0]])
    obs, _ = vec.reset(options={"basket": baskets})
    np.testing.assert_allclose(obs, baskets, rtol=1e-6)
    obs, _ = vec.reset(options=[None, {"basket": (2.5, 0.2)}, {}])
    np.testing.assert_allclose(obs[1], [2.5, 0.2], rtol=1e-6)
    mask = np.array([False, True, False])
    before = obs.copy()
    obs, info = vec.reset(options={"reset_mask": mask, "basket": (5.0, 2.0)})
    np.testing.assert_array_equal(obs[~mask], before[~mask])
    np.testing.assert_allclose(obs[1], [5.0, 2.0])
    np.testing.assert_array_equal(info["_basket"], mask)
    np.testing.assert_array_equal(info["basket"][~mask], 0.0)
    for bad in ({"basket": (9.0, 1.0)}, {"basket": (np.nan, 1.0)}, {"reset_mask": mask[:2]}):
        with pytest.raises(ValueError):
            vec.reset(options=bad)
    with pytest.raises(ValueError, match="shape"):
        vec.step(np.zeros((N + 1, vec.single_action_space.shape[0]), np.float32))
    with pytest.raises(ValueError, match="render"):
        BasketThrowVectorEnv(2, render_mode="rgb_array")


def test_episode_statistics_count_every_throw() -> None:
    """Gymnasium's vector RecordEpisodeStatistics sees N one-step episodes per step."""
    vec = gym.wrappers.vector.RecordEpisodeStatistics(gym.make_vec("BasketThrow-v0", num_envs=N))
    vec.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(2):
        _, rewards, *_, info = vec.step(_actions(vec.unwrapped, rng))
        np.testing.assert_allclose(info["episode"]["r"], rewards)
        np.testing.assert_array_equal(info["episode"]["l"], 1)
        assert info["_episode"].all()
    assert vec.episode_count == 2 * N
    vec.close()


def test_per_env_infos_have_the_single_envs_keys_and_types() -> None:
    vec, env = BasketThrowVectorEnv(1), BasketThrowEnv()
    vec.reset(seed=4)
    env.reset(seed=4)
    action = _actions(vec, np.random.default_rng(4))
    (mine,) = throw_infos(vec.step(action)[-1]["final_info"])
    theirs = env.step(action[0])[-1]
    assert set(mine) == set(theirs)
    for key, value in theirs.items():
        assert type(mine[key]) is type(value), key
        np.testing.assert_array_equal(mine[key], value)


def test_sb3_adapter_equals_dummy_vec_env() -> None:
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import DummyVecEnv

    from baselines.rl.sb3_vec import make_sb3_vec_env

    ours = make_sb3_vec_env(n_envs=N, seed=3, monitor=False)
    dummy = DummyVecEnv([BasketThrowEnv for _ in range(N)])
    dummy.seed(3)
    np.testing.assert_array_equal(ours.reset(), dummy.reset())
    rng = np.random.default_rng(2)
    actions = _actions(ours.venv, rng)
    got, want = ours.step(actions), dummy.step(actions)
    for a, b in zip(got[:3], want[:3], strict=True):
        _assert_same(a, b)
    for mine, theirs in zip(got[3], want[3], strict=True):
        assert set(mine) == set(theirs)
        for key, value in theirs.items():
            assert type(mine[key]) is type(value), key
            np.testing.assert_array_equal(mine[key], value)
    assert [task.name for task in ours.get_attr("task")] == ["paper"] * N
    ours.close()


@pytest.mark.filterwarnings("ignore:BasketThrowEnv runs in a Gymnasium vector env")
@pytest.mark.parametrize("robot", ["ideal", "realistic"])
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.DISABLED])
def test_other_autoreset_modes_equal_sync_vector_env_bit_for_bit(mode, robot) -> None:
    """Opt-in modes: every step (throws, next-step resets, masked resets) returns what
    Gymnasium's SyncVectorEnv of single envs returns in the same mode (the robot's random
    effects and perception included)."""
    vec = gym.make_vec("BasketThrow-v0", num_envs=N, autoreset_mode=mode, robot=robot)
    assert vec.metadata["autoreset_mode"] is mode and vec.autoreset_mode is mode
    assert BasketThrowVectorEnv.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    sync = SyncVectorEnv(
        [lambda: BasketThrowEnv(robot=robot) for _ in range(N)], autoreset_mode=mode
    )
    _assert_same(vec.reset(seed=7), sync.reset(seed=7), "reset")
    rng = np.random.default_rng(0)
    some = np.array([True, False, True])
    for k in range(4):
        if mode is AutoresetMode.DISABLED and k > 0:  # the client resets, in two parts
            for part, mask in enumerate((some, ~some)):
                _assert_same(
                    vec.reset(options={"reset_mask": mask}),
                    sync.reset(options={"reset_mask": mask.copy()}),
                    f"reset {k}",
                )
                if part == 0:  # sub-env 1 has thrown and not been reset
                    with pytest.raises(gym.error.ResetNeeded, match=r"sub-envs \[1\]"):
                        vec.step(_actions(vec, rng))
        if mode is AutoresetMode.NEXT_STEP and k == 1:  # a partial reset: mixed steps
            _assert_same(
                vec.reset(options={"reset_mask": some}),
                sync.reset(options={"reset_mask": some.copy()}),
            )
        actions = _actions(vec, rng)
        got, want = vec.step(actions), sync.step(actions)
        for name, a, b in zip(("obs", "reward", "term", "trunc", "info"), got, want, strict=True):
            _assert_same(a, b, f"step {k} {name}")
        if mode is AutoresetMode.NEXT_STEP and k > 0:  # 0 and 2 throw, 1 resets, in turn
            np.testing.assert_array_equal(got[2], some if k % 2 else ~some)
    assert "final_obs" not in got[-1]
    vec.close()
    sync.close()


def test_autoreset_mode_is_checked() -> None:
    assert BasketThrowVectorEnv(1, autoreset_mode="NextStep").autoreset_mode is (
        AutoresetMode.NEXT_STEP
    )
    with pytest.raises(ValueError, match="autoreset_mode must be one of"):
        BasketThrowVectorEnv(1, autoreset_mode="next")


@pytest.mark.parametrize(
    ("wrapper", "modes"),
    [
        ("NormalizeObservation", [AutoresetMode.NEXT_STEP]),
        ("FlattenObservation", [AutoresetMode.NEXT_STEP, AutoresetMode.DISABLED]),
        ("TransformObservation", [AutoresetMode.NEXT_STEP, AutoresetMode.DISABLED]),
    ],
)
def test_gymnasium_vector_observation_wrappers(wrapper, modes) -> None:
    """Each wrapper works on every mode Gymnasium allows for it (and still refuses the
    default same-step mode, so the opt-in is needed)."""
    from gymnasium.wrappers import vector as vw

    def wrap(vec):
        if wrapper == "TransformObservation":
            return vw.TransformObservation(vec, lambda obs: 2 * obs, vec.observation_space)
        return getattr(vw, wrapper)(vec)

    with pytest.raises(ValueError, match="autoreset_mode"):
        wrap(gym.make_vec("BasketThrow-v0", num_envs=N))
    for mode in modes:
        raw = gym.make_vec("BasketThrow-v0", num_envs=N, autoreset_mode=mode)
        env = wrap(gym.make_vec("BasketThrow-v0", num_envs=N, autoreset_mode=mode))
        obs, raw_obs = env.reset(seed=1)[0], raw.reset(seed=1)[0]
        actions = _actions(raw, np.random.default_rng(5))
        (obs, reward, *_), (raw_obs, raw_reward, *_) = env.step(actions), raw.step(actions)
        np.testing.assert_array_equal(reward, raw_reward)
        if wrapper == "TransformObservation":
            np.testing.assert_array_equal(obs, 2 * raw_obs)
        elif wrapper == "FlattenObservation":
            np.testing.assert_array_equal(obs, raw_obs)
        else:  # normalized: finite, and not the raw baskets
            assert np.all(np.isfinite(obs)) and not np.allclose(obs, raw_obs)
        env.close()
        raw.close()


@pytest.mark.parametrize("mode", list(AutoresetMode))
def test_pickles_to_an_env_that_steps_identically(mode) -> None:
    import pickle

    robot = "realistic" if mode is AutoresetMode.NEXT_STEP else "ideal"
    vec = gym.make_vec("BasketThrow-v0", num_envs=2, autoreset_mode=mode, n_threads=1, robot=robot)
    vec.reset(seed=[3, None])
    rng = np.random.default_rng(6)
    vec.step(_actions(vec, rng))  # mid-run: drawn generators, next-step resets pending
    if mode is AutoresetMode.DISABLED:
        vec.reset()
    clone = pickle.loads(pickle.dumps(vec))
    assert clone.autoreset_mode is mode and clone.spec.id == "BasketThrow-v0"
    for k in range(2):
        actions = _actions(vec, rng)
        _assert_same(vec.step(actions), clone.step(actions), f"step {k}")
        if mode is AutoresetMode.DISABLED:
            _assert_same(vec.reset(), clone.reset(), f"reset {k}")
    vec.close()
    clone.close()
