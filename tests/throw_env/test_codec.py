"""The action codec: movements <-> actions in [-1, 1], one and batched, and its record."""

import json

import numpy as np
import pytest

from synthesis.bspline import SplineMovement, clamped_knots
from synthesis.lwr import SynthesisBatch
from throw_env.codec import ActionBox, SplineActionCodec

LOWER = np.array([-2.0, -1.0, -3.0, 0.0, -1.5, -0.5, -1.0])
UPPER = np.array([2.0, 1.5, 3.0, 2.5, 1.5, 0.5, 1.0])


@pytest.fixture(scope="module")
def codec() -> SplineActionCodec:
    return SplineActionCodec(clamped_knots([0.2, 0.45, 0.7]), LOWER, UPPER)


def random_movement(codec: SplineActionCodec, rng: np.random.Generator) -> SplineMovement:
    coefficients = rng.uniform(LOWER, UPPER, (codec.n_basis, 7))
    return SplineMovement(codec.knots, coefficients, rng.uniform(0.4, 1.5), rng.uniform(0.35, 0.75))


def test_layout_bounds_and_roundtrip(codec) -> None:
    assert codec.size == 7 * 9 + 2 and codec.action_space.shape == (codec.size,)
    ones = codec.decode(np.ones(codec.size))
    np.testing.assert_array_equal(ones.coefficients, np.tile(UPPER, (codec.n_basis, 1)))
    assert (ones.duration, ones.release_phase) == (1.6, 0.8)
    zeros = codec.decode(-np.ones(codec.size))
    assert (zeros.duration, zeros.release_phase) == (0.3, 0.3)
    rng = np.random.default_rng(0)
    movement = random_movement(codec, rng)
    action = codec.encode(movement)
    assert action.dtype == np.float32
    # entry j N + i is coefficient i of joint j
    j, i = 3, 5
    physical = LOWER[j] + 0.5 * (action[j * codec.n_basis + i] + 1) * (UPPER[j] - LOWER[j])
    assert physical == pytest.approx(movement.coefficients[i, j], abs=1e-6 * (UPPER[j] - LOWER[j]))
    back = codec.decode(action)
    # float32 actions: half a float32 ulp of [-1, 1] times the range
    np.testing.assert_allclose(back.coefficients, movement.coefficients, atol=6e-8 * 6.0)
    assert back.duration == pytest.approx(movement.duration, abs=6e-8 * 1.3)


def test_batch_forms_equal_the_single_ones_bit_for_bit(codec) -> None:
    rng = np.random.default_rng(1)
    movements = [random_movement(codec, rng) for _ in range(5)]
    actions, clipped = codec.encode_batch(movements)
    assert not clipped.any()
    for k, m in enumerate(movements):
        np.testing.assert_array_equal(actions[k], codec.encode(m))
    batch = codec.decode_batch(actions)
    assert isinstance(batch, SynthesisBatch) and batch.coefficients.shape == (5, 9, 7)
    for k in range(5):
        one = codec.decode(actions[k])
        np.testing.assert_array_equal(batch.coefficients[k], one.coefficients)
        assert batch.durations[k] == one.duration
        assert batch.release_phases[k] == one.release_phase
    again, _ = codec.encode_batch(batch)
    np.testing.assert_array_equal(again, actions)


def test_out_of_box_movements_raise_or_clip(codec) -> None:
    rng = np.random.default_rng(2)
    movement = random_movement(codec, rng)
    slow = SplineMovement(codec.knots, movement.coefficients, 2.5, movement.release_phase)
    with pytest.raises(ValueError, match=r"duration T = 2\.5"):
        codec.encode(slow)
    wide = movement.coefficients.copy()
    wide[2, 1] = UPPER[1] + 0.1
    outside = SplineMovement(codec.knots, wide, movement.duration, movement.release_phase)
    with pytest.raises(ValueError, match="coefficient 2 of joint 1"):
        codec.encode(outside)
    actions, clipped = codec.encode_batch([movement, outside, slow], clip=True)
    assert clipped.tolist() == [False, True, True] and np.abs(actions).max() == 1.0
    with pytest.raises(ValueError, match="7 DoF"):
        codec.encode(SplineMovement(codec.knots, wide[:, :3], 1.0, 0.5))


def test_bad_actions_are_refused(codec) -> None:
    a = np.zeros(codec.size)
    with pytest.raises(ValueError, match="NaN"):
        codec.decode(np.where(np.arange(a.size) == 3, np.nan, a))
    with pytest.raises(ValueError, match="shape"):
        codec.decode(a[:-1])
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        codec.decode(a + 1.01)
    with pytest.raises(TypeError, match="numeric"):
        codec.decode(["a"] * codec.size)
    # within the documented tolerance: clipped, decoded as the bound
    assert codec.decode(a + 1.0 + 5e-7).duration == 1.6
    with pytest.raises(ValueError, match="shape"):
        codec.decode_batch(a)


def test_knot_insertion_encodes_a_coarser_movement_exactly(codec) -> None:
    coarse = clamped_knots([0.45])
    rng = np.random.default_rng(3)
    c = rng.uniform(LOWER * 0.5, UPPER * 0.5, (len(coarse) - 6, 7))
    movement = SplineMovement(coarse, c, 0.9, 0.5)
    refined = codec.on_knots(movement)
    s = np.linspace(0.0, 1.0, 101) * movement.duration
    np.testing.assert_allclose(refined.position(s), movement.position(s), atol=1e-12)
    np.testing.assert_allclose(refined.velocity(s), movement.velocity(s), atol=1e-10)
    back = codec.decode(codec.encode(movement))
    phases = np.linspace(0.0, 1.0, 101)
    np.testing.assert_allclose(
        back.position(phases * back.duration), movement.position(s), atol=1e-6
    )
    other = SplineMovement(clamped_knots([0.3]), c, 0.9, 0.5)
    with pytest.raises(ValueError, match=r"knots=env.unwrapped.codec.knots.*knots=synthesizer"):
        codec.encode(other)


def test_record_roundtrip_is_exact(codec) -> None:
    record = json.loads(json.dumps(codec.to_dict()))
    again = SplineActionCodec.from_dict(record)
    assert again == codec
    np.testing.assert_array_equal(again.knots, codec.knots)
    np.testing.assert_array_equal(again.low, codec.low)
    with pytest.raises(ValueError, match="lacks"):
        SplineActionCodec.from_dict({"knots": record["knots"]})
    with pytest.raises(ValueError, match="release_phase_range"):
        SplineActionCodec(codec.knots, LOWER, UPPER, release_phase_range=(0.5, 1.2))


def test_action_box_maps_onto_the_env_box_and_back() -> None:
    rng = np.random.default_rng(4)
    examples = rng.uniform(-0.6, 0.4, (30, 8))
    examples[:, 5] = 0.25  # an entry equal in every example still gets some width
    box = ActionBox.around(examples, margin=0.1, min_half_width=0.002)
    width = examples.max(0) - examples.min(0)
    np.testing.assert_allclose(box.high - box.low, np.maximum(1.2 * width, 0.004))
    assert np.all(box.low <= examples.min(0)) and np.all(box.high >= examples.max(0))
    inner = rng.uniform(-1, 1, (10, 8))
    env_actions = box.to_env(inner)
    assert env_actions.dtype == np.float32
    assert np.all(env_actions >= box.low - 1e-7) and np.all(env_actions <= box.high + 1e-7)
    np.testing.assert_allclose(box.from_env(env_actions), inner, atol=1e-4)
    np.testing.assert_array_equal(box.to_env(np.ones(8)), box.high.astype(np.float32))
    again = ActionBox.from_dict(json.loads(json.dumps(box.to_dict())))
    np.testing.assert_array_equal(again.low, box.low)
    np.testing.assert_array_equal(again.high, box.high)
    with pytest.raises(ValueError, match="low < high"):
        ActionBox(np.zeros(3), np.zeros(3))
