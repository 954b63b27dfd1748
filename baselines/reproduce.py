"""Reproduction of the paper's Tables I and II (Section IV-A).

For every training grid (1.0 / 0.5 / 0.25 m: 15 / 45 / 153 examples) and every
synthesizer, the movements for the 13041 test baskets on the 2.5 cm grid are
synthesized and judged by the ideal ballistic flight from the commanded release
state; average and maximum errors are reported over the full area and over the
"reduced" area (shrunk by one grid side on every edge), beside the paper's.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from baselines.evaluate import ThrowErrors, ballistic_errors, ideal_errors
from baselines.interpolation import CoefficientInterpolator, NearestExample
from synthesis.knots import fit_examples, select_common_knots
from synthesis.library import MovementLibrary
from synthesis.lwr import LWRSynthesizer, SynthesisBatch, release_states
from synthesis.timing import TimingModel
from throw_env.demos import (
    FLOOR_AREA,
    PAPER_AREA,
    Area,
    design_timing,
    floor_library,
    library_for_goals,
    make_library,
    release_at_samples,
)

GRIDS = (1.0, 0.5, 0.25)
TUNED_KERNEL_SCALE = 1.3
"""Kernel scale of the tuned locally linear LWR (Eq. 8's factor; the paper's is 2)."""
TUNED_NAME = f"LWR locally linear, kernel {TUNED_KERNEL_SCALE}"
SAMPLED_RELEASE_NAME = "LWR (paper), examples' release at the nearest 500 Hz sample"

# Paper's tables, average / max error (cm): (table, space, grid) -> full avg, full max,
# reduced avg, reduced max.
PAPER = {
    ("I", "joint", 0.25): (2.18, 10.39, 1.52, 5.79),
    ("I", "joint", 0.5): (2.72, 12.57, 1.75, 7.08),
    ("I", "joint", 1.0): (10.15, 38.97, 7.03, 15.27),
    ("I", "cartesian", 0.25): (1.70, 9.63, 1.28, 4.67),
    ("I", "cartesian", 0.5): (2.25, 13.79, 1.40, 6.01),
    ("I", "cartesian", 1.0): (9.85, 37.71, 6.37, 13.23),
    ("II", "joint", 0.25): (2.25, 10.03, 1.50, 4.89),
    ("II", "joint", 0.5): (2.41, 13.35, 1.54, 6.17),
    ("II", "joint", 1.0): (10.39, 38.31, 6.55, 13.34),
    ("II", "cartesian", 0.25): (2.25, 9.69, 1.60, 4.58),
    ("II", "cartesian", 0.5): (2.43, 13.77, 1.61, 5.91),
    ("II", "cartesian", 1.0): (10.23, 37.78, 6.40, 12.94),
}
TABLES = {"I": True, "II": False}  # table -> velocities in the regression


@dataclass(frozen=True)
class Method:
    """A synthesizer configuration in the tables.

    Attributes:
        name: the row label.
        make: builds the synthesizer from (velocities, knots).
        paper: True for the paper's own method (its numbers are printed beside).
        uses_velocities: False when the velocity flag makes no difference.
        prepare: applied to the library before fitting (e.g. :func:`release_at_samples`).
    """

    name: str
    make: Callable[[bool, np.ndarray], object]
    paper: bool = False
    uses_velocities: bool = True
    prepare: Callable[[MovementLibrary], MovementLibrary] | None = None

    def fitted(self, velocities: bool, knots: np.ndarray, library: MovementLibrary):
        """The synthesizer made with (velocities, knots), fitted on the (prepared) library."""
        return self.make(velocities, knots).fit(self.prepare(library) if self.prepare else library)


METHODS = (
    Method("LWR (paper, Eq. 6)", lambda v, k: LWRSynthesizer("constant", v, knots=k), paper=True),
    Method(
        SAMPLED_RELEASE_NAME,
        lambda v, k: LWRSynthesizer("constant", v, knots=k),
        paper=True,
        prepare=release_at_samples,
    ),
    Method(
        "LWR (paper) with a fixed 1 m timing basis",
        lambda v, k: LWRSynthesizer("constant", v, knots=k, timing=TimingModel(knot_spacing=1.0)),
    ),
    Method("LWR locally linear", lambda v, k: LWRSynthesizer("linear", v, knots=k)),
    Method(
        TUNED_NAME,
        lambda v, k: LWRSynthesizer("linear", v, kernel_scale=TUNED_KERNEL_SCALE, knots=k),
    ),
    Method(
        "Eq. 5 coefficient interpolation",
        lambda v, k: CoefficientInterpolator(knots=k),
        uses_velocities=False,
    ),
    Method("nearest example", lambda v, k: NearestExample(knots=k), uses_velocities=False),
)


def evaluate_synthesizer(synthesizer, goals: np.ndarray, space: str, arm=None) -> ThrowErrors:
    """Ideal-ballistic errors of a fitted synthesizer's movements for goals (Q, 2) (m)."""
    return ideal_errors(synthesizer.synthesize_batch(goals), goals, space, arm)


def physics_errors(
    batch, goals: np.ndarray, layout: str = "paper"
) -> tuple[ThrowErrors, np.ndarray]:
    """Errors of joint-space movements executed in MuJoCo (the env's controller and flight)
    and the success flags (error below basket radius minus ball radius); ``layout`` as in
    :func:`throw_env.batch.evaluate_movements`."""
    from throw_env.batch import evaluate_movements

    result = evaluate_movements(
        goals,
        batch.coefficients,
        batch.durations,
        batch.release_phases,
        batch.knots,
        layout=layout,
    )
    return ThrowErrors(error_m=result.error_m, reached=result.reached), result.is_success


def reduced_mask(goals: np.ndarray, grid: float, area: Area = PAPER_AREA) -> np.ndarray:
    """Goals (Q, 2) inside the area shrunk by one grid side ``grid`` (m) on every edge.

    (For the 1 m grid the paper's 2 m high area shrinks to the line z = 1.1 m.)
    """
    tol = 1e-9
    x, z = goals[:, 0], goals[:, 1]
    return (
        (x >= area.x_min + grid - tol)
        & (x <= area.x_max - grid + tol)
        & (z >= area.z_min + grid - tol)
        & (z <= area.z_max - grid + tol)
    )


def table_rows(
    space: str,
    grids: Iterable[float] = GRIDS,
    methods: Iterable[Method] = METHODS,
    goals: np.ndarray | None = None,
    progress: Callable[[str], None] | None = None,
    physics: Iterable[str] = (),
) -> list[dict]:
    """Rows of Tables I and II for one space: every (table, grid, method) cell.

    Args:
        space: ``"cartesian"`` or ``"joint"``.
        grids: training-grid sides (m).
        methods: the synthesizers compared.
        goals: test goals (Q, 2); default the paper's 2.5 cm grid (13041 goals).
        progress: called with a short description before each cell.
        physics: names of methods whose Table I movements are also executed in MuJoCo
            (joint space only): adds the PHYSICS columns.
    """
    physics = set(physics)
    if physics and space != "joint":
        raise ValueError("physics columns need joint-space movements (space='joint')")
    goals = PAPER_AREA.test_grid() if goals is None else goals
    arm = _arm() if space == "joint" else None
    rows = []
    for grid in grids:
        library = make_library(grid=grid, space=space)
        knots = select_common_knots(library)
        reduced = reduced_mask(goals, grid)
        for table, velocities in TABLES.items():
            for method in methods:
                if progress:
                    progress(f"{space} grid {grid} table {table}: {method.name}")
                start = time.perf_counter()
                synthesizer = method.fitted(velocities, knots, library)
                fit_s = time.perf_counter() - start
                batch = synthesizer.synthesize_batch(goals)
                ideal = ideal_errors(batch, goals, space, arm)
                row = {
                    "table": table,
                    "space": space,
                    "grid_m": grid,
                    "n_examples": library.n_examples,
                    "method": method.name,
                    "velocities": velocities and method.uses_velocities,
                    **_summaries(ideal, reduced),
                    "n_test": len(goals),
                    "n_knots": len(knots) - 12,
                    "fit_s": fit_s,
                }
                paper = PAPER.get((table, space, grid)) if method.paper else None
                row.update(
                    zip(["paper_" + key for key in SUMMARY_KEYS], paper or [None] * 4, strict=True)
                )
                row.update(
                    _physics_columns(batch, goals, reduced, method.name in physics and table == "I")
                )
                rows.append(row)
    return rows


SUMMARY_KEYS = ("full_mean_cm", "full_max_cm", "reduced_mean_cm", "reduced_max_cm")


def _summaries(errors: ThrowErrors, reduced: np.ndarray) -> dict:
    """Mean and max error (cm) over the full and the reduced area."""
    full = errors.summary()
    red = errors.summary(reduced) if reduced.any() else {"mean_cm": None, "max_cm": None}
    return dict(
        zip(
            SUMMARY_KEYS,
            (full["mean_cm"], full["max_cm"], red["mean_cm"], red["max_cm"]),
            strict=True,
        )
    )


def _physics_columns(batch, goals: np.ndarray, reduced: np.ndarray, run: bool) -> dict:
    """PHYSICS columns (None unless ``run``): the same movements executed in MuJoCo."""
    columns = {f"physics_{key}": None for key in SUMMARY_KEYS}
    columns["physics_success_pct"] = None
    if run:
        errors, success = physics_errors(batch, goals)
        columns.update({f"physics_{k}": v for k, v in _summaries(errors, reduced).items()})
        columns["physics_success_pct"] = float(100 * success.mean())
    return columns


ROBOT_LINE_X = (1.37, 1.63, 1.77, 1.98, 2.18)
"""The paper's real-robot examples (m): five baskets along a line (Section IV-B)."""
ROBOT_LINE_HEIGHT = 0.1
"""Basket height of our robot-line experiment (m): the bottom edge of the paper's area."""
PAPER_ROBOT_LINE_CM = 3.36


def error_budget_rows(
    grids: Iterable[float] = GRIDS, goals: np.ndarray | None = None
) -> list[dict]:
    """Where the Cartesian errors come from, per grid, for the paper's LWR and the tuned one.

    Columns: the examples' own spline fits judged at their own goals (the fit floor); the
    synthesizer's error on the test goals with its timing model, and with the design's
    exact T and s_r substituted (the shape alone); the timing model's largest errors in
    T and in the release time s_r T (ms).
    """
    goals = PAPER_AREA.test_grid() if goals is None else goals
    exact = design_timing(goals)
    rows = []
    for grid in grids:
        library = make_library(grid=grid)
        knots = select_common_knots(library)
        fits = fit_examples(library, knots)
        own = ballistic_errors(
            *release_states(knots, fits.coefficients, library.durations, library.release_phases),
            library.goals,
        ).summary()
        for method in (METHODS[0], next(m for m in METHODS if m.name == TUNED_NAME)):
            batch = method.fitted(True, knots, library).synthesize_batch(goals)
            total = ideal_errors(batch, goals, "cartesian").summary()
            shape_only = SynthesisBatch(
                knots, batch.coefficients, exact.duration, exact.release_phase
            )
            shape = ideal_errors(shape_only, goals, "cartesian").summary()
            release_error = batch.durations * batch.release_phases - (
                exact.duration * exact.release_phase
            )
            rows.append(
                {
                    "grid_m": grid,
                    "n_examples": library.n_examples,
                    "n_knots": len(knots) - 12,
                    "method": method.name,
                    "own_fit_mean_cm": own["mean_cm"],
                    "own_fit_max_cm": own["max_cm"],
                    "total_mean_cm": total["mean_cm"],
                    "total_max_cm": total["max_cm"],
                    "exact_timing_mean_cm": shape["mean_cm"],
                    "exact_timing_max_cm": shape["max_cm"],
                    "duration_error_max_ms": float(
                        np.abs(batch.durations - exact.duration).max() * 1e3
                    ),
                    "release_time_error_max_ms": float(np.abs(release_error).max() * 1e3),
                }
            )
    return rows


def error_budget_markdown(rows: list[dict]) -> str:
    """Markdown table of :func:`error_budget_rows` (cm, ms)."""
    header = [
        "grid",
        "method",
        "examples' own fits avg / max (cm)",
        "synthesized avg / max (cm)",
        "with exact timing avg / max (cm)",
        "max timing error T / t_r (ms)",
    ]
    return _markdown(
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


def _markdown(header: list[str], rows: list[list[str]]) -> str:
    """A markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def robot_line_rows(
    methods: Iterable[Method] = METHODS, height: float = ROBOT_LINE_HEIGHT, step: float = 0.025
) -> tuple[list[dict], np.ndarray, dict[str, np.ndarray]]:
    """The paper's robot experiment: 5 joint-space examples along a line, throws tested every
    ``step`` m from 1.4 to 2.1 m, executed in MuJoCo (the paper's robot: 3.36 cm average).

    Returns the rows (one per method; a method that cannot synthesize every test goal, e.g.
    a locally linear fit with too few examples in its kernel, gets a ``note``), the test
    goals (Q, 2) and each method's physics errors (m).
    """
    library = library_for_goals(
        np.column_stack([ROBOT_LINE_X, np.full(len(ROBOT_LINE_X), height)]), "joint"
    )
    knots = select_common_knots(library)
    xs = np.arange(1.4, 2.1 + step / 2, step)
    goals = np.column_stack([xs, np.full(len(xs), height)])
    arm = _arm()
    rows, errors = [], {}
    for method in methods:
        row = {
            "method": method.name,
            "n_examples": library.n_examples,
            "n_test": len(goals),
            "paper_mean_cm": PAPER_ROBOT_LINE_CM if method.paper else None,
        }
        try:
            batch = method.fitted(True, knots, library).synthesize_batch(goals)
        except ValueError as exc:
            rows.append({**row, "note": f"cannot synthesize: {exc}"})
            continue
        ideal = ideal_errors(batch, goals, "joint", arm).summary()
        physics, success = physics_errors(batch, goals)
        errors[method.name] = physics.error_m
        summary = physics.summary()
        rows.append(
            {
                **row,
                "ideal_mean_cm": ideal["mean_cm"],
                "ideal_max_cm": ideal["max_cm"],
                "physics_mean_cm": summary["mean_cm"],
                "physics_max_cm": summary["max_cm"],
                "physics_success_pct": float(100 * success.mean()),
                "note": "",
            }
        )
    return rows, goals, errors


def robot_line_markdown(rows: list[dict]) -> str:
    """Markdown table of :func:`robot_line_rows` (errors in cm)."""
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
    return _markdown(header, cells)


def floor_rows(
    methods: Iterable[Method] = METHODS, grid: float = 0.5, n_goals: int = 2000, seed: int = 0
) -> list[dict]:
    """``BasketThrowFloor-v0``: synthesizers fitted on the floor library (the arm aims
    sideways), executed in MuJoCo for ``n_goals`` baskets drawn uniformly (seeded) on the
    floor area. Rows: method, mean / max error (cm), success (%)."""

    library = floor_library(grid=grid)
    knots = select_common_knots(library)
    goals = np.random.default_rng(seed).uniform(
        (FLOOR_AREA.x_min, FLOOR_AREA.z_min), (FLOOR_AREA.x_max, FLOOR_AREA.z_max), (n_goals, 2)
    )
    rows = []
    for method in methods:
        batch = method.fitted(True, knots, library).synthesize_batch(goals)
        errors, success = physics_errors(batch, goals, layout="floor")
        summary = errors.summary()
        rows.append(
            {
                "method": method.name,
                "n_examples": library.n_examples,
                "n_test": n_goals,
                "physics_mean_cm": summary["mean_cm"],
                "physics_max_cm": summary["max_cm"],
                "physics_success_pct": float(success.mean() * 100),
            }
        )
    return rows


def floor_markdown(rows: list[dict]) -> str:
    """Markdown table of :func:`floor_rows`."""
    header = ["method", "examples", "PHYSICS avg / max (cm)", "PHYSICS success"]
    return _markdown(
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


def _arm():
    from throw_env.arm import Arm

    return Arm()


def write_rows(rows: list[dict], out: Path, stem: str) -> tuple[Path, Path]:
    """Write ``rows`` as ``<stem>.csv`` and a markdown table ``<stem>.md`` under ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    csv_path, md_path = out / f"{stem}.csv", out / f"{stem}.md"
    with csv_path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    md_path.write_text(markdown_tables(rows))
    return csv_path, md_path


def _pair(mean: float | None, worst: float | None) -> str:
    return "" if mean is None else f"{mean:.2f} / {worst:.2f}"


def markdown_tables(rows: list[dict]) -> str:
    """Markdown of the rows, one table per (paper table, space): avg / max error in cm."""
    titles = {"I": "Table I (positions + velocities)", "II": "Table II (positions only)"}
    columns = [
        ("full avg / max (cm)", ""),
        ("reduced avg / max (cm)", ""),
        ("paper full", "paper_"),
        ("paper reduced", "paper_"),
    ]
    physics = [("PHYSICS full", "physics_"), ("PHYSICS reduced", "physics_")]
    lines = []
    for table in TABLES:
        for space in sorted({r["space"] for r in rows}):
            sub = [r for r in rows if r["table"] == table and r["space"] == space]
            if not sub:
                continue
            with_physics = any(r.get("physics_full_mean_cm") is not None for r in sub)
            shown = columns + (physics if with_physics else [])
            header = ["grid", "examples", "method"] + [name for name, _ in shown]
            header += ["PHYSICS success"] if with_physics else []
            lines += [
                f"### {titles[table]}, {space} space",
                "",
                "| " + " | ".join(header) + " |",
                "|" + "---|" * len(header),
            ]
            for r in sub:
                cells = [f"{r['grid_m']} m", str(r["n_examples"]), r["method"]]
                for name, prefix in shown:
                    area = "full" if "full" in name else "reduced"
                    cells.append(
                        _pair(r.get(f"{prefix}{area}_mean_cm"), r.get(f"{prefix}{area}_max_cm"))
                    )
                if with_physics:
                    success = r.get("physics_success_pct")
                    cells.append("" if success is None else f"{success:.2f} %")
                lines.append("| " + " | ".join(cells) + " |")
            lines.append("")
    return "\n".join(lines)
