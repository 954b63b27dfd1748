"""The study's report: rliable's intervals, IQMs, throws to reach, the median seed, the
summary and the figures."""

import itertools

import numpy as np
import pytest
from scipy.stats import trim_mean

from baselines.study import report

from .helpers import needs_rliable, synthetic_rows


@needs_rliable
def test_the_interval_is_around_the_iqm_the_mean_of_the_middle_half():
    # 8 values: the middle half is the 3rd..6th smallest
    x = np.array([100.0, 1.0, 7.0, 3.0, 5.0, 2.0, 50.0, 4.0])
    point = float(report.interval(x.reshape(-1, 1), reps=50)[0])
    assert point == pytest.approx(np.mean([3.0, 4.0, 5.0, 7.0]))
    # 5 values: scipy's trim_mean cuts int(0.25 * 5) = 1 at each end
    five = np.array([9.0, 1.0, 2.0, 3.0, 4.0]).reshape(-1, 1)
    assert float(report.interval(five, reps=50)[0]) == pytest.approx(3.0)


@needs_rliable
def test_bootstrap_interval_matches_the_exact_bootstrap_distribution():
    """With 4 seeds and one task, the stratified bootstrap resamples the 4 seeds with
    replacement: 4**4 equally likely resamples, so the bootstrap distribution of the IQM is
    known exactly. rliable's percentile interval (Monte Carlo, 20000 resamples) must give
    its 2.5 % and 97.5 % quantiles where they lie well inside an atom of the distribution
    (checked: more than 5 Monte Carlo standard errors from the atom's ends)."""
    scores = np.array([1.0, 2.0, 4.0, 8.0])
    resamples = itertools.product(range(4), repeat=4)
    values = np.array([trim_mean(scores[list(i)], 0.25) for i in resamples])
    atoms, counts = np.unique(values, return_counts=True)
    cdf = np.cumsum(counts) / counts.sum()
    reps = 10000
    sigma = np.sqrt(0.025 * 0.975 / reps)
    expected = []
    for q in (0.025, 0.975):
        k = int(np.searchsorted(cdf, q))
        low_end = cdf[k - 1] if k else 0.0
        assert q - low_end > 5 * sigma and cdf[k] - q > 5 * sigma
        expected.append(atoms[k])
    point, ci = report.interval(scores.reshape(-1, 1), reps=reps, seed=3)
    assert float(point) == pytest.approx(trim_mean(scores, 0.25))
    np.testing.assert_allclose(np.ravel(ci), expected)


@needs_rliable
def test_interval_is_seeded_and_leaves_the_global_rng_alone():
    scores = np.array([[1.0], [5.0], [2.0], [9.0], [4.0]])
    np.random.seed(123)  # noqa: NPY002
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    a = report.interval(scores, reps=500, seed=7)[1]
    after = np.random.get_state()[1]  # noqa: NPY002
    b = report.interval(scores, reps=500, seed=7)[1]
    np.testing.assert_array_equal(before, after)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, report.interval(scores, reps=500, seed=8)[1])


@needs_rliable
def test_equal_seeds_give_a_zero_width_interval():
    point, ci = report.interval(np.full((5, 1), 2.5), reps=200)
    assert float(point) == 2.5
    np.testing.assert_array_equal(np.ravel(ci), [2.5, 2.5])


def test_throws_to_reach_and_median_seed():
    throws = np.array([0, 50, 100, 150])
    errors = np.array([3.0, 1.5, 0.9, 1.1])
    assert report.throws_to_reach(throws, errors, 1.0) == 100
    assert report.throws_to_reach(throws, errors, 3.0) == 0
    assert report.throws_to_reach(throws, errors, 0.5) == float("inf")
    assert report.median_seed([0, 1, 2, 3, 4], [5.0, 1.0, 3.0, 9.0, 2.0]) == 2
    assert report.median_seed([7, 8, 9, 10], [4.0, 1.0, 3.0, 2.0]) == 10  # lower middle


@needs_rliable
def test_the_report_draws_its_figures(tmp_path):
    pytest.importorskip("matplotlib")
    paths = report.write_report(synthetic_rows(), tmp_path, reps=50)
    for name in ("curves.png", "profiles.png"):
        assert tmp_path / name in paths
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@needs_rliable
def test_summary_of_synthetic_study(tmp_path):
    rows = synthetic_rows()
    rows += [{**rows[0], "seed": 9}]  # an unfinished seed (only its 0-throw row)
    (s,) = report.summarize(rows, reps=400)
    final = np.array([8.0 / 11 / (1 + k) for k in range(5)])
    assert s.seeds == [0, 1, 2, 3, 4] and s.incomplete == [9]
    np.testing.assert_allclose(s.final_mean_cm, final)
    assert s.error_iqm[0] == pytest.approx(np.mean(np.sort(final)[1:4]))
    assert s.error_iqm[1] <= s.error_iqm[0] <= s.error_iqm[2]
    assert s.selected_seed == 2  # the median final error
    # throws to reach 2 cm: seed 0 at 50 (8/6 = 1.33 cm), seed 1 at 25 (8/3.5/2 = 1.14)
    point, low, high, reached = s.reach[2.0]
    # (seeds 2-4 at 25, 0, 0): IQM of {0, 0, 25, 25, 50} = mean of the middle three
    assert reached == 5 and point == pytest.approx(np.mean([0, 25, 25]))
    assert low <= point <= high <= 50
    # 0.5 cm: seed 0 never (0.727 cm at 100), seeds 1-4 at 100, 50, 50, 25 throws
    assert s.reach[0.5][3] == 4
    assert s.reach[0.5][0] == pytest.approx(np.mean([50, 50, 100]))
    assert s.reach[0.5][2] == float("inf")  # resamples with 2+ "never" seeds: beyond budget
    np.testing.assert_array_equal(s.curve_throws, [0, 25, 50, 100])
    assert np.all(np.diff(s.curve_error[0]) < 0)
    # profile: fraction of seeds with final error <= tau
    taus = report.TAUS_CM
    np.testing.assert_allclose(s.profile[0], [np.mean(final <= t) for t in taus])
    paths = report.write_report(
        rows, tmp_path / "r", {"m": "synthetic"}, "head\n", figures=False, reps=400
    )
    text = (tmp_path / "r" / "report.md").read_text()
    assert text.startswith("head\n") and "m: synthetic" in text and "(+1 unfinished)" in text
    assert {p.name for p in paths} == {"report.md", "final.csv", "reach.csv", "curves.csv"}
    lines = (tmp_path / "r" / "final.csv").read_text().splitlines()
    assert lines[0].split(",")[-1] == "selected" and lines[3].endswith(",1")  # seed 2


@needs_rliable
def test_a_final_row_past_the_budget_is_the_final_models():
    """A run ends at whole rollouts, past its budget, and evaluates the model it ends with:
    that last row is the seed's final one."""
    rows = synthetic_rows()
    rows += [{**rows[3], "throws": 120, "mean_error_cm": 99.0}]  # seed 0's final model
    budget, _, done = report.finished_trials(rows, "m")
    assert budget == 100 and done[0][-1]["throws"] == 120 and len(done) == 5
    (s,) = report.summarize(rows, reps=100)
    assert s.final_mean_cm[0] == 99.0 and s.error_iqm[0] > 0.2  # the IQM counts it
    np.testing.assert_array_equal(s.curve_throws, [0, 25, 50, 100])  # throws every seed has


@needs_rliable
def test_a_method_without_a_finished_trial_is_listed_as_unfinished(tmp_path):
    rows = synthetic_rows()
    rows += [{**r, "method": "late", "budget": 200} for r in synthetic_rows(2)]
    assert [s.method for s in report.summarize(rows, reps=100)] == ["m"]
    assert report.unfinished_methods(rows) == {"late": (2, 100, 200)}
    report.write_report(rows, tmp_path, figures=False, reps=100)
    assert "late: 2 trial(s), furthest at 100 of 200 throws" in (tmp_path / "report.md").read_text()


@needs_rliable
def test_mixed_budgets_are_refused():
    rows = synthetic_rows()
    rows[0] = {**rows[0], "budget": 50}
    with pytest.raises(ValueError, match="budgets"):
        report.summarize(rows, reps=100)
