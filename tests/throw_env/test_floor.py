import gymnasium as gym
import numpy as np
import pytest

import throw_env  # noqa: F401
from baselines.interpolation import CoefficientInterpolator
from synthesis import LWRSynthesizer
from throw_env.batch import evaluate_movements
from throw_env.demos import SHOULDER


@pytest.fixture(scope="module")
def floor_library(libraries):
    """The 15 joint-space examples of the floor layout (1 m grid)."""
    return libraries.floor(1.0, "joint")


def test_floor_examples_aim_sideways_and_land_in_their_baskets(floor_library):
    assert floor_library.goals.shape == (15, 2)
    interp = CoefficientInterpolator().fit(floor_library)  # each example's own fit
    batch = interp.synthesize_batch(floor_library.goals)
    result = evaluate_movements(
        floor_library.goals,
        batch.coefficients,
        batch.durations,
        batch.release_phases,
        batch.knots,
        layout="floor",
        n_threads=1,
    )
    assert result.is_success.all()
    assert result.error_m.max() < 0.01
    # the release velocity points at the basket: sideways for baskets off the axis
    heading = np.arctan2(result.release_velocity[:, 1], result.release_velocity[:, 0])
    offsets = floor_library.goals - SHOULDER[:2]
    np.testing.assert_allclose(heading, np.arctan2(offsets[:, 1], offsets[:, 0]), atol=0.01)


def test_lwr_on_the_floor_library_runs_in_the_floor_env(floor_library):
    lwr = LWRSynthesizer().fit(floor_library)
    env = gym.make("BasketThrowFloor-v0", knots=lwr.knots)
    obs, _ = env.reset(seed=3)
    *_, info = env.step(env.unwrapped.codec.encode(lwr.synthesize(obs)))
    assert np.isfinite(info["error_m"]) and not info["unstable"]
    assert info["error_m"] < 0.5
