"""The shared input check and the messages it gives through the public functions."""

import numpy as np
import pytest

from synthesis import MovementLibrary, SplineMovement, TimingModel
from synthesis.bspline import check_times, clamped_knots, validate_knots
from synthesis.goals import check_goals
from synthesis.validate import finite_array


def test_accepted_arrays_come_back_as_float_arrays():
    values = np.arange(6.0).reshape(2, 3)
    assert finite_array(values, "values", ("Q", 3)) is values  # no copy
    converted = finite_array([[1, 2, 3]], "values", (2,), ("Q", 3))
    assert converted.dtype == np.float64 and converted.shape == (1, 3)
    assert finite_array(2, "t").shape == ()  # no shapes given: any shape


@pytest.mark.parametrize(
    ("value", "shapes", "message"),
    [
        (
            np.ones(3),
            ((2,), ("Q", 2)),
            r"^x must be a finite float array of shape \(2,\) or "
            r"\(Q, 2\), got shape \(3,\)$",
        ),
        (np.ones((4, 2, 1)), (("Q", 2),), r"^x .* of shape \(Q, 2\), got shape \(4, 2, 1\)$"),
        (np.ones(2), ((),), r"^x .* of shape \(\), got shape \(2,\)$"),
        (
            [[1.0, 2.0], [np.inf, np.nan]],
            (("Q", 2),),
            r"^x must be finite: it holds 2 NaN or infinite value\(s\), the first at index "
            r"\(1, 0\)$",
        ),
    ],
)
def test_messages_name_the_argument_and_the_accepted_shapes(value, shapes, message):
    with pytest.raises(ValueError, match=message):
        finite_array(value, "x", *shapes)


@pytest.mark.parametrize(
    ("value", "got"),
    [
        ("abc", "str of dtype <U3"),
        (b"ab", "bytes of dtype |S2"),
        ({"x": 3}, "dict"),
        (None, "NoneType"),
        ([1 + 2j, 3.0], "list of dtype complex128"),
        (np.array([1 + 1j, 2.0]), "ndarray of dtype complex128"),
        (np.array(["1.5", "2"]), "ndarray of dtype <U3"),
        (np.datetime64("2020-01-01"), "datetime64"),
        ([object(), 1.0], "list"),
    ],
)
def test_values_that_are_not_real_numbers_raise_type_error(value, got):
    message = rf"^x must be a finite float array of shape \(2,\), got {got}"
    with pytest.raises(TypeError, match=message):
        finite_array(value, "x", (2,))


def test_real_numbers_of_any_form_are_converted_exactly():
    assert finite_array([True, 2], "x", (2,)).tolist() == [1.0, 2.0]
    assert finite_array([2**70, 1], "x", (2,))[0] == float(2**70)  # beyond int64: objects
    assert finite_array(np.float32([0.1, 2]), "x", (2,))[0] == np.float64(np.float32(0.1))
    with pytest.raises(ValueError, match="inhomogeneous"):
        finite_array([[1.0, 2.0], [3.0]], "x")


def test_a_tensor_that_requires_grad_raises_type_error_with_the_fix():
    torch = pytest.importorskip("torch")
    with pytest.raises(TypeError, match=r"^goal .* got Tensor of dtype torch.float32: .*detach"):
        finite_array(torch.ones(2, requires_grad=True), "goal", (2,))
    assert finite_array(torch.ones(2), "goal", (2,)).tolist() == [1.0, 1.0]


def test_goals_are_checked_by_the_shared_helper():
    q, single = check_goals([1.0, 2.0], 2)
    assert single and q.shape == (1, 2)
    with pytest.raises(ValueError, match=r"^goals .* of shape \(2,\) or \(Q, 2\), got shape"):
        check_goals(np.ones((3, 3)), 2)
    with pytest.raises(ValueError, match=r"^goals must be finite"):
        check_goals([np.nan, 1.0], 2)


def test_spline_inputs_are_checked_by_the_shared_helper():
    with pytest.raises(ValueError, match=r"^knots .* of shape \(n,\), got shape \(2, 6\)"):
        validate_knots(np.zeros((2, 6)))
    with pytest.raises(ValueError, match=r"^interior knots must be finite"):
        clamped_knots([0.5, np.nan])
    with pytest.raises(ValueError, match=r"^times t must be finite"):
        check_times([0.1, np.inf], 1.0)
    with pytest.raises(ValueError, match=r"^coefficients .* of shape \(6, D\), got shape \(6,\)"):
        SplineMovement(clamped_knots(), np.ones(6), 1.0, 0.5)


def test_library_fields_are_checked_by_the_shared_helper(curved_library):
    base = dict(
        goals=curved_library.goals,
        trajectories=curved_library.trajectories,
        durations=curved_library.durations,
        release_phases=curved_library.release_phases,
        space="cartesian",
        dof_names="xyz",
    )
    k = curved_library.n_examples
    with pytest.raises(ValueError, match=r"^goals .* of shape \(K, m\), got shape"):
        MovementLibrary(**{**base, "goals": curved_library.goals.ravel()})
    with pytest.raises(
        ValueError, match=rf"^durations .* of shape \({k},\), got shape \({k - 1},\)"
    ):
        MovementLibrary(**{**base, "durations": curved_library.durations[1:]})
    bad = list(curved_library.trajectories)
    bad[3] = bad[3][:, :2]
    with pytest.raises(ValueError, match=r"^trajectories\[3\] .* of shape \(n_3, 3\)"):
        MovementLibrary(**{**base, "trajectories": bad})
    short = [t[:-1] for t in curved_library.times]
    with pytest.raises(ValueError, match=r"^times\[0\] .* of shape \(\d+,\), got shape"):
        MovementLibrary(**base, times=short)


def test_timing_inputs_are_checked_by_the_shared_helper(curved_library):
    goals = curved_library.goals
    with pytest.raises(ValueError, match=r"^release_phases .* of shape \(15,\), got shape \(3,\)"):
        TimingModel().fit(goals, np.ones(15), np.full(3, 0.5))
    model = TimingModel().fit(goals, curved_library.durations, curved_library.release_phases)
    with pytest.raises(ValueError, match=r"^local .* of shape \(Q, 2\), got shape \(4,\)"):
        model.predict_local(np.ones(4))
