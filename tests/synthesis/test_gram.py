import numpy as np

from synthesis._gram import WIDTH, StackedDesign
from synthesis.bspline import clamped_knots, design_matrix


def test_stacked_rows_match_the_design_matrix_and_its_derivative():
    knots = clamped_knots([0.1, 0.15, 0.5, 0.77])
    phases = np.r_[np.linspace(0, 1, 37), np.linspace(0, 1, 50)]
    owner = np.repeat([0, 1], [37, 50])
    for nu in (0, 1):
        stacked = StackedDesign.build(phases, owner, 2, knots, derivative=nu)
        dense = np.zeros((len(phases), len(knots) - 6))
        rows = np.arange(len(phases))[:, None]
        dense[rows, stacked.first[:, None] + np.arange(WIDTH)] = stacked.values
        np.testing.assert_allclose(dense, design_matrix(phases, knots, nu).toarray(), atol=1e-12)


def test_normal_equations_equal_per_example_products():
    knots = clamped_knots([0.3, 0.6])
    rng = np.random.default_rng(0)
    phases = np.r_[np.sort(rng.random(40)), np.sort(rng.random(25))]
    owner = np.repeat([0, 1], [40, 25])
    targets = rng.normal(size=(65, 2))
    gram, rhs = StackedDesign.build(phases, owner, 2, knots).normal_equations(targets)
    for i in (0, 1):
        a = design_matrix(phases[owner == i], knots).toarray()
        np.testing.assert_allclose(gram[i], a.T @ a, atol=1e-12)
        np.testing.assert_allclose(rhs[i], a.T @ targets[owner == i], atol=1e-12)
