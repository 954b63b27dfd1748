"""The set-up cache: the coarse knots and the library box's example actions read back equal
to a fresh computation, keyed by their arguments, recomputed when unreadable or off."""

import gymnasium as gym
import numpy as np
import pytest

import synthesis.knots
import throw_env.demos
from baselines.rl import library_box, setup_cache
from baselines.rl.config import coarse_knots
from baselines.rl.defaults import DEFAULT_GRID


@pytest.fixture
def cache(tmp_path, monkeypatch, joint_library_05):
    """An empty cache folder; the example library is the session's (no rebuild)."""
    monkeypatch.setenv("BASKET_THROW_CACHE", str(tmp_path))
    monkeypatch.setattr(throw_env.demos, "make_library", lambda grid, space: joint_library_05)
    monkeypatch.setattr(library_box, "_EXAMPLE_ACTIONS", {})
    return tmp_path


def _refuse(*args, **kwargs):
    raise AssertionError("computed again instead of read from the cache")


def test_coarse_knots_are_computed_once_and_read_back_equal(cache, joint_library_05, monkeypatch):
    fresh = synthesis.knots.select_common_knots(joint_library_05, max_knots=8)
    first = coarse_knots(8)
    np.testing.assert_array_equal(first, fresh)
    assert [p.name.split("-")[0] for p in cache.glob("*.npz")] == ["coarse_knots"]
    with monkeypatch.context() as m:
        m.setattr(synthesis.knots, "select_common_knots", _refuse)
        again = coarse_knots(8)
        assert again.dtype == fresh.dtype and again.tobytes() == fresh.tobytes()
        with pytest.raises(AssertionError, match="computed again"):
            coarse_knots(6)  # other arguments: another entry
    assert len(coarse_knots(6)) < len(first)
    assert len(list(cache.glob("coarse_knots-*.npz"))) == 2


def test_library_box_examples_are_cached_per_codec(cache, monkeypatch):
    codec = gym.make("BasketThrow-v0", knots=coarse_knots(8)).unwrapped.codec
    fresh = library_box._fit_example_actions(codec, DEFAULT_GRID)
    box = library_box.library_box(codec)
    monkeypatch.setattr(library_box, "_EXAMPLE_ACTIONS", {})
    monkeypatch.setattr(library_box, "_fit_example_actions", _refuse)
    again = library_box.library_box(codec)
    np.testing.assert_array_equal(again.low, box.low)
    np.testing.assert_array_equal(again.high, box.high)
    stored = library_box._example_actions(codec, DEFAULT_GRID)
    assert stored.tobytes() == fresh.tobytes() and not stored.flags.writeable
    other = gym.make("BasketThrow-v0").unwrapped.codec  # the default knots: not cached yet
    with pytest.raises(AssertionError, match="computed again"):
        library_box.library_box(other)


def test_unreadable_or_foreign_files_are_recomputed_and_the_cache_can_be_off(cache, monkeypatch):
    calls = []

    def compute():
        calls.append(1)
        return {"x": np.arange(3.0)}

    def read():
        return setup_cache.cached_arrays("probe", {"a": 1}, compute)

    path = setup_cache.setup_cache_path("probe", {"a": 1})
    assert path is not None and path.parent == cache
    read()
    path.write_bytes(b"cut short")
    np.testing.assert_array_equal(read()["x"], [0, 1, 2])
    assert len(calls) == 2
    # a file under the right name that holds another key is not used
    np.savez(path, x=np.zeros(3), __key__=np.array("{}"))
    np.testing.assert_array_equal(read()["x"], [0, 1, 2])
    assert len(calls) == 3
    read()
    assert len(calls) == 3
    # a stale entry (same function and arguments, other code) is removed when one is written
    stale = path.with_name(path.name.rsplit("-", 1)[0] + "-" + "0" * 32 + ".npz")
    stale.write_bytes(b"old")
    path.unlink()
    read()
    assert not stale.exists() and path.exists()
    monkeypatch.setenv("BASKET_THROW_CACHE", "off")
    assert setup_cache.setup_cache_path("probe", {"a": 1}) is None
    read()
    read()
    assert len(calls) == 6
