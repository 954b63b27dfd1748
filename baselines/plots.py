"""Figures of the reproduction (the paper's Figs. 2-4 and 6); needs the ``plots`` extra."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from synthesis import MovementLibrary
from throw_env.demos import PAPER_AREA, Area


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def error_maps(
    panels: list[tuple[str, np.ndarray]],
    goals: np.ndarray,
    example_goals: np.ndarray,
    path: Path,
    area: Area = PAPER_AREA,
    vmax_cm: float | None = None,
) -> Path:
    """Fig. 3: throw error (cm) over the area, one panel per (title, errors (Q,) in m).

    ``goals`` (Q, 2) must be an x-major grid (as :meth:`Area.test_grid`); the examples'
    goals are drawn as dots.
    """
    plt = _pyplot()
    xs, zs = np.unique(goals[:, 0]), np.unique(goals[:, 1])
    vmax = vmax_cm or max(float(np.percentile(e * 100, 99.5)) for _, e in panels)
    fig, axes = plt.subplots(1, len(panels), figsize=(4.6 * len(panels), 3.0), squeeze=False)
    for ax, (title, errors) in zip(axes[0], panels, strict=True):
        image = ax.imshow(
            (errors * 100).reshape(len(xs), len(zs)).T,
            origin="lower",
            aspect="equal",
            extent=(area.x_min, area.x_max, area.z_min, area.z_max),
            vmin=0,
            vmax=vmax,
            cmap="viridis",
        )
        ax.plot(example_goals[:, 0], example_goals[:, 1], "w.", ms=4)
        ax.set_title(
            f"{title}\nmean {errors.mean() * 100:.2f} cm, max {errors.max() * 100:.2f} cm",
            fontsize=9,
        )
        ax.set_xlabel("basket distance x (m)")
        ax.set_ylabel("basket height z (m)")
        fig.colorbar(image, ax=ax, label="error (cm)", shrink=0.8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def timing_surface(timing, library: MovementLibrary, path: Path, area: Area = PAPER_AREA) -> Path:
    """Fig. 4/7: the fitted release time T(q) s_r(q) (s) over the goals, examples as dots."""
    plt = _pyplot()
    xs = np.linspace(area.x_min, area.x_max, 81)
    zs = np.linspace(area.z_min, area.z_max, 41)
    grid = np.array([(x, z) for x in xs for z in zs])
    duration, phase = timing.predict(grid)
    release = (duration * phase).reshape(len(xs), len(zs))
    fig = plt.figure(figsize=(6.0, 4.2))
    ax = fig.add_subplot(projection="3d")
    xx, zz = np.meshgrid(xs, zs, indexing="ij")
    ax.plot_surface(xx, zz, release, cmap="coolwarm", alpha=0.8, linewidth=0)
    ax.scatter(
        library.goals[:, 0],
        library.goals[:, 1],
        library.durations * library.release_phases,
        color="r",
        s=8,
        label="examples' release times",
    )
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_zlabel("release time (s)")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def speed_profiles(
    library: MovementLibrary, synthesizer, height: float, path: Path, step: float = 0.25
) -> Path:
    """Figs. 2 and 6: Cartesian speed profiles of the examples at one basket height and of
    movements synthesized for baskets every ``step`` m in between (Cartesian library)."""
    plt = _pyplot()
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
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def line_errors(
    distances: np.ndarray, errors: dict[str, np.ndarray], examples: tuple[float, ...], path: Path
) -> Path:
    """Fig. 5: error (cm) of throws along a line, one curve per method; examples marked."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 3.4))
    for name, e in errors.items():
        ax.plot(distances, e * 100, ".-", label=name, ms=4)
    for x in examples:
        ax.axvline(x, color="0.8", lw=0.8, zorder=0)
    ax.set_xlabel("basket x (m)")
    ax.set_ylabel("error in physics (cm)")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
