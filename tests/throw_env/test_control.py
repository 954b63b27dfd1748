"""The tracking controller and the closed-form flight."""

import mujoco
import numpy as np
import pytest

from synthesis.bspline import SplineMovement
from synthesis.knots import fit_examples
from throw_env import ballistics, control
from throw_env.arm import Arm
from throw_env.codec import DEFAULT_KNOTS


@pytest.fixture(scope="module")
def controller() -> control.ThrowController:
    return control.ThrowController(control.load_model())


@pytest.fixture(scope="module")
def example_movements(joint_library_05) -> list[SplineMovement]:
    lib = joint_library_05
    fits = fit_examples(lib, DEFAULT_KNOTS)
    return [
        SplineMovement(DEFAULT_KNOTS, fits.coefficients[i], lib.durations[i], lib.release_phases[i])
        for i in (0, 22, 44)
    ]


def test_closed_form_flight_matches_fine_integration() -> None:
    """The ball's free flight, integrated by MuJoCo (RK4, 0.1 ms), comes down through the
    rim plane where ballistics.rim_crossing says, to 2 mm."""
    model = mujoco.MjModel.from_xml_path(str(Arm().model_path))
    model.opt.timestep = 1e-4
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    data = mujoco.MjData(model)
    ball = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "ball")
    qadr = model.jnt_qposadr[model.body_jntadr[ball]]
    vadr = model.jnt_dofadr[model.body_jntadr[ball]]
    for pos0, vel0, height in [
        ((0.0, 0.0, 1.3), (3.4, 0.0, 4.8), 0.64),
        ((0.1, 0.0, 1.4), (5.0, 0.3, 6.0), 2.0),
        ((-0.1, 0.0, 1.2), (2.0, -0.2, 1.0), 0.15),
    ]:
        mujoco.mj_resetData(model, data)
        data.qpos[qadr : qadr + 3] = pos0
        data.qvel[vadr : vadr + 3] = vel0
        expected = ballistics.rim_crossing(np.array(pos0), np.array(vel0), height)
        prev = data.qpos[qadr : qadr + 3].copy()
        while data.time < expected.time + 0.1:
            prev = data.qpos[qadr : qadr + 3].copy()
            mujoco.mj_step(model, data)
            now = data.qpos[qadr : qadr + 3]
            if data.qvel[vadr + 2] < 0 and prev[2] >= height > now[2]:
                frac = (prev[2] - height) / (prev[2] - now[2])
                crossing = prev + frac * (now - prev)
                break
        else:
            pytest.fail("the integrated ball never crossed the rim plane")
        assert np.linalg.norm(crossing - expected.point) < 2e-3


def test_the_controller_owns_its_models(example_movements) -> None:
    """The model it is given is copied, never written; the ball's mass is lumped into the
    hand of its own held-ball model only."""
    given = control.load_model()
    before = (given.body_mass.copy(), given.body_ipos.copy(), given.body_inertia.copy())
    ctl = control.ThrowController(given)
    ctl.execute(mujoco.MjData(given), example_movements[1])
    assert ctl.model is not given
    np.testing.assert_array_equal(given.body_mass, before[0])
    np.testing.assert_array_equal(given.body_ipos, before[1])
    np.testing.assert_array_equal(given.body_inertia, before[2])
    assert given.opt.timestep == ctl.model.opt.timestep == ctl.timestep
    held = ctl._held.body_mass[ctl.hand]
    assert held == pytest.approx(given.body_mass[ctl.hand] + given.body_mass[ctl.ball_body])


def test_execution_is_reentrant_across_threads(controller, example_movements) -> None:
    """One controller, three threads at once: each throw as it is alone, bit for bit."""
    from concurrent.futures import ThreadPoolExecutor

    alone = [controller.execute(mujoco.MjData(controller.model), mv) for mv in example_movements]

    def run(mv: SplineMovement) -> control.ExecutionResult:
        return controller.execute(mujoco.MjData(controller.model), mv)

    with ThreadPoolExecutor(3) as pool:
        together = list(pool.map(run, example_movements * 2))
    for k, res in enumerate(together):
        np.testing.assert_array_equal(res.release_position, alone[k % 3].release_position)
        np.testing.assert_array_equal(res.release_velocity, alone[k % 3].release_velocity)


def test_pose_puts_the_ball_in_the_hand(controller) -> None:
    data = mujoco.MjData(controller.model)
    q = controller.model.key_qpos[0, :7]
    controller.pose(data, q)
    adr = controller.ball_qadr
    np.testing.assert_allclose(data.qpos[adr : adr + 3], data.site_xpos[controller.site])
    np.testing.assert_allclose(data.xpos[controller.ball_body], data.site_xpos[controller.site])


def test_tracking_and_release_state(controller, example_movements) -> None:
    arm = Arm()
    data = mujoco.MjData(controller.model)
    for mv in example_movements:
        res = controller.execute(data, mv)
        assert not res.unstable and not res.torque_saturated
        assert res.tracking_rmse < 1e-4 and res.max_tracking_error < 5e-4  # rad
        assert res.release_time == mv.release_time
        assert data.time == pytest.approx(mv.release_time, abs=1e-12)  # the partial step
        q_r, qd_r = mv.release_state()
        np.testing.assert_allclose(res.release_position, arm.ball_position(q_r), atol=1e-4)
        np.testing.assert_allclose(res.release_velocity, arm.ball_jacobian(q_r) @ qd_r, atol=2e-3)


def test_follow_through_and_observer(controller, example_movements) -> None:
    data = mujoco.MjData(controller.model)
    times = []
    mv = example_movements[0]
    res_end = controller.execute(
        data, mv, until="end", hold=0.1, observer=lambda d, t, r: times.append((t, r))
    )
    res = controller.execute(mujoco.MjData(controller.model), mv)
    np.testing.assert_array_equal(res.release_position, res_end.release_position)
    assert data.time == pytest.approx(mv.duration + 0.1, abs=3e-3)
    assert times[0] == (0.0, False) and any(r for _, r in times)
    with pytest.raises(ValueError, match="until"):
        controller.execute(data, mv, until="never")
