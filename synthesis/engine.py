"""Which code solves many goals at once: compiled kernels (numba) or numpy.

``synthesize_batch`` of :class:`synthesis.LWRSynthesizer` takes ``engine="auto"``
(the compiled kernels of :mod:`synthesis.compiled` if numba is installed, else numpy),
``"numba"`` or ``"numpy"``; both give the same movements to rounding (1e-12 relative).
numba is the optional extra ``fast``; the package itself needs only numpy and scipy.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from types import ModuleType

import numpy as np

ENGINES = ("auto", "numba", "numpy")


def compiled_kernels(engine: str = "auto") -> ModuleType | None:
    """The compiled kernels for ``engine`` ("auto": numba if installed), or None for numpy.

    Raises:
        ValueError: for an unknown engine.
        ImportError: for engine "numba" when numba is not installed.
    """
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    if engine == "numpy":
        return None
    try:
        from synthesis import compiled
    except ImportError as error:
        if engine == "numba":
            raise ImportError(
                "engine='numba' needs numba: pip install 'basket-throw[fast]'"
            ) from error
        return None
    return compiled


def run_in_slices(work: Callable[[int, int], None], total: int, min_slice: int = 512) -> None:
    """Call ``work(start, stop)`` over [0, total) in slices, on one thread per core."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    workers = max(1, min(cores or 1, total // min_slice))
    bounds = np.linspace(0, total, workers + 1).astype(int)
    if workers == 1:
        work(0, total)
        return
    with ThreadPoolExecutor(max_workers=workers) as pool:
        list(pool.map(lambda ends: work(*ends), itertools.pairwise(bounds)))
