"""Tests of the MJCF model and the arm's kinematics (throw_env.arm)."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported: headless rendering

import mujoco
import numpy as np
import pytest

from throw_env.arm import JOINT_NAMES, Arm


@pytest.fixture(scope="module")
def arm() -> Arm:
    return Arm()


def arc(arm: Arm, radius: float, start_deg: float, stop_deg: float, n: int) -> np.ndarray:
    """Points (n, 3) on a circle about the shoulder in the plane y = 0; angle from straight down,
    positive forward (+x)."""
    a = np.radians(np.linspace(start_deg, stop_deg, n))
    s = np.asarray(arm.shoulder_position)
    return np.stack([s[0] + radius * np.sin(a), np.zeros(n), s[2] - radius * np.cos(a)], axis=1)


# ---------------------------------------------------------------- model


def test_model_loads_with_expected_structure(arm: Arm) -> None:
    m = arm.model
    assert m.opt.timestep == pytest.approx(0.002)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    np.testing.assert_allclose(arm.shoulder_position, [-0.5, 0.0, 1.6], atol=1e-9)
    assert arm.joint_names == JOINT_NAMES and len(JOINT_NAMES) == 7
    assert m.nu == 7
    for name in JOINT_NAMES:
        assert m.joint(name).type[0] == mujoco.mjtJoint.mjJNT_HINGE
        assert m.actuator(name).trntype[0] == mujoco.mjtTrn.mjTRN_JOINT
    assert np.all(arm.lower < arm.rest_posture) and np.all(arm.rest_posture < arm.upper)
    assert np.all(arm.upper - arm.lower > 0.8)
    # motors: ctrlrange = forcerange = torque limits
    np.testing.assert_allclose(m.actuator_ctrlrange[arm.actuator_ids, 1], arm.torque_limits)
    np.testing.assert_allclose(m.actuator_forcerange[arm.actuator_ids, 1], arm.torque_limits)
    np.testing.assert_allclose(arm.torque_limits, [150, 150, 150, 100, 40, 40, 30])
    np.testing.assert_allclose(m.dof_armature[arm.dof_indices] > 0, True)
    # masses of upper arm, forearm, hand
    np.testing.assert_allclose(
        [m.body(b).mass[0] for b in ("upper_arm", "forearm", "hand")], [2.5, 1.5, 0.5]
    )


def test_link_lengths_and_reach(arm: Arm) -> None:
    d = mujoco.MjData(arm.model)
    mujoco.mj_kinematics(arm.model, d)  # qpos0: arm straight down
    s = d.site("shoulder_site").xpos
    np.testing.assert_allclose(s - d.site("elbow_site").xpos, [0, 0, 0.30], atol=1e-12)
    np.testing.assert_allclose(
        d.site("elbow_site").xpos - d.site("wrist_site").xpos, [0, 0, 0.28], atol=1e-12
    )
    np.testing.assert_allclose(
        d.site("wrist_site").xpos - d.site("ball_site").xpos, [0, 0, 0.10], atol=1e-12
    )


def test_ball_and_basket_bodies(arm: Arm) -> None:
    m = arm.model
    ball = m.body("ball")
    assert m.jnt_type[ball.jntadr[0]] == mujoco.mjtJoint.mjJNT_FREE
    assert ball.mass[0] == pytest.approx(0.06)
    assert m.geom("ball").size[0] == pytest.approx(0.035)
    basket = m.body("basket")
    assert basket.mocapid[0] >= 0
    # the ball never collides with the arm's geoms
    arm_bodies = {m.body(b).id for b in ("upper_arm", "forearm", "hand")}
    g_ball = m.geom("ball").id
    for g in range(m.ngeom):
        if m.geom_bodyid[g] in arm_bodies:
            assert not (m.geom_contype[g] & m.geom_conaffinity[g_ball])
            assert not (m.geom_contype[g_ball] & m.geom_conaffinity[g])
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, "side") >= 0


def test_rest_posture_holds_with_gravity_compensation(arm: Arm) -> None:
    m = arm.model
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, arm.home_key_id)
    mujoco.mj_forward(m, d)
    for _ in range(500):  # 1 s
        d.ctrl[arm.actuator_ids] = d.qfrc_bias[arm.dof_indices]
        mujoco.mj_step(m, d)
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))
    np.testing.assert_allclose(d.qpos[arm.qpos_indices], arm.rest_posture, atol=1e-3)


def test_kinematic_queries_leave_data_untouched(arm: Arm) -> None:
    before = arm.data.qpos.copy()
    arm.ball_position(arm.lower / 2)
    arm.inverse_kinematics(arc(arm, 0.5, 0, 10, 5))
    np.testing.assert_array_equal(arm.data.qpos, before)


# ---------------------------------------------------------------- FK / Jacobian


def test_ball_jacobian_matches_finite_differences(arm: Arm) -> None:
    rng = np.random.default_rng(1)
    h = 1e-6
    for q in rng.uniform(arm.lower, arm.upper, size=(5, 7)):
        jac = arm.ball_jacobian(q)
        fd = np.empty((3, 7))
        for k in range(7):
            dq = np.zeros(7)
            dq[k] = h
            fd[:, k] = (arm.ball_position(q + dq) - arm.ball_position(q - dq)) / (2 * h)
        np.testing.assert_allclose(jac, fd, atol=1e-6)


def test_ball_positions_is_batched_ball_position(arm: Arm) -> None:
    qs = np.random.default_rng(2).uniform(arm.lower, arm.upper, size=(4, 7))
    np.testing.assert_array_equal(arm.ball_positions(qs), [arm.ball_position(q) for q in qs])
    assert np.linalg.norm(arm.ball_position(np.zeros(7)) - arm.shoulder_position) == (
        pytest.approx(0.68)
    )


@pytest.mark.parametrize(
    ("call", "bad", "match"),
    [
        ("ball_position", np.zeros(6), "shape"),
        ("ball_position", np.full(7, np.nan), "finite"),
        ("ball_jacobian", np.zeros((7, 1)), "shape"),
        ("ball_positions", np.zeros(7), "shape"),
        ("inverse_kinematics", np.zeros((4, 2)), "shape"),
        ("inverse_kinematics", np.array([[0.0, np.nan, 1.0]]), "finite"),
    ],
)
def test_bad_inputs_raise(arm: Arm, call: str, bad: np.ndarray, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        getattr(arm, call)(bad)


def test_bad_ik_options_raise(arm: Arm) -> None:
    target = arc(arm, 0.5, 0, 0, 1)
    with pytest.raises(ValueError, match="tol"):
        arm.inverse_kinematics(target, tol=0.0)
    with pytest.raises(ValueError, match="nullspace_gain"):
        arm.inverse_kinematics(target, nullspace_gain=2.0)
    with pytest.raises(ValueError, match="q0"):
        arm.inverse_kinematics(target, q0=np.zeros(3))


# ---------------------------------------------------------------- IK


@pytest.mark.parametrize("radius", [0.3, 0.5, 0.6])
def test_ik_along_throwing_arc(arm: Arm, radius: float) -> None:
    n = 1000
    targets = arc(arm, radius, -30, 120, n)
    res = arm.inverse_kinematics(targets)
    assert res.q.shape == (n, 7) and res.residual.shape == (n,)
    assert res.residual.max() < 1e-4
    assert res.converged.all()
    np.testing.assert_allclose(arm.ball_positions(res.q), targets, atol=1e-4)
    # well inside the limits
    assert arm.within_limits(res.q, margin=0.1).all()
    # smooth: the path's step is 0.15 deg * r; second differences stay tiny, no jumps
    assert np.abs(np.diff(res.q, axis=0)).max() < 0.01
    assert np.abs(np.diff(res.q, 2, axis=0)).max() < 1e-5
    # one posture style: planar (out-of-plane joints at rest), elbow bent, wrist flexed
    out_of_plane = [1, 2, 4, 6]
    np.testing.assert_allclose(res.q[:, out_of_plane], 0.0, atol=1e-9)
    assert np.all(res.q[:, 3] > 0.3) and np.all(res.q[:, 5] > 0.0)
    # shoulder flexion increases monotonically along the swing
    assert np.all(np.diff(res.q[:, 0]) > 0)


def test_ik_warm_start_needs_few_iterations(arm: Arm) -> None:
    targets = arc(arm, 0.5, -30, 120, 1000)
    res = arm.inverse_kinematics(targets)
    assert res.converged.all()
    assert res.iterations[1:].mean() < 15  # warm-started from the previous sample


def test_ik_reproduces_forward_kinematics_of_random_postures(arm: Arm) -> None:
    rng = np.random.default_rng(3)
    qs = rng.uniform(arm.lower, arm.upper, size=(40, 7))
    targets = arm.ball_positions(qs)
    for target in targets:  # each from the rest posture
        res = arm.inverse_kinematics(target)
        assert res.residual[0] < 1e-4
        assert arm.within_limits(res.q).all()
        np.testing.assert_allclose(arm.ball_position(res.q[0]), target, atol=1e-4)


def test_ik_single_target_and_unreachable(arm: Arm) -> None:
    target = arm.ball_position(arm.rest_posture)
    res = arm.inverse_kinematics(target)
    assert res.q.shape == (1, 7)
    np.testing.assert_allclose(res.q[0], arm.rest_posture, atol=1e-6)
    far = np.asarray(arm.shoulder_position) + np.array([1.0, 0.0, 0.0])
    res = arm.inverse_kinematics(far, max_iter=20)
    assert not res.converged[0]
    assert res.residual[0] == pytest.approx(1.0 - 0.68, abs=1e-3)
    assert arm.within_limits(res.q).all()


# ---------------------------------------------------------------- rendering


def test_side_camera_renders_the_scene() -> None:
    if os.environ.get("MUJOCO_GL") != "egl":
        pytest.skip(f"rendering test runs with MUJOCO_GL=egl, not {os.environ.get('MUJOCO_GL')!r}")
    arm = Arm()
    m, d = arm.model, arm.data
    d.mocap_pos[m.body("basket").mocapid[0]] = [3.0, 0.0, 1.0]
    mujoco.mj_forward(m, d)
    d.qpos[m.jnt_qposadr[m.body("ball").jntadr[0]] + np.arange(3)] = d.site("ball_site").xpos
    mujoco.mj_forward(m, d)
    try:
        renderer = mujoco.Renderer(m, 480, 640)
    except Exception as exc:  # no EGL device / library
        pytest.skip(f"offscreen EGL rendering unavailable: {exc}")
    with renderer:
        renderer.update_scene(d, camera="side")
        img = renderer.render()
        assert img.shape == (480, 640, 3)
        assert img.std() > 10.0
        # the basket (red) appears in the right half of the image
        red = (img[..., 0] > 150) & (img[..., 1] < 60) & (img[..., 2] < 60)
        assert red[:, 320:].sum() > 50
        # hiding the arm group changes the image where the arm is
        opt = mujoco.MjvOption()
        opt.geomgroup[2] = 0
        renderer.update_scene(d, camera="side", scene_option=opt)
        no_arm = renderer.render()
        diff = np.abs(img.astype(int) - no_arm.astype(int)).sum(axis=2) > 30
        cols = np.flatnonzero(diff.any(axis=0))
        assert cols.size > 0 and cols.max() < 200  # the arm is near x = -0.5, left of the image
