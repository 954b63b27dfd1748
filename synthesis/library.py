"""The library of example movements, and its ``.npz`` file format.

A :class:`MovementLibrary` holds K example movements, each known to reach its goal
``q_i`` (m, the basket's position): sampled trajectories ``p_ij`` at times ``t_ij``
from 0 to ``T_i`` inclusive, the release phase ``s_r,i`` of every example, and what
the D dimensions mean (``space`` and ``dof_names``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from synthesis.npz_io import (
    Member,
    UntrustedFileError,
    read_arrays,
    read_regular_file,
    write_arrays,
)
from synthesis.validate import finite_array

SCHEMA_VERSION = 1
SPACES = ("cartesian", "joint")
MAX_LIBRARY_BYTES = 1 << 28
"""Default limit (256 MiB) of :meth:`MovementLibrary.load` on a file's size and on its
arrays' total uncompressed size (the paper's 45 joint-space examples at 500 Hz take 2 MB)."""

_FLOAT, _INT, _TEXT = "f", "iu", "U"
_FIELDS = {
    "schema_version": Member(_INT, 0),
    "space": Member(_TEXT, 0),
    "dof_names": Member(_TEXT, 1),
    "goals": Member(_FLOAT, 2),
    "durations": Member(_FLOAT, 1),
    "release_phases": Member(_FLOAT, 1),
    "n_samples": Member(_INT, 1),
    "times": Member(_FLOAT, 1),
    "trajectories": Member(_FLOAT, 2),
    "meta_json": Member(_TEXT, 0),
    "velocities": Member(_FLOAT, 2),
}
"""The members of a library file: dtype kinds and dimensions (all but velocities required)."""
_REQUIRED = tuple(key for key in _FIELDS if key not in ("schema_version", "velocities"))


class LibraryFormatError(ValueError):
    """A library file is unreadable, truncated, too large, of the wrong schema, or holds
    invalid data (a ValueError)."""


@dataclass(frozen=True)
class MovementLibrary:
    """Example movements with their goals, durations and release phases.

    Args:
        goals: (K, m) goal of every example (m).
        trajectories: K arrays (n_i, D): sampled positions (m, or rad in joint space).
        durations: (K,) durations T_i (s).
        release_phases: (K,) release phases s_r,i in (0, 1).
        space: ``"cartesian"`` or ``"joint"``.
        dof_names: D names of the trajectory's dimensions.
        meta: JSON-serializable description of how the library was made.
        times: K arrays (n_i,) of sample times (s), strictly increasing from 0 to T_i
            inclusive; ``None`` means uniform samples ``linspace(0, T_i, n_i)``.
        velocities: optional K arrays (n_i, D) of exact sample velocities (per second);
            ``None`` means they are estimated from the positions when needed.

    Raises:
        ValueError: on inconsistent shapes, non-finite values, non-monotone times,
            durations that are not positive, or release phases outside (0, 1).
    """

    goals: np.ndarray
    trajectories: Sequence[np.ndarray]
    durations: np.ndarray
    release_phases: np.ndarray
    space: str
    dof_names: Sequence[str]
    meta: dict = field(default_factory=dict)
    times: Sequence[np.ndarray] | None = None
    velocities: Sequence[np.ndarray] | None = None

    def __post_init__(self) -> None:
        goals = finite_array(self.goals, "goals", ("K", "m"))
        n_examples = goals.shape[0]
        if n_examples < 1 or goals.shape[1] < 1:
            raise ValueError(
                f"a library needs at least one example and goals of at least one coordinate, "
                f"got goals of shape {goals.shape}"
            )
        durations = finite_array(self.durations, "durations", (n_examples,))
        phases = finite_array(self.release_phases, "release_phases", (n_examples,))
        if np.any(durations <= 0):
            raise ValueError("durations must be positive (s)")
        if np.any((phases <= 0) | (phases >= 1)):
            raise ValueError("release_phases must lie strictly inside (0, 1)")
        if self.space not in SPACES:
            raise ValueError(f"space must be one of {SPACES}, got {self.space!r}")
        if len(self.trajectories) != n_examples:
            raise ValueError(f"expected {n_examples} trajectories, got {len(self.trajectories)}")
        first = finite_array(self.trajectories[0], "trajectories[0]", ("n_0", "D"))
        n_dof = first.shape[1]
        if n_dof < 1:
            raise ValueError("trajectories need at least one dimension (D >= 1)")
        trajectories = [first] + [
            finite_array(p, f"trajectories[{i}]", (f"n_{i}", n_dof))
            for i, p in enumerate(self.trajectories[1:], start=1)
        ]
        dof_names = tuple(str(name) for name in self.dof_names)
        if len(dof_names) != n_dof:
            raise ValueError(f"dof_names has {len(dof_names)} names for D={n_dof} dimensions")
        times = self._checked_times(trajectories, durations)
        velocities = None
        if self.velocities is not None:
            if len(self.velocities) != n_examples:
                raise ValueError(
                    f"expected {n_examples} velocity arrays, got {len(self.velocities)}"
                )
            velocities = [
                finite_array(v, f"velocities[{i}]", p.shape)
                for i, (v, p) in enumerate(zip(self.velocities, trajectories, strict=True))
            ]
        try:
            meta = json.loads(json.dumps(self.meta))
        except (TypeError, ValueError) as exc:
            raise ValueError(f"meta must be JSON-serializable: {exc}") from None
        for name, value in [
            ("goals", goals),
            ("durations", durations),
            ("release_phases", phases),
            ("trajectories", trajectories),
            ("times", times),
            ("velocities", velocities),
            ("dof_names", dof_names),
            ("meta", meta),
        ]:
            object.__setattr__(self, name, value)

    def _checked_times(
        self, trajectories: list[np.ndarray], durations: np.ndarray
    ) -> list[np.ndarray]:
        if self.times is None:
            return [
                np.linspace(0.0, T, len(p)) for p, T in zip(trajectories, durations, strict=True)
            ]
        if len(self.times) != len(trajectories):
            raise ValueError(f"expected {len(trajectories)} time arrays, got {len(self.times)}")
        times = []
        for i, (t, p, T) in enumerate(zip(self.times, trajectories, durations, strict=True)):
            t = finite_array(t, f"times[{i}]", (p.shape[0],))
            if t.shape[0] < 2:
                raise ValueError(f"times[{i}] must hold at least 2 samples, got {t.shape[0]}")
            if np.any(np.diff(t) <= 0):
                raise ValueError(f"times[{i}] must be strictly increasing")
            if t[0] != 0.0 or abs(t[-1] - T) > 1e-9 * T:
                raise ValueError(f"times[{i}] must run from 0 to T_{i}={T} s inclusive")
            times.append(t)
        return times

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
        """Dimension D of a trajectory sample."""
        return self.trajectories[0].shape[1]

    def phases(self, i: int) -> np.ndarray:
        """Normalized sample times s_ij = t_ij / T_i of example ``i``."""
        return self.times[i] / self.durations[i]

    def sample_velocities(self, i: int) -> np.ndarray:
        """(n_i, D) velocities of example ``i`` (per second): the stored exact ones, or
        fourth-order finite differences of the positions when none are stored."""
        if self.velocities is not None:
            return self.velocities[i]
        return finite_difference(self.times[i], self.trajectories[i])

    def save(self, path: str | os.PathLike) -> Path:
        """Write the library to ``path`` (``.npz``, no pickle) atomically; return the path."""
        path = Path(path)
        counts = np.array([len(p) for p in self.trajectories], dtype=np.int64)
        arrays: dict[str, np.ndarray] = {
            "schema_version": np.array(SCHEMA_VERSION, dtype=np.int64),
            "space": np.array(self.space),
            "dof_names": np.array(self.dof_names, dtype=str),
            "goals": self.goals,
            "durations": self.durations,
            "release_phases": self.release_phases,
            "n_samples": counts,
            "times": np.concatenate(self.times),
            "trajectories": np.concatenate(self.trajectories),
            "meta_json": np.array(json.dumps(self.meta)),
        }
        if self.velocities is not None:
            arrays["velocities"] = np.concatenate(self.velocities)
        return write_arrays(Path(path), arrays)

    @classmethod
    def load(cls, path: str | os.PathLike, max_bytes: int = MAX_LIBRARY_BYTES) -> MovementLibrary:
        """Read a library written by :meth:`save`, whatever the file holds.

        The file is read as untrusted bytes: its size, the archive's declared member sizes
        and every array's dtype and shape are checked from their headers before anything is
        allocated or decompressed (see :mod:`synthesis.npz_io`); no pickle is ever loaded.

        Args:
            path: the ``.npz`` file.
            max_bytes: the largest file, and the largest total of uncompressed arrays, read
                (bytes).

        Raises:
            TypeError: if ``path`` is not a path.
            LibraryFormatError: (a ValueError) naming the file and the problem, for a file
                that is missing, not a regular file, larger than ``max_bytes``, not an
                ``.npz`` archive, of another schema version, or holding arrays of other
                dtypes, shapes or sizes than a library's, or invalid data.
        """
        path = Path(path)
        try:
            raw = read_regular_file(path, max_bytes)
            return cls._from_fields(read_arrays(raw, _FIELDS, max_bytes))
        except (UntrustedFileError, LibraryFormatError) as exc:
            raise LibraryFormatError(f"{path}: {exc}") from None
        except OSError as exc:
            raise LibraryFormatError(f"{path}: not a readable library file ({exc})") from None
        except MemoryError:
            raise
        except Exception as exc:  # anything the bytes provoke is a malformed file
            raise LibraryFormatError(
                f"{path}: not a readable library file ({type(exc).__name__}: {exc})"
            ) from None

    @classmethod
    def _from_fields(cls, fields: dict[str, np.ndarray]) -> MovementLibrary:
        """The library of the arrays of a file (dtypes and dimensions already checked)."""
        if "schema_version" not in fields:
            raise LibraryFormatError("field 'schema_version' is missing")
        version = int(fields["schema_version"])
        if version != SCHEMA_VERSION:
            raise LibraryFormatError(
                f"field 'schema_version' is {version}, this version reads {SCHEMA_VERSION}"
            )
        for key in _REQUIRED:
            if key not in fields:
                raise LibraryFormatError(f"field {key!r} is missing")
        counts = fields["n_samples"]
        total = len(fields["times"])
        if np.any(counts < 2) or np.any(counts > total) or int(counts.sum()) != total:
            raise LibraryFormatError("field 'n_samples' does not match 'times'")
        splits = np.cumsum(counts)[:-1]

        def split(key: str) -> list[np.ndarray]:
            if len(fields[key]) != total:
                raise LibraryFormatError(f"field {key!r} has the wrong number of samples")
            return np.split(fields[key], splits)

        try:
            meta = json.loads(str(fields["meta_json"]))
        except (ValueError, RecursionError) as exc:
            raise LibraryFormatError(f"field 'meta_json' is not JSON ({exc})") from None
        if not isinstance(meta, dict):
            raise LibraryFormatError(f"field 'meta_json' is not a JSON object: {meta!r:.80}")
        try:
            return cls(
                goals=fields["goals"],
                trajectories=split("trajectories"),
                durations=fields["durations"],
                release_phases=fields["release_phases"],
                space=str(fields["space"]),
                dof_names=[str(name) for name in fields["dof_names"]],
                meta=meta,
                times=split("times"),
                velocities=split("velocities") if "velocities" in fields else None,
            )
        except (ValueError, TypeError, RecursionError) as exc:
            if isinstance(exc, LibraryFormatError):
                raise
            raise LibraryFormatError(f"invalid data: {exc}") from None


def finite_difference(t: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Derivative of samples ``p`` (n, D) at times ``t`` (n,) by local quartic interpolation
    (five-point stencils, exact for polynomials of degree four, also at the ends)."""
    n = len(t)
    width = min(5, n)
    starts = np.clip(np.arange(n) - width // 2, 0, n - width)
    idx = starts[:, None] + np.arange(width)
    dt = t[idx] - t[:, None]  # (n, width) offsets from the evaluation time
    # Weights of the derivative at offset 0 of the interpolating polynomial through the stencil.
    vander = dt[:, :, None] ** np.arange(width)  # (n, width, width)
    rhs = np.zeros((n, width))
    rhs[:, 1] = 1.0
    weights = np.linalg.solve(np.swapaxes(vander, 1, 2), rhs[..., None])[..., 0]
    return np.einsum("nw,nwd->nd", weights, p[idx])
