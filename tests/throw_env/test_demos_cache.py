"""Tests of the on-disk cache of built example libraries."""

import threading
from pathlib import Path

import numpy as np
import pytest

from synthesis.library import MovementLibrary
from throw_env import demos
from throw_env.demos import cache, libraries
from throw_env.task import PAPER_AREA


@pytest.fixture
def cache_folder(tmp_path, monkeypatch) -> Path:
    """A private, empty cache folder for one test."""
    folder = tmp_path / "cache"
    monkeypatch.setenv(cache.CACHE_ENV, str(folder))
    return folder


def assert_bit_equal(a: MovementLibrary, b: MovementLibrary) -> None:
    assert a.space == b.space and a.dof_names == b.dof_names and a.meta == b.meta
    for name in ("goals", "durations", "release_phases"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and np.array_equal(x, y), name
    for name in ("trajectories", "times", "velocities"):
        xs, ys = getattr(a, name), getattr(b, name)
        assert len(xs) == len(ys), name
        for x, y in zip(xs, ys, strict=True):
            assert x.dtype == y.dtype and x.shape == y.shape and np.array_equal(x, y), name


def fail_if_built(monkeypatch) -> None:
    """Make every build of a library raise, so that a call must be served by the cache."""

    def refuse(*args, **kwargs):
        raise AssertionError("built, not read from the cache")

    monkeypatch.setattr(libraries, "library_for_goals", refuse)


def test_default_location_and_off(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.delenv(cache.CACHE_ENV, raising=False)
    assert cache.cache_dir() == tmp_path / ".cache" / "basket-throw"
    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "elsewhere"))
    assert cache.cache_dir() == tmp_path / "elsewhere"
    for off in ("off", "OFF", " Off "):
        monkeypatch.setenv(cache.CACHE_ENV, off)
        assert cache.cache_dir() is None
        assert cache.cache_path("make_library", {"grid_m": 1.0}) is None
        demos.make_library(1.0)
    assert not (tmp_path / ".cache").exists() and not (tmp_path / "elsewhere").exists()


def test_joint_library_from_the_cache_equals_a_fresh_build(cache_folder, monkeypatch) -> None:
    fresh = demos.make_library(1.0, "joint", cache=False)
    assert not cache_folder.exists()  # cache=False neither reads nor writes
    stored = demos.make_library(1.0, "joint")  # a miss: built and stored
    assert len(list(cache_folder.glob("make_library-*.npz"))) == 1
    fail_if_built(monkeypatch)
    read = demos.make_library(1.0, "joint")
    assert_bit_equal(stored, fresh)
    assert_bit_equal(read, fresh)


def test_floor_library_from_the_cache_equals_a_fresh_build(cache_folder, monkeypatch) -> None:
    fresh = demos.floor_library(1.0, "cartesian", cache=False)
    demos.floor_library(1.0, "cartesian")
    fail_if_built(monkeypatch)
    assert_bit_equal(demos.floor_library(1.0, "cartesian"), fresh)
    assert len(list(cache_folder.glob("floor_library-*.npz"))) == 1


@pytest.mark.parametrize(
    "damage",
    [
        lambda data: b"not a library",
        lambda data: data[: len(data) // 2],
        lambda data: b"",
    ],
    ids=["garbage", "truncated", "empty"],
)
def test_a_corrupt_file_is_rebuilt_and_overwritten(cache_folder, damage) -> None:
    fresh = demos.make_library(1.0, cache=False)
    demos.make_library(1.0)
    (path,) = cache_folder.glob("*.npz")
    path.write_bytes(damage(path.read_bytes()))
    assert_bit_equal(demos.make_library(1.0), fresh)
    assert_bit_equal(MovementLibrary.load(path), fresh)


def test_a_file_of_another_design_version_is_rebuilt(cache_folder) -> None:
    fresh = demos.make_library(1.0, cache=False)
    path = cache.cache_path("make_library", _arguments(1.0))
    other = MovementLibrary(
        goals=fresh.goals[:1],
        trajectories=fresh.trajectories[:1],
        durations=fresh.durations[:1],
        release_phases=fresh.release_phases[:1],
        space="cartesian",
        dof_names=fresh.dof_names,
        meta={"version": "another design"},
    )
    other.save(path)
    assert_bit_equal(demos.make_library(1.0), fresh)


def _arguments(grid: float, space: str = "cartesian", rate: float = 500.0) -> dict:
    return {"grid_m": grid, "space": space, "area_m": PAPER_AREA.to_dict(), "rate_hz": rate}


def test_the_key_changes_with_the_arguments_and_the_versions(cache_folder, monkeypatch) -> None:
    base = cache.cache_path("make_library", _arguments(0.5))
    assert cache.cache_path("make_library", _arguments(0.5)) == base
    others = [
        cache.cache_path("make_library", _arguments(1.0)),
        cache.cache_path("make_library", _arguments(0.5, "joint")),
        cache.cache_path("make_library", _arguments(0.5, rate=250.0)),
        cache.cache_path("make_library", {**_arguments(0.5), "area_m": None}),
        cache.cache_path("floor_library", _arguments(0.5)),
    ]
    assert len({base, *others}) == 1 + len(others)
    assert all(path.parent == cache_folder for path in others)
    with monkeypatch.context() as patch:
        patch.setattr(cache, "DESIGN_VERSION", "demos-next")
        assert cache.cache_path("make_library", _arguments(0.5)) != base
    with monkeypatch.context() as patch:
        patch.setattr(cache, "code_fingerprint", lambda: "edited source")
        assert cache.cache_path("make_library", _arguments(0.5)) != base
    # make_library normalizes its arguments: an int grid is the same build.
    demos.make_library(1)
    fail_if_built(monkeypatch)
    demos.make_library(1.0)


def test_a_new_version_replaces_the_stale_file(cache_folder, monkeypatch) -> None:
    demos.make_library(1.0)
    (old,) = cache_folder.glob("*.npz")
    monkeypatch.setattr(cache, "code_fingerprint", lambda: "edited source")
    demos.make_library(1.0)
    (new,) = cache_folder.glob("*.npz")
    assert new != old
    demos.make_library(0.5)  # other arguments: another file, the first one stays
    assert len(list(cache_folder.glob("*.npz"))) == 2


def test_an_unwritable_cache_warns_and_still_builds(tmp_path, monkeypatch) -> None:
    blocker = tmp_path / "a file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(cache.CACHE_ENV, str(blocker))
    with pytest.warns(RuntimeWarning, match="cannot write the library cache"):
        library = demos.make_library(1.0)
    assert_bit_equal(library, demos.make_library(1.0, cache=False))


def test_concurrent_writers_of_one_key_leave_one_whole_file(cache_folder) -> None:
    fresh = demos.make_library(1.0, cache=False)
    start = threading.Barrier(4)
    results: list[MovementLibrary] = []

    def build() -> MovementLibrary:
        start.wait()  # all four miss, build and write at once
        return fresh

    def call() -> None:
        results.append(cache.cached_library("make_library", _arguments(1.0), build))

    threads = [threading.Thread(target=call) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert len(results) == 4
    assert [p.name for p in cache_folder.iterdir()] == [
        cache.cache_path("make_library", _arguments(1.0)).name
    ]
    assert_bit_equal(demos.make_library(1.0), fresh)
