"""On-disk cache of what a training run derives from the example library before it learns:
the coarse knots (:func:`~baselines.rl.config.coarse_knots`) and the examples' actions that
the library box is taken from (:func:`~baselines.rl.library_box.library_box`).

It lives beside the example libraries (:func:`throw_env.demos.cache.cache_dir`:
``$BASKET_THROW_CACHE``, else ``~/.cache/basket-throw``; ``BASKET_THROW_CACHE=off`` turns
both off) and is keyed like them: :func:`throw_env.demos.cache.cache_key` of the function
and its arguments (the design, the code and the package versions the library build depends
on), plus SciPy's version and a fingerprint of the code that derives the result from the library
(every ``synthesis`` module, the action codec and this package's config and library box). An entry
equals a fresh computation bit for bit; a file holds its own key and is used only if that
key is the one asked for.

Files are ``<function>-<arguments hash>-<rest hash>.npz`` (arrays only, no pickles), written
to a temporary name and moved into place; writing one removes the files of the same
function and arguments with another rest hash. A file that cannot be read is recomputed and
overwritten; a cache folder that cannot be written only costs the computation (with a
warning).
"""

from __future__ import annotations

import functools
import hashlib
import json
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

import synthesis
import throw_env.codec
from baselines.outputs import atomic_path
from throw_env.demos.cache import (
    CACHE_ENV,
    CACHE_OFF,
    cache_dir,
    cache_key,
    files_fingerprint,
    remove_stale,
)

__all__ = ["cached_arrays", "derivation_fingerprint", "setup_cache_path"]

_KEY = "__key__"
"""The entry of a cache file that holds its key (JSON text)."""
_HERE = Path(__file__).resolve().parent


def _source_files() -> list[Path]:
    """The files whose code turns a library into the cached results."""
    files = sorted(Path(synthesis.__file__).resolve().parent.glob("*.py"))
    files.append(Path(throw_env.codec.__file__).resolve())
    files += [_HERE / name for name in ("config.py", "library_box.py", "setup_cache.py")]
    return files


@functools.cache
def derivation_fingerprint() -> str:
    """SHA-256 (hex) of the source files of :func:`_source_files` (once per process)."""
    return files_fingerprint(_source_files())


def _key(function: str, arguments: Mapping) -> dict:
    import scipy

    return {
        **cache_key(function, arguments),
        "scipy": scipy.__version__,
        "derivation": derivation_fingerprint(),
    }


def _digest(record: object) -> str:
    text = json.dumps(record, sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def setup_cache_path(function: str, arguments: Mapping) -> Path | None:
    """The cache file of ``function`` with ``arguments`` (JSON-serializable, SI units);
    None if the cache is off."""
    directory = cache_dir()
    if directory is None:
        return None
    key = _key(function, arguments)
    rest = {name: value for name, value in key.items() if name not in ("function", "arguments")}
    return directory / f"{function}-{_digest(key['arguments'])}-{_digest(rest)}.npz"


def _read(path: Path, key_text: str) -> dict[str, np.ndarray] | None:
    """The arrays of the file at ``path`` if it holds the key ``key_text``, else None."""
    try:
        with np.load(path, allow_pickle=False) as data:
            if _KEY not in data.files or str(data[_KEY]) != key_text:
                return None
            return {name: data[name] for name in data.files if name != _KEY}
    except Exception:  # missing, truncated or not an .npz: recomputed
        return None


def cached_arrays(
    function: str, arguments: Mapping, compute: Callable[[], dict[str, np.ndarray]]
) -> dict[str, np.ndarray]:
    """The arrays ``compute()`` returns, read from the cache if it holds them for
    ``function`` with ``arguments``, else computed and stored there.

    Args:
        function: the name of the computation, e.g. ``"coarse_knots"``.
        arguments: its arguments, JSON-serializable, normalized (floats in SI units).
        compute: computes the arrays (called only on a miss); names must not start with
            ``__``.
    """
    path = setup_cache_path(function, arguments)
    if path is None:
        return compute()
    key_text = json.dumps(_key(function, arguments), sort_keys=True, allow_nan=False)
    found = _read(path, key_text)
    if found is not None:
        return found
    arrays = {name: np.asarray(value) for name, value in compute().items()}
    try:
        with atomic_path(path) as tmp:
            np.savez(tmp, **arrays, **{_KEY: np.array(key_text)})
    except OSError as exc:
        warnings.warn(
            f"cannot write the set-up cache {path} ({exc}); set {CACHE_ENV}={CACHE_OFF} to skip it",
            RuntimeWarning,
            stacklevel=2,
        )
    else:
        remove_stale(path)
    return arrays
