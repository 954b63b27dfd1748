"""The project's user cache folder (:func:`cache_dir`), and numba's cache in it: the
compiled kernels are cached there, never in the package's own folders.

numba's default writes its cache files (``*.nbi``, ``*.nbc``) into ``__pycache__`` beside
the source, that is into ``site-packages`` for an installed package, where they outlive an
uninstall and shadow an editable install of the same packages. Every ``@njit(cache=True)``
of the project goes through :func:`njit`, which first points numba's cache at
:func:`numba_cache_dir`:

- ``NUMBA_CACHE_DIR``, if the user set it: numba's own setting, left alone;
- else ``$BASKET_THROW_CACHE/numba``, else ``~/.cache/basket-throw/numba`` (the folder of
  the project's other caches, :func:`cache_dir`);
- ``BASKET_THROW_CACHE=off`` (any case) turns caching off: every process compiles.

Within the folder numba keeps one subfolder per source folder, so a checkout and an
installed copy never share files.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["CACHE_ENV", "CACHE_OFF", "cache_dir", "njit", "numba_cache_dir"]

CACHE_ENV = "BASKET_THROW_CACHE"
"""Environment variable naming the project's cache folder (or :data:`CACHE_OFF`)."""
CACHE_OFF = "off"
"""The value of :data:`CACHE_ENV` (any case) that turns the caches off."""


def cache_dir() -> Path | None:
    """The project's cache folder: ``$BASKET_THROW_CACHE``, else ``~/.cache/basket-throw``;
    None if the caches are off (``BASKET_THROW_CACHE=off``)."""
    value = os.environ.get(CACHE_ENV, "").strip()
    if value.lower() == CACHE_OFF:
        return None
    return Path(value).expanduser() if value else Path.home() / ".cache" / "basket-throw"


def numba_cache_dir() -> Path | None:
    """The folder numba caches the kernels in (see the module docstring); None if caching
    is off."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"])
    folder = cache_dir()
    return None if folder is None else folder / "numba"


def njit(*args: Any, cache: bool = False, **kwargs: Any) -> Callable:
    """``numba.njit``, its ``cache=True`` kept in :func:`numba_cache_dir` (or dropped when
    caching is off)."""
    import numba

    folder = numba_cache_dir() if cache else None
    if folder is not None and not os.environ.get("NUMBA_CACHE_DIR"):
        numba.config.CACHE_DIR = str(folder)
    return numba.njit(*args, cache=folder is not None, **kwargs)
