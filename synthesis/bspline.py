"""Quintic clamped B-splines on normalized time s in [0, 1] (the paper's Eq. 1).

Everything here is a thin layer over :class:`scipy.interpolate.BSpline`: the
basis, its design matrices (also of derivatives) and :class:`SplineMovement`,
a movement ``M(t) = sum_k b_k B_k(t / T)`` with a duration ``T`` (s) and a
release phase ``s_r``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from synthesis.validate import finite_array, numeric_array

if TYPE_CHECKING:
    import scipy.sparse as sp
    from scipy.interpolate import BSpline

DEGREE = 5
"""Spline degree used throughout (the paper's "fifth order" splines)."""


def clamped_knots(interior: np.ndarray | list[float] = ()) -> np.ndarray:
    """Clamped knot vector on [0, 1]: six zeros, the sorted interior knots (n,), six ones.

    Raises:
        ValueError: if the interior knots are not a finite 1-D array strictly inside (0, 1).
    """
    inner = np.sort(finite_array(interior, "interior knots", ("n",)))
    if inner.size and (inner[0] <= 0.0 or inner[-1] >= 1.0):
        raise ValueError("interior knots must lie strictly inside (0, 1)")
    return np.concatenate([np.zeros(DEGREE + 1), inner, np.ones(DEGREE + 1)])


def validate_knots(knots: np.ndarray) -> np.ndarray:
    """Return ``knots`` (n,) as a float array after checking it is a clamped quintic knot
    vector on [0, 1].

    Raises:
        ValueError: if ``knots`` is not a finite 1-D array of at least 12 values,
            non-decreasing, with six zeros first, six ones last and distinct interior knots
            strictly inside (0, 1).
    """
    t = finite_array(knots, "knots", ("n",))
    if t.size < 2 * (DEGREE + 1):
        raise ValueError(f"knots must hold at least {2 * (DEGREE + 1)} values, got {t.size}")
    if np.any(np.diff(t) < 0):
        raise ValueError("knots must be non-decreasing")
    if np.any(t[: DEGREE + 1] != 0.0) or np.any(t[-DEGREE - 1 :] != 1.0):
        raise ValueError("knots must be clamped: six zeros first and six ones last")
    inner = t[DEGREE + 1 : -DEGREE - 1]
    if inner.size and (inner[0] <= 0.0 or inner[-1] >= 1.0 or np.any(np.diff(inner) <= 0)):
        raise ValueError("interior knots must be distinct and strictly inside (0, 1)")
    return t


def basis_count(knots: np.ndarray) -> int:
    """Number N of quintic B-spline basis functions on ``knots`` (n,): n - 6."""
    return len(knots) - DEGREE - 1


def design_matrix(s: np.ndarray, knots: np.ndarray, derivative: int = 0) -> sp.csr_array:
    """Sparse (n, N) matrix of the basis (or its ``derivative``-th s-derivative) at phases ``s``.

    ``s`` (any shape, read flattened) must lie in [0, 1]. Derivatives use the exact identity
    that the derivative of a degree-5 B-spline basis is a fixed linear map of the degree-4
    basis on the inner knots.

    Raises:
        ValueError: if a phase is not finite or lies outside [0, 1].
    """
    import scipy.sparse as sp  # scipy is imported where a spline is first used
    from scipy.interpolate import BSpline

    s = finite_array(s, "phases s").ravel()
    if s.size and (s.min() < 0.0 or s.max() > 1.0):
        raise ValueError("phases s must lie inside [0, 1]")
    n_basis = basis_count(knots)
    if derivative == 0:
        return sp.csr_array(BSpline.design_matrix(s, knots, DEGREE))
    # The nu-th derivative of sum_k c_k B_k is a spline of degree 5 - nu whose coefficients are
    # a linear map of c; applying it to the identity gives that map explicitly.
    deriv = BSpline(knots, np.eye(n_basis), DEGREE).derivative(derivative)
    lower = BSpline.design_matrix(s, deriv.t, DEGREE - derivative)
    return sp.csr_array(lower @ sp.csr_array(deriv.c[: lower.shape[1]]))


def check_times(t: float | np.ndarray, duration: float) -> np.ndarray:
    """Times ``t`` (s, any shape) as a float array clipped to [0, T], T = ``duration`` (s).

    Raises:
        ValueError: if a time is not finite or lies outside [0, T] by more than rounding
            (1e-12 T).
    """
    t = finite_array(t, "times t")
    tol = 1e-12 * duration
    if t.size and (t.min() < -tol or t.max() > duration + tol):
        raise ValueError(f"times must lie in [0, T={duration:.6g} s]")
    return np.clip(t, 0.0, duration)


def _real(value: object, name: str) -> float:
    """``value`` as a Python float, if it is one real number (TypeError, ValueError else)."""
    if type(value) is float:
        return value
    array = numeric_array(value, name, "a real number")
    if array.shape != ():
        raise ValueError(f"{name} must be a real number, got shape {array.shape}")
    return float(array)


@dataclass(frozen=True, eq=False)
class SplineMovement:
    """A movement ``M(t) = sum_k b_k B_k(t / T)`` with a release at ``t = s_r T``.

    Attributes:
        knots: clamped quintic knot vector on normalized time [0, 1].
        coefficients: (N, D) spline coefficients, in the units of the trajectory
            (m for Cartesian space, rad for joint space).
        duration: T, the movement's duration (s).
        release_phase: s_r in (0, 1), the normalized time at which the ball leaves the hand.

    Raises:
        TypeError: if the knots, coefficients, duration or release phase are not real
            numbers.
        ValueError: if the knots are not a clamped quintic vector on [0, 1], the
            coefficients not a finite (N, D) array, the duration not positive or the release
            phase not inside (0, 1).
    """

    knots: np.ndarray
    coefficients: np.ndarray
    duration: float
    release_phase: float

    def __post_init__(self) -> None:
        knots = validate_knots(self.knots)
        coef = finite_array(self.coefficients, "coefficients", (basis_count(knots), "D"))
        object.__setattr__(self, "knots", knots)
        object.__setattr__(self, "coefficients", coef)
        self._set_timing(self.duration, self.release_phase)

    def _set_timing(self, duration: float, phase: float) -> None:
        duration, phase = _real(duration, "duration"), _real(phase, "release_phase")
        if not np.isfinite(duration) or duration <= 0.0:
            raise ValueError(f"duration must be a positive number of seconds, got {duration}")
        if not 0.0 < phase < 1.0:
            raise ValueError(f"release_phase must be inside (0, 1), got {phase}")
        object.__setattr__(self, "duration", duration)
        object.__setattr__(self, "release_phase", phase)

    @classmethod
    def from_checked(
        cls, knots: np.ndarray, coefficients: np.ndarray, duration: float, release_phase: float
    ) -> SplineMovement:
        """Construct without re-validating ``knots`` (already validated) and ``coefficients``
        ((N, D) float, finite: e.g. a synthesizer's solution); timing is still checked."""
        movement = object.__new__(cls)
        object.__setattr__(movement, "knots", knots)
        object.__setattr__(movement, "coefficients", coefficients)
        movement._set_timing(duration, release_phase)
        return movement

    @cached_property
    def _spline(self) -> BSpline:
        from scipy.interpolate import BSpline

        return BSpline(self.knots, self.coefficients, DEGREE, extrapolate=False)

    @property
    def n_basis(self) -> int:
        """Number N of basis functions."""
        return self.coefficients.shape[0]

    @property
    def n_dof(self) -> int:
        """Dimension D of the trajectory."""
        return self.coefficients.shape[1]

    @property
    def release_time(self) -> float:
        """Release instant s_r * T (s)."""
        return self.release_phase * self.duration

    def _phase(self, t: float | np.ndarray) -> np.ndarray:
        return check_times(t, self.duration) / self.duration

    def _evaluate(self, t: float | np.ndarray, nu: int) -> np.ndarray:
        values = self._spline(self._phase(t), nu) / self.duration**nu
        return np.asarray(values)

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """Position at times ``t`` (s): scalar -> (D,), array (n,) -> (n, D)."""
        return self._evaluate(t, 0)

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """Velocity at times ``t`` (s), per second: scalar -> (D,), (n,) -> (n, D)."""
        return self._evaluate(t, 1)

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        """Acceleration at times ``t`` (s), per second squared: scalar -> (D,), (n,) -> (n, D)."""
        return self._evaluate(t, 2)

    def states(self, times: np.ndarray, start: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions and velocities (per second) at ``times`` (s, (n,)) and accelerations (per
        second squared) at ``times[start:]``: :meth:`position`, :meth:`velocity` and
        :meth:`acceleration` there, bit for bit, from one check of the times (the three
        would check, clip and normalize them thrice; the controller's plan needs all three).

        Raises:
            ValueError: as :meth:`position`, for times outside [0, T].
        """
        phase, spline, duration = self._phase(times), self._spline, self.duration
        return (
            spline(phase, 0) / duration**0,
            spline(phase, 1) / duration**1,
            spline(phase[start:], 2) / duration**2,
        )

    def release_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Position and velocity (per second) at the release instant, each (D,)."""
        t_r = self.release_time
        return self.position(t_r), self.velocity(t_r)
