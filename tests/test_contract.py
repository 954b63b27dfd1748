"""The exception contract of docs/reliability.md, entry point by entry point: TypeError for
bad types, ValueError for bad values (LibraryFormatError for library files),
NotFittedError (a RuntimeError) before fit, and one refusal of degenerate example sets from
every synthesizer."""

from types import SimpleNamespace

import numpy as np
import pytest

from baselines.interpolation import CoefficientInterpolator, NearestExample
from synthesis import (
    LibraryFormatError,
    LWRSynthesizer,
    MovementLibrary,
    NotFittedError,
    SplineMovement,
    TimingModel,
)
from synthesis.bspline import clamped_knots
from synthesis.knots import check_sampling, fit_examples, select_common_knots
from throw_env.codec import DEFAULT_KNOTS, ActionBox
from throw_env.env import BasketThrowEnv
from throw_env.task import PAPER, judge

from .synthesis.helpers import curved_shape, grid_goals, linear_duration, make_library

SYNTHESIZERS = {
    "lwr": LWRSynthesizer,
    "lwr-linear": lambda: LWRSynthesizer("linear"),
    "coefficients": CoefficientInterpolator,
    "nearest": NearestExample,
}
NOT_NUMBERS = ["abc", None, {"x": 3}, [1j, 2.0], object()]


def _library(goals: np.ndarray, rate: float = 500.0) -> MovementLibrary:
    return make_library(goals, curved_shape, linear_duration, rate=rate)


@pytest.fixture(scope="module")
def w() -> SimpleNamespace:
    library = _library(grid_goals(5, 3))
    return SimpleNamespace(
        library=library,
        fitted={name: make().fit(library) for name, make in SYNTHESIZERS.items()},
        timing=TimingModel().fit(library.goals, library.durations, library.release_phases),
        env=BasketThrowEnv(),
    )


def _library_fields(library: MovementLibrary) -> dict:
    return dict(
        goals=library.goals,
        trajectories=library.trajectories,
        durations=library.durations,
        release_phases=library.release_phases,
        space="cartesian",
        dof_names="xyz",
    )


# ---------------------------------------------------------------- synthesis
@pytest.mark.parametrize("value", NOT_NUMBERS)
@pytest.mark.parametrize("field", ["goals", "durations", "release_phases"])
def test_library_fields_that_are_not_numbers(w, field, value) -> None:
    with pytest.raises(TypeError, match=field):
        MovementLibrary(**{**_library_fields(w.library), field: value})


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"goals": np.ones(15)}, "goals"),
        ({"durations": -np.ones(15)}, "durations must be positive"),
        ({"release_phases": np.ones(15)}, "release_phases"),
        ({"space": "polar"}, "space"),
        ({"dof_names": "xy"}, "dof_names"),
        ({"goals": np.zeros((15, 0))}, "at least one coordinate"),
    ],
)
def test_library_fields_with_bad_values(w, change, message) -> None:
    with pytest.raises(ValueError, match=message):
        MovementLibrary(**{**_library_fields(w.library), **change})


def test_library_load_of_a_path_that_is_not_one() -> None:
    with pytest.raises(TypeError):
        MovementLibrary.load(None)
    with pytest.raises(LibraryFormatError, match="not a readable library file"):
        MovementLibrary.load("/nonexistent/lib.npz")
    assert issubclass(LibraryFormatError, ValueError)


@pytest.mark.parametrize("name", SYNTHESIZERS)
def test_unfitted_synthesizers_raise_not_fitted_error(name) -> None:
    synthesizer = SYNTHESIZERS[name]()
    for method in ("synthesize", "synthesize_batch"):
        with pytest.raises(NotFittedError, match=r"is not fitted: fit the synthesizer"):
            getattr(synthesizer, method)(np.array([3.0, 1.0]))
    assert issubclass(NotFittedError, RuntimeError)
    with pytest.raises(NotFittedError, match="TimingModel is not fitted"):
        TimingModel().predict(np.array([3.0, 1.0]))


def _degenerate_libraries(library: MovementLibrary) -> dict[str, tuple[MovementLibrary, str]]:
    goals = library.goals.copy()
    goals[4] = goals[3]
    fields = _library_fields(library)
    one = {k: v[:1] if k != "space" and k != "dof_names" else v for k, v in fields.items()}
    return {
        "duplicated goal": (
            MovementLibrary(**{**fields, "goals": goals}, times=library.times),
            r"^examples 3 and 4 of the library have the same goal \[2\.2, 0\.1\]",
        ),
        "one example": (
            MovementLibrary(**one),
            r"^synthesis needs at least 2 examples with distinct goals, the library has 1$",
        ),
        "20 Hz samples": (
            _library(grid_goals(5, 3), rate=20.0),
            r"^example 0 of the library is sampled too coarsely for the knot vector: 19 "
            r"samples over T = 0\.863 s \(20\.86 Hz\)",
        ),
    }


@pytest.mark.parametrize("problem", ["duplicated goal", "one example", "20 Hz samples"])
def test_degenerate_example_sets_get_one_refusal_from_every_synthesizer(w, problem) -> None:
    library, message = _degenerate_libraries(w.library)[problem]
    messages = set()
    for make in SYNTHESIZERS.values():
        with pytest.raises(ValueError, match=message) as info:
            make().fit(library)
        messages.add(str(info.value))
    assert len(messages) == 1


def test_too_coarse_samples_for_fixed_knots_are_refused_by_every_synthesizer() -> None:
    library = _library(grid_goals(5, 3), rate=100.0)  # 88 samples for 48 coefficients
    for make in (
        lambda: LWRSynthesizer(knots=DEFAULT_KNOTS),
        lambda: CoefficientInterpolator(knots=DEFAULT_KNOTS),
        lambda: NearestExample(knots=DEFAULT_KNOTS),
    ):
        with pytest.raises(ValueError, match=r"sampled too coarsely .* 48 spline coefficients"):
            make().fit(library)
    for function in (fit_examples, check_sampling):
        with pytest.raises(ValueError, match="sampled too coarsely"):
            function(library, DEFAULT_KNOTS)
    check_sampling(_library(grid_goals(5, 3), rate=150.0), DEFAULT_KNOTS)


@pytest.mark.parametrize("function", [select_common_knots, lambda v: fit_examples(v, None)])
def test_knot_functions_want_a_library(function) -> None:
    with pytest.raises(TypeError, match="MovementLibrary"):
        function({"goals": [[1.0, 2.0]]})


@pytest.mark.parametrize("name", SYNTHESIZERS)
def test_synthesizer_goals(w, name) -> None:
    synthesizer = w.fitted[name]
    for value in NOT_NUMBERS:
        with pytest.raises(TypeError, match="goal"):
            synthesizer.synthesize(value)
        with pytest.raises(TypeError, match="goals"):
            synthesizer.synthesize_batch(value)
    with pytest.raises(ValueError, match="shape"):
        synthesizer.synthesize(np.ones(3))
    with pytest.raises(ValueError, match="finite"):
        synthesizer.synthesize_batch([[3.0, np.nan]])
    with pytest.raises(ValueError, match="outside the convex hull"):
        synthesizer.synthesize_batch([[3.0, 1.0], [5.3, 1.0]])
    assert np.all(np.isfinite(synthesizer.synthesize(np.array([5.2, 2.1])).coefficients))


def test_the_timing_model_refuses_to_extrapolate(w) -> None:
    with pytest.raises(ValueError, match=r"outside the convex hull .* \[30\.0, 1\.0\]"):
        w.timing.predict(np.array([30.0, 1.0]))
    with pytest.raises(ValueError, match="outside the convex hull"):
        w.timing.predict_local(np.array([[30.0, 0.0]]))
    with pytest.raises(TypeError, match="goals"):
        w.timing.predict("3, 1")
    duration, phase = w.timing.predict(w.library.goals)
    assert np.all(duration > 0) and np.all((phase > 0) & (phase < 1))
    goals = np.repeat(w.library.goals[:3], 3, axis=0)
    with pytest.raises(ValueError, match="mostly duplicates"):
        TimingModel().fit(goals, np.ones(9), np.full(9, 0.5))


def test_lwr_needs_goals_that_determine_its_timing_model() -> None:
    goals = np.array([[1.5, 0.5], [4.0, 0.3], [3.0, 1.9]])  # 3 goals of a 2-D span
    message = r"timing model needs goals .*at least 4 goals"
    with pytest.raises(ValueError, match=message):
        TimingModel().fit(goals, np.ones(3), np.full(3, 0.5))
    with pytest.raises(ValueError, match=message):
        LWRSynthesizer().fit(_library(goals))
    on_a_line = np.array([[1.5, 0.5], [3.0, 0.5], [4.5, 0.5]])
    assert LWRSynthesizer().fit(_library(on_a_line)).synthesize(np.array([2.0, 0.5]))


def test_spline_movements() -> None:
    knots, coefficients = clamped_knots(), np.zeros((6, 2))
    with pytest.raises(TypeError, match="duration"):
        SplineMovement(knots, coefficients, "1.0", 0.5)
    with pytest.raises(TypeError, match="release_phase"):
        SplineMovement(knots, coefficients, 1.0, None)
    with pytest.raises(TypeError, match="coefficients"):
        SplineMovement(knots, coefficients.astype(complex), 1.0, 0.5)
    with pytest.raises(ValueError, match="duration must be a positive"):
        SplineMovement(knots, coefficients, 0.0, 0.5)
    with pytest.raises(ValueError, match="release_phase must be inside"):
        SplineMovement(knots, coefficients, 1.0, 1.0)
    assert SplineMovement(knots, coefficients, np.float32(1.5), np.array(0.5)).duration == 1.5


# ---------------------------------------------------------------- throw_env
@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"layout": "moon"}, "layout"),
        ({"render_mode": "human"}, "render_mode"),
        ({"max_error": 0.0}, "max_error"),
        ({"wn": -1.0}, "wn"),
        ({"knots": [0.0, 1.0]}, "knots"),
        ({"duration_range": (1.0, 0.5)}, "duration_range"),
    ],
)
def test_env_arguments(kwargs, message) -> None:
    with pytest.raises(ValueError, match=message):
        BasketThrowEnv(**kwargs)


@pytest.mark.parametrize("value", NOT_NUMBERS)
def test_codec_and_task_inputs_that_are_not_numbers(w, value) -> None:
    codec = w.env.codec
    for call in (
        lambda: codec.decode(value),
        lambda: codec.decode_batch(value),
        lambda: judge(value, [1.0, 0.0, 1.0], [3.0, 0.0, 1.0]),
        lambda: PAPER.area.contains(value),
        lambda: PAPER.goal_xyz(value),
        lambda: ActionBox(value, np.ones(2)),
    ):
        with pytest.raises(TypeError):
            call()
    with pytest.raises(TypeError, match="SplineMovement"):
        codec.encode(value)


def test_codec_and_task_inputs_with_bad_values(w) -> None:
    codec = w.env.codec
    with pytest.raises(ValueError, match="shape"):
        codec.decode(np.zeros(codec.size + 1))
    with pytest.raises(ValueError, match="NaN"):
        judge([np.nan, 0.0, 1.0], [1.0, 0.0, 1.0], [3.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="shape"):
        PAPER.area.contains([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="low < high"):
        ActionBox(np.ones(2), np.ones(2))
    outcome = judge([np.nan, 0.0, 1.0], [1.0, 0.0, 1.0], [3.0, 0.0, 1.0], unstable=True)
    assert outcome.error_m == 10.0 and not outcome.is_success


def test_stepping_before_reset_is_gymnasiums_reset_needed() -> None:
    import gymnasium as gym

    import throw_env  # noqa: F401

    env = gym.make("BasketThrow-v0")
    action = np.zeros(env.action_space.shape, np.float32)
    with pytest.raises(gym.error.ResetNeeded):
        env.step(action)
    bare = env.unwrapped
    *_, info = bare.step(action)  # the unwrapped env throws at its initial basket
    np.testing.assert_array_equal(info["basket"], bare.task.goal_xyz(bare.task.area.low))
