"""The paper's robot findings on the realistic robot: designed against coached examples.

    basket-throw robot-findings --out docs/results/robot

On robot instances 0-4 of ``robot="realistic"``: LWR (paper) on the robot line (5 examples)
and over the paper's area (the 45 examples of the 0.5 m grid, 200 random baskets), from the
designed examples and from the same examples coached on that instance; each row's mean,
median and max error, success, and the noise floor of its commands, with 95 % intervals
over the instances. Writes ``findings.json`` and ``findings.md``. See ``docs/robot.md``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from baselines.experiments.formats import markdown
from baselines.experiments.robot import mean_ci95, robot_errors, robot_line_goals
from baselines.outputs import output_lock, write_json, write_text
from throw_env.demos import library_for_goals, make_library
from throw_env.task import PAPER_AREA, SUCCESS_RADIUS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``basket-throw robot-findings``."""
    parser.add_argument("--out", default="results/robot", help="output folder")
    parser.add_argument("--robot", default="realistic", help="robot preset")
    parser.add_argument("--instances", type=int, default=5, help="robot instances (seeds 0..)")
    parser.add_argument("--n-goals", type=int, default=200, help="random baskets of the area")
    parser.add_argument("--repeats", type=int, default=8, help="executions per noise floor")


def run(args: argparse.Namespace) -> int:
    """Run the job holding the output folder's lock; return the exit code."""
    with output_lock(args.out):
        return _job(args)


def _job(args: argparse.Namespace) -> int:
    """Run the job and write the record."""
    start = time.time()
    line_examples, line_goals = robot_line_goals()
    experiments = {
        "robot line": (library_for_goals(line_examples, "joint"), line_goals),
        "area, 0.5 m grid": (
            make_library(grid=0.5, space="joint"),
            PAPER_AREA.sample(np.random.default_rng(2007), args.n_goals),
        ),
    }
    rows, record = [], []
    for name, (library, goals) in experiments.items():
        for coached in (False, True):
            runs = [
                robot_errors(args.robot, i, library, goals, coached=coached, seed=i,
                             repeats=args.repeats)
                for i in range(args.instances)
            ]  # fmt: skip
            entry = {
                "experiment": name,
                "examples": f"{library.n_examples} {'coached' if coached else 'designed'}",
                "mean_cm": mean_ci95([100 * r.errors_m.mean() for r in runs]),
                "median_cm": mean_ci95([100 * np.median(r.errors_m) for r in runs]),
                "max_cm": mean_ci95([100 * r.errors_m.max() for r in runs]),
                "success_pct": mean_ci95(
                    [100 * np.mean(r.errors_m < SUCCESS_RADIUS) for r in runs]
                ),
                "noise_floor_cm": mean_ci95([100 * r.noise_floor_m.mean() for r in runs]),
                "coaching_throws": [r.coaching_throws for r in runs],
            }
            record.append(entry)
            rows.append([entry["experiment"], entry["examples"]] + [
                f"{m:.2f} [{lo:.2f}, {hi:.2f}]" for m, lo, hi in
                (entry[k] for k in ("mean_cm", "median_cm", "max_cm", "success_pct",
                                    "noise_floor_cm"))
            ])  # fmt: skip
            print(rows[-1], flush=True)
    command = args.command_line
    wall = round(time.time() - start, 1)
    write_json(f"{args.out}/findings.json", {"command": command, "robot": args.robot,
               "instances": args.instances, "rows": record, "wall_s": wall})  # fmt: skip
    header = ["experiment", "examples", "mean (cm)", "median (cm)", "max (cm)", "success (%)",
              "noise floor (cm)"]  # fmt: skip
    text = (
        f"# The robot findings on `{args.robot}`\n\n`{command}` ({wall} s). LWR (paper); "
        f"each cell: mean over robot instances 0-{args.instances - 1} [95 % interval].\n\n"
        + markdown(header, rows, "llrrrrr")
    )
    write_text(f"{args.out}/findings.md", text)
    print(f"wrote {args.out}/findings.json and findings.md")
    return 0
