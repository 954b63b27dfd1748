"""Which code solves many goals at once: compiled kernels (numba) or numpy.

``synthesize_batch`` of :class:`synthesis.LWRSynthesizer` takes ``engine="auto"``
(the compiled kernels if numba is installed, else numpy), ``"numba"`` or ``"numpy"``;
both give the same movements to rounding (1e-12 relative). numba is the optional extra
``fast``; the package itself needs only numpy and scipy.
"""

from __future__ import annotations

from types import ModuleType

ENGINES = ("auto", "numba", "numpy")


def compiled_kernels(engine: str = "auto") -> ModuleType | None:
    """The compiled kernels for ``engine`` ("auto": numba if installed), or None for numpy.

    ``compiled_kernels() is None`` tells whether ``engine="auto"`` runs numpy.

    Raises:
        ValueError: for an unknown engine.
        ImportError: for engine "numba" when numba is not installed.
    """
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    if engine == "numpy":
        return None
    try:
        from synthesis import _compiled
    except ImportError as error:
        if engine == "numba":
            raise ImportError(
                "engine='numba' needs numba: pip install 'basket-throw[fast]'"
            ) from error
        return None
    return _compiled
