"""Train a SB3 agent (PPO / SAC / TD3) on BasketThrow-v0 (the rl extra).

    basket-throw train --algo ppo --timesteps 400000 --seed 0 --out results/train_rl
    basket-throw train ... --resume          # continue from the last checkpoint
    basket-throw train ... --interior-knots 16   # 156 action dims instead of 338
    basket-throw train --env-id BasketThrowGoal-v0 --algo sac ...  # SAC + HER
    basket-throw train ... --residual   # residual RL: correct the paper's LWR
    tensorboard --logdir results/train_rl/tb

(``python scripts/train_rl.py`` takes the same flags.) Hyperparameters come from
``baselines/hyperparams/<algo>.yml`` (RL Zoo format). One timestep is one env throw; the
run ends at --timesteps rounded up to whole rollouts (PPO: n_steps x n_envs throws),
resumed or not. Writes under ``--out``: final_model.pt and best_model.pt (safe weights:
load them with ``baselines.rl.agent.load``), the same as SB3 zips (to go on training with
SB3), evaluations.npz, curve.csv (mean/median error (cm) and success rate on the fixed
evaluation baskets vs env throws), checkpoints/, tb/, monitor/segment_<k>_from_<throws>/
(one per part of a resumed run), and train_meta.json (the run's agent record: codec,
action box, network, hyperparameters, run facts, the SHA-256 of every checkpoint and
weights file). ``baselines.rl.agent_save.export_agent`` writes one model into an agents folder
with its record. Every file is written atomically; a second run on the same --out refuses
while the first one runs.

--resume continues from the newest checkpoint this run wrote (its SHA-256 is in
train_meta.json; any other, changed or unreadable checkpoint is passed over, with a line
saying so), with new baskets, and keeps the earlier evaluations and logs.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from typing import TYPE_CHECKING

from baselines.cli.errors import BAD_INPUT, CommandError

if TYPE_CHECKING:
    from baselines.rl.config import TrainConfig


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of ``basket-throw train``: one per :class:`~baselines.rl.config.TrainConfig`
    field, and --residual, --interior-knots."""
    from baselines.extras import require

    require("rl", needed_for="training")
    from baselines.rl.config import add_arguments as config_arguments

    config_arguments(p)  # one flag per TrainConfig field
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


def run(args: argparse.Namespace) -> int:
    """Build the run's :class:`~baselines.rl.config.TrainConfig` and train under the lock
    of --out; return the exit code."""
    started = time.perf_counter()
    from baselines.outputs import output_lock
    from baselines.rl.config import coarse_knots, config_from_arguments
    from baselines.rl.hyperparams import hyperparams_path

    if args.residual and args.hyperparams is not None:
        raise CommandError("--residual picks the hyperparameter file: do not pass --hyperparams")
    knots = None if args.interior_knots is None else coarse_knots(args.interior_knots)
    config = config_from_arguments(args, command=args.command_line, knots=knots)
    if args.residual:
        residual = hyperparams_path(config.algo).with_name(f"{config.algo}_residual.yml")
        if not residual.exists():
            raise CommandError(f"--residual: there is no {residual}", BAD_INPUT)
        config = dataclasses.replace(config, hyperparams=residual)
    with output_lock(config.out):
        return train(config, started)


def train(config: TrainConfig, started: float | None = None) -> int:
    """Train as ``config`` says, write curve.csv and report; return the exit code.
    ``started``: ``time.perf_counter()`` at the start (the run's wall and set-up times count
    from there)."""
    from baselines.rl.curves import write_curve
    from baselines.rl.train import train as train_agent

    result = train_agent(config, started=started)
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
