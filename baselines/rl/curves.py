"""Learning curves: an ``EvalCallback``'s ``evaluations.npz`` as rows and as CSV."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from baselines.outputs import write_text

__all__ = ["CURVE_FIELDS", "read_curve", "write_curve"]

CURVE_FIELDS = ("timesteps", "mean_error_cm", "median_error_cm", "max_error_cm", "success_rate")
"""Columns of a curve: env throws, mean/median/max error (cm), success rate (fraction)."""


def read_curve(evaluations: str | Path) -> list[dict[str, float]]:
    """Rows (:data:`CURVE_FIELDS`) of an ``evaluations.npz`` written by training's
    ``EvalCallback`` (rewards = -error (m) per evaluation basket); [] if there is none."""
    if not Path(evaluations).exists():
        return []
    with np.load(evaluations) as npz:
        d = {k: npz[k] for k in npz.files}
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
