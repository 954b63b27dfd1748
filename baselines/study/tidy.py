"""The study's tidy CSV: one row per evaluation of every trial.

Columns (:data:`TIDY_FIELDS`): ``method``, ``seed``, ``budget`` (the trial's env throws),
``throws`` (env throws done at the evaluation), ``mean_error_cm``, ``median_error_cm``,
``success_rate`` (on the method's evaluation baskets). A trial's final row is the one at
its budget; the report uses only trials that reached it.
"""

from __future__ import annotations

import csv
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from baselines.experiments.formats import csv_text
from baselines.outputs import write_text
from baselines.study.registry import ROW_FIELDS, get_method

__all__ = ["TIDY_FIELDS", "read_tidy", "run_folder", "study_rows", "tidy_csv", "write_tidy"]

TIDY_FIELDS = ("method", "seed", "budget", *ROW_FIELDS)
"""The tidy CSV's columns."""

_TYPES = {"method": str, "seed": int, "budget": int, "throws": int}


def run_folder(runs: str | Path, method: str, seed: int) -> Path:
    """The run folder of the trial (``method``, ``seed``) under the study's ``runs``."""
    return Path(runs) / method / f"seed_{int(seed)}"


def study_rows(runs: str | Path, trials: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The tidy rows of ``trials`` (dicts with ``method``, ``seed``, ``budget``), read
    from their run folders under ``runs``, in the order of ``trials``."""
    rows = []
    for trial in trials:
        method = get_method(trial["method"])
        for row in method.curve(run_folder(runs, trial["method"], trial["seed"])):
            head = {"method": trial["method"], "seed": int(trial["seed"])}
            rows.append({**head, "budget": int(trial["budget"]), **row})
    return rows


def tidy_csv(rows: Iterable[Mapping[str, Any]]) -> str:
    """``rows`` as CSV text with the :data:`TIDY_FIELDS` columns."""
    picked = ({k: row[k] for k in TIDY_FIELDS} for row in rows)
    return csv_text(picked, TIDY_FIELDS, lineterminator="\n")


def write_tidy(path: str | Path, rows: Iterable[Mapping[str, Any]]) -> Path:
    """Write ``rows`` as the tidy CSV at ``path`` (atomically); return ``path``."""
    return write_text(path, tidy_csv(rows))


def read_tidy(path: str | Path) -> list[dict[str, Any]]:
    """The rows of the tidy CSV at ``path``, typed (ints, floats, the method's name).

    Raises:
        ValueError: if the file's header is not :data:`TIDY_FIELDS` or a value does not
            parse.
    """
    with open(path, newline="") as handle:
        reader = csv.DictReader(handle)
        if tuple(reader.fieldnames or ()) != TIDY_FIELDS:
            raise ValueError(f"{path}: header {reader.fieldnames} is not {list(TIDY_FIELDS)}")
        try:
            return [{k: _TYPES.get(k, float)(v) for k, v in row.items()} for row in reader]
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{path}: a value does not parse ({exc})") from None
