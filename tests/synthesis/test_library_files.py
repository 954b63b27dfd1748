"""Library files as untrusted bytes: every malformed file is a LibraryFormatError, sizes are
checked from the headers before anything is allocated, and nothing is ever unpickled."""

import functools
import os
import pickle
import tempfile
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest

from synthesis import LibraryFormatError, MovementLibrary
from synthesis import hostile_files as hostile

from .helpers import curved_shape, grid_goals, linear_duration, make_library


@functools.cache
def valid_file() -> bytes:
    """The bytes of a valid 4-example library sampled at 50 Hz (about 9 kB)."""
    library = make_library(grid_goals(2, 2), curved_shape, linear_duration, rate=50.0)
    with tempfile.TemporaryDirectory() as folder:
        return library.save(Path(folder) / "lib.npz").read_bytes()


@pytest.fixture
def small_file() -> bytes:
    return valid_file()


def _load(tmp_path, raw: bytes, **kwargs) -> MovementLibrary:
    path = tmp_path / "lib.npz"
    path.write_bytes(raw)
    return MovementLibrary.load(path, **kwargs)


class _Marker:
    """Unpickling this creates the file it names."""

    def __init__(self, path: str) -> None:
        self.path = path

    def __reduce__(self):
        return (open, (self.path, "w"))


def _cases(raw: bytes, marker: str) -> dict[str, tuple[bytes, str]]:
    """Hostile variants of the valid file ``raw`` and what their refusal says."""
    parts = hostile.members(raw)
    goals = hostile.arrays(raw)["goals"]

    def member(name: str, data: bytes) -> bytes:
        return hostile.archive({**parts, name: data})

    pickled = hostile.npy(np.array([_Marker(marker)], dtype=object))
    return {
        "8 TB array declared in 200 bytes": (
            member("goals", hostile.npy_with_header(hostile.header("<f8", (2**40, 1)))),
            "declares 8796093022208 bytes",
        ),
        "nested header": (
            member("goals", hostile.npy_with_header("(" * 400 + ")" * 400)),
            "header",
        ),
        "untokenizable header": (
            member("goals", hostile.npy_with_header("{'descr': '<f8', 'shape': ((((")),
            "TokenError",
        ),
        "header over 10 kB": (member("goals", hostile.npy_with_header(" " * 20_000)), "header"),
        "npy version 3": (
            member("goals", hostile.npy_with_header(hostile.header(), bytes(24), version=3)),
            "version",
        ),
        "negative shape": (
            member("goals", hostile.npy_with_header(hostile.header("<f8", (2, -2)))),
            "shape",
        ),
        "structured dtype": (
            member("goals", hostile.npy(np.zeros(2, [("a", "<f8")]))),
            "structured",
        ),
        "string descr": (
            member("goals", hostile.npy_with_header(hostile.header("[('a', '<f8')]", (1,)))),
            "descr",
        ),
        "short data": (
            member("goals", hostile.npy_with_header(hostile.header("<f8", (2, 2)), bytes(31))),
            "declares 32 bytes",
        ),
        "pickled object array": (member("goals", pickled), "dtype object"),
        "strings as sample counts": (
            hostile.with_arrays(raw, n_samples=np.array(["a", "b", "c", "d"])),
            "n_samples",
        ),
        "complex goals": (hostile.with_arrays(raw, goals=goals.astype(complex)), "complex"),
        "0-d times": (hostile.with_arrays(raw, times=np.array(3.0)), "times"),
        "sample counts that overflow": (
            hostile.with_arrays(raw, n_samples=np.full(4, 2**62)),
            "n_samples",
        ),
        "deeply nested meta": (
            hostile.with_arrays(raw, meta_json=np.array("[" * 100_000 + "]" * 100_000)),
            "meta_json",
        ),
        "meta not an object": (hostile.with_arrays(raw, meta_json=np.array("[1]")), "meta_json"),
        "meta not JSON": (hostile.with_arrays(raw, meta_json=np.array("{'a': 1}")), "meta_json"),
        "goals without coordinates": (
            hostile.with_arrays(raw, goals=np.zeros((4, 0))),
            "at least one coordinate",
        ),
        "encrypted member": (hostile.patch_directory(raw, "goals", flag_bits=1), "encrypted"),
        "unknown compression": (
            hostile.patch_directory(raw, "goals", compress_type=99),
            "compression method 99",
        ),
        "lzma member": (hostile.archive(parts, compression=zipfile.ZIP_LZMA), "compression"),
        "member twice": (hostile.archive(parts, duplicate="goals"), "twice"),
        "unexpected member": (member("extra", hostile.npy(np.zeros(2))), "extra.npy"),
        "missing member": (
            hostile.archive({k: v for k, v in parts.items() if k != "times"}),
            "'times' is missing",
        ),
        "other schema": (hostile.with_arrays(raw, schema_version=np.array(7)), "schema_version"),
        "empty file": (b"", "end record"),
        "random bytes": (np.random.default_rng(0).bytes(300), "end record"),
        "truncated": (raw[: len(raw) // 2], "end record"),
        "wrong crc": (hostile.flip_data_byte(raw, "trajectories"), "CRC"),
    }


CASES = list(_cases(valid_file(), "/nonexistent"))


@pytest.mark.parametrize("case", CASES)
def test_hostile_files_give_a_library_format_error_naming_the_file(
    small_file, tmp_path, case
) -> None:
    marker = tmp_path / "unpickled"
    raw, message = _cases(small_file, str(marker))[case]
    with pytest.raises(LibraryFormatError, match=message) as info:
        _load(tmp_path, raw)
    assert str(info.value).startswith(str(tmp_path / "lib.npz"))
    assert isinstance(info.value, ValueError) and not marker.exists()


def _peak_bytes(function) -> int:
    tracemalloc.start()
    try:
        function()
    except LibraryFormatError:
        pass
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def test_a_deflate_bomb_is_refused_from_the_zip_directory_without_decompressing(
    tmp_path,
) -> None:
    bomb = hostile.deflate_bomb("goals", 64 << 20)  # 64 MiB of zeros in about 65 kB
    assert len(bomb) < 100_000
    path = tmp_path / "bomb.npz"
    path.write_bytes(bomb)
    with pytest.raises(LibraryFormatError, match="declare 67108992 bytes uncompressed"):
        MovementLibrary.load(path, max_bytes=1 << 20)
    assert _peak_bytes(lambda: MovementLibrary.load(path, max_bytes=1 << 20)) < 1 << 20


def test_a_bomb_that_understates_its_size_is_cut_at_the_declared_size(tmp_path) -> None:
    bomb = hostile.patch_directory(hostile.deflate_bomb("goals", 64 << 20), "goals", file_size=999)
    path = tmp_path / "bomb.npz"
    path.write_bytes(bomb)
    with pytest.raises(LibraryFormatError, match="goals"):
        MovementLibrary.load(path)
    assert _peak_bytes(lambda: MovementLibrary.load(path)) < 1 << 20


def test_the_eight_terabyte_header_allocates_nothing(small_file, tmp_path) -> None:
    raw, _ = _cases(small_file, "/nonexistent")["8 TB array declared in 200 bytes"]
    path = tmp_path / "lib.npz"
    path.write_bytes(raw)
    assert _peak_bytes(lambda: MovementLibrary.load(path)) < 1 << 20


def test_files_larger_than_the_limit_are_refused_before_reading(small_file, tmp_path) -> None:
    with pytest.raises(LibraryFormatError, match="larger than the limit of 1000 bytes"):
        _load(tmp_path, small_file, max_bytes=1000)
    assert _load(tmp_path, small_file, max_bytes=len(small_file)).n_examples == 4


def test_what_is_not_a_regular_file_is_refused(tmp_path) -> None:
    for path in (tmp_path, "/dev/zero"):  # a folder, an endless device
        with pytest.raises(LibraryFormatError, match="not a regular file"):
            MovementLibrary.load(path)
    with pytest.raises(LibraryFormatError, match="not a readable library file"):
        MovementLibrary.load(tmp_path / "missing.npz")
    with pytest.raises(TypeError):
        MovementLibrary.load(3.5)


def test_every_valid_encoding_of_the_arrays_reads_back_equal(small_file, tmp_path) -> None:
    reference = _load(tmp_path, small_file)
    arrays = hostile.arrays(small_file)
    variants = {
        "deflated": hostile.archive(hostile.members(small_file), zipfile.ZIP_DEFLATED),
        "fortran order": hostile.with_arrays(small_file, goals=np.asfortranarray(arrays["goals"])),
        "big endian": hostile.with_arrays(small_file, times=arrays["times"].astype(">f8")),
        "npy version 2": hostile.archive(
            {
                **hostile.members(small_file),
                "goals": hostile.npy_with_header(
                    hostile.header("<f8", (4, 2)), arrays["goals"].tobytes(), version=2
                ),
            }
        ),
    }
    for name, raw in variants.items():
        loaded = _load(tmp_path, raw)
        np.testing.assert_array_equal(loaded.goals, reference.goals, err_msg=name)
        for a, b in zip(loaded.times, reference.times, strict=True):
            np.testing.assert_array_equal(a, b, err_msg=name)
    assert loaded.goals.flags.writeable


def test_loading_never_unpickles(tmp_path) -> None:
    marker = tmp_path / "ran"
    payload = pickle.dumps(_Marker(str(marker)))
    raw = hostile.archive({"goals": hostile.npy_with_header(hostile.header("|O", (1,)), payload)})
    with pytest.raises(LibraryFormatError, match="dtype object"):
        _load(tmp_path, raw)
    assert not marker.exists() and not os.path.exists(str(marker))
