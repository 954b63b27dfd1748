"""Property tests (hypothesis, derandomized: the same examples on every run).

- In-box actions give finite results and observations in observation_space.
- Hostile library bytes (random, mutated valid files, re-zipped mutated members, arrays of
  any dtype and shape, crafted headers) give a LibraryFormatError or a valid library,
  never anything else.
- Goals inside the examples' hull are accepted by every synthesizer and the timing model,
  goals outside refused.
- A goal set is a plane, refused as nearly collinear, or a line by its singular values
  alone, wherever it lies and however it is turned.
- The file limits: YAML aliases are read exactly up to the expanded-size limit and refused
  beyond it; the network size bound never exceeds a real SB3 network's parameters (so no
  legitimate weights file is refused); mutated ``evaluations.npz`` bytes give a ValueError
  naming the file or consistent arrays.

``scripts/fuzz.py`` runs the same kinds of inputs at a larger size.
"""

import zipfile
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.spatial import ConvexHull

from baselines.interpolation import CoefficientInterpolator, NearestExample
from baselines.rl.curves import read_evaluations
from baselines.rl.hyperparams import MAX_YAML_NODES, load_hyperparams
from baselines.rl.weights import network_size, stored_parameters
from synthesis import LibraryFormatError, LWRSynthesizer, MovementLibrary, TimingModel
from synthesis import hostile_files as hostile
from synthesis.goals import SPAN_CONDITION, goal_span
from throw_env.codec import ACTION_TOLERANCE
from throw_env.env import BASKET_TOLERANCE, BasketThrowEnv

from .synthesis.helpers import (
    curved_shape,
    grid_goals,
    linear_duration,
    make_library,
    uniform_goals,
)


def _settings(n: int) -> settings:
    return settings(
        max_examples=n,
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )


# ------------------------------------------------------------------------ env
@pytest.fixture(scope="module")
def env() -> BasketThrowEnv:
    return BasketThrowEnv()


def _actions(size: int) -> st.SearchStrategy[np.ndarray]:
    edge = 1.0 + ACTION_TOLERANCE
    values = st.one_of(
        st.floats(-1.0, 1.0, width=32),
        st.sampled_from([-1.0, 1.0, -edge, edge, 0.0]),
    )
    return st.one_of(
        hnp.arrays(np.float32, size, elements=st.floats(-1.0, 1.0, width=32)),
        hnp.arrays(np.float64, size, elements=values),
        st.builds(lambda v: np.full(size, v), values),
    )


@_settings(60)
@given(data=st.data())
def test_in_box_actions_give_finite_results(env, data) -> None:
    seed = data.draw(st.integers(0, 2**31 - 1), label="seed")
    action = data.draw(_actions(env.action_space.shape[0]), label="action")
    env.reset(seed=seed)
    obs, reward, terminated, truncated, info = env.step(action)
    assert terminated and not truncated
    assert env.observation_space.contains(obs)
    assert np.isfinite(reward) and -env.max_error <= reward <= 0.0
    for key in ("release_position", "release_velocity", "crossing_point"):
        assert np.all(np.isfinite(info[key]))
    assert np.isfinite(info["tracking_rmse"]) or (info["unstable"] and not info["is_success"])


@_settings(200)
@given(offset=st.tuples(*[st.floats(-3e-6, 3e-6)] * 2), corner=st.integers(0, 3))
def test_baskets_near_the_edges_are_accepted_within_the_tolerance(env, offset, corner) -> None:
    area = env.task.area
    edge = np.array([area.low, area.high])[[corner % 2, corner // 2], [0, 1]]
    basket = edge + np.array(offset)
    accepted = bool(area.contains(basket, tol=BASKET_TOLERANCE))
    try:
        obs, _ = env.reset(options={"basket": basket})
    except ValueError as exc:
        assert not accepted and "outside the area" in str(exc)
    else:
        assert accepted and env.observation_space.contains(obs)


# -------------------------------------------------------------- library files
class _Valid(NamedTuple):
    raw: bytes
    folder: Path

    def __repr__(self) -> str:
        return f"<a valid library file of {len(self.raw)} bytes>"


@pytest.fixture(scope="module")
def valid(tmp_path_factory) -> _Valid:
    library = make_library(grid_goals(2, 2), curved_shape, linear_duration, rate=50.0)
    folder = tmp_path_factory.mktemp("files")
    return _Valid(library.save(folder / "valid.npz").read_bytes(), folder)


def _load_is_safe(raw: bytes, folder) -> None:
    path = folder / "hostile.npz"
    path.write_bytes(raw)
    try:
        library = MovementLibrary.load(path)
    except LibraryFormatError as exc:
        assert str(exc).startswith(str(path))
        return
    assert library.n_examples >= 1 and np.all(np.isfinite(library.goals))


@st.composite
def _mutated(draw, raw: bytes) -> bytes:
    data = bytearray(raw)
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["flip", "truncate", "insert", "overwrite"]))
        at = draw(st.integers(0, max(0, len(data) - 1)))
        if kind == "flip" and data:
            data[at] ^= 1 << draw(st.integers(0, 7))
        elif kind == "truncate":
            del data[at:]
        elif kind == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=64))
        else:
            chunk = draw(st.binary(min_size=1, max_size=16))
            data[at : at + len(chunk)] = chunk
    return bytes(data)


@_settings(400)
@given(data=st.data())
def test_random_and_mutated_bytes_give_only_library_format_errors(valid, data) -> None:
    raw, folder = valid
    candidate = data.draw(st.one_of(st.binary(max_size=2048), _mutated(raw)), label="bytes")
    _load_is_safe(candidate, folder)


_DTYPES = [
    "<f8",
    ">f8",
    "<f4",
    "<i8",
    "<u1",
    "|b1",
    "<c16",
    "<U5",
    "|S3",
    "<M8[s]",
    "|O",
    "|V8",
]


@_settings(400)
@given(data=st.data())
def test_mutated_members_of_valid_archives_give_only_library_format_errors(valid, data) -> None:
    raw, folder = valid
    parts = hostile.members(raw)
    name = data.draw(st.sampled_from(sorted(parts)), label="member")
    how = data.draw(st.sampled_from(["bytes", "array", "header", "drop"]), label="how")
    if how == "bytes":
        parts[name] = data.draw(_mutated(parts[name]), label="member bytes")
    elif how == "array":
        dtype = np.dtype(data.draw(st.sampled_from(_DTYPES), label="dtype"))
        shape = data.draw(hnp.array_shapes(min_dims=0, max_dims=3, max_side=5), label="shape")
        if dtype.kind in "OV":  # objects (pickled by numpy) and raw bytes
            array = np.zeros(shape, dtype=dtype)
        else:
            array = data.draw(hnp.arrays(dtype, shape), label="array")
        parts[name] = hostile.npy(array)
    elif how == "header":
        descr = data.draw(st.sampled_from([*_DTYPES, "[('a', '<f8')]", "<f8;", ""]))
        latin1 = st.characters(max_codepoint=255)
        shape = data.draw(
            st.lists(st.integers(-2, 2**62), max_size=3).map(tuple) | st.text(latin1, max_size=12)
        )
        header = data.draw(st.just(hostile.header(descr, shape)) | st.text(latin1, max_size=300))
        version = data.draw(st.sampled_from([1, 2, 3]))
        parts[name] = hostile.npy_with_header(header, data.draw(st.binary(max_size=64)), version)
    else:
        del parts[name]
    compression = data.draw(st.sampled_from([zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED]))
    _load_is_safe(hostile.archive(parts, compression), folder)


# --------------------------------------------------------------- goals and hull
_GRID = make_library(grid_goals(5, 3), curved_shape, linear_duration)
_SCATTERED = make_library(uniform_goals(12, 3), curved_shape, linear_duration)
_MAKERS = {
    "lwr": LWRSynthesizer,
    "lwr-linear": lambda: LWRSynthesizer("linear"),
    "coefficients": CoefficientInterpolator,
    "nearest": NearestExample,
}
_SPARSE_SUPPORT = ("no example carries weight", "too few examples carry weight")
"""LWR needs an example whose kernel reaches the goal (locally linear LWR: r + 1 of them);
on scattered goals, Eq. 8's radii leave holes inside the hull, refused with these."""


@pytest.fixture(scope="module")
def fitted() -> dict:
    out = {}
    for kind, library in (("grid", _GRID), ("scattered", _SCATTERED)):
        for name, make in _MAKERS.items():
            out[kind, name] = make().fit(library)
        timing = TimingModel().fit(library.goals, library.durations, library.release_phases)
        out[kind, "timing"] = timing
    return out


def _inside(library: MovementLibrary) -> st.SearchStrategy[np.ndarray]:
    """Convex combinations of the examples' goals (Q = 1..4 goals)."""
    weights = hnp.arrays(np.float64, library.n_examples, elements=st.floats(0.0, 1.0))
    weights = weights.filter(lambda w: w.sum() > 1e-3)
    goal = weights.map(lambda w: (w / w.sum()) @ library.goals)
    return st.lists(goal, min_size=1, max_size=4).map(np.array)


def _outside(library: MovementLibrary) -> st.SearchStrategy[np.ndarray]:
    """Points beyond a vertex of the hull (by 1e-6 to 10 times its distance from the
    centroid), or off any hull far away."""
    vertices = library.goals[ConvexHull(library.goals).vertices]
    centre = library.goals.mean(axis=0)
    beyond = st.builds(
        lambda v, f: v + f * (v - centre),
        st.sampled_from(list(vertices)),
        st.floats(1e-6, 10.0),
    )
    far = hnp.arrays(np.float64, 2, elements=st.floats(-1e6, 1e6)).filter(
        lambda q: np.linalg.norm(q - centre) > 10.0
    )
    return (beyond | far).map(lambda q: q[None, :])


@pytest.mark.parametrize("kind", ["grid", "scattered"])
@pytest.mark.parametrize("name", [*_MAKERS, "timing"])
@_settings(40)
@given(data=st.data())
def test_goals_inside_the_hull_are_accepted_and_outside_refused(fitted, kind, name, data):
    model = fitted[kind, name]
    library = _GRID if kind == "grid" else _SCATTERED
    run = model.predict if name == "timing" else model.synthesize_batch
    inside = data.draw(_inside(library), label="inside")
    try:
        result = run(inside)
    except ValueError as exc:
        assert name.startswith("lwr") and kind == "scattered"
        assert any(text in str(exc) for text in _SPARSE_SUPPORT)
    else:
        durations, phases = (
            result if name == "timing" else (result.durations, result.release_phases)
        )
        assert np.all(durations > 0) and np.all((phases > 0) & (phases < 1))
        if name != "timing":
            assert np.all(np.isfinite(result.coefficients))
    outside = data.draw(_outside(library), label="outside")
    with pytest.raises(ValueError, match="outside the convex hull"):
        run(np.concatenate([inside, outside]))


# ------------------------------------------------------------ degenerate goals
def _goals_with_singular_values(ratio: float, n: int, seed: int, offset: float) -> np.ndarray:
    """``n`` 2-D goals (m) whose centred singular values are exactly (1, ``ratio``), rotated
    and moved by ``offset`` (m)."""
    rng = np.random.default_rng(seed)
    basis, _ = np.linalg.qr(np.column_stack([np.ones(n), rng.standard_normal((n, 2))]))
    angle = rng.uniform(0, np.pi)
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    return basis[:, 1:] @ np.diag([1.0, ratio]) @ rotation + offset


@_settings(200)
@given(
    exponent=st.one_of(st.floats(-2.6, 0.0), st.floats(-8.0, -3.4), st.floats(-14.0, -11.0)),
    n=st.integers(4, 30),
    seed=st.integers(0, 2**16),
    offset=st.floats(-10.0, 10.0),
)
def test_a_goal_span_is_accepted_or_refused_by_its_singular_values_alone(
    exponent, n, seed, offset
) -> None:
    goals = _goals_with_singular_values(10.0**exponent, n, seed, offset)
    if exponent > np.log10(SPAN_CONDITION):
        assert goal_span(goals)[1].shape == (2, 2)
    elif exponent > -9:
        with pytest.raises(ValueError, match="nearly collinear"):
            goal_span(goals)
    else:  # a line, to rounding
        assert goal_span(goals)[1].shape == (1, 2)


# --------------------------------------------------------------- file limits
def _bomb_yaml(fan_out: int, levels: int) -> tuple[str, int]:
    """A hyperparameter file whose ``callback`` nests ``levels`` levels of ``fan_out``
    aliases, and its number of nodes with every alias expanded."""
    lines, sizes = ["l0: &l0 [" + ", ".join(["x"] * fan_out) + "]"], [1 + fan_out]
    for level in range(1, levels):
        lines.append(f"l{level}: &l{level} [" + ", ".join([f"*l{level - 1}"] * fan_out) + "]")
        sizes.append(1 + fan_out * sizes[-1])
    lines.append(f"BasketThrow-v0: {{callback: *l{levels - 1}}}")
    # the root, its keys and values, the entry's key and its mapping of one pair
    return "\n".join(lines) + "\n", 1 + levels + sum(sizes) + 1 + 2 + sizes[-1]


@_settings(60)
@given(fan_out=st.integers(1, 12), levels=st.integers(1, 8))
def test_yaml_aliases_are_read_exactly_up_to_the_expanded_size_limit(
    tmp_path_factory, fan_out, levels
) -> None:
    text, size = _bomb_yaml(fan_out, levels)
    path = tmp_path_factory.mktemp("yaml") / "hp.yml"
    path.write_text(text)
    if size > MAX_YAML_NODES:
        with pytest.raises(ValueError, match="alias bomb"):
            load_hyperparams("ppo", path)
        return
    value = load_hyperparams("ppo", path)["callback"]
    for _ in range(levels):
        assert isinstance(value, list) and len(value) == fan_out
        value = value[0]
    assert value == "x"


@_settings(12)
@given(
    algo=st.sampled_from(["ppo", "sac", "td3"]),
    widths=st.lists(st.integers(1, 48), max_size=3),
    critics=st.integers(1, 4),
    n_obs=st.integers(1, 12),
    n_act=st.integers(1, 6),
)
def test_the_network_size_bound_never_exceeds_the_real_network(
    algo, widths, critics, n_obs, n_act
) -> None:
    import gymnasium as gym

    from baselines.rl.hyperparams import algo_class

    kwargs = {"net_arch": widths} if algo == "ppo" else {"net_arch": widths, "n_critics": critics}
    obs = gym.spaces.Box(-1.0, 1.0, (n_obs,), np.float32)
    act = gym.spaces.Box(-1.0, 1.0, (n_act,), np.float32)
    policy = algo_class(algo).policy_aliases["MlpPolicy"](obs, act, lambda _: 0.0, **kwargs)
    assert network_size(algo, kwargs, n_obs, n_act) <= stored_parameters(policy.state_dict())


@_settings(100)
@given(data=st.data())
def test_mutated_evaluations_files_give_only_value_errors(tmp_path_factory, data) -> None:
    folder = tmp_path_factory.mktemp("evaluations")
    path = folder / "evaluations.npz"
    rows, baskets = data.draw(st.integers(1, 4)), data.draw(st.integers(1, 4))
    np.savez(
        path,
        timesteps=np.arange(rows),
        results=-np.ones((rows, baskets)),
        ep_lengths=np.ones((rows, baskets), dtype=int),
        successes=np.ones((rows, baskets), dtype=bool),
    )
    path.write_bytes(data.draw(_mutated(path.read_bytes())))
    try:
        arrays = read_evaluations(path)
    except ValueError as exc:
        assert str(exc).startswith(str(path))
        return
    assert arrays["results"].ndim == 2 and len(arrays["timesteps"]) == len(arrays["results"])
