"""The tracking controller and the closed-form flight."""

import dataclasses

import mujoco
import numpy as np
import pytest

from synthesis.bspline import SplineMovement
from synthesis.knots import fit_examples
from throw_env import ballistics, control
from throw_env.arm import Arm
from throw_env.codec import DEFAULT_KNOTS
from throw_env.dynamics import load_model
from throw_env.render import RENDER_EVERY, ThrowRenderer


@pytest.fixture(scope="module")
def controller() -> control.ThrowController:
    return control.ThrowController()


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


def test_the_controller_owns_its_models() -> None:
    """The ball's mass is lumped into the hand of the held model only; the plant (the arm
    alone) and the controller's model are the held model's arm."""
    ctl = control.ThrowController()
    scene = load_model()
    hand = int(ctl.model.site_bodyid[ctl.site])
    np.testing.assert_array_equal(ctl.model.body_mass, scene.body_mass)
    held = ctl.held_model.body_mass[hand]
    assert held == pytest.approx(scene.body_mass[hand] + scene.body_mass[ctl.ball_body])
    assert ctl.plant.nv == 7 and ctl.controller_model is ctl.plant
    assert ctl.timestep == scene.opt.timestep == ctl.plant.opt.timestep


def test_execution_is_reentrant_across_threads(controller, example_movements) -> None:
    """One controller, three threads at once: each throw as it is alone, bit for bit."""
    from concurrent.futures import ThreadPoolExecutor

    alone = [_run(controller, mv) for mv in example_movements]
    with ThreadPoolExecutor(3) as pool:
        together = list(pool.map(lambda mv: _run(controller, mv), example_movements * 2))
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
    for mv in example_movements:
        res = _run(controller, mv)
        assert not res.unstable and not res.torque_saturated
        assert res.tracking_rmse < 1e-4 and res.max_tracking_error < 5e-4  # rad
        assert res.release_time == mv.release_time
        q_r, qd_r = mv.release_state()
        np.testing.assert_allclose(res.release_position, arm.ball_position(q_r), atol=1e-4)
        np.testing.assert_allclose(res.release_velocity, arm.ball_jacobian(q_r) @ qd_r, atol=2e-3)


def test_the_steps_reach_the_release_exactly_in_any_slices(controller, example_movements) -> None:
    """The partial step ends at t_r; the servo cycles run in slices (as the renderer runs
    them) give the bits of one run."""
    mv = example_movements[1]
    (plan,) = controller.plan([mv])
    assert plan.partial > 0 and plan.n_steps == plan.n_full + 1
    data = mujoco.MjData(controller.plant)
    run = controller.start(controller.plant, data, plan)
    for first in range(0, plan.n_full, 7):
        controller.steps(run, first, min(first + 7, plan.n_full))
    assert data.time == pytest.approx(plan.n_full * controller.timestep, abs=1e-12)
    controller.steps(run, plan.n_full)
    assert data.time == pytest.approx(mv.release_time, abs=1e-12)
    assert _same(controller.finish(run), controller.run(plan))


def test_the_rendered_throw_releases_as_the_env_does(controller, example_movements) -> None:
    """The renderer steps the same law on the scene: the same release bit for bit, then the
    follow-through to T and the hold, one frame every RENDER_EVERY steps."""
    mv = example_movements[0]
    basket = mujoco.mj_name2id(controller.model, mujoco.mjtObj.mjOBJ_BODY, "basket")
    mocap = int(controller.model.body_mocapid[basket])
    renderer = ThrowRenderer(controller.model, controller, "rgb_array_list", 32, 24, mocap)
    states = []
    renderer.frame = lambda data: states.append(data.time) or np.zeros((1, 1, 3), np.uint8)
    renderer._goal = np.array([3.0, 0.0, 1.0])
    data = mujoco.MjData(controller.model)
    result = renderer._simulate(data, mv)
    assert _same(result, _run(controller, mv))
    (plan,) = controller.plan([mv])
    hold = renderer._flight_hold(mv, result.release_position, result.release_velocity)
    after = controller.follow_through(mv, plan, hold)
    assert data.time == pytest.approx(after.end_time, abs=1e-9)
    assert after.end_time == pytest.approx(mv.duration + hold, abs=controller.timestep)
    before = len(range(0, plan.n_full, RENDER_EVERY))
    assert len(states) == before + 1 + len(range(RENDER_EVERY, after.n_full, RENDER_EVERY)) + 1
    assert states[0] == 0.0


def _run(controller: control.ThrowController, mv: SplineMovement) -> control.ExecutionResult:
    (plan,) = controller.plan([mv])
    return controller.run(plan)


def _same(a: control.ExecutionResult, b: control.ExecutionResult) -> bool:
    return all(
        np.array_equal(getattr(a, f.name), getattr(b, f.name), equal_nan=True)
        for f in dataclasses.fields(a)
    )
