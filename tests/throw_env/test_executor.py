"""The batched executor: the controller's law for many throws at once, bit for bit equal to
the law written out plainly (tests/throw_env/reference_law.py)."""

import dataclasses
import re
import shutil
import sys

import mujoco
import numpy as np
import pytest

from synthesis.bspline import SplineMovement
from synthesis.lwr import LWRSynthesizer
from tests.fresh_process import imported_packages
from tests.throw_env.reference_law import reference_execute
from throw_env import control
from throw_env.arm import DEFAULT_MODEL_PATH
from throw_env.codec import DEFAULT_KNOTS, SplineActionCodec
from throw_env.control import DEFAULT_WN, ExecutionResult, ThrowController
from throw_env.dynamics import (
    InverseDynamics,
    arm_model,
    compiled_available,
    held_model,
    load_model,
    same_arm_dynamics,
)
from throw_env.executor import BatchExecutor, shared_controller
from throw_env.robot import get_robot
from throw_env.task import FLOOR, PAPER

IDEAL = get_robot("ideal")


@pytest.fixture(scope="module")
def executor() -> BatchExecutor:
    ex = BatchExecutor()
    yield ex
    ex.close()


@pytest.fixture(scope="module")
def movements(lwr_05, libraries) -> list[SplineMovement]:
    """Synthesized throws on both layouts, perturbed actions of ragged lengths, one released
    exactly at a step boundary (no partial step) and one too fast for the motors (saturated)."""
    rng = np.random.default_rng(5)
    paper = lwr_05.synthesize_batch(PAPER.area.sample(rng, 4))
    floor_lwr = LWRSynthesizer().fit(libraries.floor(1.0, "joint"))
    floor = floor_lwr.synthesize_batch(FLOOR.area.sample(rng, 3))
    model = load_model()
    lo, hi = model.jnt_range[:7, 0], model.jnt_range[:7, 1]
    actions = np.clip(rng.normal(0.0, 0.05, (3, 7 * (len(DEFAULT_KNOTS) - 6) + 2)), -1, 1)
    actions[:, -2:] = rng.uniform(-0.9, 0.9, (3, 2))
    perturbed = SplineActionCodec(DEFAULT_KNOTS, lo, hi).decode_batch(actions)
    out = [b.movement(i) for b in (paper, floor, perturbed) for i in range(len(b))]
    m = out[0]
    out.append(SplineMovement(m.knots, m.coefficients, 0.5, 0.4))  # t_r = 100 steps
    out.append(SplineMovement(m.knots, m.coefficients, 0.3, 0.55))  # saturates the motors
    return out


@pytest.fixture(scope="module")
def expected(movements) -> list[ExecutionResult]:
    model = load_model()
    return [ExecutionResult(**reference_execute(model, m, DEFAULT_WN)) for m in movements]


def _same(a, b) -> bool:
    """Field by field, bit for bit (NaN equal to NaN: an unstable throw's tracking)."""
    return all(
        np.array_equal(getattr(a, f.name), getattr(b, f.name), equal_nan=True)
        if np.asarray(getattr(a, f.name)).dtype.kind == "f"
        else np.array_equal(getattr(a, f.name), getattr(b, f.name))
        for f in dataclasses.fields(a)
    )


@pytest.mark.parametrize("compiled", [True, False])
def test_the_executor_equals_the_reference_law_bit_for_bit(compiled, movements, expected) -> None:
    """The compiled loop and its Python form, on 1 and 2 threads, whole ragged batches and
    one throw at a time, with and without a partial step, saturated or not."""
    for n_threads in (1, 2):
        executor = BatchExecutor(n_threads=n_threads, compiled=compiled)
        assert executor.compiled == compiled
        whole = executor.execute(movements)
        assert len(whole) == len(movements) and len(set(whole.n_steps.tolist())) >= 5  # ragged
        for i, m in enumerate(movements):
            assert _same(whole.result(i), expected[i]), (i, whole.result(i), expected[i])
            if n_threads == 1:
                assert _same(executor.execute([m]).result(0), expected[i])
        executor.close()
    h = executor.timestep
    assert any(m.release_time / h == n for m, n in zip(movements, whole.n_steps, strict=True))
    assert whole.torque_saturated[-1] and not whole.torque_saturated[:7].any()
    assert not whole.unstable.any() and whole.tracking_rmse[:7].max() < 1e-4  # synthesized
    assert executor.model.nv == 7  # the arm alone steps, exactly like the held model


def test_a_controller_warms_up_as_python_then_compiles_bit_for_bit(
    monkeypatch, movements, expected
) -> None:
    """With ``compiled=None`` the first WARM_UP_THROWS throws run as Python, the next
    compiled (where numba can); a batch that passes the count runs compiled at once. The
    bits never change."""
    monkeypatch.setattr(control, "WARM_UP_THROWS", 3)
    executor = BatchExecutor(compiled=None)
    for i in range(3):
        assert _same(executor.execute([movements[i]]).result(0), expected[i])
        assert not executor.compiled
    assert _same(executor.execute([movements[3]]).result(0), expected[3])
    assert executor.compiled == compiled_available()
    batch = BatchExecutor(compiled=None)
    whole = batch.execute(movements)
    assert all(_same(whole.result(i), e) for i, e in enumerate(expected))
    assert batch.compiled == compiled_available()


def test_without_numba_the_loops_run_as_python(monkeypatch, movements, expected) -> None:
    monkeypatch.setitem(sys.modules, "numba", None)  # as if numba were not importable
    compiled_available.cache_clear()
    try:
        monkeypatch.setattr(control, "WARM_UP_THROWS", 0)
        executor = BatchExecutor(compiled=None)
        assert _same(executor.execute([movements[0]]).result(0), expected[0])
        assert not executor.compiled
    finally:
        compiled_available.cache_clear()


def test_a_few_throws_never_import_numba() -> None:
    """The cold start: make, reset and a step of the env run as Python (numba's import and
    start-up cost about 0.5 s)."""
    code = (
        "import gymnasium as gym, numpy as np, throw_env\n"
        "env = gym.make('BasketThrow-v0'); env.reset(seed=0)\n"
        "env.step(np.zeros(env.action_space.shape, np.float32))"
    )
    assert imported_packages(code, ("numba", "mujoco")) == ["mujoco"]


def test_results_depend_neither_on_threads_nor_on_the_batch(executor, movements) -> None:
    whole = executor.execute(movements)
    shuffled = np.random.default_rng(0).permutation(len(movements))
    other = BatchExecutor(n_threads=2)
    try:
        parts = other.execute([movements[i] for i in shuffled])
        single = other.execute([movements[2]])
    finally:
        other.close()
    for j, i in enumerate(shuffled):
        assert _same(parts.result(j), whole.result(i))
    assert _same(single.result(0), whole.result(2))


def test_a_shared_executor_loads_its_models_once_and_throws_the_same(executor, movements):
    """evaluate_movements' executors share one controller per (wn, robot, seed), made once."""
    whole = executor.execute(movements)
    first, second = BatchExecutor.shared(n_threads=2), BatchExecutor.shared(n_threads=1)
    try:
        assert first.controller is second.controller is shared_controller(DEFAULT_WN, IDEAL, 0)
        for ex in (first, second, first):  # again: its threads' state reused
            again = ex.execute(movements)
            assert all(_same(again.result(i), whole.result(i)) for i in range(len(movements)))
        robot = BatchExecutor.shared(robot="realistic", robot_seed=1)
        assert robot.controller is not first.controller and robot.instance is not None
        assert BatchExecutor.shared(robot="realistic", robot_seed=1).controller is robot.controller
    finally:
        first.close()
        second.close()


def test_inputs(executor, lwr_05) -> None:
    batch = lwr_05.synthesize_batch(PAPER.area.sample(np.random.default_rng(1), 2))
    from_batch = executor.execute(batch)
    from_list = executor.execute([batch.movement(0), batch.movement(1)])
    assert all(_same(from_batch.result(i), from_list.result(i)) for i in range(2))
    assert len(executor.execute([])) == 0
    planar = SplineMovement(DEFAULT_KNOTS, np.zeros((len(DEFAULT_KNOTS) - 6, 2)), 1.0, 0.5)
    with pytest.raises(ValueError, match="7 joint"):
        executor.execute([planar])
    with pytest.raises(TypeError, match="SplineMovement"):
        executor.execute([np.zeros(3)])
    with pytest.raises(ValueError, match="positive"):
        BatchExecutor(n_threads=0)


@pytest.mark.parametrize("compiled", [True, False])
def test_an_unstable_throw_is_flagged_like_the_controller(
    compiled, tmp_path, monkeypatch, movements
) -> None:
    """Actuators without torque limits and a PD loop far above its stability limit: both
    executions diverge, flag the throw and zero its release state alike (compiled or not)."""
    monkeypatch.chdir(tmp_path)  # MuJoCo logs its warnings to MUJOCO_LOG.TXT here
    for name in ("scene.xml", "arm.xml"):
        shutil.copy(DEFAULT_MODEL_PATH.parent / name, tmp_path / name)
    arm_xml = tmp_path / "arm.xml"
    arm_xml.write_text(
        re.sub(r'(ctrlrange|forcerange)="-?[0-9.]+ [0-9.]+"', r'\1="-1e6 1e6"', arm_xml.read_text())
    )
    scene = tmp_path / "scene.xml"
    want = ExecutionResult(**reference_execute(load_model(scene), movements[0], 1000.0))
    executor = BatchExecutor(scene, wn=1000.0, compiled=compiled)
    got = executor.execute(movements[:1]).result(0)
    executor.close()
    assert want.unstable and got.unstable
    assert _same(got, want)
    np.testing.assert_array_equal(got.release_position, 0.0)


def test_feed_forward_is_mj_inverse_of_the_held_model(movements) -> None:
    """The compiled loop and its Python form over the arm alone give mj_inverse of the held
    scene, bit for bit."""
    held = held_model(load_model())
    arm = arm_model(held)
    m = movements[1]
    t = np.linspace(0.0, m.release_time, 50)
    q, qd, qdd = m.position(t), m.velocity(t), m.acceleration(t)
    data, want = mujoco.MjData(held), np.empty_like(q)
    for k in range(len(q)):
        data.qpos[:7], data.qvel[:7], data.qacc[:7] = q[k], qd[k], qdd[k]
        mujoco.mj_inverse(held, data)
        want[k] = data.qfrc_inverse[:7]
    np.testing.assert_array_equal(InverseDynamics(arm, compiled=False)(q, qd, qdd), want)
    np.testing.assert_array_equal(InverseDynamics(arm, compiled=True)(q, qd, qdd), want)
    with pytest.raises(ValueError, match="non-finite"):
        InverseDynamics(arm, compiled=False)(q * np.nan, qd, qdd)


def test_arm_model_falls_back_to_the_held_model_when_it_differs() -> None:
    held = ThrowController().held_model
    arm = arm_model(held)
    assert arm.nv == 7 and arm.nbody == 5 and arm.ngeom == 0
    assert same_arm_dynamics(arm, held)
    other = load_model()
    other.dof_damping[1] *= 2.0  # not what the scene file says
    assert arm_model(other) is other
