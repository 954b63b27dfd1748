"""Calibrate the realistic robot to the paper's robot line, and report its noise floor.

    basket-throw calibrate-robot --out docs/results/robot

Bisects the factor on the typical realistic robot's random effects whose robot line (the
paper's 5 examples coached on each robot instance, LWR (paper), tests every 2.5 cm from 1.4
to 2.1 m) misses by the paper's 3.36 cm on average over the instances, then evaluates the
chosen robot on every instance: mean error, noise floor, 95 % confidence intervals
(Student's t over the instances). Writes ``calibration.json`` and ``calibration.md``.
See ``docs/robot.md``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from baselines.experiments.formats import markdown
from baselines.experiments.robot import calibrate, mean_ci95, robot_line_errors
from baselines.outputs import output_lock, write_json, write_text
from throw_env.robot import RANDOM_EFFECTS, REALISTIC_TYPICAL


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``basket-throw calibrate-robot``."""
    parser.add_argument("--out", default="results/robot", help="output folder")
    parser.add_argument("--target-cm", type=float, default=3.36, help="robot-line mean error")
    parser.add_argument("--instances", type=int, default=5, help="robot instances (seeds 0..)")
    parser.add_argument("--low", type=float, default=1.0, help="smallest factor tried")
    parser.add_argument("--high", type=float, default=8.0, help="largest factor tried")
    parser.add_argument("--iterations", type=int, default=6, help="bisection steps")
    parser.add_argument(
        "--factor", type=float, default=None, help="skip the search: evaluate this factor"
    )


def run(args: argparse.Namespace) -> int:
    """Run the job holding the output folder's lock; return the exit code."""
    with output_lock(args.out):
        return _job(args)


def _job(args: argparse.Namespace) -> int:
    """Run the job and write the record."""
    start = time.time()
    base = REALISTIC_TYPICAL
    instances = tuple(range(args.instances))
    tried: list[tuple[float, float]] = []
    factor = args.factor
    if factor is None:
        factor, tried = calibrate(
            base, args.target_cm / 100, instances, low=args.low, high=args.high,
            iterations=args.iterations,
        )  # fmt: skip
        print(f"factor {factor:.4g} after {len(tried)} tries")
    robot = base.scaled(factor)
    rows, errors, floors = [], [], []
    for i in instances:
        line = robot_line_errors(robot, i, seed=i)
        errors.append(line.errors_m.mean())
        floors.append(line.noise_floor_m.mean())
        rows.append({
            "robot_seed": i,
            "mean_cm": round(100 * float(line.errors_m.mean()), 3),
            "median_cm": round(100 * float(np.median(line.errors_m)), 3),
            "max_cm": round(100 * float(line.errors_m.max()), 3),
            "noise_floor_cm": round(100 * float(line.noise_floor_m.mean()), 3),
            "coaching_throws": line.coaching_throws,
        })  # fmt: skip
        print(rows[-1])
    record = {
        "command": args.command_line,
        "target_cm": args.target_cm,
        "factor": factor,
        "tried": [{"factor": f, "mean_cm": 100 * e} for f, e in tried],
        "random_effects": {n: getattr(robot, n) for n in RANDOM_EFFECTS},
        "instances": rows,
        "mean_cm_ci95": [100 * v for v in mean_ci95(np.array(errors))],
        "noise_floor_cm_ci95": [100 * v for v in mean_ci95(np.array(floors))],
        "wall_s": round(time.time() - start, 1),
    }
    write_json(f"{args.out}/calibration.json", record)
    mean, lo, hi = record["mean_cm_ci95"]
    fmean, flo, fhi = record["noise_floor_cm_ci95"]
    text = (
        f"# Robot-line calibration\n\n`{record['command']}` ({record['wall_s']} s)\n\n"
        f"Factor on the realistic preset's random effects: {factor:.4g}. Robot line, LWR "
        f"(paper) from 5 coached examples, over {len(instances)} instances: "
        f"{mean:.2f} cm [{lo:.2f}, {hi:.2f}] (paper: {args.target_cm} cm); noise floor "
        f"{fmean:.2f} cm [{flo:.2f}, {fhi:.2f}].\n\n"
        + markdown(list(rows[0]), [[str(v) for v in row.values()] for row in rows], "r" * 6)
    )
    write_text(f"{args.out}/calibration.md", text)
    print(f"wrote {args.out}/calibration.json and calibration.md")
    return 0
