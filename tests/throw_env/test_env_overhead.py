"""The cheaper set-up of a throw gives the bits of the plain one: the references of the law
(one spline, one time check), a decoded action's movement, the scene's start pose posed when
it is read."""

import mujoco
import numpy as np
import pytest

from synthesis.bspline import SplineMovement
from throw_env.codec import DEFAULT_KNOTS
from throw_env.env import BasketThrowEnv


def _movement(rng: np.random.Generator, knots: np.ndarray = DEFAULT_KNOTS) -> SplineMovement:
    coefficients = rng.uniform(-1.0, 1.0, (len(knots) - 6, 7))
    return SplineMovement(knots, coefficients, rng.uniform(0.3, 1.6), rng.uniform(0.3, 0.8))


@pytest.mark.parametrize("seed", range(5))
def test_reference_is_the_movements_own_values(seed: int) -> None:
    """``SplineMovement.states`` is ``position``, ``velocity`` and ``acceleration`` bit for bit,
    on the env's knots and on others, with non-contiguous coefficients."""
    rng = np.random.default_rng(seed)
    knots = DEFAULT_KNOTS if seed % 2 else np.array([0.0] * 6 + [0.3, 0.55] + [1.0] * 6)
    movement = _movement(rng, knots)
    if seed == 4:  # a transposed view, as a decoded action once held
        movement = SplineMovement(
            knots, np.asfortranarray(movement.coefficients), movement.duration, 0.5
        )
    h = 0.002
    n_full = int(movement.release_time / h)
    start = np.arange(n_full) * h
    mid = np.append(start + 0.5 * h, n_full * h + 0.5 * (movement.release_time - n_full * h))
    times = np.concatenate([start, [n_full * h], mid])
    q, qd, qdd = movement.states(times, n_full + 1)
    np.testing.assert_array_equal(q, movement.position(times))
    np.testing.assert_array_equal(qd, movement.velocity(times))
    np.testing.assert_array_equal(qdd, movement.acceleration(mid))


def test_reference_refuses_times_beyond_the_movement() -> None:
    movement = _movement(np.random.default_rng(0))
    with pytest.raises(ValueError, match="times must lie in"):
        movement.states(np.array([0.0, movement.duration * 1.01]), 1)


def test_decoded_movement_equals_the_checked_one() -> None:
    """``codec.decode`` skips the knots' checks; the movement is the checked constructor's."""
    env = BasketThrowEnv()
    action = np.random.default_rng(1).uniform(-1, 1, env.action_space.shape)
    movement = env.codec.decode(action)
    x = env.codec._physical(action)
    n = env.codec.n_basis
    plain = SplineMovement(env.codec.knots, x[: 7 * n].reshape(7, n).T, x[-2], x[-1])
    np.testing.assert_array_equal(movement.coefficients, plain.coefficients)
    assert (movement.duration, movement.release_phase) == (plain.duration, plain.release_phase)
    t = np.linspace(0.0, movement.duration, 50)
    np.testing.assert_array_equal(movement.velocity(t), plain.velocity(t))
    env.close()


def test_scene_start_pose_is_posed_when_read() -> None:
    """The scene's state after ``reset`` (posed when read) is the eagerly posed one."""
    env = BasketThrowEnv()
    env.reset(seed=3)
    data = env.scene.data
    want = mujoco.MjData(env.scene.model)
    env.scene.controller.pose(want, env.scene.home)
    want.mocap_pos[env.scene.basket_mocap] = env.basket_position
    mujoco.mj_kinematics(env.scene.model, want)
    mujoco.mj_camlight(env.scene.model, want)
    for field in ("qpos", "qvel", "mocap_pos", "xpos", "site_xpos", "cam_xpos", "light_xpos"):
        np.testing.assert_array_equal(getattr(data, field), getattr(want, field), err_msg=field)
    env.close()
