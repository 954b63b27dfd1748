"""The figures: written, labelled from the task's areas, the threshold from the task."""

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from matplotlib.figure import Figure

from baselines.experiments import plots
from baselines.experiments.compare import PolicyResult
from throw_env.task import FLOOR_AREA, PAPER_AREA, SUCCESS_RADIUS


@pytest.fixture
def saved(monkeypatch):
    """The figures saved during a test (their axes stay readable after closing)."""
    figures = []
    original = Figure.savefig

    def savefig(self, *args, **kwargs):
        figures.append(self)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", savefig)
    return figures


def test_error_maps_on_a_grid_and_scattered_label_the_areas_axes(tmp_path, saved):
    goals = FLOOR_AREA.grid(0.5)
    errors = np.linspace(0.0, 0.1, len(goals))
    path = plots.error_maps(
        [("a", errors), ("b", errors[::-1])], goals, goals[::4], tmp_path / "grid.png", FLOOR_AREA
    )
    assert path.stat().st_size > 5_000
    ax = saved[-1].axes[0]
    assert ax.get_xlabel() == "basket distance x (m)" and "y (m)" in ax.get_ylabel()
    assert ax.get_xlim() == FLOOR_AREA.bounds("x") and ax.get_ylim() == FLOOR_AREA.bounds("y")
    assert ax.images[0].get_extent() == list(FLOOR_AREA.extent)
    scattered = PAPER_AREA.sample(np.random.default_rng(0), 30)
    plots.error_maps([("c", errors[:30])], scattered, scattered[:3], tmp_path / "dots.png",
                     grid=False)  # fmt: skip
    ax = saved[-1].axes[0]
    assert ax.get_ylabel() == "basket height z (m)" and not ax.images


def _result(name, err, n_examples=None, throws=None, best=None):
    return PolicyResult(
        name, np.full(5, err), np.ones(5, bool), "", n_examples, throws, 1.0, 1e-3,
        extra={"best_model_timesteps": best},
    )  # fmt: skip


def test_the_budget_figure_draws_points_curves_levels_and_a_log_axis(tmp_path, saved):
    from baselines.experiments.budget import MethodCurve

    curves = [
        MethodCurve("LWR", [45], [1.4], "comparison goals"),
        MethodCurve("agent", [1000, 2000], [20.0, 6.0], "its baskets"),
    ]
    plots.budget_curves(curves, tmp_path / "budget.png", levels_cm=(5.0, 0.5))
    ax = saved[-1].axes[0]
    assert ax.get_xscale() == "log" == ax.get_yscale()
    levels = {round(line.get_ydata()[0], 9) for line in ax.get_lines() if len(line.get_ydata()) == 2
              and line.get_ydata()[0] == line.get_ydata()[1]}  # fmt: skip
    assert {5.0, 0.5, round(SUCCESS_RADIUS * 100, 9)} <= levels
    labelled = {text.get_text(): text.get_position()[1] for text in ax.texts}
    assert labelled["5 cm"] == 5.0 and labelled["0.5 cm"] == 0.5
    assert labelled[f"{SUCCESS_RADIUS * 100:.1f} cm"] == SUCCESS_RADIUS * 100
    assert "cm" not in ax.get_title()  # the levels are named on the axis, not in the title
    drawn = {line.get_label(): list(line.get_xdata()) for line in ax.get_lines()}
    assert drawn["LWR [comparison goals]"] == [45]
    assert drawn["agent [its baskets]"] == [1000, 2000]


def test_comparison_error_maps_share_one_log_scale(tmp_path, saved):
    """Errors from 0.01 cm to the largest 99th percentile, one colour each decade apart."""
    goals = PAPER_AREA.grid(0.5)
    results = [_result("LWR", 0.0, n_examples=45), _result("agent", 0.0, throws=10)]
    results[0].errors_m = np.linspace(0.0, 0.02, len(goals))
    results[1].errors_m = np.full(len(goals), 0.5)
    results[0].example_goals = PAPER_AREA.grid(1.0)
    plots.comparison_error_maps(results, goals, tmp_path / "maps.png", grid=True)
    images = [ax.images[0] for ax in saved[-1].axes if ax.images]
    assert [im.get_clim() for im in images] == [(plots.MAP_FLOOR_CM, pytest.approx(50.0))] * 2
    norm = images[0].norm
    assert norm(0.1) - norm(0.01) == pytest.approx(norm(1.0) - norm(0.1))
    dots = [
        [len(line.get_xdata()) for line in ax.get_lines()] for ax in saved[-1].axes if ax.images
    ]
    assert dots == [[15], []]  # each policy's own examples; none for the agent


def test_error_maps_share_one_colour_bar_and_readable_titles(tmp_path, saved):
    goals = PAPER_AREA.grid(0.5)
    panels = [(f"a policy with a long name number {i}", goals[:, 0] / 100) for i in range(5)]
    plots.error_maps(panels, goals, goals, tmp_path / "maps.png", vmin_cm=0.01)
    figure = saved[-1]
    bars = [ax for ax in figure.axes if ax.get_label() == "<colorbar>"]
    assert len(bars) == 1 and bars[0].get_ylabel() == "error (cm)"
    maps = [ax for ax in figure.axes if ax.images]
    assert len(maps) == 5
    assert all(ax.title.get_fontsize() >= 10 for ax in maps)
    assert all(max(map(len, ax.get_title().splitlines())) <= 40 for ax in maps)


def test_error_maps_want_one_example_set_per_panel(tmp_path):
    goals = PAPER_AREA.grid(0.5)
    with pytest.raises(ValueError, match="1 example sets for 2 panels"):
        plots.error_maps(
            [("a", goals[:, 0]), ("b", goals[:, 0])], goals, [goals], tmp_path / "m.png"
        )


def test_the_papers_figures_are_written(tmp_path, cartesian_library):
    from synthesis.lwr import LWRSynthesizer

    lwr = LWRSynthesizer().fit(cartesian_library)
    middle = sum(PAPER_AREA.bounds("z")) / 2
    paths = [
        plots.timing_surface(lwr.timing, cartesian_library, tmp_path / "timing.png"),
        plots.speed_profiles(cartesian_library, lwr, middle, tmp_path / "speed.png", step=1.0),
        plots.line_errors(np.array([1.4, 1.5]), {"m": np.array([0.01, 0.02])}, (1.45,),
                          tmp_path / "line.png"),
    ]  # fmt: skip
    assert all(p.stat().st_size > 5_000 for p in paths)


def test_learning_curve_titles_say_which_run(tmp_path, saved):
    from baselines.experiments.learning_plot import learning_curve_figure

    def run(examples, throws):
        return [
            {"throws": t, "examples": examples + t, "mean_cm": 1.0 / (1 + t), "max_cm": 2.0}
            for t in range(0, throws + 1, 50)
        ]

    learning_curve_figure(run(15, 500), tmp_path / "a.png")
    learning_curve_figure(run(45, 1000), tmp_path / "b.png")
    titles = [figure.axes[0].get_title() for figure in saved[-2:]]
    assert "15 examples + 500 throws" in titles[0] and "45 examples + 1000 throws" in titles[1]
    learning_curve_figure(
        {"x": run(15, 100), "y": run(45, 100)}, tmp_path / "c.png", (0.25,), title="T"
    )
    assert saved[-1].axes[0].get_title() == "T"
    assert [text.get_text() for text in saved[-1].axes[0].texts] == ["0.25 cm"]
