"""The paper's Tables I and II (Section IV-A), the error budget, the robot line (Section
IV-B) and the floor layout: the rows, computed; :mod:`~baselines.experiments.reports`
writes them.

For every training grid (1.0 / 0.5 / 0.25 m: 15 / 45 / 153 examples) and every
synthesizer, the movements for the 13041 test baskets on the 2.5 cm grid are synthesized
and judged by the ideal ballistic flight from the commanded release state; average and
maximum errors are reported over the full area and over the "reduced" area (shrunk by one
grid side on every edge), beside the paper's.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from baselines.experiments.throw_errors import (
    ThrowErrors,
    ballistic_errors,
    ideal_errors,
    physics_errors,
)
from baselines.synthesizers import (
    METHODS,
    PAPER_LWR,
    TUNED_NAME,
    Method,
    interior_knots,
    method_named,
)
from synthesis.knots import fit_examples, select_common_knots
from synthesis.library import MovementLibrary
from synthesis.lwr import SynthesisBatch, release_states
from throw_env.demos import design_timing, floor_library, library_for_goals, make_library
from throw_env.task import FLOOR_AREA, PAPER_AREA, Area

__all__ = [
    "GRIDS",
    "PAPER_ROBOT_LINE_CM",
    "PAPER_TABLES",
    "ROBOT_LINE_HEIGHT",
    "ROBOT_LINE_X",
    "SUMMARY_KEYS",
    "TABLES",
    "ErrorMaps",
    "error_budget_rows",
    "error_maps",
    "evaluate_synthesizer",
    "floor_rows",
    "reduced_mask",
    "robot_line_rows",
    "table_rows",
]

GRIDS = (1.0, 0.5, 0.25)
"""Training-grid sides (m) of the paper's libraries: 15 / 45 / 153 examples."""
PAPER_TABLES = {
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
"""The paper's Tables I and II (cm): (table, space, grid (m)) -> (full avg, full max,
reduced avg, reduced max)."""
TABLES = {"I": True, "II": False}
"""Paper table -> whether the regression uses the examples' velocities."""
SUMMARY_KEYS = ("full_mean_cm", "full_max_cm", "reduced_mean_cm", "reduced_max_cm")


def _arm() -> Any:
    from throw_env.arm import Arm

    return Arm()


def evaluate_synthesizer(
    synthesizer: Any, goals: np.ndarray, space: str, arm: Any = None
) -> ThrowErrors:
    """Ideal-ballistic errors of a fitted synthesizer's movements for goals (Q, 2) (m)."""
    return ideal_errors(synthesizer.synthesize_batch(goals), goals, space, arm)


def reduced_mask(goals: np.ndarray, grid: float, area: Area = PAPER_AREA) -> np.ndarray:
    """Goals (Q, 2) (m) inside the area shrunk by one grid side ``grid`` (m) on every edge.

    (For the 1 m grid the paper's 2 m high area shrinks to the line z = 1.1 m.)
    """
    return area.shrunk(grid).contains(goals, tol=1e-9)


def _summaries(errors: ThrowErrors, reduced: np.ndarray) -> dict[str, float | None]:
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


def _physics_columns(
    batch: SynthesisBatch, goals: np.ndarray, reduced: np.ndarray, run: bool
) -> dict[str, float | None]:
    """PHYSICS columns (None unless ``run``): the same movements executed in MuJoCo."""
    columns: dict[str, float | None] = {f"physics_{key}": None for key in SUMMARY_KEYS}
    columns["physics_success_pct"] = None
    if run:
        errors = physics_errors(batch, goals)
        columns.update({f"physics_{k}": v for k, v in _summaries(errors, reduced).items()})
        columns["physics_success_pct"] = errors.success_pct
    return columns


def table_rows(
    space: str,
    grids: Iterable[float] = GRIDS,
    methods: Iterable[Method] = METHODS,
    goals: np.ndarray | None = None,
    progress: Callable[[str], None] | None = None,
    physics: Iterable[str] = (),
) -> list[dict[str, Any]]:
    """Rows of Tables I and II for one space: every (table, grid, method) cell.

    Args:
        space: ``"cartesian"`` or ``"joint"``.
        grids: training-grid sides (m).
        methods: the synthesizers compared.
        goals: test goals (Q, 2) (m); default the paper's 2.5 cm grid (13041 goals).
        progress: called with a short description before each cell.
        physics: names of methods whose Table I movements are also executed in MuJoCo
            (joint space only): adds the PHYSICS columns.

    Returns:
        One dict per cell: errors in cm (``full_*``, ``reduced_*``, ``paper_*``,
        ``physics_*``), ``physics_success_pct`` (%), ``fit_s`` (s) and the cell's labels.
    """
    physics = set(physics)
    if physics and space != "joint":
        raise ValueError("physics columns need joint-space movements (space='joint')")
    goals = PAPER_AREA.test_grid() if goals is None else goals
    methods = tuple(methods)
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
                row = {
                    "table": table,
                    "space": space,
                    "grid_m": grid,
                    "n_examples": library.n_examples,
                    "method": method.name,
                    "velocities": velocities and method.uses_velocities,
                    **_summaries(ideal_errors(batch, goals, space, arm), reduced),
                    "n_test": len(goals),
                    "n_knots": interior_knots(knots),
                    "fit_s": fit_s,
                }
                paper = PAPER_TABLES.get((table, space, grid)) if method.paper else None
                row.update(
                    zip(["paper_" + key for key in SUMMARY_KEYS], paper or [None] * 4, strict=True)
                )
                row.update(
                    _physics_columns(batch, goals, reduced, method.name in physics and table == "I")
                )
                rows.append(row)
    return rows


@dataclass(frozen=True)
class ErrorMaps:
    """The data of Fig. 3 for one library: errors (m) of the paper's LWR and the tuned one
    on the test grid (and, in joint space, the paper's LWR executed in physics).

    Attributes:
        library: the examples.
        paper: the paper's LWR fitted on them (its ``timing`` draws Fig. 4).
        goals: (Q, 2) the test grid (m), first-axis-major.
        panels: (title, errors (Q,) (m)) per map.
    """

    library: MovementLibrary
    paper: Any
    goals: np.ndarray
    panels: list[tuple[str, np.ndarray]]


def error_maps(space: str, grid: float = 0.5, goals: np.ndarray | None = None) -> ErrorMaps:
    """:class:`ErrorMaps` of the ``grid`` library (m) of ``space`` on ``goals`` (default the
    paper's 2.5 cm test grid)."""
    library = make_library(grid=grid, space=space)
    knots = select_common_knots(library)
    goals = PAPER_AREA.test_grid() if goals is None else goals
    arm = _arm() if space == "joint" else None
    paper = PAPER_LWR.fitted(True, knots, library)
    tuned = method_named(TUNED_NAME).fitted(True, knots, library)
    panels = [
        (PAPER_LWR.name, evaluate_synthesizer(paper, goals, space, arm).error_m),
        (TUNED_NAME, evaluate_synthesizer(tuned, goals, space, arm).error_m),
    ]
    if space == "joint":
        physics = physics_errors(paper.synthesize_batch(goals), goals)
        panels.insert(1, (f"{PAPER_LWR.name}, PHYSICS", physics.error_m))
    return ErrorMaps(library, paper, goals, panels)


def error_budget_rows(
    grids: Iterable[float] = GRIDS, goals: np.ndarray | None = None
) -> list[dict[str, Any]]:
    """Where the Cartesian errors come from, per grid, for the paper's LWR and the tuned one.

    Columns: the examples' own spline fits judged at their own goals (the fit floor); the
    synthesizer's error on the test goals with its timing model, and with the design's
    exact T and s_r substituted (the shape alone); the timing model's largest errors in
    T and in the release time s_r T (ms). Errors in cm.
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
        for method in (PAPER_LWR, method_named(TUNED_NAME)):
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
                    "n_knots": interior_knots(knots),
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


ROBOT_LINE_X = (1.37, 1.63, 1.77, 1.98, 2.18)
"""The paper's real-robot examples (m): five baskets along a line (Section IV-B)."""
ROBOT_LINE_HEIGHT = PAPER_AREA.bounds("z")[0]
"""Basket height of our robot-line experiment (m): the bottom edge of the paper's area."""
ROBOT_LINE_TEST = (1.4, 2.1)
"""First and last basket x (m) of the robot line's test throws."""
PAPER_ROBOT_LINE_CM = 3.36
"""The paper's average error on its real robot (cm)."""


def robot_line_rows(
    methods: Iterable[Method] = METHODS, height: float = ROBOT_LINE_HEIGHT, step: float = 0.025
) -> tuple[list[dict[str, Any]], np.ndarray, dict[str, np.ndarray]]:
    """The paper's robot experiment: 5 joint-space examples along a line, throws tested every
    ``step`` m from 1.4 to 2.1 m, executed in MuJoCo (the paper's robot: 3.36 cm average).

    Returns the rows (one per method; a method that cannot synthesize every test goal, e.g.
    a locally linear fit with too few examples in its kernel, gets a ``note``; errors in
    cm), the test goals (Q, 2) (m) and each method's physics errors (m).
    """
    library = library_for_goals(
        np.column_stack([ROBOT_LINE_X, np.full(len(ROBOT_LINE_X), height)]), "joint"
    )
    knots = select_common_knots(library)
    first, last = ROBOT_LINE_TEST
    xs = np.arange(first, last + step / 2, step)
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
        physics = physics_errors(batch, goals)
        errors[method.name] = physics.error_m
        summary = physics.summary()
        rows.append(
            {
                **row,
                "ideal_mean_cm": ideal["mean_cm"],
                "ideal_max_cm": ideal["max_cm"],
                "physics_mean_cm": summary["mean_cm"],
                "physics_max_cm": summary["max_cm"],
                "physics_success_pct": physics.success_pct,
                "note": "",
            }
        )
    return rows, goals, errors


def floor_rows(
    methods: Iterable[Method] = METHODS, grid: float = 0.5, n_goals: int = 2000, seed: int = 0
) -> list[dict[str, Any]]:
    """``BasketThrowFloor-v0``: synthesizers fitted on the floor library (the arm aims
    sideways), executed in MuJoCo for ``n_goals`` baskets drawn uniformly (seeded) on the
    floor area. Rows: method, mean / max error (cm), success (%)."""
    library = floor_library(grid=grid)
    knots = select_common_knots(library)
    goals = FLOOR_AREA.sample(np.random.default_rng(seed), n_goals)
    rows = []
    for method in methods:
        batch = method.fitted(True, knots, library).synthesize_batch(goals)
        errors = physics_errors(batch, goals, layout="floor")
        summary = errors.summary()
        rows.append(
            {
                "method": method.name,
                "n_examples": library.n_examples,
                "n_test": n_goals,
                "physics_mean_cm": summary["mean_cm"],
                "physics_max_cm": summary["max_cm"],
                "physics_success_pct": errors.success_pct,
            }
        )
    return rows
