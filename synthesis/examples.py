"""Example movements given as splines on a synthesizer's own knots, and their ``.npz`` format.

A :class:`MovementLibrary` holds *sampled* examples, which a synthesizer fits on its knots
by least squares. A movement that is already a spline on those knots (an executed throw
whose action was such a spline) needs no sampling and no fit: its coefficients ``c_i`` are
the example. :func:`spline_normal_equations` gives the per-example normal equations of
such an example exactly: the Gram matrix ``G_i = A_i^T A_i`` of the samples a recording at
``rate`` Hz would have had (n_i = ceil(T_i rate) + 1 instants, the designer's rule), so the
example weighs what a demonstration of the same movement would, and the right-hand side
``h_i = G_i c_i``, whose own least-squares solution is ``c_i`` itself. No position is
resampled, so nothing is approximated.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from synthesis._gram import StackedDesign
from synthesis.bspline import basis_count, validate_knots
from synthesis.library import MAX_LIBRARY_BYTES, LibraryFormatError
from synthesis.npz_io import (
    Member,
    UntrustedFileError,
    read_arrays,
    read_regular_file,
    write_arrays,
)
from synthesis.validate import finite_array

__all__ = ["EXAMPLES_SCHEMA_VERSION", "SplineExamples", "spline_normal_equations"]

EXAMPLES_SCHEMA_VERSION = 1
_FIELDS = {
    "schema_version": Member("iu", 0),
    "knots": Member("f", 1),
    "goals": Member("f", 2),
    "coefficients": Member("f", 3),
    "durations": Member("f", 1),
    "release_phases": Member("f", 1),
    "dof_names": Member("U", 1),
    "meta_json": Member("U", 0),
}
"""The members of an examples file: dtype kinds and dimensions (all required)."""


@dataclass(frozen=True)
class SplineExamples:
    """K example movements, each a spline on one common knot vector, with the goal it reaches.

    Args:
        knots: the clamped quintic knot vector on [0, 1] of every example.
        goals: (K, m) goal of every example (m).
        coefficients: (K, N, D) spline coefficients on normalized time (m, or rad in joint
            space), N = len(knots) - 6.
        durations: (K,) durations T_i (s).
        release_phases: (K,) release phases s_r,i in (0, 1).
        dof_names: D names of the trajectory's dimensions.
        meta: JSON-serializable description of how the examples were made.

    Raises:
        ValueError: on inconsistent shapes, non-finite values, durations that are not
            positive or release phases outside (0, 1).
    """

    knots: np.ndarray
    goals: np.ndarray
    coefficients: np.ndarray
    durations: np.ndarray
    release_phases: np.ndarray
    dof_names: tuple[str, ...]
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        knots = validate_knots(self.knots)
        goals = finite_array(self.goals, "goals", ("K", "m"))
        k = len(goals)
        coefficients = finite_array(self.coefficients, "coefficients", (k, basis_count(knots), "D"))
        durations = finite_array(self.durations, "durations", (k,))
        phases = finite_array(self.release_phases, "release_phases", (k,))
        if np.any(durations <= 0):
            raise ValueError("durations must be positive (s)")
        if np.any((phases <= 0) | (phases >= 1)):
            raise ValueError("release_phases must lie strictly inside (0, 1)")
        dof_names = tuple(str(name) for name in self.dof_names)
        if len(dof_names) != coefficients.shape[2]:
            raise ValueError(
                f"dof_names has {len(dof_names)} names for D={coefficients.shape[2]} dimensions"
            )
        try:
            meta = json.loads(json.dumps(self.meta))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"meta must be JSON-serializable: {exc}") from None
        for name, value in [
            ("knots", knots),
            ("goals", goals),
            ("coefficients", coefficients),
            ("durations", durations),
            ("release_phases", phases),
            ("dof_names", dof_names),
            ("meta", meta),
        ]:
            object.__setattr__(self, name, value)

    @property
    def n_examples(self) -> int:
        """Number K of examples."""
        return self.goals.shape[0]

    @property
    def goal_dim(self) -> int:
        """Dimension m of a goal."""
        return self.goals.shape[1]

    @property
    def n_dof(self) -> int:
        """Dimension D of a trajectory."""
        return self.coefficients.shape[2]

    def subset(self, index: np.ndarray | slice) -> SplineExamples:
        """The examples selected by ``index`` (a slice, integer indices or a boolean mask)."""
        return SplineExamples(
            self.knots,
            self.goals[index],
            self.coefficients[index],
            self.durations[index],
            self.release_phases[index],
            self.dof_names,
            self.meta,
        )

    def save(self, path: str | os.PathLike) -> Path:
        """Write the examples to ``path`` (``.npz``, no pickle) atomically; return the path."""
        arrays = {
            "schema_version": np.array(EXAMPLES_SCHEMA_VERSION, dtype=np.int64),
            "knots": self.knots,
            "goals": self.goals,
            "coefficients": self.coefficients,
            "durations": self.durations,
            "release_phases": self.release_phases,
            "dof_names": np.array(self.dof_names, dtype=str),
            "meta_json": np.array(json.dumps(self.meta)),
        }
        return write_arrays(Path(path), arrays)

    @classmethod
    def load(cls, path: str | os.PathLike, max_bytes: int = MAX_LIBRARY_BYTES) -> SplineExamples:
        """Read examples written by :meth:`save`, whatever the file holds: read as untrusted
        bytes like :meth:`synthesis.library.MovementLibrary.load` (sizes, dtypes and shapes
        checked before anything is allocated; no pickle).

        Raises:
            LibraryFormatError: (a ValueError) naming the file and the problem, for a file
                that is missing, larger than ``max_bytes``, not an ``.npz`` archive of these
                fields, of another schema version, or holding invalid data.
        """
        path = Path(path)
        try:
            fields = read_arrays(read_regular_file(path, max_bytes), _FIELDS, max_bytes)
            missing = [key for key in _FIELDS if key not in fields]
            if missing:
                raise LibraryFormatError(f"field {missing[0]!r} is missing")
            version = int(fields["schema_version"])
            if version != EXAMPLES_SCHEMA_VERSION:
                raise LibraryFormatError(
                    f"field 'schema_version' is {version}, this version reads "
                    f"{EXAMPLES_SCHEMA_VERSION}"
                )
            meta = json.loads(str(fields["meta_json"]))
            if not isinstance(meta, dict):
                raise LibraryFormatError("field 'meta_json' is not a JSON object")
            return cls(
                knots=fields["knots"],
                goals=fields["goals"],
                coefficients=fields["coefficients"],
                durations=fields["durations"],
                release_phases=fields["release_phases"],
                dof_names=tuple(str(name) for name in fields["dof_names"]),
                meta=meta,
            )
        except (UntrustedFileError, LibraryFormatError) as exc:
            raise LibraryFormatError(f"{path}: {exc}") from None
        except OSError as exc:
            raise LibraryFormatError(f"{path}: not a readable examples file ({exc})") from None
        except MemoryError:
            raise
        except Exception as exc:  # anything the bytes provoke is a malformed file
            raise LibraryFormatError(
                f"{path}: invalid examples file ({type(exc).__name__}: {exc})"
            ) from None


def sample_count(duration: float, rate: float) -> int:
    """Samples of a recording of ``duration`` (s) at ``rate`` (Hz): ceil(T rate) + 1."""
    return math.ceil(duration * rate) + 1


def spline_normal_equations(
    knots: np.ndarray,
    coefficients: np.ndarray,
    durations: np.ndarray,
    rate: float = 500.0,
    velocity_weight: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Exact per-example normal equations of K spline examples on ``knots``.

    Args:
        knots: the clamped quintic knot vector on [0, 1] of the examples (and the fit).
        coefficients: (K, N, D) the examples' coefficients.
        durations: (K,) their durations T_i (s): they set the number of samples.
        rate: the sample rate (Hz) of the recording whose weight each example gets.
        velocity_weight: if given, the weight of the phase-velocity rows (as
            :class:`synthesis.lwr.LWRSynthesizer`'s ``velocity_weight``); ``None`` gives
            positions only.

    Returns:
        Gram matrices (K, N, N) and right-hand sides (K, N, D) with ``rhs_i = G_i c_i``.
    """
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate must be positive and finite (Hz), got {rate}")
    counts = [sample_count(float(t), rate) for t in durations]
    phases = np.concatenate([np.linspace(0.0, 1.0, n) for n in counts])
    owner = np.repeat(np.arange(len(counts)), counts)
    no_targets = np.zeros((len(phases), 1))
    gram = StackedDesign.build(phases, owner, len(counts), knots).normal_equations(no_targets)[0]
    if velocity_weight is not None:
        derivative = StackedDesign.build(phases, owner, len(counts), knots, 1)
        gram += velocity_weight * derivative.normal_equations(no_targets)[0]
    return gram, gram @ coefficients
