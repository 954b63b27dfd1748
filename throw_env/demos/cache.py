"""An on-disk cache of built example libraries.

Building the joint-space libraries runs inverse kinematics on every sample (seconds for the
paper's 45 examples), so :func:`~throw_env.demos.make_library` and
:func:`~throw_env.demos.floor_library` store what they build and read it back next time. A
library read from the cache equals a fresh build bit for bit (arrays and ``meta``).

Where: the folder named by the environment variable ``BASKET_THROW_CACHE``, else
``~/.cache/basket-throw``. ``BASKET_THROW_CACHE=off`` (any case) turns the cache off: every
call builds.

Key: a SHA-256 of a JSON record (see :func:`cache_key`) that holds the building function and
its arguments, :data:`~throw_env.demos.design.DESIGN_VERSION`, the design's parameters, the
entry angle, the IK tolerances, the library file's schema version, the versions of Python,
NumPy and MuJoCo, and a fingerprint of the code and the arm's model the build runs (the
source files of :mod:`throw_env.demos`, the ballistics, the task, the arm and its MJCF
assets, and the library format): editing any of them makes a new key. A file is named
``<function>-<arguments hash>-<rest hash>.npz``; writing one removes the files of the same
function and arguments with another rest hash (stale builds).

Files are written by :meth:`synthesis.library.MovementLibrary.save` (``.npz`` without
pickles, to a temporary file renamed into place, so processes that write the same key at
once are safe) and read by :meth:`~synthesis.library.MovementLibrary.load`. A file that
cannot be read is rebuilt and overwritten; a cache folder that cannot be written only costs
the rebuild (with a warning).
"""

from __future__ import annotations

import functools
import hashlib
import json
import sys
import warnings
from collections.abc import Callable, Iterable, Mapping
from importlib import metadata
from pathlib import Path

import numpy as np

import synthesis.library
from synthesis.library import SCHEMA_VERSION, MovementLibrary
from synthesis.user_cache import CACHE_ENV, CACHE_OFF, cache_dir
from throw_env.demos.design import DESIGN_VERSION, ENTRY_ANGLE, design_parameters
from throw_env.demos.joint import JOINT_IK_STEP_TOL, JOINT_IK_TOL, MAX_IK_RESIDUAL

__all__ = [
    "CACHE_ENV",
    "CACHE_OFF",
    "cache_dir",
    "cache_key",
    "cache_path",
    "cached_library",
    "code_fingerprint",
]

_THROW_ENV = Path(__file__).resolve().parent.parent


def _source_files() -> list[Path]:
    """The files whose contents a built library depends on."""
    files = sorted((_THROW_ENV / "demos").glob("*.py"))
    files += [_THROW_ENV / name for name in ("ballistics.py", "task.py", "arm.py")]
    files += sorted((_THROW_ENV / "assets").glob("*.xml"))
    files.append(Path(synthesis.library.__file__).resolve())
    return files


def files_fingerprint(paths: Iterable[Path]) -> str:
    """SHA-256 (hex) of the names and bytes of ``paths`` (an unreadable file counts as such)."""
    digest = hashlib.sha256()
    for path in paths:
        digest.update(path.name.encode() + b"\0")
        try:
            digest.update(path.read_bytes())
        except OSError:
            digest.update(b"<unreadable>")
        digest.update(b"\0")
    return digest.hexdigest()


@functools.cache
def code_fingerprint() -> str:
    """SHA-256 (hex) of the source files and the arm's model files a library build runs
    (computed once per process)."""
    return files_fingerprint(_source_files())


def _version(package: str) -> str:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return "not installed"


def cache_key(function: str, arguments: Mapping) -> dict:
    """The JSON record that identifies a build: ``function`` called with ``arguments``
    (JSON-serializable; lengths in m, rates in Hz), and everything the result depends on."""
    return {
        "function": function,
        "arguments": dict(arguments),
        "design_version": DESIGN_VERSION,
        "design": design_parameters(),
        "entry_angle_rad": ENTRY_ANGLE,
        "ik": {
            "tol_m": JOINT_IK_TOL,
            "step_tol_rad": JOINT_IK_STEP_TOL,
            "max_residual_m": MAX_IK_RESIDUAL,
        },
        "library_schema": SCHEMA_VERSION,
        "python": list(sys.version_info[:3]),
        "numpy": np.__version__,
        "mujoco": _version("mujoco"),
        "code": code_fingerprint(),
    }


def _digest(record: object) -> str:
    text = json.dumps(record, sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def cache_path(function: str, arguments: Mapping, directory: Path | None = None) -> Path | None:
    """The cache file of a build (see :func:`cache_key`) in ``directory`` (default:
    :func:`cache_dir`); None if the cache is off."""
    directory = cache_dir() if directory is None else Path(directory)
    if directory is None:
        return None
    key = cache_key(function, arguments)
    rest = {name: value for name, value in key.items() if name not in ("function", "arguments")}
    return directory / f"{function}-{_digest(key['arguments'])}-{_digest(rest)}.npz"


def remove_stale(path: Path) -> None:
    """Remove the cache files of the same function and arguments as ``path`` but another
    design, code or package version."""
    prefix = path.name.rsplit("-", 1)[0] + "-"
    for other in path.parent.glob(f"{prefix}*.npz"):
        if other != path:
            try:
                other.unlink(missing_ok=True)
            except OSError:
                pass  # another process's, or not ours to remove: harmless


def cached_library(
    function: str, arguments: Mapping, build: Callable[[], MovementLibrary]
) -> MovementLibrary:
    """The library that ``build()`` returns, read from the cache if it holds the build of
    ``function`` with ``arguments``, else built and stored there.

    Args:
        function: the name of the building function, e.g. ``"make_library"``.
        arguments: its arguments, JSON-serializable, normalized (floats in SI units).
        build: builds the library (called only on a miss).
    """
    path = cache_path(function, arguments)
    if path is None:
        return build()
    try:
        library = MovementLibrary.load(path)
    except Exception:
        pass  # missing, truncated, of another schema or otherwise unreadable: rebuilt below
    else:
        if library.meta.get("version") == DESIGN_VERSION:
            return library
    library = build()
    try:
        library.save(path)
    except OSError as exc:
        warnings.warn(
            f"cannot write the library cache {path} ({exc}); set {CACHE_ENV}={CACHE_OFF} "
            f"to skip it",
            RuntimeWarning,
            stacklevel=3,
        )
    else:
        remove_stale(path)
    return library
