"""The timing model on scattered goals: linear timing exact, a fine basis solved sparsely."""

import numpy as np
import pytest

import synthesis.timing as timing
from synthesis.timing import TimingModel

from .helpers import grid_goals, uniform_goals


def linear(goals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return 0.8 + 0.05 * goals[:, 0] + 0.03 * goals[:, 1], 0.4 + 0.01 * goals[:, 0]


@pytest.mark.parametrize("n", [60, 1200])  # a dense basis, then one above DENSE_LIMIT
def test_scattered_goals_reproduce_linear_timing(n):
    goals = np.concatenate([grid_goals(5, 3), uniform_goals(n, seed=n)])
    model = TimingModel().fit(goals, *linear(goals))
    assert (np.prod(model.basis_shape) > timing.DENSE_LIMIT) == (n > 1000)
    q = uniform_goals(300, seed=1)
    T, s_r = model.predict(q)
    np.testing.assert_allclose(T, linear(q)[0], atol=1e-9)
    np.testing.assert_allclose(s_r, linear(q)[1], atol=1e-9)


def test_sparse_and_dense_solutions_agree(monkeypatch):
    goals = np.concatenate([grid_goals(5, 3), uniform_goals(1200, seed=4)])
    durations = 0.9 + 0.1 * np.sin(goals[:, 0]) * np.cos(goals[:, 1])
    phases = 0.5 + 0.02 * goals[:, 0] * goals[:, 1]
    q = uniform_goals(200, seed=5)
    sparse = TimingModel().fit(goals, durations, phases).predict(q)
    monkeypatch.setattr(timing, "DENSE_LIMIT", 10**9)
    dense = TimingModel().fit(goals, durations, phases).predict(q)
    for a, b in zip(sparse, dense, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
