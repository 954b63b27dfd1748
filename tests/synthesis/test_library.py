import numpy as np
import pytest

from synthesis import LibraryFormatError, MovementLibrary


def test_save_load_round_trip(curved_library, tmp_path):
    path = curved_library.save(tmp_path / "lib.npz")
    loaded = MovementLibrary.load(path)
    np.testing.assert_array_equal(loaded.goals, curved_library.goals)
    np.testing.assert_array_equal(loaded.durations, curved_library.durations)
    assert loaded.dof_names == curved_library.dof_names
    assert loaded.space == "cartesian"
    for a, b in zip(loaded.trajectories, curved_library.trajectories, strict=True):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(loaded.times, curved_library.times, strict=True):
        np.testing.assert_array_equal(a, b)


def test_truncated_file_gives_a_clear_error(curved_library, tmp_path):
    path = curved_library.save(tmp_path / "lib.npz")
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(LibraryFormatError, match=r"lib\.npz"):
        MovementLibrary.load(path)


def _rewrite(path, **changes):
    with np.load(path, allow_pickle=False) as data:
        fields = {k: data[k] for k in data.files}
    fields.update(changes)
    np.savez(path, **fields)


def test_nan_in_file_names_the_field(curved_library, tmp_path):
    path = curved_library.save(tmp_path / "lib.npz")
    with np.load(path) as data:
        traj = data["trajectories"].copy()
    traj[10, 1] = np.nan
    _rewrite(path, trajectories=traj)
    with pytest.raises(LibraryFormatError, match="trajectories"):
        MovementLibrary.load(path)


def test_wrong_schema_version(curved_library, tmp_path):
    path = curved_library.save(tmp_path / "lib.npz")
    _rewrite(path, schema_version=np.array(99))
    with pytest.raises(LibraryFormatError, match="schema_version"):
        MovementLibrary.load(path)


def test_missing_file(tmp_path):
    with pytest.raises(LibraryFormatError, match="not a readable"):
        MovementLibrary.load(tmp_path / "nope.npz")


def test_save_is_atomic_and_leaves_no_temporary(curved_library, tmp_path):
    curved_library.save(tmp_path / "lib.npz")
    assert [p.name for p in tmp_path.iterdir()] == ["lib.npz"]


def test_validation_rejects_bad_inputs(curved_library):
    base = dict(
        goals=curved_library.goals,
        trajectories=curved_library.trajectories,
        durations=curved_library.durations,
        release_phases=curved_library.release_phases,
        space="cartesian",
        dof_names="xyz",
    )
    with pytest.raises(ValueError, match="space"):
        MovementLibrary(**{**base, "space": "polar"})
    with pytest.raises(ValueError, match="release_phases"):
        MovementLibrary(**{**base, "release_phases": np.ones(len(base["goals"]))})
    with pytest.raises(ValueError, match="dof_names"):
        MovementLibrary(**{**base, "dof_names": "xy"})
    times = [t[::-1] for t in curved_library.times]
    with pytest.raises(ValueError, match="increasing"):
        MovementLibrary(**base, times=times)


def test_finite_difference_velocities_are_accurate():
    t = np.linspace(0.0, 1.3, 651)
    p = np.column_stack([np.sin(t), t**3, np.cos(2 * t)])
    lib = MovementLibrary(
        goals=[[1.0, 2.0]],
        trajectories=[p],
        durations=[1.3],
        release_phases=[0.5],
        space="cartesian",
        dof_names="xyz",
    )
    exact = np.column_stack([np.cos(t), 3 * t**2, -2 * np.sin(2 * t)])
    np.testing.assert_allclose(lib.sample_velocities(0), exact, atol=1e-9)
