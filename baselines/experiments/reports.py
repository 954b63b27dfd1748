"""Writers of the experiments' results: markdown tables, CSV and JSON.

Every file is written atomically (:func:`baselines.outputs.write_text`: a temporary file
in the same folder, then ``os.replace``), so a reader never sees half a table. Errors are
printed in cm and times in s, with the unit in the column name.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from baselines.experiments.budget import MethodCurve, reach_markdown, reach_rows
from baselines.experiments.compare import CSV_FIELDS, PolicyResult
from baselines.experiments.formats import csv_text, markdown
from baselines.experiments.tables import TABLES
from baselines.outputs import write_text
from throw_env.task import SUCCESS_RADIUS

__all__ = [
    "comparison_markdown",
    "error_budget_markdown",
    "floor_markdown",
    "markdown",
    "robot_line_markdown",
    "tables_markdown",
    "write_comparison",
    "write_rows",
    "write_text",
]

_TITLES = {"I": "Table I (positions + velocities)", "II": "Table II (positions only)"}


def _pair(mean: float | None, worst: float | None) -> str:
    return "" if mean is None else f"{mean:.2f} / {worst:.2f}"


# ------------------------------------------------------------------- the paper's tables
def tables_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """Markdown of :func:`~baselines.experiments.tables.table_rows`, one table per (paper
    table, space): avg / max error in cm."""
    columns = [
        ("full avg / max (cm)", ""),
        ("reduced avg / max (cm)", ""),
        ("paper full", "paper_"),
        ("paper reduced", "paper_"),
    ]
    physics = [("PHYSICS full", "physics_"), ("PHYSICS reduced", "physics_")]
    blocks = []
    for table in TABLES:
        for space in sorted({r["space"] for r in rows}):
            sub = [r for r in rows if r["table"] == table and r["space"] == space]
            if not sub:
                continue
            with_physics = any(r.get("physics_full_mean_cm") is not None for r in sub)
            shown = columns + (physics if with_physics else [])
            header = ["grid", "examples", "method"] + [name for name, _ in shown]
            header += ["PHYSICS success"] if with_physics else []
            cells = []
            for r in sub:
                row = [f"{r['grid_m']} m", str(r["n_examples"]), r["method"]]
                for name, prefix in shown:
                    area = "full" if "full" in name else "reduced"
                    row.append(
                        _pair(r.get(f"{prefix}{area}_mean_cm"), r.get(f"{prefix}{area}_max_cm"))
                    )
                if with_physics:
                    success = r.get("physics_success_pct")
                    row.append("" if success is None else f"{success:.2f} %")
                cells.append(row)
            blocks.append(f"### {_TITLES[table]}, {space} space\n\n" + markdown(header, cells))
    return "\n".join(blocks)


def write_rows(rows: Sequence[dict[str, Any]], out: str | Path, stem: str) -> tuple[Path, Path]:
    """Write table rows as ``<stem>.csv`` and their markdown (:func:`tables_markdown`) as
    ``<stem>.md`` under ``out``; return both paths."""
    out = Path(out)
    csv_path = write_text(out / f"{stem}.csv", csv_text(rows, list(rows[0])))
    md_path = write_text(out / f"{stem}.md", tables_markdown(rows))
    return csv_path, md_path


def error_budget_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """Markdown of :func:`~baselines.experiments.tables.error_budget_rows` (cm, ms)."""
    header = [
        "grid",
        "method",
        "examples' own fits avg / max (cm)",
        "synthesized avg / max (cm)",
        "with exact timing avg / max (cm)",
        "max timing error T / t_r (ms)",
    ]
    return markdown(
        header,
        [
            [
                f"{r['grid_m']} m ({r['n_examples']} ex., {r['n_knots']} knots)",
                r["method"],
                _pair(r["own_fit_mean_cm"], r["own_fit_max_cm"]),
                _pair(r["total_mean_cm"], r["total_max_cm"]),
                _pair(r["exact_timing_mean_cm"], r["exact_timing_max_cm"]),
                f"{r['duration_error_max_ms']:.2f} / {r['release_time_error_max_ms']:.2f}",
            ]
            for r in rows
        ],
    )


def robot_line_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """Markdown of :func:`~baselines.experiments.tables.robot_line_rows` (errors in cm)."""
    header = [
        "method",
        "ideal avg / max (cm)",
        "PHYSICS avg / max (cm)",
        "PHYSICS success",
        "paper (robot) avg",
    ]
    cells = []
    for r in rows:
        if r.get("note"):
            cells.append([r["method"], r["note"], "", "", ""])
            continue
        paper = "" if r["paper_mean_cm"] is None else f"{r['paper_mean_cm']:.2f}"
        cells.append(
            [
                r["method"],
                _pair(r["ideal_mean_cm"], r["ideal_max_cm"]),
                _pair(r["physics_mean_cm"], r["physics_max_cm"]),
                f"{r['physics_success_pct']:.1f} %",
                paper,
            ]
        )
    return markdown(header, cells)


def floor_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """Markdown of :func:`~baselines.experiments.tables.floor_rows` (errors in cm)."""
    header = ["method", "examples", "PHYSICS avg / max (cm)", "PHYSICS success"]
    return markdown(
        header,
        [
            [
                r["method"],
                str(r["n_examples"]),
                _pair(r["physics_mean_cm"], r["physics_max_cm"]),
                f"{r['physics_success_pct']:.1f} %",
            ]
            for r in rows
        ],
    )


# ------------------------------------------------------------------------ the comparison
def comparison_markdown(
    results: Sequence[PolicyResult],
    answer: str,
    goals_desc: str,
    wall_s: float | None = None,
    reach: str | None = None,
) -> str:
    """The comparison as a markdown table with the one-line answer above it, each learner's
    notes below, the "throws to reach" table (``reach``, markdown) if given, and the wall
    time (s) of the run if given."""
    header = [
        "policy",
        "mean (cm)",
        "median (cm)",
        "max (cm)",
        "success",
        "learned from",
        "fit / train time (s)",
        "s per decision",
        "prior knowledge",
    ]
    cells = []
    for r in results:
        row = r.row()
        cells.append(
            [
                row["policy"],
                f"{row['mean_error_cm']:.2f}",
                f"{row['median_error_cm']:.2f}",
                f"{row['max_error_cm']:.2f}",
                f"{row['success_rate']:.1%}",
                row["learned_from"],
                f"{row['fit_or_train_time_s']:.3g}",
                f"{row['s_per_decision']:.2e}",
                row["prior_knowledge"] or "the examples",
            ]
        )
    lines = [
        f"**{answer}**",
        "",
        f"Physics errors (MuJoCo, `BasketThrow-v0`'s controller and flight) on "
        f"{goals_desc}; success = error < {SUCCESS_RADIUS * 100:.1f} cm (basket radius "
        f"minus ball radius).",
        "",
        markdown(header, cells, align="lrrrrlrrl").rstrip("\n"),
    ]
    for r in results:
        if r.n_env_throws:
            lines += ["", f"{r.policy}: {r.notes}."]
    if reach:
        lines += [
            "",
            "Throws to reach a mean error: budgets count the examples and the env throws "
            "each method learned from (`budget.png`).",
            "",
            reach.rstrip("\n"),
        ]
    if wall_s is not None:
        lines += ["", f"Wall time of this comparison: {wall_s:.0f} s."]
    return "\n".join(lines) + "\n"


def write_comparison(
    results: Sequence[PolicyResult],
    answer: str,
    goals_desc: str,
    out: str | Path,
    wall_s: float | None = None,
    curves: Sequence[MethodCurve] = (),
    appendix: str = "",
    facts: dict[str, Any] | None = None,
) -> list[Path]:
    """Write ``compare.csv`` (one row per policy, :data:`CSV_FIELDS`), ``compare.json``
    (the answer, the rows and the "throws to reach" rows of ``curves``,
    :class:`~baselines.experiments.budget.MethodCurve`, and ``facts``, e.g. the robot's
    noise floor), ``reach.csv`` (those rows, if
    any) and ``compare.md`` (:func:`comparison_markdown`, then ``appendix``) under ``out``;
    return their paths."""
    out = Path(out)
    rows = [r.row() for r in results]
    reach = reach_rows(curves)
    paths = [
        write_text(out / "compare.csv", csv_text(rows, CSV_FIELDS)),
        write_text(
            out / "compare.json",
            json.dumps(
                {"answer": answer, "rows": rows, "throws_to_reach": reach, **(facts or {})},
                indent=2,
            ),
        ),
    ]
    if reach:
        paths.append(write_text(out / "reach.csv", csv_text(reach, list(reach[0]))))
    table = reach_markdown(curves) if curves else None
    md = comparison_markdown(results, answer, goals_desc, wall_s, table) + appendix
    return [*paths, write_text(out / "compare.md", md)]
