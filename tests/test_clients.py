"""Third-party clients (Gymnasium's vector envs, CleanRL's wrapper stack, SB3, RL Zoo): the
commands of docs/clients.md, run as a user would."""

import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AsyncVectorEnv, AutoresetMode, SyncVectorEnv

import throw_env  # noqa: F401  (registers the envs)
from throw_env.env import NEXT_STEP_WARNING

ROOT = Path(__file__).resolve().parents[1]
N = 2


def _cleanrl_env() -> gym.Env:
    """The single env as CleanRL's ppo_continuous_action.py wraps it (its make_env)."""
    env = gym.make("BasketThrow-v0")
    env = gym.wrappers.FlattenObservation(env)
    env = gym.wrappers.RecordEpisodeStatistics(env)
    env = gym.wrappers.ClipAction(env)
    env = gym.wrappers.NormalizeObservation(env)
    env = gym.wrappers.TransformObservation(env, lambda obs: np.clip(obs, -10, 10), None)
    env = gym.wrappers.NormalizeReward(env, gamma=0.99)
    return gym.wrappers.TransformReward(env, lambda reward: np.clip(reward, -10, 10))


def _run(vec, steps: int = 3) -> None:
    vec.reset(seed=0)
    for _ in range(steps):
        vec.step(np.zeros(vec.action_space.shape, np.float32))


def _next_step_warnings(make) -> list[warnings.WarningMessage]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        vec = make()
        _run(vec)
        vec.close()
    return [w for w in caught if str(w.message) == NEXT_STEP_WARNING]


def test_next_step_vector_env_warns_once_per_env() -> None:
    """Gymnasium's default (NEXT_STEP) SyncVectorEnv, as CleanRL builds it: one UserWarning
    per sub-env, at its first reset after a throw, naming both fixes."""
    caught = _next_step_warnings(lambda: SyncVectorEnv([_cleanrl_env for _ in range(N)]))
    assert len(caught) == N and all(w.category is UserWarning for w in caught)
    assert "make_vec('BasketThrow-v0'" in NEXT_STEP_WARNING
    assert "AutoresetMode.SAME_STEP" in NEXT_STEP_WARNING
    make_vec = lambda: gym.make_vec("BasketThrow-v0", num_envs=N, vectorization_mode="sync")  # noqa: E731
    assert len(_next_step_warnings(make_vec)) == N


@pytest.mark.parametrize(
    "make",
    [
        lambda: SyncVectorEnv(
            [_cleanrl_env for _ in range(N)], autoreset_mode=AutoresetMode.SAME_STEP
        ),
        lambda: gym.make_vec(
            "BasketThrow-v0",
            num_envs=N,
            vectorization_mode="sync",
            vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP},
        ),
        lambda: gym.make_vec("BasketThrow-v0", num_envs=N),
        lambda: gym.make_vec("BasketThrow-v0", num_envs=N, autoreset_mode=AutoresetMode.NEXT_STEP),
    ],
    ids=["cleanrl-same-step", "make-vec-sync-same-step", "native", "native-next-step"],
)
def test_no_warning_where_every_step_throws_or_the_env_is_native(make) -> None:
    assert _next_step_warnings(make) == []


def test_no_warning_under_sb3_vec_envs_or_a_plain_loop() -> None:
    from stable_baselines3.common.env_util import make_vec_env

    from baselines.rl.sb3_vec import make_sb3_vec_env

    for make in (lambda: make_vec_env("BasketThrow-v0", n_envs=N), make_sb3_vec_env):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            venv = make()
            venv.reset()
            for _ in range(3):
                venv.step(np.zeros((venv.num_envs, *venv.action_space.shape), np.float32))
            venv.close()
        assert not [w for w in caught if str(w.message) == NEXT_STEP_WARNING]
    env = gym.make("BasketThrow-v0")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for _ in range(2):
            env.reset(seed=1)
            env.step(env.action_space.sample())


def _loud_env() -> gym.Env:
    """The env in a worker process that prints every warning to its stderr."""
    warnings.simplefilter("always")
    warnings.showwarning = lambda message, category, *_, **__: print(
        f"{category.__name__}: {message}", file=sys.stderr, flush=True
    )
    return gym.make("BasketThrow-v0")


def test_async_next_step_workers_warn(capfd) -> None:
    """AsyncVectorEnv's workers warn in NEXT_STEP mode (to their stderr), not in SAME_STEP."""
    for mode, expected in ((AutoresetMode.NEXT_STEP, N), (AutoresetMode.SAME_STEP, 0)):
        vec = AsyncVectorEnv([_loud_env] * N, context="fork", autoreset_mode=mode)
        _run(vec)
        vec.close()
        assert capfd.readouterr().err.count("autoreset_mode NEXT_STEP") == expected, mode


def _finish(proc: subprocess.Popen, timeout: float = 300) -> subprocess.CompletedProcess:
    """Wait for ``proc`` (started with piped, text stdout and stderr) like subprocess.run."""
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        raise
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


SUBPROC = """
import json, sys
import numpy as np
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import SubprocVecEnv
venv = make_vec_env(sys.argv[1], n_envs=2, seed=0, vec_env_cls=SubprocVecEnv,
                    vec_env_kwargs={"start_method": "spawn"})
obs = venv.reset()
_, rewards, dones, infos = venv.step(np.zeros((2,) + venv.action_space.shape, np.float32))
print(json.dumps({"obs": obs.tolist(), "rewards": rewards.tolist(), "dones": dones.tolist()}))
venv.close()
"""


def test_subproc_vec_env_from_python_c_needs_the_module_qualified_id() -> None:
    """``python -c``: spawned workers never import throw_env; ``"throw_env:BasketThrow-v0"``
    makes gym.make import it there. Same numbers as an in-process DummyVecEnv. (The two
    commands run side by side: they are independent.)"""
    from stable_baselines3.common.env_util import make_vec_env

    env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}

    def start(env_id: str) -> subprocess.Popen:
        return subprocess.Popen(
            [sys.executable, "-c", SUBPROC, env_id],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
            cwd="/",
        )

    plain, qualified = (
        _finish(p) for p in [start("BasketThrow-v0"), start("throw_env:BasketThrow-v0")]
    )
    assert plain.returncode != 0 and "NameNotFound" in plain.stderr
    assert qualified.returncode == 0, qualified.stderr[-2000:]
    got = json.loads(qualified.stdout.strip().splitlines()[-1])
    dummy = make_vec_env("BasketThrow-v0", n_envs=2, seed=0)
    np.testing.assert_array_equal(np.float32(got["obs"]), dummy.reset())
    _, rewards, dones, _ = dummy.step(np.zeros((2, *dummy.action_space.shape), np.float32))
    np.testing.assert_array_equal(np.float32(got["rewards"]), np.float32(rewards))
    assert np.all(np.isfinite(rewards)) and got["dones"] == dones.tolist() == [True, True]
    dummy.close()


AGENTS = ROOT / "baselines" / "agents"


@pytest.mark.parametrize("name", ["ppo_basket_throw", "ppo_basket_throw_338"])
def test_exported_sb3_zip_acts_as_the_agent(name, tmp_path) -> None:
    """``PPO.load(zip).predict`` gives the agent's env actions (float32 rounding: 2 ulps of
    1), within [-1, 1], and SB3 alone on the exported zip throws as the agent does."""
    from stable_baselines3 import PPO

    from baselines.rl.agent import load
    from baselines.rl.sb3_export import export_sb3_zip

    out = export_sb3_zip(AGENTS / f"{name}.pt", tmp_path / "agent.zip")
    agent, model = load(AGENTS / f"{name}.pt"), PPO.load(out, device="cpu")
    env = agent.make_env()
    assert model.action_space == env.action_space
    assert model.observation_space == env.observation_space
    area = env.unwrapped.task.area
    baskets = np.random.default_rng(0).uniform(area.low, area.high, (500, 2)).astype(np.float32)
    want, got = agent.predict(baskets)[0], model.predict(baskets, deterministic=True)[0]
    np.testing.assert_allclose(got, want, rtol=0, atol=2 * np.finfo(np.float32).eps)
    assert np.abs(got).max() <= 1.0
    # the unfolded weights act in the box's coordinates: far from the agent's actions
    raw = agent.model.predict(baskets, deterministic=True)[0]
    assert np.abs(raw - want).max() > 0.1
    # stochastic actions: the box's map of the original's Gaussian
    log_std = model.policy.log_std.detach().numpy().astype(np.float64)
    scale = 0.5 * (agent.box.high - agent.box.low)
    original = agent.model.log_std.detach().numpy().astype(np.float64)
    np.testing.assert_allclose(log_std, original + np.log(scale), atol=1e-6)
    env.reset(seed=0, options={"basket": baskets[0]})
    error = env.step(got[0])[-1]["error_m"]
    env.reset(seed=0, options={"basket": baskets[0]})
    assert abs(error - env.step(want[0])[-1]["error_m"]) < 1e-4
    env.close()


def test_export_refuses_what_cannot_be_folded(tmp_path) -> None:
    from baselines.rl.sb3_export import export_sb3_zip

    with pytest.raises(ValueError, match=r"residual agent cannot be exported.*nonlinear"):
        export_sb3_zip(AGENTS / "ppo_residual_basket_throw.pt", tmp_path / "r.zip")
    assert not list(tmp_path.iterdir())
    # SAC / TD3 are exported with their box as the zip's action space:
    # tests/baselines/test_agent_load.py::test_sac_and_td3_zips_act_as_the_agents


def test_export_refuses_a_policy_that_saturates(tmp_path) -> None:
    """A mean beyond [-1, 1] acts at the box's edge in the agent, not in a folded policy."""
    import torch

    from baselines.rl.agent import load
    from baselines.rl.agent_save import save_agent
    from baselines.rl.sb3_export import export_sb3_zip

    agent = load(AGENTS / "ppo_basket_throw_338.pt")
    with torch.no_grad():
        agent.model.action_net.bias[0] += 3.0
    path = save_agent(agent, tmp_path / "saturated.pt")
    with pytest.raises(ValueError, match=r"outside \[-1, 1\]"):
        export_sb3_zip(path, tmp_path / "saturated.zip")
    assert not (tmp_path / "saturated.zip").exists()


def _gl() -> bool:
    try:
        import mujoco

        mujoco.Renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 8, 8).close()
        return True
    except Exception:
        return False


needs_gl = pytest.mark.skipif(not _gl(), reason="no OpenGL context here")


def _orange(frame: np.ndarray) -> int:
    """Pixels of the flight's trail colour (throw_env.render.TRAIL_RGBA, shaded and blended;
    not the basket's red)."""
    r, g, b = (frame[..., k].astype(int) for k in range(3))
    return int(np.sum((r - b > 80) & (g > 90)))


@needs_gl
def test_show_last_throw_films_each_throw_for_sb3_video_recorders() -> None:
    """Under SB3's DummyVecEnv (reset inside step), ``render()`` shows the throw with its
    flight drawn; the steps' results are those of the unwrapped env."""
    from stable_baselines3.common.env_util import make_vec_env

    from baselines.rl.agent import load
    from throw_env.wrappers import ShowLastThrow

    kwargs = {"render_mode": "rgb_array"}
    shown = make_vec_env(
        "BasketThrow-v0", 1, seed=4, wrapper_class=ShowLastThrow, env_kwargs=kwargs
    )
    plain = make_vec_env("BasketThrow-v0", 1, seed=4, env_kwargs=kwargs)
    obs = shown.reset()
    np.testing.assert_array_equal(obs, plain.reset())
    rest = shown.render()
    assert _orange(rest) < 60 and np.array_equal(rest, plain.render())
    action = load(AGENTS / "ppo_basket_throw_338.pt").predict(obs)[0]
    got, want = shown.step(action), plain.step(action)
    for a, b in zip(got[:3], want[:3], strict=True):
        np.testing.assert_array_equal(a, b)
    thrown = shown.render()
    assert thrown.shape == (480, 640, 3) and _orange(thrown) > 120
    assert _orange(plain.render()) < 60  # the env alone: the arm at rest, the next basket
    shown.close()
    plain.close()


def _zoo(args: list[str], cwd: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    return subprocess.Popen(
        [sys.executable, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=cwd,
    )


@needs_gl
def test_rl_zoo_enjoy_and_record_video_on_an_exported_agent(tmp_path) -> None:
    """The commands of docs/clients.md: ``enjoy --gym-packages throw_env --no-render`` and
    ``record_video`` run through runpy after ``import throw_env`` (it has no
    ``--gym-packages``: the plain command fails with a KeyError). The three commands run side
    by side: they are independent (their own output folders)."""
    pytest.importorskip("rl_zoo3")
    from baselines.rl.sb3_export import export_zoo_folder

    run = export_zoo_folder(AGENTS / "ppo_basket_throw.pt", tmp_path / "zoo")
    assert run == tmp_path / "zoo" / "ppo" / "BasketThrow-v0_1"
    common = ["--algo", "ppo", "--env", "BasketThrow-v0", "-f", "zoo", "-n", "2"]
    runpy = "import runpy, throw_env; runpy.run_module('rl_zoo3.record_video', run_name='__main__')"
    enjoy, plain, video = (
        _finish(p)
        for p in [
            _zoo(
                ["-m", "rl_zoo3.enjoy", *common, "--gym-packages", "throw_env", "--no-render"],
                tmp_path,
            ),
            _zoo(["-m", "rl_zoo3.record_video", *common, "-o", "plain"], tmp_path),
            _zoo(["-c", runpy, *common, "-o", "videos"], tmp_path),
        ]
    )
    assert enjoy.returncode == 0 and "Mean reward" in enjoy.stdout, enjoy.stderr[-2000:]
    assert plain.returncode != 0 and "KeyError: 'BasketThrow-v0'" in plain.stderr
    assert video.returncode == 0, video.stderr[-2000:]
    (mp4,) = (tmp_path / "videos").glob("*.mp4")
    from moviepy import VideoFileClip

    frames = list(VideoFileClip(str(mp4)).iter_frames())
    assert len(frames) == 3 and _orange(frames[0]) < 60 and _orange(frames[-1]) > 120
