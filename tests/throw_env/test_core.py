"""The env core: the single env and the vector env, through the same tests, see the same
world (observations in the space, info keys and types, validation errors, numbers, caps)."""

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from throw_env.batch import evaluate_movements
from throw_env.core import BASKET_TOLERANCE, INFO_KINDS, MAX_WN, throw_infos
from throw_env.env import BasketThrowEnv
from throw_env.vector import BasketThrowVectorEnv

N = 2


@dataclass(frozen=True)
class Kind:
    """One env kind seen as a single env: its observation space, its first sub-env's
    observation at a reset and its first throw's reward and info."""

    make: Callable[..., Any]
    space: Callable[[Any], Any]
    reset: Callable[..., np.ndarray]
    step: Callable[[Any, np.ndarray], tuple[float, dict[str, Any], np.ndarray]]


def _vector_step(env: BasketThrowVectorEnv, action: np.ndarray) -> tuple:
    obs, rewards, *_, info = env.step(np.stack([action] * N))
    return float(rewards[0]), throw_infos(info["final_info"])[0], obs[0]


def _single_step(env: BasketThrowEnv, action: np.ndarray) -> tuple:
    obs, reward, *_, info = env.step(action)
    return reward, info, obs


KINDS = {
    "single": Kind(
        make=BasketThrowEnv,
        space=lambda env: env.observation_space,
        reset=lambda env, **kw: env.reset(**kw)[0],
        step=_single_step,
    ),
    "vector": Kind(
        make=lambda **kw: BasketThrowVectorEnv(N, **kw),
        space=lambda env: env.single_observation_space,
        reset=lambda env, **kw: env.reset(**kw)[0][0],
        step=_vector_step,
    ),
}


@pytest.fixture(scope="module", params=list(KINDS))
def kind(request) -> Kind:
    return KINDS[request.param]


@pytest.fixture(scope="module")
def envs(kind) -> dict[str, Any]:
    return {layout: kind.make(layout=layout) for layout in ("paper", "floor")}


@pytest.mark.parametrize("layout", ["paper", "floor"])
def test_observations_lie_in_the_space_at_and_just_outside_the_edges(kind, envs, layout):
    env = envs[layout]
    space = kind.space(env)
    low, high = np.array(env.task.area.low), np.array(env.task.area.high)
    near = 0.5 * BASKET_TOLERANCE  # the 5e-7 m: accepted, and moved onto the edge
    for basket in (low, high, low - near, high + near, [low[0] - near, high[1] + near]):
        obs = kind.reset(env, options={"basket": basket})
        assert space.contains(obs), (basket, obs)
        np.testing.assert_array_equal(obs, np.clip(basket, low, high).astype(np.float32))
    for seed in range(3):
        assert space.contains(kind.reset(env, seed=seed))
    action = np.zeros(env.codec.size, np.float32)
    assert space.contains(kind.step(env, action)[2])


@pytest.mark.parametrize("layout", ["paper", "floor"])
def test_the_same_basket_and_action_give_the_batch_evaluators_numbers(kind, envs, layout):
    """Both envs step what ``throw_env.batch.evaluate_movements`` (the experiments' path)
    computes, bit for bit, with the single env's info keys and types."""
    env = envs[layout]
    rng = np.random.default_rng(3)
    basket = env.task.area.sample(rng)
    action = np.clip(rng.normal(0.0, 0.05, env.codec.size), -1, 1).astype(np.float32)
    kind.reset(env, options={"basket": basket})
    reward, info, _ = kind.step(env, action)
    assert list(info) == list(INFO_KINDS)
    for key, value in info.items():
        assert type(value) is INFO_KINDS[key], key
    batch = env.codec.decode_batch(action[None])
    want = evaluate_movements(
        basket[None],
        batch.coefficients,
        batch.durations,
        batch.release_phases,
        batch.knots,
        layout=layout,
    )
    assert reward == -info["error_m"] == -want.error_m[0]
    np.testing.assert_array_equal(info["release_position"], want.release_position[0])
    np.testing.assert_array_equal(info["release_velocity"], want.release_velocity[0])
    np.testing.assert_array_equal(info["basket"], env.task.goal_xyz(basket))
    assert info["is_success"] == want.is_success[0]


BAD_OPTIONS = {
    "not a dict": "basket",
    "basket a dict": {"basket": {"x": 3}},
    "basket a string": {"basket": "2, 1"},
    "basket complex": {"basket": (2.0, 1.0j)},
    "basket of shape (1,)": {"basket": (2.0,)},
    "basket NaN": {"basket": (2.0, np.nan)},
    "basket far out": {"basket": (9.0, 1.0)},
    "basket just beyond the tolerance": {"basket": (1.2 - 2 * BASKET_TOLERANCE, 1.0)},
    "unknown key": {"baskets": (2.0, 1.0)},
}
"""Options that ``reset`` refuses; ``test_env_inputs.py`` holds the single env's messages."""


def _refusal(reset: Callable[[], Any]) -> tuple[type, str]:
    with pytest.raises((TypeError, ValueError)) as caught:
        reset()
    return caught.type, str(caught.value)


@pytest.mark.parametrize("case", BAD_OPTIONS)
def test_bad_options_get_the_single_envs_errors(case):
    """The vector env refuses them, as a dict for every sub-env or as one sub-env's dict,
    with the single env's error; its own message names what it accepts besides."""
    single, vector = BasketThrowEnv(), BasketThrowVectorEnv(N)
    options = BAD_OPTIONS[case]
    want = _refusal(lambda: single.reset(options=options))
    assert _refusal(lambda: vector.reset(options=[None, options])) == want
    kind, message = _refusal(lambda: vector.reset(options=options))
    for accepted_besides in (f", a sequence of {N} dicts", " and 'reset_mask'", f" or ({N}, 2)"):
        message = message.replace(accepted_besides, "")
    assert (kind, message) == want
    vector.close()


@pytest.mark.parametrize(
    ("seed", "error"), [("7", TypeError), (7.0, TypeError), (True, TypeError), (-1, ValueError)]
)
def test_bad_seeds_get_the_same_errors(kind, envs, seed, error):
    with pytest.raises(error, match="seed must be a non-negative integer"):
        kind.reset(envs["paper"], seed=seed)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"wn": 1e160}, "wn must be a frequency"),
        ({"wn": 10 * MAX_WN}, "wn must be a frequency"),
        ({"wn": 0.0}, "wn must be a frequency"),
        ({"max_error": float("inf")}, "max_error"),
        ({"layout": "moon"}, "layout"),
    ],
)
def test_bad_arguments_get_the_same_errors(kind, kwargs, message):
    with pytest.raises(ValueError, match=message):
        kind.make(**kwargs)


def test_the_vector_env_checks_each_sub_envs_basket_as_the_single_env():
    vec = BasketThrowVectorEnv(N)
    low = np.array(vec.task.area.low)
    inside = low - 0.5 * BASKET_TOLERANCE
    obs, _ = vec.reset(options={"basket": np.stack([inside, low + 1.0])})
    np.testing.assert_array_equal(obs[0], low.astype(np.float32))
    obs, _ = vec.reset(options=[{"basket": inside}, None])
    assert vec.single_observation_space.contains(obs[0])
    with pytest.raises(ValueError, match=r"^options\['basket'\] \[9\.0, 1\.0\] lies outside"):
        vec.reset(options={"basket": [[2.0, 1.0], [9.0, 1.0]]})
    with pytest.raises(ValueError, match=r"unknown options \['baskets'\]"):
        vec.reset(options=[{"baskets": inside}, None])
    vec.close()


def test_a_throw_needs_one_basket_per_movement():
    env = BasketThrowEnv()
    movement = env.codec.decode(np.zeros(env.codec.size))
    with pytest.raises(ValueError, match="one per movement"):
        env.throw([movement], np.array([[2.0, 1.0], [3.0, 1.0]]))
    info = env.throw([movement, movement], np.array([[2.0, 1.0], [3.0, 1.0]]))
    assert info["basket"].shape == (2, 3) and info["error_m"].shape == (2,)
    assert info["error_m"][0] != info["error_m"][1]  # each judged at its own basket
