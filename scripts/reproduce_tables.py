#!/usr/bin/env python
"""Reproduce the paper's Tables I and II and its figures (Section IV).

    python scripts/reproduce_tables.py --space cartesian --out docs/results
    python scripts/reproduce_tables.py --space joint --out docs/results
    python scripts/reproduce_tables.py --robot-line --out docs/results
    python scripts/reproduce_tables.py --floor --out docs/results

writes tables_<space>.csv / .md (every synthesizer, grid and table, with the paper's
numbers beside its own method; in joint space also PHYSICS columns: the same movements
executed in MuJoCo) and the figures: error over the area (Fig. 3), the timing function
(Fig. 4) and the speed profiles (Figs. 2/6). ``--robot-line`` repeats the paper's robot
experiment (5 examples along a line, Fig. 5) in physics; ``--floor`` evaluates the
synthesizers on BasketThrowFloor-v0 (baskets on the floor, the arm aims sideways).
Every file is written atomically; a second run on the same --out refuses while the first
one runs.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from tqdm import tqdm

from baselines.experiments import plots, reports
from baselines.experiments.tables import (
    GRIDS,
    ROBOT_LINE_X,
    TABLES,
    error_budget_rows,
    error_maps,
    floor_rows,
    robot_line_rows,
    table_rows,
)
from baselines.outputs import run_locked
from baselines.synthesizers import METHODS, PAPER_LWR, TUNED_NAME
from throw_env.task import PAPER_AREA


def robot_line(out: Path) -> list[Path]:
    """The robot-line experiment: table and Fig. 5 (error over the distance)."""
    rows, goals, errors = robot_line_rows()
    md = reports.write_text(out / "robot_line.md", reports.robot_line_markdown(rows))
    figure = plots.line_errors(goals[:, 0], errors, ROBOT_LINE_X, out / "robot_line.png")
    print(md.read_text())
    return [md, figure]


def figures(space: str, out: Path, grid: float = 0.5) -> list[Path]:
    """Figs. 2-4 and 6 for the ``grid`` library of ``space``."""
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


def main(argv: list[str] | None = None) -> int:
    """Parse arguments and run under the lock of --out; return the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--space", choices=("cartesian", "joint"), default="cartesian")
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
        default=list(GRIDS),
        help="training-grid sides in m (default: 1.0 0.5 0.25)",
    )
    parser.add_argument("--out", type=Path, default=Path("results/tables"))
    parser.add_argument("--no-figures", action="store_true", help="tables only")
    parser.add_argument(
        "--floor",
        action="store_true",
        help="evaluate on BasketThrowFloor-v0 (2000 seeded baskets) instead",
    )
    args = parser.parse_args(argv)
    return run_locked(args.out, lambda: reproduce(args))


def reproduce(args: argparse.Namespace) -> int:
    """Run the experiment the parsed ``args`` choose and write its files; return 0."""
    if args.robot_line:
        written = robot_line(args.out)
        print("wrote:", *[str(p) for p in written], sep="\n  ")
        return 0
    if args.floor:
        path = reports.write_text(args.out / "floor.md", reports.floor_markdown(floor_rows()))
        print(path.read_text())
        print("wrote:", path)
        return 0
    physics = args.physics
    if physics is None:
        physics = [PAPER_LWR.name, TUNED_NAME] if args.space == "joint" else []

    bar = tqdm(total=len(args.grids) * len(TABLES) * len(METHODS), desc="cells", unit="cell")

    def progress(label: str) -> None:
        bar.set_postfix_str(label[-60:])
        bar.update()

    rows = table_rows(args.space, grids=args.grids, progress=progress, physics=physics)
    bar.close()
    written = list(reports.write_rows(rows, args.out, f"tables_{args.space}"))
    if args.space == "cartesian":
        budget = reports.write_text(
            args.out / "error_budget.md",
            reports.error_budget_markdown(error_budget_rows(args.grids)),
        )
        print(budget.read_text())
        written.append(budget)
    if not args.no_figures:
        written += figures(args.space, args.out)
    print((args.out / f"tables_{args.space}.md").read_text())
    print("wrote:", *[str(p) for p in written], sep="\n  ")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
