"""Every figure of the experiments: the paper's Figs. 2-6 and the comparison's error maps
and learning curves. Needs the ``plots`` extra (matplotlib, drawn off-screen). Each figure
is written atomically: a reader never finds half a PNG."""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from baselines.outputs import save_figure
from synthesis.library import MovementLibrary
from throw_env.task import PAPER_AREA, SUCCESS_RADIUS, Area

__all__ = [
    "budget_curves",
    "comparison_error_maps",
    "error_maps",
    "finish_figure",
    "line_errors",
    "pyplot",
    "speed_profiles",
    "timing_surface",
]

_AXIS_WORDS = {"x": "distance", "y": "sideways offset", "z": "height"}
"""How an area's axis is named on a figure: ``basket <word> <axis> (m)``."""
MAP_FLOOR_CM = 0.01
"""Bottom (cm) of the comparison's logarithmic error colour scale: below the best
synthesizer's median error (``docs/results/compare/compare.md``)."""
_TITLE_WIDTH = 38
"""Characters per line of a map panel's title (longer policy names wrap)."""
_TITLE_SIZE = 11
"""Font size (pt) of a map panel's title."""
_LEGEND_WIDTH = 52
"""Characters per line of a budget-figure legend entry (two columns below the axes)."""
_TIMING_GRID = 0.05
"""Spacing (m) of the goals on which the timing surface is drawn."""


def pyplot() -> Any:
    """matplotlib's pyplot on the headless Agg backend (the plots extra)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _axis_label(area: Area, i: int) -> str:
    name = area.axes[i]
    word = _AXIS_WORDS.get(name)
    return f"basket {word} {name} (m)" if word else f"basket {name} (m)"


def finish_figure(fig: Any, path: Path, dpi: int) -> Path:
    """Lay out (unless the figure has its own layout engine), write atomically
    (:func:`baselines.outputs.save_figure`) and close ``fig``."""
    if fig.get_layout_engine() is None:
        fig.tight_layout()
    try:
        return save_figure(fig, path, dpi=dpi)
    finally:
        pyplot().close(fig)


def error_maps(
    panels: Sequence[tuple[str, np.ndarray]],
    goals: np.ndarray,
    example_goals: np.ndarray | Sequence[np.ndarray | None],
    path: Path,
    area: Area = PAPER_AREA,
    vmax_cm: float | None = None,
    grid: bool = True,
    ncols: int = 3,
    vmin_cm: float | None = None,
) -> Path:
    """Fig. 3: throw error (cm) over the area, one panel per (title, errors (Q,) in m).

    Args:
        panels: (title, errors (Q,) (m)) per panel, at most ``ncols`` per row.
        goals: (Q, 2) the baskets (m); with ``grid``, the area's first-axis-major grid
            (as :meth:`throw_env.task.Area.grid`), drawn as an image; otherwise scattered
            baskets, drawn as dots.
        example_goals: (K, 2) the examples' baskets (m), drawn as white dots on every
            panel; or one such array per panel (None: no dots on that panel).
        path: the PNG written.
        area: the goal area (its extent and axis names).
        vmax_cm: top of the shared colour scale (cm); default the 99.5th percentile of
            all panels' errors.
        vmin_cm: bottom of a logarithmic colour scale (cm; smaller errors take its colour),
            which shows differences well below 1 cm next to misses of several cm; None: a
            linear scale from 0.
    """
    plt = pyplot()
    goals = np.asarray(goals, dtype=float)
    vmax = vmax_cm or max(float(np.percentile(e * 100, 99.5)) for _, e in panels)
    ncols = min(ncols, len(panels))
    nrows = -(-len(panels) // ncols)
    fig, axes = plt.subplots(
        nrows, ncols, figsize=(4.4 * ncols + 1.2, 3.0 * nrows), squeeze=False, layout="constrained"
    )
    for ax in axes.ravel()[len(panels) :]:
        ax.set_visible(False)
    n_0, n_1 = len(np.unique(goals[:, 0])), len(np.unique(goals[:, 1]))
    if vmin_cm is None:
        style: dict[str, Any] = {"vmin": 0, "vmax": vmax, "cmap": "viridis"}
    else:
        from matplotlib.colors import LogNorm

        style = {"norm": LogNorm(vmin_cm, max(vmax, 10 * vmin_cm), clip=True), "cmap": "viridis"}
    if isinstance(example_goals, np.ndarray):
        example_goals = [example_goals] * len(panels)
    if len(example_goals) != len(panels):
        raise ValueError(f"{len(example_goals)} example sets for {len(panels)} panels")
    for ax, (title, errors), examples in zip(axes.ravel(), panels, example_goals, strict=False):
        if grid:
            image = ax.imshow(
                (errors * 100).reshape(n_0, n_1).T, origin="lower", extent=area.extent, **style
            )
        else:
            image = ax.scatter(goals[:, 0], goals[:, 1], c=errors * 100, s=6, linewidths=0, **style)
        if examples is not None:
            ax.plot(examples[:, 0], examples[:, 1], "w.", ms=5, mec="k", mew=0.4, clip_on=False)
        ax.set_xlim(*area.bounds(area.axes[0]))
        ax.set_ylim(*area.bounds(area.axes[1]))
        ax.set_aspect("equal")
        name = textwrap.fill(title, _TITLE_WIDTH)
        stats = f"mean {errors.mean() * 100:.2f} cm, max {errors.max() * 100:.2f} cm"
        ax.set_title(f"{name}\n{stats}", fontsize=_TITLE_SIZE)
        ax.set_xlabel(_axis_label(area, 0))
        ax.set_ylabel(_axis_label(area, 1))
    extend = "max" if vmin_cm is None else "both"
    visible = [ax for ax in axes.ravel() if ax.get_visible()]
    fig.colorbar(image, ax=visible, label="error (cm)", shrink=0.6, extend=extend)
    return finish_figure(fig, path, 120)


def comparison_error_maps(
    results: Sequence[Any],
    goals: np.ndarray,
    path: Path,
    grid: bool,
    area: Area = PAPER_AREA,
) -> Path:
    """:func:`error_maps` of the comparison: one panel per policy
    (:class:`~baselines.experiments.compare.PolicyResult`), on one logarithmic colour scale
    from :data:`MAP_FLOOR_CM` to the largest 99th percentile of any policy's errors, so
    that 0.05 cm and 0.5 cm differ as much as 0.5 and 5 cm. Each panel's white dots are
    the examples that policy interpolates (its ``example_goals``; none for an RL agent)."""
    vmax = max(float(np.percentile(r.errors_m * 100, 99)) for r in results)
    panels = [(r.policy, r.errors_m) for r in results]
    examples = [r.example_goals for r in results]
    return error_maps(
        panels, goals, examples, path, area, vmax_cm=vmax, grid=grid, vmin_cm=MAP_FLOOR_CM
    )


def budget_curves(
    curves: Sequence[Any],
    path: Path,
    levels_cm: Sequence[float] = (5.0, 2.0, 1.0, 0.5),
    floor_cm: float | None = None,
    title: str | None = None,
) -> Path:
    """Every method's mean error (cm) against the throws it used (examples + env throws,
    log axis): synthesizers as points at their example count, learners as curves along
    their budget (:class:`~baselines.experiments.budget.MethodCurve`), the levels of the
    "throws to reach" table as dotted lines labelled at the right axis, and on a robot its
    noise floor ``floor_cm`` (cm) as a solid line; ``title`` (None: the ideal robot's)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9.0, 7.6))
    markers = iter("osD^vP")
    for i, c in enumerate(curves):
        color = f"C{i % 10}"
        label = textwrap.fill(f"{c.method} [{c.measured_on}]", _LEGEND_WIDTH)
        if c.is_point:
            ax.plot(c.throws, c.mean_cm, next(markers, "o"), color=color, ms=7, label=label)
        else:
            ax.plot(c.throws, c.mean_cm, ".-", color=color, ms=3, lw=1.2, label=label)
    on_the_axis = ax.get_yaxis_transform()
    for level in levels_cm:
        ax.axhline(level, color="0.5", ls=":", lw=0.8)
        ax.text(1.005, level, f"{level:g} cm", transform=on_the_axis, va="center", fontsize=9)
    threshold = SUCCESS_RADIUS * 100
    ax.axhline(threshold, color="0.2", ls="--", lw=0.8, label=f"success ({threshold:.1f} cm)")
    ax.text(1.005, threshold, f"{threshold:.1f} cm", transform=on_the_axis, va="center", fontsize=9)
    if floor_cm is not None:
        ax.axhline(
            floor_cm, color="k", lw=1.6, label=f"the robot's noise floor ({floor_cm:.2f} cm)"
        )
        ax.text(1.005, floor_cm, "floor", transform=on_the_axis, va="center", fontsize=9)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("throws learned from: examples + env throws (log)")
    ax.set_ylabel("mean error (cm, log)")
    title = title or "Every method's mean error against the throws it learned from"
    ax.set_title(title, fontsize=11)
    ax.legend(fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2)
    ax.grid(alpha=0.3, which="both")
    return finish_figure(fig, path, 120)


def timing_surface(
    timing: Any, library: MovementLibrary, path: Path, area: Area = PAPER_AREA
) -> Path:
    """Fig. 4/7: the fitted release time T(q) s_r(q) (s) over the goals, examples as dots
    (``timing``: a fitted :class:`synthesis.timing.TimingModel`)."""
    plt = pyplot()
    goals = area.grid(_TIMING_GRID)
    shape = area.grid_shape(_TIMING_GRID)
    duration, phase = timing.predict(goals)
    release = (duration * phase).reshape(shape)
    fig = plt.figure(figsize=(6.0, 4.2))
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(
        goals[:, 0].reshape(shape),
        goals[:, 1].reshape(shape),
        release,
        cmap="coolwarm",
        alpha=0.8,
        linewidth=0,
    )
    ax.scatter(
        library.goals[:, 0],
        library.goals[:, 1],
        library.durations * library.release_phases,
        color="r",
        s=8,
        label="examples' release times",
    )
    ax.set_xlabel(_axis_label(area, 0))
    ax.set_ylabel(_axis_label(area, 1))
    ax.set_zlabel("release time (s)")
    ax.legend(loc="upper left", fontsize=8)
    return finish_figure(fig, path, 120)


def speed_profiles(
    library: MovementLibrary, synthesizer: Any, height: float, path: Path, step: float = 0.25
) -> Path:
    """Figs. 2 and 6: Cartesian speed profiles (m/s) of the examples at one basket
    ``height`` (m) and of movements synthesized for baskets every ``step`` m in between
    (Cartesian library, fitted ``synthesizer``)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.4), sharey=True)
    on_row = np.flatnonzero(np.isclose(library.goals[:, 1], height))
    cmap = plt.get_cmap("viridis")
    x_lo, x_hi = library.goals[on_row, 0].min(), library.goals[on_row, 0].max()
    for i in on_row:
        speed = np.linalg.norm(library.sample_velocities(i), axis=1)
        colour = cmap((library.goals[i, 0] - x_lo) / (x_hi - x_lo))
        axes[0].plot(library.times[i] * 1000, speed, color=colour)
    for x in np.arange(x_lo, x_hi + 1e-9, step):
        movement = synthesizer.synthesize(np.array([x, height]))
        t = np.linspace(0.0, movement.duration, 400)
        speed = np.linalg.norm(movement.velocity(t), axis=1)
        axes[1].plot(t * 1000, speed, color=cmap((x - x_lo) / (x_hi - x_lo)))
        axes[1].plot(
            movement.release_time * 1000, np.linalg.norm(movement.release_state()[1]), "k.", ms=4
        )
    axes[0].set_title(f"examples, basket height {height} m")
    axes[1].set_title(f"synthesized, baskets every {step} m")
    for ax in axes:
        ax.set_xlabel("time (ms)")
    axes[0].set_ylabel("ball speed (m/s)")
    return finish_figure(fig, path, 120)


def line_errors(
    distances: np.ndarray,
    errors: Mapping[str, np.ndarray],
    examples: Sequence[float],
    path: Path,
) -> Path:
    """Fig. 5: error (cm) of throws along a line at basket x ``distances`` (m), one curve
    per method (errors in m); the examples' x (m) marked."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 3.4))
    for name, e in errors.items():
        ax.plot(distances, e * 100, ".-", label=name, ms=4)
    for x in examples:
        ax.axvline(x, color="0.8", lw=0.8, zorder=0)
    ax.set_xlabel(_axis_label(PAPER_AREA, 0))
    ax.set_ylabel("error in physics (cm)")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=7)
    return finish_figure(fig, path, 120)
