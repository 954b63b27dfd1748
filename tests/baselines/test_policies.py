"""SynthesisPolicy: any synthesizer as a one-step policy, through the env's codec."""

import gymnasium as gym
import numpy as np
import pytest

import throw_env  # noqa: F401
from baselines.experiments.compare import synthesizers
from baselines.policies import SynthesisPolicy
from synthesis.lwr import LWRSynthesizer, SynthesisBatch

GOALS = np.array([[1.3, 0.2], [2.71, 1.03], [3.9, 1.8], [5.1, 0.55]])


@pytest.fixture(scope="module")
def env():
    e = gym.make("BasketThrow-v0")
    yield e
    e.close()


@pytest.fixture(scope="module")
def library(joint_library_05):
    return joint_library_05


@pytest.fixture(scope="module")
def factories(env):
    return dict(synthesizers(env.unwrapped.codec.knots))


@pytest.mark.parametrize("index", range(4), ids=["lwr_constant", "lwr_linear", "eq5", "nearest"])
def test_policy_actions_decode_to_the_synthesized_movements(env, library, factories, index):
    u = env.unwrapped
    synth = list(factories.values())[index]().fit(library)
    policy = SynthesisPolicy(synth, env)
    obs = GOALS.astype(np.float32)
    actions, state = policy.predict(obs, deterministic=True)
    assert state is None
    assert actions.shape == (len(GOALS), u.codec.size) and actions.dtype == np.float32
    assert all(env.action_space.contains(a) for a in actions)
    batch = synth.synthesize_batch(obs.astype(np.float64))
    decoded = u.codec.decode_batch(actions)
    # the codec is float32: exact up to float32 rounding of [-1, 1] over the joint ranges
    np.testing.assert_allclose(decoded.coefficients, batch.coefficients, rtol=0, atol=1e-6)
    np.testing.assert_allclose(decoded.durations, batch.durations, rtol=0, atol=1e-7)
    np.testing.assert_allclose(decoded.release_phases, batch.release_phases, rtol=0, atol=1e-7)
    # re-encoding the decoded movement gives the very same action
    for a in actions:
        np.testing.assert_array_equal(u.codec.encode(u.codec.decode(a)), a)
    # one observation at a time equals the batch
    single, _ = policy.predict(obs[2])
    assert single.shape == (u.codec.size,)
    np.testing.assert_array_equal(single, actions[2])
    assert policy.n_clipped == 0


def test_movements_outside_the_box_are_clipped_and_counted_or_refused(env, library):
    codec = env.unwrapped.codec

    class TooSlow:
        """A synthesizer whose throws take longer than the codec's duration range."""

        knots = codec.knots

        def __init__(self):
            self.inner = LWRSynthesizer(knots=codec.knots).fit(library)

        def synthesize_batch(self, goals):
            b = self.inner.synthesize_batch(goals)
            durations = b.durations.copy()
            durations[0] = codec.duration_range[1] + 0.5
            return SynthesisBatch(b.knots, b.coefficients, durations, b.release_phases)

    policy = SynthesisPolicy(TooSlow(), env)
    actions, _ = policy.predict(GOALS[:2])
    assert policy.n_clipped == 1
    assert actions[0, -2] == 1.0 and -1.0 < actions[1, -2] < 1.0  # T is the action's 7N-th
    strict = SynthesisPolicy(TooSlow(), env, clip=False)
    with pytest.raises(ValueError, match="duration"):
        strict.predict(GOALS[:2])


def test_policy_refuses_foreign_knots_and_bad_observations(env, library):
    synth = LWRSynthesizer().fit(library)  # its own knots equal the env's default
    policy = SynthesisPolicy(synth, env)
    with pytest.raises(ValueError, match="shape"):
        policy.predict(np.zeros((2, 3), np.float32))
    other = gym.make("BasketThrow-v0", knots=np.r_[np.zeros(6), 0.5, np.ones(6)])
    with pytest.raises(ValueError, match="knots"):
        SynthesisPolicy(synth, other)
    other.close()
    with pytest.raises(ValueError, match="fit"):
        SynthesisPolicy(LWRSynthesizer(), env)
    with pytest.raises(TypeError):
        SynthesisPolicy(object(), env)
