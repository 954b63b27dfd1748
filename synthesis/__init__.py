"""The paper's method: common knots, locally weighted regression and re-timing.

Needs only numpy and scipy (numba, if installed, speeds up ``synthesize_batch``: see
:mod:`synthesis.engine`); never imports MuJoCo. Modules whose names start with an
underscore are the solver's internals.

The public names below are imported when first used (PEP 562), so that ``import synthesis``
(and a package that needs one light module of it, e.g. an agent's loader) does not pay for
scipy until it is needed.
"""

import importlib
from typing import Any

_PUBLIC = {
    "LWRSynthesizer": "synthesis.lwr",
    "LibraryFormatError": "synthesis.library",
    "MovementLibrary": "synthesis.library",
    "NotFittedError": "synthesis.validate",
    "SplineExamples": "synthesis.examples",
    "SplineMovement": "synthesis.bspline",
    "SynthesisBatch": "synthesis.lwr",
    "TimingModel": "synthesis.timing",
    "fit_examples": "synthesis.knots",
    "select_common_knots": "synthesis.knots",
}
"""Each public name and the module that defines it."""

__version__ = "0.1.0"
"""The distribution's version: its one source (``pyproject.toml`` reads it from here)."""

__all__ = [
    "LWRSynthesizer",
    "LibraryFormatError",
    "MovementLibrary",
    "NotFittedError",
    "SplineExamples",
    "SplineMovement",
    "SynthesisBatch",
    "TimingModel",
    "fit_examples",
    "select_common_knots",
]


def __getattr__(name: str) -> Any:
    """A public name, imported from its module on first use."""
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'synthesis' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_PUBLIC])
