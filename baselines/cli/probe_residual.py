"""How far a residual on T can take the paper's LWR (the numbers its scale is chosen from).

    basket-throw probe-residual --n-goals 1500 --seed 0 --out results/residual_probe

(``python scripts/probe_residual.py`` takes the same flags.) Executes LWR's throws (45
joint-space examples, BasketThrow-v0's action space) at random baskets over the paper's
area in physics, measures each signed miss along the throwing direction and its
derivative with respect to T's action entry, and executes LWR's throws again with the T
correction that cancels the miss to first order. Writes <out>/residual_probe.json
(baselines.experiments.residual_probe.timing_probe) and prints it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from baselines.cli.errors import CommandError


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of ``basket-throw probe-residual``."""
    p.add_argument("--n-goals", type=int, default=1500, help="random baskets")
    p.add_argument("--seed", type=int, default=0, help="seed of the baskets")
    p.add_argument("--out", type=Path, default=Path("results/residual_probe"), help="output folder")
    p.add_argument("--threads", type=int, default=2, help="physics threads")


def run(args: argparse.Namespace) -> int:
    """Probe with the parsed ``args`` under the lock of --out and write
    <out>/residual_probe.json; return the exit code."""
    import numpy as np

    from baselines.experiments.residual_probe import timing_probe
    from baselines.outputs import output_lock, write_json
    from throw_env.task import PAPER_AREA

    if args.n_goals < 1:
        raise CommandError("--n-goals must be a positive integer")
    with output_lock(args.out):
        goals = PAPER_AREA.sample(np.random.default_rng(args.seed), args.n_goals)
        result = {"seed": args.seed, **timing_probe(goals, n_threads=args.threads)}
        write_json(args.out / "residual_probe.json", result)
    print(json.dumps(result, indent=2))
    print(f"wrote {args.out}/residual_probe.json")
    return 0
