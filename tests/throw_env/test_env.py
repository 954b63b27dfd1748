"""BasketThrowEnv: the Gymnasium contract, its codec handle, and the judge it applies."""

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest

import throw_env  # noqa: F401  (registers the envs)
from synthesis.lwr import LWRSynthesizer
from throw_env import ballistics
from throw_env.codec import DEFAULT_KNOTS
from throw_env.env import BasketThrowEnv


@pytest.fixture(scope="module")
def env() -> BasketThrowEnv:
    return gym.make("BasketThrow-v0").unwrapped


def test_spaces_and_contract(env) -> None:
    n = len(DEFAULT_KNOTS) - 6
    assert env.action_space.shape == (7 * n + 2,) and env.action_space.dtype == np.float32
    assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)
    assert env.observation_space.shape == (2,) and env.observation_space.dtype == np.float32
    np.testing.assert_allclose(env.observation_space.low, [1.2, 0.1], rtol=1e-6)
    np.testing.assert_allclose(env.observation_space.high, [5.2, 2.1], rtol=1e-6)
    obs, info = env.reset(seed=3, options={"basket": (2.0, 1.0)})
    assert obs.dtype == np.float32 and obs.shape == (2,)
    np.testing.assert_allclose(obs, [2.0, 1.0], rtol=1e-6)
    out = env.step(env.action_space.sample())
    _, reward, terminated, truncated, info = out
    assert type(terminated) is bool and type(truncated) is bool
    assert terminated and not truncated and isinstance(reward, float)
    assert reward == -info["error_m"]
    for key in (
        "error_m",
        "is_success",
        "release_position",
        "release_velocity",
        "release_time",
        "crossing_point",
        "tracking_rmse",
        "torque_saturated",
    ):
        assert key in info
    assert type(info["is_success"]) is bool and type(info["torque_saturated"]) is bool


def test_checkers_pass_without_warnings() -> None:
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make("BasketThrow-v0").unwrapped, skip_render_check=True)
        sb3_check_env(BasketThrowEnv(), warn=True)
        check_env(gym.make("BasketThrowFloor-v0").unwrapped, skip_render_check=True)


def test_determinism_and_pickle(env) -> None:
    action = np.random.default_rng(0).uniform(-1, 1, env.action_space.shape).astype(np.float32)
    results = []
    for e in (env, BasketThrowEnv(), pickle.loads(pickle.dumps(env))):
        e.reset(seed=7)
        results.append(e.step(action))
    for other in results[1:]:
        np.testing.assert_array_equal(other[0], results[0][0])
        assert other[1] == results[0][1]
        np.testing.assert_array_equal(
            other[4]["release_velocity"], results[0][4]["release_velocity"]
        )
    a, b = pickle.loads(pickle.dumps(env)), env
    np.testing.assert_array_equal(a.reset()[0], b.reset()[0])  # the generator travels


def test_a_pickled_env_steps_as_the_original() -> None:
    """EzPickle rebuilds the env from its arguments; the episode (basket, generator) travels."""
    from gymnasium.utils import EzPickle

    env = BasketThrowEnv(layout="floor", wn=120.0)
    assert isinstance(env, EzPickle)
    action = np.random.default_rng(2).uniform(-1, 1, env.action_space.shape).astype(np.float32)
    env.reset(seed=4, options={"basket": (2.5, -0.5)})
    clone = pickle.loads(pickle.dumps(env))
    assert clone.task.name == "floor"  # the arguments travel (wn: the same step below)
    for got, want in zip(clone.step(action), env.step(action), strict=True):
        if isinstance(want, dict):
            assert got.keys() == want.keys()
            for key in want:
                np.testing.assert_array_equal(got[key], want[key])
        else:
            np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(clone.reset()[0], env.reset()[0])


def test_bad_actions_and_options(env) -> None:
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, np.float32)
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.where(np.arange(a.size) == 3, np.nan, a))
    with pytest.raises(ValueError, match="shape"):
        env.step(a[:-1])
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        env.step(a + 2)
    with pytest.raises(ValueError, match="outside the area"):
        env.reset(options={"basket": (9.0, 1.0)})


def test_random_actions_and_corners_give_finite_results(env) -> None:
    rng = np.random.default_rng(1)
    shape = env.action_space.shape
    actions = [np.full(shape, v, np.float32) for v in (-1.0, 1.0)]
    actions += [rng.choice([-1.0, 1.0], shape).astype(np.float32) for _ in range(4)]
    actions += [rng.uniform(-1, 1, shape).astype(np.float32) for _ in range(6)]
    for action in actions:
        env.reset(seed=int(rng.integers(1000)))
        _, reward, terminated, _, info = env.step(action)
        assert terminated and np.isfinite(reward) and -env.max_error <= reward <= 0
        for key in ("release_position", "release_velocity", "crossing_point"):
            assert np.all(np.isfinite(info[key]))
        assert np.isfinite(info["tracking_rmse"])


def test_lwr_as_written_and_error_agrees_with_ballistics(joint_library_05, lwr_05) -> None:
    env = gym.make("BasketThrow-v0").unwrapped
    errors = []
    rng = np.random.default_rng(5)
    for _ in range(20):
        obs, _ = env.reset(seed=int(rng.integers(1 << 30)))
        movement = lwr_05.synthesize(obs)
        *_, info = env.step(env.codec.encode(movement))
        err, _ = ballistics.miss_distance(
            info["release_position"], info["release_velocity"], info["basket"]
        )
        assert abs(err - info["error_m"]) < 1e-3
        errors.append(info["error_m"])
    assert np.mean(errors) < 0.03 and np.max(errors) < 0.085


def test_codec_is_the_env_handle_and_refuses_foreign_knots(lwr_05) -> None:
    env = BasketThrowEnv()
    codec = env.codec
    assert env.action_space == codec.action_space and env.knots is codec.knots
    np.testing.assert_array_equal(codec.joint_lower, env.scene.model.jnt_range[:7, 0])
    movement = lwr_05.synthesize(np.array([3.0, 1.0]))
    back = codec.decode(codec.encode(movement))
    np.testing.assert_allclose(back.coefficients, movement.coefficients, atol=1e-6)
    other = LWRSynthesizer(knot_options={"tol": 1e-3})
    from throw_env.demos import make_library

    other.fit(make_library(grid=1.0, space="joint"))
    with pytest.raises(ValueError, match="knots"):
        codec.encode(other.synthesize(np.array([3.0, 1.0])))
    env2 = BasketThrowEnv(knots=other.knots)
    env2.reset(options={"basket": (3.0, 1.0)})
    *_, info = env2.step(env2.codec.encode(other.synthesize(np.array([3.0, 1.0]))))
    assert info["error_m"] < 0.2


@pytest.mark.parametrize("layout", ["paper", "floor"])
def test_step_equals_the_batch_evaluator(layout) -> None:
    """``env.step`` and ``throw_env.batch.evaluate_movements`` run one controller and one
    judge: the same actions give the same release states and errors, bit for bit."""
    from throw_env.batch import evaluate_movements

    env = BasketThrowEnv(layout=layout)
    rng = np.random.default_rng(11)
    goals = env.task.area.sample(rng, 3)
    # small random perturbations around the mid-box posture: ragged throw lengths
    actions = np.clip(rng.normal(0.0, 0.05, (3, *env.action_space.shape)), -1, 1)
    actions[:, -2:] = rng.uniform(-0.9, 0.9, (3, 2))
    actions = actions.astype(np.float32)
    batch = env.codec.decode_batch(actions)
    result = evaluate_movements(
        goals,
        batch.coefficients,
        batch.durations,
        batch.release_phases,
        batch.knots,
        layout=layout,
        n_threads=1,
    )
    assert len(set(result.n_steps.tolist())) == 3
    for i in range(3):
        env.reset(options={"basket": goals[i]})
        *_, info = env.step(actions[i])
        np.testing.assert_array_equal(info["release_position"], result.release_position[i])
        np.testing.assert_array_equal(info["release_velocity"], result.release_velocity[i])
        assert info["error_m"] == result.error_m[i]
        assert info["is_success"] == result.is_success[i]


def test_vector_envs() -> None:
    from gymnasium.vector import AutoresetMode

    vec = gym.make_vec(
        "BasketThrow-v0",
        num_envs=2,
        vectorization_mode="sync",
        vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP},
    )
    vec.reset(seed=0)
    for _ in range(2):
        _, rewards, terminated, truncated, _ = vec.step(vec.action_space.sample())
        assert terminated.all() and not truncated.any() and np.all(rewards < 0)
    vec.close()


def test_floor_layout() -> None:
    env = gym.make("BasketThrowFloor-v0").unwrapped
    assert env.task.name == "floor"
    np.testing.assert_allclose(env.observation_space.low, [1.2, -1.0])
    _, info = env.reset(options={"basket": (2.0, -0.5)})
    assert info["basket"][1] == -0.5 and info["basket"][2] == pytest.approx(0.15)
    _, reward, terminated, _, info = env.step(env.action_space.sample())
    assert terminated and np.isfinite(reward)


def _egl_available() -> bool:
    try:
        import mujoco

        r = mujoco.Renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 8, 8)
        r.close()
        return True
    except Exception:
        return False


needs_gl = pytest.mark.skipif(not _egl_available(), reason="no OpenGL context here")


def _draft(env: gym.Env) -> gym.Env:
    """``env`` drawn at draft quality: a 256-pixel shadow map and no multisampling instead
    of the scene's 4096 pixels and 4 samples, several times faster on a software OpenGL
    (the frames' count, size and content checked here do not depend on it). Before the
    first frame: the renderer reads them when it opens its context."""
    quality = env.unwrapped.scene.renderer.model.vis.quality
    quality.shadowsize, quality.offsamples = 256, 0
    return env


@needs_gl
def test_rendering_films_the_last_throw_on_demand(lwr_05) -> None:
    env = _draft(gym.make("BasketThrow-v0", render_mode="rgb_array_list", width=160, height=120))
    plain = BasketThrowEnv()
    obs, _ = env.reset(options={"basket": (2.0, 0.6)})
    plain.reset(options={"basket": (2.0, 0.6)})
    action = env.unwrapped.codec.encode(lwr_05.synthesize(obs))
    *_, info = env.step(action)
    *_, plain_info = plain.step(action)
    # step renders nothing and simulates exactly what a render-free env does
    renderer = env.unwrapped.scene.renderer
    assert renderer.frames == [] and renderer._renderer is None
    np.testing.assert_array_equal(info["release_velocity"], plain_info["release_velocity"])
    frames = env.render()
    assert info["is_success"] and len(frames) >= 40
    assert frames[0].shape == (120, 160, 3) and frames[0].dtype == np.uint8
    assert np.ptp(frames[0]) > 50 and not np.array_equal(frames[0], frames[-1])
    again = env.render()  # filmed once
    assert len(again) == len(frames) and np.array_equal(again[-1], frames[-1])
    env.close()
    env = _draft(gym.make("BasketThrow-v0", render_mode="rgb_array", width=160, height=120))
    env.reset(seed=0)
    start = env.render()
    assert start.shape == (120, 160, 3)
    env.step(action)
    assert not np.array_equal(env.render(), start)
    env.close()


@needs_gl
def test_record_throw_video_keeps_whole_throws(tmp_path, lwr_05) -> None:
    from gymnasium.wrappers import RecordVideo

    from throw_env.wrappers import RecordThrowVideo

    counts = {}
    for wrapper in (RecordVideo, RecordThrowVideo):
        env = wrapper(
            _draft(gym.make("BasketThrow-v0", render_mode="rgb_array_list", width=64, height=48)),
            str(tmp_path / wrapper.__name__),
            episode_trigger=lambda episode: True,
        )
        obs, _ = env.reset(seed=1)
        env.step(env.unwrapped.codec.encode(lwr_05.synthesize(obs)))
        counts[wrapper.__name__] = len(env.recorded_frames)
        env.close()  # writes the video
    assert counts["RecordVideo"] == 2  # start pose and landing: why the subclass exists
    assert counts["RecordThrowVideo"] >= 41
    assert list((tmp_path / "RecordThrowVideo").glob("*.mp4"))


def test_headless_without_mujoco_gl_picks_a_backend(tmp_path) -> None:
    """No display, MUJOCO_GL unset: importing throw_env picks EGL or OSMesa if present;
    rendering then works, or fails with a clear RuntimeError, never an abort."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    code = (
        "import os, gymnasium as gym, throw_env\n"
        "print(os.environ.get('MUJOCO_GL'))\n"
        "e = gym.make('BasketThrow-v0', render_mode='rgb_array', width=32, height=24)\n"
        "e.reset(seed=0)\n"
        "try:\n"
        "    print(e.render().shape)\n"
        "except RuntimeError as exc:\n"
        "    print('RuntimeError', exc)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr[-2000:]
    backend, result = out.stdout.split("\n")[:2]
    assert backend in ("egl", "osmesa", "None")
    assert result == "(24, 32, 3)" or result.startswith("RuntimeError cannot open an OpenGL")


def test_spec_serializes_with_array_kwargs() -> None:
    from throw_env.codec import DEFAULT_KNOTS

    knots = np.array(DEFAULT_KNOTS)
    env = gym.make("BasketThrow-v0", knots=knots)
    spec = gym.envs.registration.EnvSpec.from_json(env.spec.to_json())
    again = gym.make(spec)
    np.testing.assert_array_equal(again.unwrapped.codec.knots, knots)
    assert again.action_space == env.action_space
