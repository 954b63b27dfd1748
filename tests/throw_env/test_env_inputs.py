"""The env's inputs: what bad options, seeds and actions get, observations always inside
observation_space, and an unstable simulation reported, not raised."""

import numpy as np
import pytest

from tests.throw_env.reference_law import reference_execute
from throw_env.codec import ACTION_TOLERANCE
from throw_env.dynamics import load_model
from throw_env.env import BASKET_TOLERANCE, BasketThrowEnv
from throw_env.executor import BatchExecutor


@pytest.fixture(scope="module")
def env() -> BasketThrowEnv:
    return BasketThrowEnv()


@pytest.mark.parametrize(
    ("options", "error", "message"),
    [
        ([("basket", (2.0, 1.0))], TypeError, r"^options must be a dict or None, got list$"),
        ("basket", TypeError, "options must be a dict"),
        ({"basket": {"x": 3}}, TypeError, r"^options\['basket'\] must be .* got dict"),
        ({"basket": "2, 1"}, TypeError, r"options\['basket'\] .* got str"),
        ({"basket": (2.0, 1.0j)}, TypeError, r"options\['basket'\] .* complex"),
        ({"basket": (2.0,)}, ValueError, r"options\['basket'\] .* got shape \(1,\)"),
        ({"basket": (2.0, np.nan)}, ValueError, r"options\['basket'\] must be finite"),
        ({"basket": (9.0, 1.0)}, ValueError, "outside the area"),
        ({"baskets": (2.0, 1.0)}, ValueError, r"unknown options \['baskets'\]"),
    ],
)
def test_bad_options_get_clear_errors(env, options, error, message) -> None:
    with pytest.raises(error, match=message):
        env.reset(options=options)


def test_seeds_are_integers(env) -> None:
    with pytest.raises(TypeError, match="seed must be a non-negative integer"):
        env.reset(seed="7")
    with pytest.raises(TypeError, match="seed"):
        env.reset(seed=7.0)
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)
    a, _ = env.reset(seed=np.int64(7))
    b, _ = env.reset(seed=7)
    np.testing.assert_array_equal(a, b)


def test_options_without_a_basket_draw_one(env) -> None:
    a, _ = env.reset(seed=3, options={})
    b, _ = env.reset(seed=3, options={"basket": None})
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("layout", ["paper", "floor"])
def test_baskets_at_and_just_outside_the_edges_give_observations_in_the_space(layout) -> None:
    env = BasketThrowEnv(layout=layout)
    low, high = np.array(env.task.area.low), np.array(env.task.area.high)
    inside = 0.999 * BASKET_TOLERANCE
    corners = [low, high, low - inside, high + inside, [low[0] - inside, high[1] + inside]]
    for basket in corners:
        obs, _ = env.reset(options={"basket": basket})
        assert env.observation_space.contains(obs), (basket, obs)
        assert env.task.area.contains(obs.astype(float), tol=1e-6)
        np.testing.assert_allclose(obs, basket, atol=2e-6)
    with pytest.raises(ValueError, match="outside the area"):
        env.reset(options={"basket": low - 2 * BASKET_TOLERANCE})


def test_tensors_and_other_numbers_as_actions(env) -> None:
    torch = pytest.importorskip("torch")
    env.reset(seed=0)
    action = np.random.default_rng(0).uniform(-1, 1, env.action_space.shape).astype(np.float32)
    expected = env.step(action)[1]
    assert env.step(torch.from_numpy(action))[1] == expected
    assert env.step(action.astype(np.float64))[1] == expected
    assert env.step(action.tolist())[1] == expected
    with pytest.raises(TypeError, match=r"detach\(\)"):
        env.step(torch.from_numpy(action).requires_grad_(True))
    assert env.step(torch.from_numpy(action).requires_grad_(True).detach())[1] == expected


@pytest.mark.parametrize(
    ("make", "error", "message"),
    [
        (lambda a: a.astype(np.complex64), TypeError, "complex"),
        (lambda a: a + 0j, TypeError, "complex"),
        (lambda a: a.astype(str), TypeError, "got ndarray of dtype <U"),
        (lambda a: None, TypeError, "got NoneType"),
        (lambda a: {"action": a}, TypeError, "got dict"),
        (lambda a: a[:-1], ValueError, "shape"),
        (lambda a: a[None], ValueError, "shape"),
        (lambda a: np.where(np.arange(a.size) == 5, np.inf, a), ValueError, "NaN or infinite"),
        (lambda a: a + 1.0 + 2 * ACTION_TOLERANCE, ValueError, r"\[-1, 1\]"),
    ],
)
def test_bad_actions_get_clear_errors(env, make, error, message) -> None:
    env.reset(seed=0)
    with pytest.raises(error, match=message):
        env.step(make(np.zeros(env.action_space.shape, np.float32)))


def test_the_action_tolerance_is_documented_and_applied(env) -> None:
    doc = type(env).__doc__
    assert "ACTION_TOLERANCE" in doc and "1e-6" in doc and ACTION_TOLERANCE == 1e-6
    env.reset(seed=0)
    ones = np.ones(env.action_space.shape)
    assert env.step(ones + ACTION_TOLERANCE)[1] == env.step(ones)[1]


def test_an_unstable_simulation_is_reported_not_raised(env, tmp_path, monkeypatch) -> None:
    """Without torque limits, PD gains above the 2 ms loop's stability bound (about 350 rad/s)
    make the arm diverge within a few steps; the env reports it in ``info``."""
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warnings to MUJOCO_LOG.TXT here
    model = load_model()
    model.actuator_forcelimited[:] = 0
    model.actuator_ctrllimited[:] = 0
    unstable_env = BasketThrowEnv()
    executor = BatchExecutor(wn=1000.0)
    executor.model.actuator_forcelimited[:] = 0
    executor.model.actuator_ctrllimited[:] = 0
    unstable_env.executor = executor
    obs, _ = unstable_env.reset(seed=5)
    action = np.zeros(unstable_env.action_space.shape, np.float32)
    next_obs, reward, terminated, truncated, info = unstable_env.step(action)
    assert info["unstable"] is True and info["is_success"] is False
    assert info["error_m"] == unstable_env.max_error and reward == -unstable_env.max_error
    assert np.isnan(info["tracking_rmse"])
    assert not np.any(info["release_position"]) and not np.any(info["crossing_point"])
    assert terminated and not truncated
    assert unstable_env.observation_space.contains(next_obs)
    np.testing.assert_array_equal(next_obs, obs)
    result = reference_execute(model, unstable_env.codec.decode(action), 1000.0)
    assert result["unstable"] and np.isnan(result["tracking_rmse"])
    assert np.isnan(result["max_tracking_error"])
    # The same movement with the env's own controller is stable and tracked.
    env.reset(seed=5)
    info = env.step(action)[4]
    assert not info["unstable"] and np.isfinite(info["tracking_rmse"])


def test_wn_is_bounded(env) -> None:
    with pytest.raises(ValueError, match="wn must be a frequency"):
        BasketThrowEnv(wn=1e160)
    with pytest.raises(ValueError, match="wn"):
        BasketThrowEnv(wn=0.0)
