"""throw_env.robot: the robot model, its instance, and its effects inside the law."""

import gymnasium as gym
import numpy as np
import pytest

import throw_env  # noqa: F401
from throw_env.control import servo_steps
from throw_env.core import INFO_KINDS, ROBOT_INFO_KINDS
from throw_env.robot import (
    PRESETS,
    RANDOM_EFFECTS,
    SYSTEMATIC_EFFECTS,
    RobotModel,
    get_robot,
)
from throw_env.servo import NO_ACTUATOR, NO_NOISE

N = 7


def _kernel(drive, noise=NO_NOISE, actuator=NO_ACTUATOR, lag=1.0, kp=2.0, kd=0.5):
    """Run the law's kernel as Python on a fake plant whose state is fixed, and
    return the torques it applied at each step (what ``mj_step`` saw in ``ctrl``)."""
    steps = len(drive)
    qpos, qvel, ctrl = np.full(N, 0.1), np.full(N, -0.2), np.zeros(N)
    applied = []
    qs, taus = np.empty((steps, N)), np.empty((steps, N))
    servo_steps(
        lambda model, data: applied.append(ctrl.copy()), None, None, qpos, qvel, ctrl,
        drive, np.full(N, kp), np.full(N, kd), qs, taus, noise, actuator,
        np.zeros(1, dtype=np.int64), lag,
    )  # fmt: skip
    return np.array(applied), taus


def test_the_kernel_applies_the_commanded_torque_without_a_robot():
    drive = np.arange(4 * N, dtype=float).reshape(4, N)
    applied, taus = _kernel(drive)
    np.testing.assert_array_equal(taus, drive - (2.0 * 0.1 + 0.5 * -0.2))
    np.testing.assert_array_equal(applied, taus)


def test_the_kernel_delays_lags_and_feeds_back_noise():
    rng = np.random.default_rng(0)
    drive = rng.standard_normal((6, N))
    noise = 0.01 * rng.standard_normal((2, 6, N))
    _, taus = _kernel(drive, noise=noise)
    np.testing.assert_allclose(
        taus, drive - (2.0 * (0.1 + noise[0]) + 0.5 * (-0.2 + noise[1])), rtol=0, atol=1e-15
    )
    # a delay of two cycles: the first command until the third, then the one two before
    applied, taus = _kernel(drive, actuator=np.full((3, N), np.nan))
    np.testing.assert_allclose(applied[:2], taus[[0, 0]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(applied[2:], taus[:-2], rtol=0, atol=1e-15)
    # a first-order lag without delay: applied_k = applied_{k-1} + a (tau_k - applied_{k-1})
    applied, taus = _kernel(drive, actuator=np.full((1, N), np.nan), lag=0.25)
    expected = [taus[0]]
    for tau in taus[1:]:
        expected.append(expected[-1] + 0.25 * (tau - expected[-1]))
    np.testing.assert_allclose(applied, expected, rtol=0, atol=1e-14)


def test_robot_models_validate_their_fields_and_switch_effects_off_alone():
    with pytest.raises(ValueError, match="mass_error"):
        RobotModel(mass_error=-0.1)
    with pytest.raises(TypeError, match="torque_lag"):
        RobotModel(torque_lag="fast")
    with pytest.raises(ValueError, match="delay_steps"):
        RobotModel(delay_steps=1.5)
    with pytest.raises(ValueError, match="unknown robot"):
        get_robot("perfect")
    with pytest.raises(ValueError, match="unknown effects"):
        PRESETS["realistic"].without("gravity")
    assert PRESETS["ideal"].is_ideal and not PRESETS["realistic"].is_ideal
    realistic = PRESETS["realistic"]
    for effect in (*SYSTEMATIC_EFFECTS, *RANDOM_EFFECTS):
        off = realistic.without(effect)
        assert getattr(off, effect) == 0
        others = [e for e in (*SYSTEMATIC_EFFECTS, *RANDOM_EFFECTS) if e != effect]
        assert all(getattr(off, e) == getattr(realistic, e) for e in others)
    # an instance's draws do not depend on which effects are on
    full, lean = realistic.instance(3), realistic.without("mass_error").instance(3)
    np.testing.assert_array_equal(full.damping, lean.damping)
    np.testing.assert_array_equal(full.com_offset, lean.com_offset)
    assert np.all(lean.mass_scale == 1.0) and not np.all(full.mass_scale == 1.0)


def _throw(seed: int, robot: str = "realistic", robot_seed: int = 0, basket=None):
    env = gym.make("BasketThrow-v0", robot=robot, robot_seed=robot_seed)
    codec = env.unwrapped.codec
    obs, _ = env.reset(seed=seed, options=None if basket is None else {"basket": basket})
    action = np.zeros(codec.action_space.shape, np.float32)
    _, reward, *_, info = env.step(action)
    env.close()
    return obs, reward, info


def test_the_ideal_robot_is_the_default_env():
    obs, reward, info = _throw(4, robot="ideal")
    env = gym.make("BasketThrow-v0")
    obs0, _ = env.reset(seed=4)
    _, reward0, *_, info0 = env.step(np.zeros(env.action_space.shape, np.float32))
    np.testing.assert_array_equal(obs, obs0)
    assert reward == reward0 and list(info) == list(info0) == list(INFO_KINDS)


def test_a_robot_instance_repeats_bit_for_bit_and_instances_differ():
    first, again = _throw(7), _throw(7)
    np.testing.assert_array_equal(first[0], again[0])
    assert first[1] == again[1]
    for key in ROBOT_INFO_KINDS:
        np.testing.assert_array_equal(first[2][key], again[2][key])
    assert _throw(8)[1] != first[1]  # another throw's random effects
    assert _throw(7, robot_seed=1)[1] != first[1]  # another robot


def test_the_policy_sees_the_perceived_basket_and_the_judge_the_true_one():
    obs, reward, info = _throw(2, basket=(3.0, 1.2))
    true = np.array([3.0, 0.0, 1.2])
    np.testing.assert_array_equal(info["basket"], true)
    seen = info["observed_basket"]
    assert 0 < np.abs(seen - true).max() < 0.05
    np.testing.assert_array_equal(obs, np.float32(seen[[0, 2]]))
    horizontal = np.hypot(*(info["crossing_point"] - true)[:2])
    assert -reward == pytest.approx(horizontal, abs=1e-12)
    assert 0 < np.abs(info["measured_landing"] - info["crossing_point"]).max() < 0.05


def test_the_vector_env_on_a_robot_equals_the_single_env():
    single = _throw(5)
    vec = gym.make_vec(
        "BasketThrow-v0", num_envs=2, vectorization_mode="vector_entry_point", robot="realistic"
    )
    obs, _ = vec.reset(seed=5)
    _, reward, *_, info = vec.step(np.zeros(vec.action_space.shape, np.float32))
    vec.close()
    np.testing.assert_array_equal(obs[0], single[0])
    assert reward[0] == single[1]
    assert info["final_info"]["observed_basket"].shape == (2, 3)


def test_the_realistic_preset_is_the_calibrated_typical_robot():
    import json
    from pathlib import Path

    from throw_env.robot import RANDOM_SCALE, REALISTIC_TYPICAL

    record = Path(__file__).resolve().parents[2] / "docs/results/robot/calibration.json"
    calibration = json.loads(record.read_text())
    assert RANDOM_SCALE == calibration["factor"]
    assert 0.85 * 3.36 <= calibration["mean_cm_ci95"][0] <= 1.15 * 3.36
    assert PRESETS["realistic"] == REALISTIC_TYPICAL.scaled(RANDOM_SCALE)
    assert calibration["random_effects"] == {n: getattr(PRESETS["realistic"], n)
                                             for n in RANDOM_EFFECTS}  # fmt: skip
