"""The synthesizer variants: the paper's LWR (:data:`PAPER_LWR`) and its variants, Eq. 5
coefficient interpolation and the nearest example, each a named :class:`Method`. The
experiments compare them; a residual agent (:mod:`baselines.rl.residual`) corrects one."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from synthesis.bspline import DEGREE
from throw_env.demos import release_at_samples

if TYPE_CHECKING:
    from synthesis.library import MovementLibrary

__all__ = [
    "METHODS",
    "PAPER_LWR",
    "SAMPLED_RELEASE_NAME",
    "TUNED_KERNEL_SCALE",
    "TUNED_NAME",
    "Method",
    "interior_knots",
    "method_named",
]

TUNED_KERNEL_SCALE = 1.3
"""Kernel scale of the tuned locally linear LWR (Eq. 8's factor; the paper's is 2)."""
TUNED_NAME = f"LWR locally linear, kernel {TUNED_KERNEL_SCALE}"
SAMPLED_RELEASE_NAME = "LWR (paper), examples' release at the nearest 500 Hz sample"


@dataclass(frozen=True)
class Method:
    """A synthesizer configuration in the tables.

    Attributes:
        name: the row label.
        make: builds the synthesizer from (velocities, knots).
        paper: True for the paper's own method (its numbers are printed beside).
        uses_velocities: False when the velocity flag makes no difference.
        prepare: applied to the library before fitting (e.g. ``release_at_samples``).
    """

    name: str
    make: Callable[[bool, np.ndarray], Any]
    paper: bool = False
    uses_velocities: bool = True
    prepare: Callable[[MovementLibrary], MovementLibrary] | None = None

    def fitted(self, velocities: bool, knots: np.ndarray, library: MovementLibrary) -> Any:
        """The synthesizer made with (velocities, knots), fitted on the (prepared) library."""
        return self.make(velocities, knots).fit(self.prepare(library) if self.prepare else library)


def _lwr(local: str, **kwargs: Any) -> Callable[[bool, np.ndarray], Any]:
    """The maker of an LWR synthesizer with these settings (scipy imported when it makes
    one, not when this module is imported)."""

    def make(velocities: bool, knots: np.ndarray) -> Any:
        from synthesis.lwr import LWRSynthesizer
        from synthesis.timing import TimingModel

        timing = kwargs.get("timing_spacing")
        more = {k: v for k, v in kwargs.items() if k != "timing_spacing"}
        if timing is not None:
            more["timing"] = TimingModel(knot_spacing=timing)
        return LWRSynthesizer(local, velocities, knots=knots, **more)

    return make


def _interpolator(name: str) -> Callable[[bool, np.ndarray], Any]:
    """The maker of :mod:`baselines.interpolation`'s ``name`` on the given knots."""

    def make(velocities: bool, knots: np.ndarray) -> Any:
        from baselines import interpolation

        return getattr(interpolation, name)(knots=knots)

    return make


PAPER_LWR = Method("LWR (paper, Eq. 6)", _lwr("constant"), paper=True)
"""The paper's LWR (Eq. 6, locally constant), the first row of every table."""
METHODS = (
    PAPER_LWR,
    Method(SAMPLED_RELEASE_NAME, _lwr("constant"), paper=True, prepare=release_at_samples),
    Method("LWR (paper) with a fixed 1 m timing basis", _lwr("constant", timing_spacing=1.0)),
    Method("LWR locally linear", _lwr("linear")),
    Method(TUNED_NAME, _lwr("linear", kernel_scale=TUNED_KERNEL_SCALE)),
    Method(
        "Eq. 5 coefficient interpolation",
        _interpolator("CoefficientInterpolator"),
        uses_velocities=False,
    ),
    Method("nearest example", _interpolator("NearestExample"), uses_velocities=False),
)


def method_named(name: str) -> Method:
    """The method of :data:`METHODS` labelled ``name``.

    Raises:
        ValueError: if no method has that label.
    """
    for method in METHODS:
        if method.name == name:
            return method
    raise ValueError(f"no method named {name!r}; the methods are {[m.name for m in METHODS]}")


def interior_knots(knots: np.ndarray) -> int:
    """Number of interior knots of a clamped quintic knot vector."""
    return len(knots) - 2 * (DEGREE + 1)
