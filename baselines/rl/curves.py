"""Learning curves: an ``EvalCallback``'s ``evaluations.npz`` as rows and as CSV."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from baselines.outputs import write_text
from synthesis.npz_io import Member, UntrustedFileError, read_arrays, read_regular_file

__all__ = ["CURVE_FIELDS", "MAX_EVALUATIONS_BYTES", "read_curve", "read_evaluations", "write_curve"]

CURVE_FIELDS = ("timesteps", "mean_error_cm", "median_error_cm", "max_error_cm", "success_rate")
"""Columns of a curve: env throws, mean/median/max error (cm), success rate (fraction)."""
MAX_EVALUATIONS_BYTES = 64 * 2**20
"""Largest ``evaluations.npz`` read, and the largest total of its arrays (64 MiB)."""
_MEMBERS = {
    "timesteps": Member("iu", 1),
    "results": Member("fiu", 2),
    "ep_lengths": Member("fiu", 2),
    "successes": Member("biuf", 2),
}


def read_evaluations(evaluations: str | Path) -> dict[str, np.ndarray]:
    """The arrays of an ``evaluations.npz`` (SB3's ``EvalCallback``: ``timesteps`` (n,),
    ``results`` and ``ep_lengths`` (n, baskets), optionally ``successes``), read as
    untrusted bytes (:mod:`synthesis.npz_io`: sizes, dtypes and shapes checked from the
    headers before anything is allocated; nothing is unpickled).

    Raises:
        ValueError: naming the file, for anything but such arrays within
            :data:`MAX_EVALUATIONS_BYTES`, one row per evaluation.
        OSError: if the file cannot be opened.
    """
    path = Path(evaluations)
    try:
        arrays = read_arrays(
            read_regular_file(path, MAX_EVALUATIONS_BYTES), _MEMBERS, MAX_EVALUATIONS_BYTES
        )
    except UntrustedFileError as exc:
        raise ValueError(f"{path}: not an evaluations file: {exc}") from None
    except (OSError, MemoryError):
        raise
    except Exception as exc:  # anything else the bytes provoke (zipfile, zlib): malformed
        raise ValueError(f"{path}: not an evaluations file ({type(exc).__name__}: {exc})") from None
    missing = [k for k in ("timesteps", "results", "ep_lengths") if k not in arrays]
    if missing:
        raise ValueError(f"{path}: not an evaluations file: it lacks {missing}")
    rows = {k: len(v) for k, v in arrays.items()}
    if len(set(rows.values())) != 1 or not arrays["results"].shape[1]:
        raise ValueError(
            f"{path}: not an evaluations file: its arrays' rows {rows} differ, or no basket"
        )
    return arrays


def read_curve(evaluations: str | Path) -> list[dict[str, float]]:
    """Rows (:data:`CURVE_FIELDS`) of an ``evaluations.npz`` written by training's
    ``EvalCallback`` (rewards = -error (m) per evaluation basket); [] if there is none.

    Raises:
        ValueError: for a file that :func:`read_evaluations` refuses.
    """
    if not Path(evaluations).exists():
        return []
    d = read_evaluations(evaluations)
    rows = []
    for i, ts in enumerate(d["timesteps"]):
        err = -np.asarray(d["results"][i], dtype=float) * 100.0
        succ = d["successes"][i] if "successes" in d and len(d["successes"]) > i else []
        rows.append(
            {
                "timesteps": int(ts),
                "mean_error_cm": float(err.mean()),
                "median_error_cm": float(np.median(err)),
                "max_error_cm": float(err.max()),
                "success_rate": float(np.mean(succ)) if len(succ) else float("nan"),
            }
        )
    return rows


def write_curve(evaluations: str | Path, path: str | Path) -> list[dict[str, float]]:
    """Write :func:`read_curve`'s rows of ``evaluations`` as a CSV at ``path`` (atomically);
    return them."""
    rows = read_curve(evaluations)
    buffer = io.StringIO(newline="")
    writer = csv.DictWriter(buffer, fieldnames=list(CURVE_FIELDS))
    writer.writeheader()
    writer.writerows(rows)
    write_text(path, buffer.getvalue())
    return rows
