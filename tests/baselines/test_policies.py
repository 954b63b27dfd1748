"""SynthesisPolicy: any synthesizer as a one-step policy with SB3's predict interface."""

import gymnasium as gym
import numpy as np
import pytest

import throw_env  # noqa: F401
from baselines.interpolation import CoefficientInterpolator, NearestExample
from baselines.policies import SynthesisPolicy, decode_actions
from baselines.reproduce import TUNED_KERNEL_SCALE
from synthesis.lwr import LWRSynthesizer
from throw_env.batch import evaluate_movements

GOALS = np.array([[1.3, 0.2], [2.71, 1.03], [3.9, 1.8], [5.1, 0.55]])


@pytest.fixture(scope="module")
def env():
    e = gym.make("BasketThrow-v0")
    yield e
    e.close()


@pytest.fixture(scope="module")
def library():
    from throw_env.demos import make_library

    return make_library(0.5, space="joint")


FACTORIES = {
    "lwr_constant": lambda k: LWRSynthesizer("constant", knots=k),
    "lwr_linear": lambda k: LWRSynthesizer("linear", kernel_scale=TUNED_KERNEL_SCALE, knots=k),
    "eq5": lambda k: CoefficientInterpolator(knots=k),
    "nearest": lambda k: NearestExample(knots=k),
}


@pytest.mark.parametrize("name", sorted(FACTORIES))
def test_policy_reproduces_the_synthesized_movement_through_the_codec(env, library, name):
    u = env.unwrapped
    synth = FACTORIES[name](u.knots).fit(library)
    policy = SynthesisPolicy(synth, env)
    actions, state = policy.predict(GOALS.astype(np.float32), deterministic=True)
    assert state is None
    assert actions.shape == (len(GOALS), 338) and actions.dtype == np.float32
    assert env.action_space.contains(actions[0])
    batch = synth.synthesize_batch(GOALS.astype(np.float32).astype(np.float64))
    coef, durations, phases = decode_actions(env, actions)
    # the codec is float32: exact up to float32 rounding of [-1, 1] over the joint ranges
    np.testing.assert_allclose(coef, batch.coefficients, rtol=0, atol=1e-6)
    np.testing.assert_allclose(durations, batch.durations, rtol=0, atol=1e-7)
    np.testing.assert_allclose(phases, batch.release_phases, rtol=0, atol=1e-7)
    # re-encoding the decoded movement gives the very same action
    np.testing.assert_array_equal(u.encode(u.decode(actions[1])), actions[1])
    # one observation at a time equals the batch
    single, _ = policy.predict(GOALS[2].astype(np.float32))
    np.testing.assert_array_equal(single, actions[2])
    assert policy.n_clipped == 0


def test_env_step_equals_batch_physics_of_the_decoded_actions(env, library):
    """What compare_policies does (decode + evaluate_movements) is what env.step does."""
    u = env.unwrapped
    policy = SynthesisPolicy(LWRSynthesizer(knots=u.knots).fit(library), env)
    obs = GOALS.astype(np.float32)
    actions, _ = policy.predict(obs)
    step_errors = []
    for o, a in zip(obs, actions, strict=True):
        env.reset(options={"basket": o.astype(np.float64)})
        *_, info = env.step(a)
        step_errors.append(info["error_m"])
    coef, durations, phases = decode_actions(env, actions)
    result = evaluate_movements(
        obs.astype(np.float64), coef, durations, phases, u.knots, n_workers=1
    )
    np.testing.assert_allclose(result.error_m, step_errors, rtol=0, atol=1e-12)
    assert max(step_errors) < 0.3


def test_policy_refuses_foreign_knots_and_bad_observations(env, library):
    synth = LWRSynthesizer().fit(library)  # its own knots equal the env's default
    policy = SynthesisPolicy(synth, env)
    with pytest.raises(ValueError, match="shape"):
        policy.predict(np.zeros((2, 3), np.float32))
    other = gym.make("BasketThrow-v0", knots=np.r_[np.zeros(6), 0.5, np.ones(6)])
    with pytest.raises(ValueError, match="knots"):
        SynthesisPolicy(synth, other)
    with pytest.raises(ValueError, match="fit"):
        SynthesisPolicy(LWRSynthesizer(), env)
    with pytest.raises(TypeError):
        SynthesisPolicy(object(), env)
