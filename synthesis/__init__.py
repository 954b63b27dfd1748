"""The paper's method: common knots, locally weighted regression and re-timing.

Pure numpy/scipy; never imports MuJoCo.
"""

from synthesis.bspline import SplineMovement
from synthesis.library import LibraryFormatError, MovementLibrary

__all__ = ["LibraryFormatError", "MovementLibrary", "SplineMovement"]
