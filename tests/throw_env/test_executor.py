"""The batched executor: the controller's law for many throws at once, bit for bit."""

import dataclasses
import re
import shutil

import mujoco
import numpy as np
import pytest

from synthesis.bspline import SplineMovement
from synthesis.lwr import LWRSynthesizer
from throw_env.arm import DEFAULT_MODEL_PATH
from throw_env.codec import DEFAULT_KNOTS, SplineActionCodec
from throw_env.control import ThrowController, load_model
from throw_env.dynamics import InverseDynamics, arm_model, same_arm_dynamics
from throw_env.executor import BatchExecutor
from throw_env.task import FLOOR, PAPER


@pytest.fixture(scope="module")
def executor() -> BatchExecutor:
    ex = BatchExecutor()
    yield ex
    ex.close()


@pytest.fixture(scope="module")
def movements(lwr_05, libraries) -> list[SplineMovement]:
    """Synthesized throws on both layouts, and perturbed actions of ragged lengths (one of
    them released exactly at a step boundary: no partial step)."""
    rng = np.random.default_rng(5)
    paper = lwr_05.synthesize_batch(PAPER.area.sample(rng, 4))
    floor_lwr = LWRSynthesizer().fit(libraries.floor(1.0, "joint"))
    floor = floor_lwr.synthesize_batch(FLOOR.area.sample(rng, 3))
    model = ThrowController().model
    lo, hi = model.jnt_range[:7, 0], model.jnt_range[:7, 1]
    actions = np.clip(rng.normal(0.0, 0.05, (3, 7 * (len(DEFAULT_KNOTS) - 6) + 2)), -1, 1)
    actions[:, -2:] = rng.uniform(-0.9, 0.9, (3, 2))
    perturbed = SplineActionCodec(DEFAULT_KNOTS, lo, hi).decode_batch(actions)
    out = [b.movement(i) for b in (paper, floor, perturbed) for i in range(len(b))]
    m = out[0]
    out.append(SplineMovement(m.knots, m.coefficients, 0.5, 0.4))  # t_r = 100 steps
    return out


def _same(a, b) -> bool:
    """Field by field, bit for bit (NaN equal to NaN: an unstable throw's tracking)."""
    return all(
        np.array_equal(getattr(a, f.name), getattr(b, f.name), equal_nan=True)
        if np.asarray(getattr(a, f.name)).dtype.kind == "f"
        else np.array_equal(getattr(a, f.name), getattr(b, f.name))
        for f in dataclasses.fields(a)
    )


def test_executor_equals_the_controller_bit_for_bit(executor, movements) -> None:
    controller = ThrowController()
    data = mujoco.MjData(controller.model)
    expected = [controller.execute(data, m) for m in movements]
    run = executor.execute(movements)
    assert len(run) == len(movements) and len(set(run.n_steps.tolist())) >= 5  # ragged
    h = executor.timestep
    assert any(m.release_time / h == n for m, n in zip(movements, run.n_steps, strict=True))
    for i, want in enumerate(expected):
        got = run.result(i)
        assert _same(got, want), (i, got, want)
    assert not run.unstable.any() and run.tracking_rmse[:7].max() < 1e-4  # synthesized
    assert executor.model.nv == 7  # the arm alone steps, exactly like the held model


@pytest.mark.parametrize("compiled", [True, False])
def test_both_engines_equal_the_controller_bit_for_bit(compiled, movements) -> None:
    """The compiled loops (numba) and ``mujoco.batch`` (numpy), on 1 and 2 threads, whole
    ragged batches and one throw at a time."""
    if compiled:
        pytest.importorskip("numba")
    controller = ThrowController()
    data = mujoco.MjData(controller.model)
    expected = [controller.execute(data, m) for m in movements]
    for n_threads in (1, 2):
        executor = BatchExecutor(n_threads=n_threads, compiled=compiled)
        assert executor.compiled == compiled
        whole = executor.execute(movements)
        for i, m in enumerate(movements):
            assert _same(whole.result(i), expected[i])
            assert _same(executor.execute([m]).result(0), expected[i])
        executor.close()


def test_results_depend_neither_on_threads_nor_on_the_batch(executor, movements) -> None:
    whole = executor.execute(movements)
    shuffled = np.random.default_rng(0).permutation(len(movements))
    other = BatchExecutor(n_threads=2, chunk_size=3)
    try:
        parts = other.execute([movements[i] for i in shuffled])
        single = other.execute([movements[2]])
    finally:
        other.close()
    for j, i in enumerate(shuffled):
        assert _same(parts.result(j), whole.result(i))
    assert _same(single.result(0), whole.result(2))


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
    executions diverge, flag the throw and zero its release state alike (both engines)."""
    if compiled:
        pytest.importorskip("numba")
    monkeypatch.chdir(tmp_path)  # MuJoCo logs its warnings to MUJOCO_LOG.TXT here
    for name in ("scene.xml", "arm.xml"):
        shutil.copy(DEFAULT_MODEL_PATH.parent / name, tmp_path / name)
    arm_xml = tmp_path / "arm.xml"
    arm_xml.write_text(
        re.sub(r'(ctrlrange|forcerange)="-?[0-9.]+ [0-9.]+"', r'\1="-1e6 1e6"', arm_xml.read_text())
    )
    scene = tmp_path / "scene.xml"
    controller = ThrowController(load_model(scene), wn=1000.0)
    want = controller.execute(mujoco.MjData(controller.model), movements[0])
    executor = BatchExecutor(scene, wn=1000.0, compiled=compiled)
    got = executor.execute(movements[:1]).result(0)
    executor.close()
    assert want.unstable and got.unstable
    assert _same(got, want)
    np.testing.assert_array_equal(got.release_position, 0.0)


def test_feed_forward_is_mj_inverse_of_the_held_model(movements) -> None:
    """The compiled loop and the Python loop over the arm alone give the controller's
    mj_inverse of the held model, bit for bit."""
    controller = ThrowController()
    arm = arm_model(controller.held_model)
    m = movements[1]
    t = np.linspace(0.0, m.release_time, 50)
    q, qd, qdd = m.position(t), m.velocity(t), m.acceleration(t)
    want = controller._inverse_dynamics(q, qd, qdd)
    np.testing.assert_array_equal(InverseDynamics(arm, compiled=False)(q, qd, qdd), want)
    try:
        compiled = InverseDynamics(arm, compiled=True)
    except ImportError:
        pytest.skip("numba is not installed")
    np.testing.assert_array_equal(compiled(q, qd, qdd), want)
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
