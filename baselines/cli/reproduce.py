"""Reproduce the paper's Tables I and II and its figures (Section IV).

    basket-throw reproduce --space cartesian --out docs/results
    basket-throw reproduce --space joint --out docs/results
    basket-throw reproduce --robot-line --out docs/results
    basket-throw reproduce --floor --out docs/results

(``python scripts/reproduce_tables.py`` takes the same flags.) Writes tables_<space>.csv /
.md (every synthesizer, grid and table, with the paper's numbers beside its own method; in
joint space also PHYSICS columns: the same movements executed in MuJoCo) and the figures
(the plots extra): error over the area (Fig. 3), the timing function (Fig. 4) and the
speed profiles (Figs. 2/6). ``--robot-line`` repeats the paper's robot experiment (5
examples along a line, Fig. 5) in physics; ``--floor`` evaluates the synthesizers on
BasketThrowFloor-v0 (baskets on the floor, the arm aims sideways). Every file is written
atomically; a second run on the same --out refuses while the first one runs.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``basket-throw reproduce``."""
    parser.add_argument(
        "--space", choices=("cartesian", "joint"), default="cartesian", help="the examples' space"
    )
    parser.add_argument(
        "--robot-line",
        action="store_true",
        help="run the robot experiment (5 examples on a line) instead",
    )
    parser.add_argument(
        "--physics",
        nargs="*",
        default=None,
        metavar="METHOD",
        help="joint space: methods also executed in MuJoCo (default: the "
        "paper's LWR and the tuned locally linear LWR; none: no names)",
    )
    parser.add_argument(
        "--grids",
        type=float,
        nargs="+",
        default=None,
        help="training-grid sides in m (default: the tables' 1.0 0.5 0.25)",
    )
    parser.add_argument("--out", type=Path, default=Path("results/tables"), help="output folder")
    parser.add_argument("--no-figures", action="store_true", help="tables only")
    parser.add_argument(
        "--floor",
        action="store_true",
        help="evaluate on BasketThrowFloor-v0 (2000 seeded baskets) instead",
    )


def run(args: argparse.Namespace) -> int:
    """Run the experiment the parsed ``args`` choose under the lock of --out; return 0."""
    from baselines.extras import require
    from baselines.outputs import output_lock

    if args.robot_line or not args.no_figures:
        require("plots", needed_for="the figures (--no-figures leaves them out)")
    with output_lock(args.out):
        return reproduce(args)


def robot_line(out: Path) -> list[Path]:
    """The robot-line experiment: table and Fig. 5 (error over the distance)."""
    from baselines.experiments import plots, reports
    from baselines.experiments.tables import ROBOT_LINE_X, robot_line_rows

    rows, goals, errors = robot_line_rows()
    md = reports.write_text(out / "robot_line.md", reports.robot_line_markdown(rows))
    figure = plots.line_errors(goals[:, 0], errors, ROBOT_LINE_X, out / "robot_line.png")
    print(md.read_text())
    return [md, figure]


def figures(space: str, out: Path, grid: float = 0.5) -> list[Path]:
    """Figs. 2-4 and 6 for the ``grid`` library of ``space``."""
    from baselines.experiments import plots
    from baselines.experiments.tables import error_maps
    from throw_env.task import PAPER_AREA

    maps = error_maps(space, grid)
    paths = [
        plots.error_maps(
            maps.panels, maps.goals, maps.library.goals, out / f"error_map_{space}_{grid}.png"
        ),
        plots.timing_surface(maps.paper.timing, maps.library, out / f"timing_{space}_{grid}.png"),
    ]
    if space == "cartesian":
        middle = sum(PAPER_AREA.bounds("z")) / 2  # the examples' middle row of baskets (m)
        paths.append(
            plots.speed_profiles(
                maps.library, maps.paper, middle, out / f"speed_profiles_{grid}.png"
            )
        )
    return paths


def reproduce(args: argparse.Namespace) -> int:
    """Run the experiment the parsed ``args`` choose and write its files; return 0."""
    from tqdm import tqdm

    from baselines.experiments import reports
    from baselines.experiments.tables import (
        GRIDS,
        TABLES,
        error_budget_rows,
        floor_rows,
        table_rows,
    )
    from baselines.synthesizers import METHODS, PAPER_LWR, TUNED_NAME

    if args.robot_line:
        written = robot_line(args.out)
        print("wrote:", *[str(p) for p in written], sep="\n  ")
        return 0
    if args.floor:
        path = reports.write_text(args.out / "floor.md", reports.floor_markdown(floor_rows()))
        print(path.read_text())
        print("wrote:", path)
        return 0
    grids = list(GRIDS) if args.grids is None else args.grids
    physics = args.physics
    if physics is None:
        physics = [PAPER_LWR.name, TUNED_NAME] if args.space == "joint" else []

    bar = tqdm(total=len(grids) * len(TABLES) * len(METHODS), desc="cells", unit="cell")

    def progress(label: str) -> None:
        bar.set_postfix_str(label[-60:])
        bar.update()

    rows = table_rows(args.space, grids=grids, progress=progress, physics=physics)
    bar.close()
    written = list(reports.write_rows(rows, args.out, f"tables_{args.space}"))
    if args.space == "cartesian":
        budget = reports.write_text(
            args.out / "error_budget.md",
            reports.error_budget_markdown(error_budget_rows(grids)),
        )
        print(budget.read_text())
        written.append(budget)
    if not args.no_figures:
        written += figures(args.space, args.out)
    print((args.out / f"tables_{args.space}.md").read_text())
    print("wrote:", *[str(p) for p in written], sep="\n  ")
    return 0
