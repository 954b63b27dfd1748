"""How far a residual on T can take the paper's LWR (the numbers its scale is chosen from).

    python scripts/probe_residual.py --n-goals 1500 --seed 0 --out results/residual_probe

Executes LWR's throws (45 joint-space examples, BasketThrow-v0's action space) at random
baskets over the paper's area in physics, measures each signed miss along the throwing
direction and its derivative with respect to T's action entry, and executes LWR's throws
again with the T correction that cancels the miss to first order. Writes
<out>/residual_probe.json (baselines.experiments.residual_probe.timing_probe) and prints it.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv: list[str] | None = None) -> int:
    """Parse arguments, probe, write the JSON file; return the exit code."""
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--n-goals", type=int, default=1500, help="random baskets (default 1500)")
    p.add_argument("--seed", type=int, default=0, help="seed of the baskets (default 0)")
    p.add_argument("--out", type=Path, default=Path("results/residual_probe"))
    p.add_argument("--threads", type=int, default=2, help="physics threads")
    args = p.parse_args(argv)

    from baselines.outputs import run_locked

    return run_locked(args.out, lambda: run(args))


def run(args: argparse.Namespace) -> int:
    """Probe with the parsed ``args`` and write <out>/residual_probe.json."""
    import numpy as np

    from baselines.experiments.residual_probe import timing_probe
    from baselines.outputs import write_json
    from throw_env.task import PAPER_AREA

    if args.n_goals < 1:
        print("error: --n-goals must be a positive integer", file=sys.stderr)
        return 2
    goals = PAPER_AREA.sample(np.random.default_rng(args.seed), args.n_goals)
    result = {"seed": args.seed, **timing_probe(goals, n_threads=args.threads)}
    write_json(args.out / "residual_probe.json", result)
    print(json.dumps(result, indent=2))
    print(f"wrote {args.out}/residual_probe.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
