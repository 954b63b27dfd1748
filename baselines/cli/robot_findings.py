"""The paper's robot findings on the realistic robot: designed against coached examples,
desired against measured trajectories, joint against Cartesian space.

    basket-throw robot-findings --out docs/results/robot

On robot instances 0-4 of ``robot="realistic"``: LWR (paper) on the robot line (5 examples)
and over the paper's area (the 45 examples of the 0.5 m grid, 200 random baskets), from the
designed examples and from the same examples coached on that instance, trained on the
desired or the measured joint trajectories or in Cartesian space
(:data:`baselines.experiments.robot.TRAININGS`); each row's mean,
median and max error, success, and the noise floor of its commands, with 95 % intervals
over the instances. Writes ``findings.json`` (after every row: a rerun with the same settings,
the noise floor's estimator included, resumes) and ``findings.md``. See ``docs/robot.md``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from baselines.experiments.formats import markdown
from baselines.experiments.robot import (
    FLOOR_ESTIMATOR,
    RobotErrors,
    mean_ci95,
    robot_errors,
    robot_line_goals,
)
from baselines.outputs import output_lock, write_json, write_text
from baselines.rl.json_files import read_json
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


EXPERIMENTS = (
    ("robot line", False, "desired"),
    ("robot line", True, "desired"),
    ("robot line", True, "measured"),
    ("robot line", True, "cartesian"),
    ("area, 0.5 m grid", False, "desired"),
    ("area, 0.5 m grid", True, "desired"),
)
"""The table's rows: (experiment, coached, training) (see
:data:`baselines.experiments.robot.TRAININGS`)."""


def _job(args: argparse.Namespace) -> int:
    """Run the rows not yet in ``<out>/findings.json`` (for the same settings), writing the
    record after each row, so an interrupted run resumes where it stopped."""
    line_examples, line_goals = robot_line_goals()
    setups = {
        "robot line": (library_for_goals(line_examples, "joint"), line_goals),
        "area, 0.5 m grid": (
            make_library(grid=0.5, space="joint"),
            PAPER_AREA.sample(np.random.default_rng(2007), args.n_goals),
        ),
    }
    settings = {"robot": args.robot, "instances": args.instances, "n_goals": args.n_goals,
                "repeats": args.repeats, "floor_estimator": FLOOR_ESTIMATOR}  # fmt: skip
    path = Path(args.out) / "findings.json"
    done = _finished_rows(path, settings)
    record = []
    for name, coached, training in EXPERIMENTS:
        library, goals = setups[name]
        examples = f"{library.n_examples} {'coached' if coached else 'designed'}"
        entry = done.get((name, examples, training))
        if entry is None:
            row_start = time.time()
            runs = [
                robot_errors(args.robot, i, library, goals, coached=coached, training=training,
                             seed=i, repeats=args.repeats)
                for i in range(args.instances)
            ]  # fmt: skip
            entry = {**_row(name, examples, training, runs),
                     "wall_s": round(time.time() - row_start, 1)}  # fmt: skip
        record.append(entry)
        print(_cells(entry), flush=True)
        write_json(path, {"command": args.command_line, **settings, "rows": record})
    header = ["experiment", "examples", "trained on", "mean (cm)", "median (cm)", "max (cm)",
              "success (%)", "noise floor (cm)"]  # fmt: skip
    text = (
        f"# The robot findings on `{args.robot}`\n\n`{args.command_line}`. LWR (paper); each "
        f"cell: mean over robot instances 0-{args.instances - 1} [95 % interval]; "
        f"{sum(r['wall_s'] for r in record):.0f} s in all.\n\n"
        + markdown(header, [_cells(entry) for entry in record], "lllrrrrr")
    )
    write_text(f"{args.out}/findings.md", text)
    print(f"wrote {path} and findings.md")
    return 0


def _row(name: str, examples: str, training: str, runs: list[RobotErrors]) -> dict[str, Any]:
    """One row of the record: the runs' statistics over the instances."""
    return {
        "experiment": name,
        "examples": examples,
        "training": training,
        "mean_cm": mean_ci95([100 * r.errors_m.mean() for r in runs]),
        "median_cm": mean_ci95([100 * np.median(r.errors_m) for r in runs]),
        "max_cm": mean_ci95([100 * r.errors_m.max() for r in runs]),
        "success_pct": mean_ci95([100 * np.mean(r.errors_m < SUCCESS_RADIUS) for r in runs]),
        "noise_floor_cm": mean_ci95([100 * r.noise_floor_m.mean() for r in runs]),
        "coaching_throws": [r.coaching_throws for r in runs],
    }


def _cells(entry: dict[str, Any]) -> list[str]:
    """A row of the table."""
    stats = ("mean_cm", "median_cm", "max_cm", "success_pct", "noise_floor_cm")
    return [entry["experiment"], entry["examples"], entry["training"]] + [
        f"{m:.2f} [{lo:.2f}, {hi:.2f}]" for m, lo, hi in (entry[k] for k in stats)
    ]


def _finished_rows(path: Path, settings: dict[str, Any]) -> dict[tuple[str, str, str], Any]:
    """The rows of an earlier record at ``path`` made with the same ``settings`` (none if
    there is no such record)."""
    if not path.is_file():
        return {}
    record = read_json(path)
    if not isinstance(record, dict) or any(record.get(k) != v for k, v in settings.items()):
        return {}
    rows = record.get("rows", [])
    keys = ("experiment", "examples", "training")
    return {
        tuple(r[k] for k in keys): r
        for r in (rows if isinstance(rows, list) else [])
        if isinstance(r, dict) and all(isinstance(r.get(k), str) for k in keys)
    }
