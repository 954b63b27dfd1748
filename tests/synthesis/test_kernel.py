"""The kernel radius rules: Eq. 8 on grids, k nearest neighbours on scattered examples."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from synthesis.bspline import clamped_knots
from synthesis.engine import compiled_kernels
from synthesis.examples import SplineExamples
from synthesis.kernel import knn_radii, tricube
from synthesis.lwr import LWRSynthesizer

from .helpers import AREA_HIGH, AREA_LOW, ENGINES, grid_goals

KNOTS = clamped_knots([0.25, 0.5, 0.75])


def scattered_examples(seed: int = 0) -> SplineExamples:
    """The 15 goals of a 1 m grid and 400 scattered goals, some in tight clusters, with
    coefficients smooth in the goal."""
    rng = np.random.default_rng(seed)
    spread = rng.uniform(AREA_LOW, AREA_HIGH, (300, 2))
    clusters = rng.uniform(AREA_LOW, AREA_HIGH, (20, 2))
    tight = np.repeat(clusters, 5, axis=0) + rng.normal(0, 1e-3, (100, 2))
    goals = np.clip(np.concatenate([grid_goals(5, 3), spread, tight]), AREA_LOW, AREA_HIGH)
    k = np.arange(len(KNOTS) - 6)
    coefficients = np.stack(
        [np.sin(k * 0.3 * g[0])[:, None] * np.array([1.0, g[1], g[0] * g[1]]) for g in goals]
    )
    return SplineExamples(
        KNOTS, goals, coefficients, 0.8 + 0.05 * goals[:, 0], 0.5 + 0.01 * goals[:, 1], "xyz"
    )


def test_knn_radius_is_the_distance_to_the_kth_example():
    goals = np.array([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0], [3.0, 2.0]])
    tree = cKDTree(goals)
    np.testing.assert_allclose(knn_radii(tree, np.array([[0.0, 0.0]]), 1.5, 2), [1.5])
    np.testing.assert_allclose(knn_radii(tree, np.array([[2.0, 0.0]]), 1.0, 3), [2.0])
    np.testing.assert_allclose(knn_radii(tree, np.array([[2.0, 0.0]]), 1.0, 4), [np.sqrt(5)])
    with pytest.raises(ValueError, match="share a goal"):
        knn_radii(cKDTree(goals[[0, 0, 1]]), goals[:1], 1.5, 2)


@pytest.mark.parametrize("engine", ENGINES)
def test_knn_rule_leaves_no_holes_where_eq8_does(engine):
    examples = scattered_examples()
    test_grid = np.stack(
        np.meshgrid(np.linspace(1.2, 5.2, 161), np.linspace(0.1, 2.1, 81), indexing="ij"), -1
    ).reshape(-1, 2)  # the paper's 2.5 cm test grid, edges included
    paper = LWRSynthesizer("linear", knots=KNOTS, kernel_scale=1.3).fit(examples)
    with pytest.raises(ValueError):
        paper.synthesize_batch(test_grid, engine=engine)
    knn = LWRSynthesizer("linear", knots=KNOTS, kernel_scale=1.1, radius_rule="knn").fit(examples)
    batch = knn.synthesize_batch(test_grid, engine=engine)
    assert np.all(np.isfinite(batch.coefficients))
    # The guarantee behind it: at least k examples weigh tricube(1 / scale) or more.
    weights = knn.weights(test_grid[::37])
    assert np.all(np.sum(weights >= tricube(np.array([1 / 1.1]))[0] - 1e-12, axis=1) >= 6)


@pytest.mark.skipif(compiled_kernels() is None, reason="numba not installed")
def test_engines_agree_with_the_knn_rule():
    examples = scattered_examples(1)
    goals = np.random.default_rng(2).uniform(AREA_LOW, AREA_HIGH, (200, 2))
    for local in ("constant", "linear"):
        lwr = LWRSynthesizer(local, knots=KNOTS, kernel_scale=1.2, radius_rule="knn").fit(examples)
        a = lwr.synthesize_batch(goals, engine="numpy").coefficients
        single = lwr.synthesize(goals[7]).coefficients
        b = lwr.synthesize_batch(goals, engine="numba").coefficients
        # The tight clusters make some systems ill-conditioned: agreement to 1e-9, not 1e-12.
        scale = np.abs(a).max()
        assert np.abs(single - a[7]).max() <= 1e-9 * scale
        assert np.abs(b - a).max() <= 1e-9 * scale


def test_radius_options_are_checked():
    with pytest.raises(ValueError, match="radius_rule"):
        LWRSynthesizer(radius_rule="widest")
    with pytest.raises(ValueError, match="radius_neighbours"):
        LWRSynthesizer(radius_rule="knn", radius_neighbours=0)
    paper = LWRSynthesizer().fit(scattered_examples().subset(slice(0, 15)))
    assert paper.radius_rule == "nearest" and paper.radii is not None
