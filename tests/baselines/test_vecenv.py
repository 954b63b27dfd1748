"""The training VecEnv: the native vector env with the action box applied to the batch, equal
to SB3's VecEnvs of single envs in ``LibraryBox``, and the same training on either."""

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.vec_env import VecMonitor

import throw_env  # noqa: F401
from baselines.rl.library_box import BoxTransform, LibraryBox, library_box
from baselines.rl.sb3_vec import SB3VectorEnv
from baselines.rl.train import TrainConfig, train
from baselines.rl.transforms import TransformedEnv, TransformedVectorEnv, VecTransform
from baselines.rl.vecenv import INFO_KEYWORDS, env_threads, make_env
from throw_env.codec import ActionBox
from throw_env.dynamics import compiled_available
from throw_env.executor import available_cores, default_threads
from throw_env.vector import BasketThrowVectorEnv

TINY = {"n_steps": 64, "batch_size": 64, "n_epochs": 2}


@pytest.fixture(scope="module")
def box():
    return library_box(gym.make("BasketThrow-v0").unwrapped.codec)


def test_the_training_env_is_the_vector_env_with_the_box(box, tmp_path):
    venv = make_env(3, seed=11, box=box, monitor_dir=str(tmp_path), n_threads=1)
    assert isinstance(venv, VecMonitor) and venv.info_keywords == INFO_KEYWORDS
    boxed = venv.venv
    assert isinstance(boxed, VecTransform) and boxed.transform.box is box
    assert isinstance(boxed.venv, SB3VectorEnv)
    vector = boxed.venv.venv
    assert isinstance(vector, BasketThrowVectorEnv) and vector.num_envs == 3
    assert vector.executor.n_threads == 1
    assert venv.action_space == gym.spaces.Box(-1.0, 1.0, (338,), np.float32)
    assert (tmp_path / "monitor.csv").exists()
    for adapter, env in (
        (VecTransform, boxed.venv),
        (TransformedEnv, gym.make("BasketThrow-v0")),
        (TransformedVectorEnv, gym.make_vec("BasketThrow-v0", num_envs=2)),
    ):
        with pytest.raises(ValueError, match="shape"):
            adapter(env, BoxTransform(ActionBox(-np.ones(3), np.ones(3))))
    venv.close()


def test_the_vector_env_threads_follow_the_engine():
    """One thread per throw at most with the compiled loop, one with its Python form."""
    assert env_threads(1) == 1
    assert env_threads(64) == (min(available_cores(), 64) if compiled_available() else 1)
    assert default_threads(2, compiled=False) == 1 == default_threads(5, compiled=False)
    assert default_threads(2, compiled=True) == min(available_cores(), 2)
    assert env_threads(2, 3) == 3
    assert make_env(2).venv.venv.executor.n_threads == env_threads(2)


def test_actions_reach_the_env_as_library_box_maps_them(box, monkeypatch):
    """The same actions (some outside [-1, 1]) on the vector env and on single envs in
    LibraryBox: every sub-env receives LibraryBox's action, and every output is equal."""
    vector = make_env(3, seed=11, box=box)
    single = make_env(3, seed=11, box=box, vec_env="dummy")
    inner = vector.venv.venv
    received = []
    step_async = inner.step_async
    monkeypatch.setattr(inner, "step_async", lambda a: (received.append(a), step_async(a)))
    reference = LibraryBox(gym.make("BasketThrow-v0"), box=box)
    gvec = TransformedVectorEnv(gym.make_vec("BasketThrow-v0", num_envs=3), BoxTransform(box))
    gvec_sent = []
    gvec_step = gvec.env.step
    monkeypatch.setattr(gvec.env, "step", lambda a: (gvec_sent.append(a), gvec_step(a))[1])
    gvec.reset(seed=11)
    rng = np.random.default_rng(4)
    np.testing.assert_array_equal(vector.reset(), single.reset())
    for _ in range(2):
        actions = rng.uniform(-1.2, 1.2, (3, 338)).astype(np.float32)
        got = vector.step(actions)
        want = single.step(actions)
        sent = received.pop()
        assert sent.dtype == np.float32 and sent.shape == (3, 338)
        gvec.step(actions)
        np.testing.assert_array_equal(gvec_sent.pop(), sent)  # Gymnasium's vector env too
        for i in range(3):
            np.testing.assert_array_equal(sent[i], reference.action(actions[i]))
        for a, b in zip(got[:3], want[:3], strict=True):
            np.testing.assert_array_equal(a, b)
        for g, w in zip(got[3], want[3], strict=True):
            for key in ("error_m", "is_success", "release_position", "release_velocity"):
                np.testing.assert_array_equal(g[key], w[key])
            np.testing.assert_array_equal(g["terminal_observation"], w["terminal_observation"])
            assert g["episode"]["l"] == w["episode"]["l"] == 1
            for key in INFO_KEYWORDS:
                assert g["episode"][key] == w["episode"][key] == w[key]
    vector.close()
    single.close()


def test_a_run_trains_the_same_agent_on_the_vector_env_and_on_single_envs(tmp_path):
    """Same seeds, same n_envs: identical weights and evaluations (at one torch thread)."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the models are built at the thread count train() learns at
    try:
        runs = {}
        for kind in ("dummy", "vector"):
            runs[kind] = train(
                TrainConfig(
                    "ppo",
                    256,
                    seed=4,
                    out=tmp_path / kind,
                    n_envs=2,
                    vec_env=kind,
                    eval_freq=128,
                    n_eval_baskets=3,
                    checkpoint_freq=256,
                    progress_bar=False,
                    overrides=TINY,
                )
            )
    finally:
        torch.set_num_threads(threads)
    weights = {k: torch.load(r.model_path, weights_only=True) for k, r in runs.items()}
    assert weights["dummy"].keys() == weights["vector"].keys()
    for name, tensor in weights["dummy"].items():
        assert torch.equal(tensor, weights["vector"][name]), name
    a, b = (dict(np.load(runs[k].evaluations_path)) for k in ("dummy", "vector"))
    assert a.keys() == b.keys() and len(a["timesteps"]) == 2
    for key, value in a.items():
        np.testing.assert_array_equal(value, b[key])
    assert runs["vector"].metadata["vec_env"] == "vector"
    assert runs["vector"].metadata["env_threads"] is None
    assert 0 < runs["vector"].metadata["segments"][0]["setup_s"]
