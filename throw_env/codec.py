"""The action codec of ``BasketThrow-v0``: a whole movement <-> a vector in [-1, 1].

An action is a joint-space movement: the quintic B-spline coefficients of the 7 joints on
a fixed knot vector (N per joint, joint-major; by default the env's pinned
:data:`DEFAULT_KNOTS`), the duration T (s) and the release phase s_r, each mapped affinely
from [-1, 1] to its physical range (the joint's limits (rad), ``duration_range`` (s),
``release_phase_range``). B-splines lie in the convex hull of their
coefficients, so a decoded trajectory stays within the joint limits.

:class:`SplineActionCodec` is that map (one movement or a batch, both ways) and its JSON
record; :class:`ActionBox` is a sub-box of the action space (e.g. the region the example
throws span) mapped affinely onto [-1, 1], for agents that act inside it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from gymnasium import spaces

from synthesis.bspline import DEGREE, SplineMovement, basis_count, clamped_knots, validate_knots

if TYPE_CHECKING:
    from synthesis.lwr import SynthesisBatch
from synthesis.validate import numeric_array

__all__ = [
    "ACTION_TOLERANCE",
    "DEFAULT_INTERIOR_KNOTS",
    "DEFAULT_KNOTS",
    "DURATION_RANGE",
    "RELEASE_PHASE_RANGE",
    "ActionBox",
    "SplineActionCodec",
]

DURATION_RANGE = (0.3, 1.6)
"""Default bounds (s) of the movement duration T encoded by the action."""
RELEASE_PHASE_RANGE = (0.3, 0.8)
"""Default bounds of the release phase s_r encoded by the action."""
ACTION_TOLERANCE = 1e-6
"""Actions may exceed [-1, 1] by this much (float rounding of a caller's affine map); they
are clipped to the box before decoding. Anything further out is refused."""
DEFAULT_INTERIOR_KNOTS: tuple[float, ...] = (
    0.08118811881188118,
    0.17346938775510207,
    0.241635687732342,
    0.24669603524229075,
    0.2518518518518518,
    0.2576419213973799,
    0.2633663366336634,
    0.26930693069306927,
    0.2752475247524752,
    0.28118811881188116,
    0.2871287128712871,
    0.295049504950495,
    0.30978260869565216,
    0.326530612244898,
    0.33333333333333337,
    0.34438775510204084,
    0.3520408163265306,
    0.37244897959183676,
    0.4209183673469388,
    0.5502183406113538,
    0.5567685589519651,
    0.5633187772925764,
    0.5698689956331878,
    0.5764192139737991,
    0.5843520782396088,
    0.5916870415647921,
    0.5981481481481481,
    0.6055555555555555,
    0.6141304347826086,
    0.6211453744493393,
    0.6303797468354431,
    0.6377952755905512,
    0.6428571428571429,
    0.6544715447154471,
    0.6694560669456067,
    0.6746724890829695,
    0.7092592592592593,
    0.765079365079365,
    0.8091286307053942,
    0.826530612244898,
    0.9336734693877551,
    0.9566326530612246,
)
"""Interior knots of :data:`DEFAULT_KNOTS` (normalized time, strictly increasing in (0, 1))."""

DEFAULT_KNOTS: np.ndarray = clamped_knots(DEFAULT_INTERIOR_KNOTS)
"""The env's pinned default knot vector: clamped quintic on [0, 1] (six zeros, the interior
knots, six ones). It is what :class:`synthesis.lwr.LWRSynthesizer` selects with its default
options on the paper's 0.5 m joint-space library,
``synthesis.knots.select_common_knots(throw_env.demos.make_library(0.5, space="joint"))``:
42 interior knots, N = 48 basis functions per joint, so the default action has
7 N + 2 = 338 dimensions. It is a literal, not recomputed at import, so that the action
space of ``BasketThrow-v0`` stays fixed even if the designer or the knot selection changes;
``tests/throw_env/test_joint_demos.py`` checks that it still equals the selection."""
DEFAULT_KNOTS.flags.writeable = False

_ENCODE_TOLERANCE = 1e-9
"""A movement may exceed the physical bounds by this fraction of the range (rounding)."""
_KNOT_ATOL = 1e-12


def _float_pair(name: str, value: Sequence[float]) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be two numbers (lo, hi), got {value!r}") from None
    return lo, hi


def _knots_equal(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.allclose(a, b, rtol=0.0, atol=_KNOT_ATOL))


def _refinement(coarse: np.ndarray, fine: np.ndarray) -> list[float] | None:
    """The knots to insert into ``coarse`` to obtain ``fine``; None if ``fine`` does not
    contain every knot of ``coarse`` (with multiplicity)."""
    missing: list[float] = []
    i = 0
    for knot in fine:
        if i < len(coarse) and abs(coarse[i] - knot) <= _KNOT_ATOL:
            i += 1
        else:
            missing.append(float(knot))
    return missing if i == len(coarse) else None


class SplineActionCodec:
    """The affine map between movements and actions in [-1, 1]^(n_dof N + 2).

    Args:
        knots: the clamped quintic knot vector on [0, 1]; N = ``len(knots) - 6``.
        joint_lower, joint_upper: (n_dof,) joint limits (rad), the coefficients' ranges.
        duration_range: bounds of T (s), 0 < lo < hi.
        release_phase_range: bounds of s_r, 0 < lo < hi < 1.

    Layout of an action: entries ``j N .. j N + N - 1`` are joint j's coefficients, entry
    ``n_dof N`` is T and entry ``n_dof N + 1`` is s_r.
    """

    def __init__(
        self,
        knots: np.ndarray,
        joint_lower: np.ndarray,
        joint_upper: np.ndarray,
        duration_range: Sequence[float] = DURATION_RANGE,
        release_phase_range: Sequence[float] = RELEASE_PHASE_RANGE,
    ) -> None:
        self.knots = validate_knots(knots).copy()
        self.knots.flags.writeable = False
        lower = np.array(numeric_array(joint_lower, "joint_lower"), dtype=float).ravel()
        upper = np.array(numeric_array(joint_upper, "joint_upper"), dtype=float).ravel()
        if lower.shape != upper.shape or lower.size == 0:
            raise ValueError("joint_lower and joint_upper must be (n_dof,) arrays of one size")
        if not (
            np.all(np.isfinite(lower)) and np.all(np.isfinite(upper)) and np.all(lower < upper)
        ):
            raise ValueError("joint limits must be finite with lower < upper (rad)")
        t_lo, t_hi = _float_pair("duration_range", duration_range)
        s_lo, s_hi = _float_pair("release_phase_range", release_phase_range)
        if not (0.0 < t_lo < t_hi and math.isfinite(t_hi)):
            raise ValueError(f"duration_range must be 0 < lo < hi (s), got {duration_range}")
        if not (0.0 < s_lo < s_hi < 1.0):
            raise ValueError(
                f"release_phase_range must be 0 < lo < hi < 1, got {release_phase_range}"
            )
        self.joint_lower, self.joint_upper = lower, upper
        self.joint_lower.flags.writeable = self.joint_upper.flags.writeable = False
        self.duration_range = (t_lo, t_hi)
        self.release_phase_range = (s_lo, s_hi)
        self.n_basis = basis_count(self.knots)
        self.n_dof = lower.size
        self.low = np.concatenate([np.repeat(lower, self.n_basis), [t_lo, s_lo]])
        """(n_dof N + 2,) physical value of action -1 per entry (rad, ..., s, -)."""
        self.high = np.concatenate([np.repeat(upper, self.n_basis), [t_hi, s_hi]])
        """(n_dof N + 2,) physical value of action +1 per entry."""
        self.low.flags.writeable = self.high.flags.writeable = False

    # ------------------------------------------------------------------ facts
    @property
    def size(self) -> int:
        """Number of action entries, n_dof N + 2."""
        return self.n_dof * self.n_basis + 2

    @property
    def action_space(self) -> spaces.Box:
        """``Box(-1, 1, (n_dof N + 2,), float32)``."""
        return spaces.Box(-1.0, 1.0, (self.size,), np.float32)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SplineActionCodec):
            return NotImplemented
        return (
            _knots_equal(self.knots, other.knots)
            and np.array_equal(self.low, other.low)
            and np.array_equal(self.high, other.high)
        )

    def __repr__(self) -> str:
        return (
            f"SplineActionCodec({len(self.knots) - 2 * (DEGREE + 1)} interior knots, "
            f"{self.n_dof} DoF, {self.size} action entries, T in {self.duration_range} s, "
            f"s_r in {self.release_phase_range})"
        )

    # --------------------------------------------------------------- decoding
    def check_actions(self, actions: Any, batched: bool = False) -> np.ndarray:
        """``actions`` as float64 (D,) (or (Q, D) if ``batched``) clipped to [-1, 1].

        Raises:
            TypeError: if ``actions`` is not real numbers (complex, strings, objects, a
                tensor that requires grad).
            ValueError: on a ragged or wrongly shaped action, NaN/inf, or values outside
                [-1, 1] by more than :data:`ACTION_TOLERANCE`.
        """
        shape = ("Q", self.size) if batched else (self.size,)
        a = numeric_array(actions, "action", f"a numeric array of shape {shape}")
        if a.ndim != len(shape) or a.shape[-1] != self.size:
            raise ValueError(f"action must have shape {shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError("action holds NaN or infinite values")
        if np.any(np.abs(a) > 1.0 + ACTION_TOLERANCE):
            raise ValueError("action values must lie in [-1, 1] (the action space's box)")
        return np.clip(a, -1.0, 1.0)

    def _physical(self, actions: np.ndarray) -> np.ndarray:
        return self.low + 0.5 * (actions + 1.0) * (self.high - self.low)

    def decode(self, action: np.ndarray) -> SplineMovement:
        """The movement (joint space, rad) that an action (D,) in [-1, 1] stands for."""
        x = self._physical(self.check_actions(action))
        n = self.n_basis
        coefficients = np.ascontiguousarray(x[: self.n_dof * n].reshape(self.n_dof, n).T)
        # the knots were checked once (the codec's), the coefficients are finite and (N, 7)
        return SplineMovement.from_checked(self.knots, coefficients, float(x[-2]), float(x[-1]))

    def decode_batch(self, actions: np.ndarray) -> SynthesisBatch:
        """The movements of actions (Q, D): coefficients (Q, N, n_dof) (rad), T (Q,) (s),
        s_r (Q,); row i equals ``decode(actions[i])`` bit for bit."""
        x = self._physical(self.check_actions(actions, batched=True))
        n = self.n_basis
        coefficients = x[:, : self.n_dof * n].reshape(len(x), self.n_dof, n).transpose(0, 2, 1)
        from synthesis.lwr import SynthesisBatch

        return SynthesisBatch(self.knots, np.ascontiguousarray(coefficients), x[:, -2], x[:, -1])

    # --------------------------------------------------------------- encoding
    def on_knots(self, movement: SplineMovement) -> SplineMovement:
        """``movement`` on the codec's knots: itself if they are its knots, exactly by knot
        insertion if the codec's knots refine the movement's.

        Raises:
            ValueError: if the codec's knots do not contain the movement's.
        """
        if _knots_equal(movement.knots, self.knots):
            return movement
        insert = _refinement(np.asarray(movement.knots), self.knots)
        if insert is None:
            raise ValueError(
                f"the movement's knot vector ({len(movement.knots)} knots) is neither the "
                f"codec's ({len(self.knots)} knots) nor refined by it: fit the synthesizer on "
                f"the codec's knots, LWRSynthesizer(knots=env.unwrapped.codec.knots), or make "
                f"the env on the movement's knots, gym.make(..., knots=synthesizer.knots)"
            )
        from scipy.interpolate import BSpline  # (only knot insertion needs it here)

        spline = BSpline(np.asarray(movement.knots), movement.coefficients, DEGREE)
        for knot in insert:
            spline = spline.insert_knot(knot)
        return SplineMovement(self.knots, spline.c, movement.duration, movement.release_phase)

    def _normalized(self, movements: Sequence[SplineMovement]) -> np.ndarray:
        rows = []
        for movement in movements:
            if not isinstance(movement, SplineMovement):
                raise TypeError(f"expected a SplineMovement, got {type(movement).__name__}")
            if movement.n_dof != self.n_dof:
                raise ValueError(
                    f"the movement must be in joint space ({self.n_dof} DoF), got "
                    f"{movement.n_dof} dimensions"
                )
            m = self.on_knots(movement)
            rows.append(np.concatenate([m.coefficients.T.ravel(), [m.duration, m.release_phase]]))
        x = np.array(rows, dtype=float).reshape(len(rows), self.size)
        return 2.0 * (x - self.low) / (self.high - self.low) - 1.0, x

    def _outside(self, a: np.ndarray, x: np.ndarray) -> str | None:
        """What lies outside the box in the normalized row ``a`` (physical ``x``), or None."""
        bad = np.flatnonzero(np.abs(a) > 1.0 + _ENCODE_TOLERANCE)
        if not bad.size:
            return None
        i, n = int(bad[0]), self.n_basis
        if i < self.n_dof * n:
            return (
                f"coefficient {i % n} of joint {i // n} = {x[i]:.4f} rad outside its limits "
                f"[{self.low[i]:.3f}, {self.high[i]:.3f}]"
            )
        if i == self.n_dof * n:
            return f"duration T = {x[i]:.4f} s outside duration_range {self.duration_range}"
        return (
            f"release phase s_r = {x[i]:.4f} outside release_phase_range {self.release_phase_range}"
        )

    def encode(self, movement: SplineMovement) -> np.ndarray:
        """The action (float32, (D,)) of a joint-space movement; ``decode`` inverts it up to
        float32 rounding.

        Raises:
            ValueError: if the movement's knots are not the codec's (nor refined by them),
                it has the wrong number of DoF, or a coefficient, T or s_r lies outside the
                codec's ranges (joint limits, ``duration_range``, ``release_phase_range``).
        """
        actions, _ = self.encode_batch([movement], clip=False)
        return actions[0]

    def encode_batch(
        self, movements: SynthesisBatch | Sequence[SplineMovement], clip: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """Actions (Q, D) float32 of Q movements, and a (Q,) bool array of the clipped ones.

        Args:
            movements: a :class:`~synthesis.lwr.SynthesisBatch` or a sequence of movements.
            clip: clip a movement outside the box to [-1, 1] (and flag it) instead of
                raising ``ValueError``.
        """
        from synthesis.lwr import SynthesisBatch

        if isinstance(movements, SynthesisBatch):
            movements = [movements.movement(i) for i in range(len(movements))]
        a, x = self._normalized(list(movements))
        clipped = np.zeros(len(a), dtype=bool)
        for i in range(len(a)):
            problem = self._outside(a[i], x[i])
            if problem is not None and not clip:
                raise ValueError(f"the movement does not fit the action box: {problem}")
            clipped[i] = problem is not None
        return np.clip(a, -1.0, 1.0).astype(np.float32), clipped

    # ----------------------------------------------------------------- record
    def to_dict(self) -> dict[str, Any]:
        """JSON-serializable record; :meth:`from_dict` rebuilds an equal codec (floats are
        written by ``json`` in their shortest round-trip form, so nothing is lost)."""
        return {
            "knots": self.knots.tolist(),
            "joint_lower": self.joint_lower.tolist(),
            "joint_upper": self.joint_upper.tolist(),
            "duration_range": list(self.duration_range),
            "release_phase_range": list(self.release_phase_range),
        }

    @classmethod
    def from_dict(cls, record: dict[str, Any]) -> SplineActionCodec:
        """The codec of a :meth:`to_dict` record.

        Raises:
            ValueError: if a field is missing or invalid.
        """
        if not isinstance(record, dict):
            raise ValueError(f"a codec record must be a dict, got {type(record).__name__}")
        fields = ("knots", "joint_lower", "joint_upper", "duration_range", "release_phase_range")
        missing = [f for f in fields if f not in record]
        if missing:
            raise ValueError(f"the codec record lacks {missing}")
        return cls(*(record[f] for f in fields))


@dataclass(frozen=True, eq=False)
class ActionBox:
    """A sub-box [low, high] of the action space, mapped affinely onto [-1, 1].

    An agent acting inside it outputs a in [-1, 1]^D; the env receives
    ``low + (a + 1) / 2 (high - low)`` (:meth:`to_env`), as float32.

    Attributes:
        low, high: (D,) bounds in the env's action units, -1 <= low < high <= 1.
    """

    low: np.ndarray
    high: np.ndarray

    def __post_init__(self) -> None:
        low = np.array(numeric_array(self.low, "low"), dtype=np.float64).ravel()
        high = np.array(numeric_array(self.high, "high"), dtype=np.float64).ravel()
        if low.shape != high.shape or low.size == 0:
            raise ValueError(
                f"low and high must be (D,) arrays of one size, got {low.shape}, {high.shape}"
            )
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
            raise ValueError("the box's bounds must be finite")
        if not (np.all(low >= -1.0) and np.all(high <= 1.0) and np.all(low < high)):
            raise ValueError("the box must satisfy -1 <= low < high <= 1 in every entry")
        low.flags.writeable = high.flags.writeable = False
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)

    @classmethod
    def around(
        cls, actions: np.ndarray, margin: float = 0.1, min_half_width: float = 0.002
    ) -> ActionBox:
        """The box of actions (K, D): per entry [min, max] widened by ``margin`` times its
        width on each side and to at least ``min_half_width`` (action units) around its
        centre, clipped to [-1, 1]."""
        if not (np.isfinite(margin) and margin >= 0):
            raise ValueError(f"margin must be a non-negative fraction, got {margin}")
        if not (np.isfinite(min_half_width) and 0 < min_half_width <= 1):
            raise ValueError(
                f"min_half_width must lie in (0, 1] (action units), got {min_half_width}"
            )
        a = numeric_array(actions, "actions")
        if a.ndim != 2 or len(a) == 0:
            raise ValueError(f"actions must have shape (K, D) with K >= 1, got {a.shape}")
        lo, hi = a.min(axis=0), a.max(axis=0)
        half = np.maximum(0.5 * (hi - lo) * (1.0 + 2.0 * margin), min_half_width)
        mid = 0.5 * (lo + hi)
        return cls(np.clip(mid - half, -1.0, 1.0), np.clip(mid + half, -1.0, 1.0))

    def to_env(self, action: np.ndarray) -> np.ndarray:
        """The env's action (float32, (..., D)) for actions (..., D) of the box's [-1, 1]."""
        a = np.clip(numeric_array(action, "action"), -1.0, 1.0)
        return np.clip(self.low + 0.5 * (a + 1.0) * (self.high - self.low), -1.0, 1.0).astype(
            np.float32
        )

    def from_env(self, env_action: np.ndarray) -> np.ndarray:
        """The box's action (float64, (..., D)) of env actions (..., D) inside the box."""
        e = numeric_array(env_action, "env_action")
        return 2.0 * (e - self.low) / (self.high - self.low) - 1.0

    def to_dict(self) -> dict[str, list[float]]:
        """JSON-serializable record (exact: shortest round-trip floats)."""
        return {"low": self.low.tolist(), "high": self.high.tolist()}

    @classmethod
    def from_dict(cls, record: dict[str, Any]) -> ActionBox:
        """The box of a :meth:`to_dict` record."""
        if not isinstance(record, dict) or "low" not in record or "high" not in record:
            raise ValueError("an action-box record needs 'low' and 'high'")
        return cls(record["low"], record["high"])
