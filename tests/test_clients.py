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
    makes gym.make import it there. Same numbers as an in-process DummyVecEnv."""
    from stable_baselines3.common.env_util import make_vec_env

    env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}

    def run(env_id: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, "-c", SUBPROC, env_id],
            capture_output=True,
            text=True,
            env=env,
            cwd="/",
            timeout=300,
        )

    plain = run("BasketThrow-v0")
    assert plain.returncode != 0 and "NameNotFound" in plain.stderr
    qualified = run("throw_env:BasketThrow-v0")
    assert qualified.returncode == 0, qualified.stderr[-2000:]
    got = json.loads(qualified.stdout.strip().splitlines()[-1])
    dummy = make_vec_env("BasketThrow-v0", n_envs=2, seed=0)
    np.testing.assert_array_equal(np.float32(got["obs"]), dummy.reset())
    _, rewards, dones, _ = dummy.step(np.zeros((2, *dummy.action_space.shape), np.float32))
    np.testing.assert_array_equal(np.float32(got["rewards"]), np.float32(rewards))
    assert got["dones"] == dones.tolist() == [True, True]
    dummy.close()
