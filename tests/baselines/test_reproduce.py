import numpy as np

from baselines.interpolation import CoefficientInterpolator
from baselines.reproduce import (
    METHODS,
    evaluate_synthesizer,
    markdown_tables,
    reduced_mask,
    table_rows,
)
from throw_env import demos


def test_reduced_area_counts():
    goals = demos.PAPER_AREA.test_grid()
    assert reduced_mask(goals, 0.5).sum() == 121 * 41
    assert reduced_mask(goals, 1.0).sum() == 81  # the 2 m high area shrinks to a line


def test_examples_own_fits_hit_their_baskets():
    library = demos.make_library(grid=1.0)
    interp = CoefficientInterpolator().fit(library)
    errors = evaluate_synthesizer(interp, library.goals, "cartesian")
    assert errors.reached.all()
    assert errors.error_m.max() < 2e-3  # the spline-fit floor: a few mm at most


def test_table_rows_cover_every_method_and_table():
    goals = np.array([[2.0, 1.0], [3.3, 0.4], [4.9, 1.9], [1.3, 2.0]])
    rows = table_rows("cartesian", grids=[1.0], goals=goals)
    assert len(rows) == 2 * len(METHODS)
    assert {r["table"] for r in rows} == {"I", "II"}
    for row in rows:
        assert np.isfinite(row["full_mean_cm"]) and row["full_max_cm"] >= row["full_mean_cm"]
    paper_rows = [r for r in rows if r["paper_full_mean_cm"] is not None]
    # the paper's method on exact and on sample-recorded releases, in Tables I and II
    assert [r["paper_full_mean_cm"] for r in paper_rows] == [9.85, 9.85, 10.23, 10.23]
    text = markdown_tables(rows)
    assert "9.85 / 37.71" in text and "Table II" in text


def test_robot_line_runs_in_physics_and_flags_unusable_methods():
    from baselines.reproduce import METHODS, PAPER_ROBOT_LINE_CM, TUNED_NAME, robot_line_rows

    chosen = [m for m in METHODS if m.paper or m.name == TUNED_NAME]
    rows, goals, errors = robot_line_rows(chosen, step=0.1)
    assert len(goals) == 8  # 1.4, 1.5, ..., 2.1 m
    paper, sampled, tuned = rows
    assert paper["paper_mean_cm"] == PAPER_ROBOT_LINE_CM
    assert paper["physics_success_pct"] == 100.0
    # physics executes the commanded movement: it agrees with the ideal judge to a millimetre
    assert abs(paper["physics_mean_cm"] - paper["ideal_mean_cm"]) < 0.1
    # a narrow locally linear kernel has goals with a single weighted example on this line
    assert "cannot synthesize" in tuned["note"]
    assert sampled["paper_mean_cm"] == PAPER_ROBOT_LINE_CM
    assert set(errors) == {paper["method"], sampled["method"]}


def test_error_budget_separates_fit_floor_timing_and_shape():
    from baselines.reproduce import error_budget_rows

    goals = demos.PAPER_AREA.grid(0.1)
    paper, tuned = error_budget_rows(grids=[0.5], goals=goals)
    # the examples' own fits are far more accurate than any synthesis between them
    assert paper["own_fit_mean_cm"] < 0.1 < paper["total_mean_cm"]
    assert tuned["total_mean_cm"] < paper["total_mean_cm"]
    # both synthesizers share the library's timing model
    assert paper["duration_error_max_ms"] == tuned["duration_error_max_ms"]
