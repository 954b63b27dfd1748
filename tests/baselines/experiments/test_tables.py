"""The tables' rows: areas, methods, the robot line, the floor layout, the error budget."""

import numpy as np
import pytest

from baselines.experiments.tables import (
    PAPER_ROBOT_LINE_CM,
    SUMMARY_KEYS,
    error_budget_rows,
    floor_rows,
    reduced_mask,
    robot_line_rows,
    table_rows,
)
from baselines.synthesizers import METHODS, PAPER_LWR, TUNED_NAME, method_named
from throw_env.task import PAPER_AREA

GOALS = np.array([[2.0, 1.1], [3.3, 0.4], [4.9, 1.9], [1.3, 2.0], [3.0, 1.1]])


def test_reduced_area_counts():
    goals = PAPER_AREA.test_grid()
    assert reduced_mask(goals, 0.5).sum() == 121 * 41
    assert reduced_mask(goals, 1.0).sum() == 81  # the 2 m high area shrinks to a line
    line = goals[reduced_mask(goals, 1.0)]
    np.testing.assert_allclose(line[:, 1], 1.1)
    assert line[:, 0].min() == pytest.approx(2.2) and line[:, 0].max() == pytest.approx(4.2)


def test_table_rows_cover_every_method_and_table():
    rows = table_rows("cartesian", grids=[1.0], goals=GOALS)
    assert len(rows) == 2 * len(METHODS)
    assert [r["table"] for r in rows] == ["I"] * len(METHODS) + ["II"] * len(METHODS)
    for row, method in zip(rows, METHODS * 2, strict=True):
        assert row["method"] == method.name and row["n_examples"] == 15
        assert row["full_max_cm"] >= row["full_mean_cm"] > 0
        # the reduced area of the 1 m grid is the line z = 1.1 m: two of the goals
        assert row["reduced_max_cm"] >= row["reduced_mean_cm"] > 0
        assert (row["paper_full_mean_cm"] is not None) == method.paper
        assert row["velocities"] == (row["table"] == "I" and method.uses_velocities)
        assert row["physics_full_mean_cm"] is None and row["n_test"] == len(GOALS)
    for method in METHODS:
        table_1, table_2 = (r for r in rows if r["method"] == method.name)
        same = [table_1[k] == table_2[k] for k in SUMMARY_KEYS]
        # a method that ignores velocities gives the same numbers in both tables
        assert all(same) == (not method.uses_velocities)


def test_physics_columns_need_joint_space():
    with pytest.raises(ValueError, match="joint"):
        table_rows("cartesian", grids=[1.0], goals=GOALS, physics=[PAPER_LWR.name])


def test_joint_rows_with_physics_agree_with_the_commanded_movements():
    chosen = [PAPER_LWR, method_named("nearest example")]
    rows = table_rows("joint", grids=[1.0], methods=chosen, goals=GOALS, physics=[PAPER_LWR.name])
    paper_1 = rows[0]
    assert paper_1["physics_full_mean_cm"] == pytest.approx(paper_1["full_mean_cm"], abs=0.1)
    assert 0 <= paper_1["physics_success_pct"] <= 100
    # physics only where asked: the paper's LWR in Table I
    assert all(r["physics_full_mean_cm"] is None for r in rows[1:])


def test_unknown_method_is_refused():
    with pytest.raises(ValueError, match="no method named"):
        method_named("LWR (paper, Eq. 7)")


def test_robot_line_runs_in_physics_and_flags_unusable_methods():
    chosen = [m for m in METHODS if m.paper or m.name == TUNED_NAME]
    rows, goals, errors = robot_line_rows(chosen, step=0.1)
    np.testing.assert_allclose(goals[:, 0], np.linspace(1.4, 2.1, 8))
    np.testing.assert_array_equal(goals[:, 1], PAPER_AREA.low[1])
    paper, sampled, tuned = rows
    assert paper["paper_mean_cm"] == sampled["paper_mean_cm"] == PAPER_ROBOT_LINE_CM
    assert tuned["paper_mean_cm"] is None
    assert paper["physics_success_pct"] == 100.0
    # physics executes the commanded movement: it agrees with the ideal judge to a millimetre
    assert abs(paper["physics_mean_cm"] - paper["ideal_mean_cm"]) < 0.1
    # a narrow locally linear kernel has goals with a single weighted example on this line
    assert "cannot synthesize" in tuned["note"]
    assert set(errors) == {paper["method"], sampled["method"]}
    assert errors[paper["method"]].mean() * 100 == pytest.approx(paper["physics_mean_cm"])


def test_floor_rows_on_seeded_floor_baskets():
    chosen = [PAPER_LWR, method_named(TUNED_NAME)]
    paper, tuned = floor_rows(chosen, n_goals=12, seed=3)
    assert paper["n_test"] == tuned["n_test"] == 12 and paper["n_examples"] == 45
    # the locally linear fit follows the aiming angle; the kernel average does not
    assert tuned["physics_mean_cm"] < paper["physics_mean_cm"]
    assert tuned["physics_success_pct"] == 100.0


def test_error_budget_separates_fit_floor_timing_and_shape():
    goals = PAPER_AREA.grid(0.1)
    paper, tuned = error_budget_rows(grids=[0.5], goals=goals)
    # the examples' own fits are far more accurate than any synthesis between them
    assert paper["own_fit_mean_cm"] < 0.1 < paper["total_mean_cm"]
    assert tuned["total_mean_cm"] < paper["total_mean_cm"]
    # both synthesizers share the library's timing model
    assert paper["duration_error_max_ms"] == tuned["duration_error_max_ms"]
    assert paper["own_fit_mean_cm"] == tuned["own_fit_mean_cm"]
