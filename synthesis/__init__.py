"""The paper's method: common knots, locally weighted regression and re-timing.

Needs only numpy and scipy (numba, if installed, speeds up ``synthesize_batch``: see
:mod:`synthesis.engine`); never imports MuJoCo. Modules whose names start with an
underscore are the solver's internals.
"""

from synthesis.bspline import SplineMovement
from synthesis.examples import SplineExamples
from synthesis.knots import fit_examples, select_common_knots
from synthesis.library import LibraryFormatError, MovementLibrary
from synthesis.lwr import LWRSynthesizer, SynthesisBatch
from synthesis.timing import TimingModel
from synthesis.validate import NotFittedError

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
