"""Joint-space example throws: IK of the Cartesian designs."""

import numpy as np
import pytest

from synthesis.knots import fit_examples, select_common_knots
from throw_env import demos
from throw_env.arm import JOINT_NAMES, Arm
from throw_env.batch import evaluate_movements
from throw_env.codec import DEFAULT_KNOTS
from throw_env.task import PAPER_AREA


@pytest.fixture(scope="module")
def arm() -> Arm:
    return Arm()


def test_joint_library_structure(joint_library_05, libraries) -> None:
    lib = joint_library_05
    cart = libraries.paper(0.5, "cartesian")
    assert lib.space == "joint" and tuple(lib.dof_names) == JOINT_NAMES
    assert lib.n_examples == 45 and lib.n_dof == 7
    np.testing.assert_array_equal(lib.goals, cart.goals)
    np.testing.assert_array_equal(lib.durations, cart.durations)
    np.testing.assert_array_equal(lib.release_phases, cart.release_phases)
    for i in range(lib.n_examples):
        np.testing.assert_array_equal(lib.times[i], cart.times[i])
        assert lib.trajectories[i].shape == (len(cart.times[i]), 7)
    # One style: the same start posture for every throw.
    starts = np.array([p[0] for p in lib.trajectories])
    np.testing.assert_allclose(starts - starts[0], 0.0, atol=1e-9)


def test_residual_limits_and_velocities(joint_library_05, libraries, arm) -> None:
    lib = joint_library_05
    cart = libraries.paper(0.5, "cartesian")
    for i in range(0, lib.n_examples, 4):
        q = lib.trajectories[i]
        fk = arm.ball_positions(q)
        assert np.abs(fk - cart.trajectories[i]).max() < 1e-4  # 0.1 mm
        assert np.all(arm.within_limits(q, margin=0.1))
        jac = np.stack([arm.ball_jacobian(x) for x in q[::10]])
        v = np.einsum("nij,nj->ni", jac, lib.sample_velocities(i)[::10])
        np.testing.assert_allclose(v, cart.sample_velocities(i)[::10], atol=1e-6)
    assert lib.meta["ik"]["max_residual_m"] < 1e-4


def test_smooth_and_one_style(joint_library_05) -> None:
    """No branch flips: release postures vary smoothly between neighbouring goals, and every
    trajectory is smooth in time (bounded second differences)."""
    lib = joint_library_05
    shape = PAPER_AREA.grid_shape(0.5)
    release = np.array(
        [
            lib.trajectories[i][round(lib.release_phases[i] * (len(lib.times[i]) - 1))]
            for i in range(lib.n_examples)
        ]
    ).reshape(*shape, 7)
    for axis in (0, 1):
        assert np.abs(np.diff(release, axis=axis)).max() < 0.6  # rad per 0.5 m of goal
        assert np.abs(np.diff(release, n=2, axis=axis)).max() < 0.2  # no kinks or flips
    elbows = np.concatenate([p[:, 3] for p in lib.trajectories])
    assert elbows.min() > 0.5  # always bent the same way
    for i in range(lib.n_examples):
        q, dt = lib.trajectories[i], lib.times[i][1]
        assert np.abs(np.diff(q, 2, axis=0)).max() / dt**2 < 400.0  # rad/s^2


def test_default_knots_are_the_selection(joint_library_05) -> None:
    knots = select_common_knots(joint_library_05)
    assert knots.shape == DEFAULT_KNOTS.shape
    np.testing.assert_allclose(knots, DEFAULT_KNOTS, rtol=0, atol=1e-12)


def test_examples_fit_the_codec_box(joint_library_05) -> None:
    import gymnasium as gym

    codec = gym.make("throw_env:BasketThrow-v0").unwrapped.codec
    fits = fit_examples(joint_library_05, codec.knots)
    lo, hi = codec.joint_lower, codec.joint_upper
    assert np.all(fits.coefficients >= lo + 0.1) and np.all(fits.coefficients <= hi - 0.1)
    assert codec.duration_range[0] + 0.1 < joint_library_05.durations.min()
    assert joint_library_05.durations.max() < codec.duration_range[1] - 0.1
    assert codec.release_phase_range[0] + 0.1 < joint_library_05.release_phases.min()
    assert joint_library_05.release_phases.max() < codec.release_phase_range[1] - 0.1


def test_every_example_lands_in_its_own_basket(joint_library_05) -> None:
    """The 45 examples (fitted on the env's knots) executed in physics hit their baskets."""
    lib = joint_library_05
    fits = fit_examples(lib, DEFAULT_KNOTS)
    res = evaluate_movements(
        lib.goals, fits.coefficients, lib.durations, lib.release_phases, DEFAULT_KNOTS, n_threads=1
    )
    print(
        f"\n45 examples in physics: mean {100 * res.error_m.mean():.3f} cm, "
        f"max {100 * res.error_m.max():.3f} cm; commanded (ideal) mean "
        f"{100 * res.ideal_error_m.mean():.3f} cm"
    )
    assert np.all(res.is_success) and not np.any(res.unstable)
    assert res.error_m.max() < 0.01
    assert np.abs(res.error_m - res.ideal_error_m).max() < 0.002


@pytest.mark.slow
def test_fine_grid_examples_land(libraries) -> None:
    """All 153 examples of the 0.25 m grid, on their own selected knots."""
    lib = libraries.paper(0.25, "joint")
    knots = select_common_knots(lib)
    fits = fit_examples(lib, knots)
    res = evaluate_movements(
        lib.goals, fits.coefficients, lib.durations, lib.release_phases, knots, n_threads=2
    )
    print(
        f"\n153 examples: mean {100 * res.error_m.mean():.3f} cm, "
        f"max {100 * res.error_m.max():.3f} cm"
    )
    assert np.all(res.is_success)


def test_joint_conversion_reports_each_example(libraries) -> None:
    """The diagnostics: one entry per example, the worst of them in the library's meta."""
    cart = libraries.paper(1.0, "cartesian")
    lib, diag = demos.joint_conversion(cart)
    for values in diag.max_residual, diag.min_limit_margin, diag.max_velocity_error:
        assert values.shape == (cart.n_examples,)
    assert np.all(diag.max_residual < demos.JOINT_IK_TOL)
    assert np.all(diag.min_limit_margin > 0.1)
    assert np.all(diag.max_velocity_error < 1e-9)  # the task-space part is exact
    assert lib.meta["ik"]["max_residual_m"] == diag.max_residual.max()
    assert lib.meta["ik"]["min_limit_margin_rad"] == diag.min_limit_margin.min()


def test_joint_library_needs_a_cartesian_library(joint_library_05) -> None:
    with pytest.raises(ValueError, match="Cartesian"):
        demos.joint_library(joint_library_05)
