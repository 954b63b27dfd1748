#!/usr/bin/env python
"""Reproduce the paper's Tables I and II and its figures (Section IV).

    python scripts/reproduce_tables.py --space cartesian --out results/tables

writes tables_<space>.csv / .md (every synthesizer, grid and table, with the paper's
numbers beside its own method) and the figures: error over the area (Fig. 3), the
timing function (Fig. 4) and the speed profiles (Figs. 2/6).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from tqdm import tqdm

from baselines import plots
from baselines.reproduce import (
    GRIDS,
    METHODS,
    TUNED_KERNEL_SCALE,
    evaluate_synthesizer,
    table_rows,
    write_rows,
)
from synthesis.knots import select_common_knots
from synthesis.lwr import LWRSynthesizer
from throw_env.demos import PAPER_AREA, make_library


def figures(space: str, out: Path, grid: float = 0.5) -> list[Path]:
    """Figs. 2-4 and 6 for the ``grid`` library of ``space``."""
    library = make_library(grid=grid, space=space)
    knots = select_common_knots(library)
    goals = PAPER_AREA.test_grid()
    arm = None
    if space == "joint":
        from throw_env.arm import Arm

        arm = Arm()
    paper = LWRSynthesizer("constant", knots=knots).fit(library)
    tuned = LWRSynthesizer("linear", kernel_scale=TUNED_KERNEL_SCALE, knots=knots).fit(library)
    panels = [
        ("LWR (paper, Eq. 6)", evaluate_synthesizer(paper, goals, space, arm).error_m),
        (
            f"LWR locally linear, kernel {TUNED_KERNEL_SCALE}",
            evaluate_synthesizer(tuned, goals, space, arm).error_m,
        ),
    ]
    paths = [
        plots.error_maps(panels, goals, library.goals, out / f"error_map_{space}_{grid}.png"),
        plots.timing_surface(paper.timing, library, out / f"timing_{space}_{grid}.png"),
    ]
    if space == "cartesian":
        paths.append(plots.speed_profiles(library, paper, 1.1, out / f"speed_profiles_{grid}.png"))
    return paths


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--space", choices=("cartesian", "joint"), default="cartesian")
    parser.add_argument(
        "--grids",
        type=float,
        nargs="+",
        default=list(GRIDS),
        help="training-grid sides in m (default: 1.0 0.5 0.25)",
    )
    parser.add_argument("--out", type=Path, default=Path("results/tables"))
    parser.add_argument("--no-figures", action="store_true", help="tables only")
    args = parser.parse_args(argv)

    bar = tqdm(total=len(args.grids) * 2 * len(METHODS), desc="cells", unit="cell")

    def progress(label: str) -> None:
        bar.set_postfix_str(label[-60:])
        bar.update()

    rows = table_rows(args.space, grids=args.grids, progress=progress)
    bar.close()
    written = list(write_rows(rows, args.out, f"tables_{args.space}"))
    if not args.no_figures:
        written += figures(args.space, args.out)
    print((args.out / f"tables_{args.space}.md").read_text())
    print("wrote:", *[str(p) for p in written], sep="\n  ")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
