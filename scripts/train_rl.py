"""Train a SB3 agent (PPO / SAC / TD3) on BasketThrow-v0.

    python scripts/train_rl.py --algo ppo --timesteps 400000 --seed 0 --out results/train_rl
    python scripts/train_rl.py ... --resume          # continue from the last checkpoint
    python scripts/train_rl.py ... --interior-knots 16   # 156 action dims instead of 338
    python scripts/train_rl.py --env-id BasketThrowGoal-v0 --algo sac ...  # SAC + HER
    python scripts/train_rl.py ... --residual   # residual RL: correct the paper's LWR
    tensorboard --logdir results/train_rl/tb

Hyperparameters come from ``baselines/hyperparams/<algo>.yml`` (RL Zoo format). One
timestep is one env throw; the run ends at --timesteps rounded up to whole rollouts (PPO:
n_steps x n_envs throws), resumed or not. Writes under ``--out``: final_model.pt and
best_model.pt (safe weights: load them with ``baselines.rl.agent.load``), the same as SB3
zips (to go on training with SB3), evaluations.npz, curve.csv (mean/median error (cm) and
success rate on the fixed evaluation baskets vs env throws), checkpoints/, tb/,
monitor/segment_<k>_from_<throws>/ (one per part of a resumed run), and train_meta.json
(the run's agent record: codec, action box, network, hyperparameters, run facts, the
SHA-256 of every checkpoint and weights file). ``baselines.rl.agent.export_agent`` writes
one model into an agents folder with its record. Every file is written atomically;
a second run on the same --out refuses while the first one runs.

--resume continues from the newest checkpoint this run wrote (its SHA-256 is in
train_meta.json; any other, changed or unreadable checkpoint is passed over, with a line
saying so), with new baskets, and keeps the earlier evaluations and logs.
"""

from __future__ import annotations

import argparse
import dataclasses
import shlex
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

if TYPE_CHECKING:
    from baselines.rl.config import TrainConfig


def main(argv: list[str] | None = None) -> int:
    """Parse arguments, train under the lock of --out; return the exit code."""
    started = time.perf_counter()
    from baselines.rl.config import add_arguments, coarse_knots, config_from_arguments
    from baselines.rl.hyperparams import hyperparams_path

    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_arguments(p)  # one flag per TrainConfig field
    p.add_argument(
        "--residual",
        action="store_true",
        help="residual RL on the paper's LWR: the hyperparameters of "
        "baselines/hyperparams/<algo>_residual.yml (the agent corrects LWR's action)",
    )
    p.add_argument(
        "--interior-knots",
        type=int,
        default=None,
        help="a coarser action space: at most this many interior knots, selected from the "
        "examples (default: the env's 42, 338 action dims)",
    )
    args = p.parse_args(argv)
    command = "python scripts/train_rl.py " + " ".join(
        shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:])
    )
    if args.residual and args.hyperparams is not None:
        p.error("--residual picks the hyperparameter file: do not pass --hyperparams too")
    knots = None if args.interior_knots is None else coarse_knots(args.interior_knots)
    config = config_from_arguments(args, command=command, knots=knots)
    if args.residual:
        residual = hyperparams_path(config.algo).with_name(f"{config.algo}_residual.yml")
        if not residual.exists():
            print(f"error: --residual: there is no {residual}", file=sys.stderr)
            return 2
        config = dataclasses.replace(config, hyperparams=residual)

    from baselines.outputs import run_locked

    return run_locked(config.out, lambda: run(config, started))


def run(config: TrainConfig, started: float | None = None) -> int:
    """Train as ``config`` says, write curve.csv and report; return the exit code.
    ``started``: ``time.perf_counter()`` at the start (the run's wall and set-up times count
    from there)."""
    from baselines.rl.curves import write_curve
    from baselines.rl.train import train

    result = train(config, started=started)
    curve = write_curve(result.evaluations_path, config.out / "curve.csv")
    last = curve[-1] if curve else None
    print(
        f"trained {config.algo} for {result.total_timesteps} throws in "
        f"{result.wall_time_s:.0f} s; wrote {config.out}"
    )
    if last:
        best = min(curve, key=lambda r: r["mean_error_cm"])
        print(
            f"last evaluation: {last['mean_error_cm']:.2f} cm mean error, success "
            f"{last['success_rate']:.2%}; best: {best['mean_error_cm']:.2f} cm at "
            f"{best['timesteps']} throws (best_model.pt)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
