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
import shlex
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv: list[str] | None = None) -> int:
    """Parse arguments, train under the lock of --out; return the exit code."""
    started = time.perf_counter()
    from baselines.rl.hyperparams import ALGOS
    from baselines.rl.train import N_EVAL_BASKETS
    from baselines.rl.wrappers import ENV_ID, GOAL_ENV_ID, VEC_ENVS

    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--algo", choices=list(ALGOS), default="ppo")
    p.add_argument(
        "--env-id",
        choices=[ENV_ID, GOAL_ENV_ID],
        default=ENV_ID,
        help=f"{GOAL_ENV_ID}: the goal-conditioned env, SAC / TD3 with HerReplayBuffer "
        "(its entries in the YAML files)",
    )
    p.add_argument(
        "--timesteps",
        type=int,
        default=None,
        help="env throws in all (default: the YAML's n_timesteps)",
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("results/train_rl"))
    p.add_argument("--n-envs", type=int, default=None, help="default: the YAML's n_envs")
    box = p.add_mutually_exclusive_group()
    box.add_argument(
        "--narrow",
        dest="narrow",
        action="store_true",
        default=None,
        help="narrow the action box to the library's region (LibraryBox)",
    )
    box.add_argument(
        "--no-narrow",
        dest="narrow",
        action="store_false",
        help="act on the raw action box of BasketThrow-v0",
    )
    hp = p.add_mutually_exclusive_group()
    hp.add_argument(
        "--hyperparams", type=Path, default=None, help="another RL-Zoo-format YAML file"
    )
    hp.add_argument(
        "--residual",
        action="store_true",
        help="residual RL on the paper's LWR: the hyperparameters of "
        "baselines/hyperparams/<algo>_residual.yml (the agent corrects LWR's action)",
    )
    p.add_argument("--eval-freq", type=int, default=10_000, help="throws between evaluations")
    p.add_argument("--n-eval-baskets", type=int, default=N_EVAL_BASKETS)
    p.add_argument("--checkpoint-freq", type=int, default=20_000, help="throws between checkpoints")
    p.add_argument(
        "--resume", action="store_true", help="continue from the last checkpoint under --out"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--vec-env",
        choices=VEC_ENVS,
        default=None,
        help="the training VecEnv: the native vector env (default: n_envs throws per step; "
        f"DummyVecEnv for {GOAL_ENV_ID}), SB3's SubprocVecEnv or DummyVecEnv (the same seed "
        "trains the same agent)",
    )
    p.add_argument(
        "--env-threads",
        type=int,
        default=None,
        help="threads the vector env simulates on (default: every core, at most one per "
        "sub-env (with numba; one per 4 without); fewer can be faster when other work "
        "keeps the cores busy)",
    )
    p.add_argument("--verbose", type=int, default=0)
    p.add_argument(
        "--torch-threads",
        type=int,
        default=1,
        help="torch threads of the learner process (default 1: the envs get the cores; "
        "runs are bitwise reproducible only at a fixed count)",
    )
    p.add_argument(
        "--interior-knots",
        type=int,
        default=None,
        help="a coarser action space: at most this many interior knots, selected from the "
        "examples (default: the env's 42, 338 action dims)",
    )
    args = p.parse_args(argv)

    from baselines.outputs import run_locked

    command = "python scripts/train_rl.py " + " ".join(
        shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:])
    )
    return run_locked(args.out, lambda: run(args, command, started))


def run(args: argparse.Namespace, command: str, started: float | None = None) -> int:
    """Train with the parsed ``args``, write curve.csv and report; return the exit code.
    ``started``: ``time.perf_counter()`` at the start (the run's wall and set-up times count
    from there)."""
    from baselines.rl.curves import write_curve
    from baselines.rl.hyperparams import hyperparams_path
    from baselines.rl.train import coarse_knots, train

    hyperparams = args.hyperparams
    if args.residual:
        hyperparams = hyperparams_path(args.algo).with_name(f"{args.algo}_residual.yml")
        if not hyperparams.exists():
            print(f"error: --residual: there is no {hyperparams}", file=sys.stderr)
            return 2
    result = train(
        args.algo,
        args.timesteps,
        args.seed,
        args.out,
        n_envs=args.n_envs,
        narrow=args.narrow,
        hyperparams=hyperparams,
        eval_freq=args.eval_freq,
        n_eval_baskets=args.n_eval_baskets,
        checkpoint_freq=args.checkpoint_freq,
        resume=args.resume,
        progress_bar=not args.no_progress,
        vec_env=args.vec_env,
        env_threads=args.env_threads,
        verbose=args.verbose,
        command=command,
        knots=None if args.interior_knots is None else coarse_knots(args.interior_knots),
        torch_threads=args.torch_threads,
        started=started,
        env_id=args.env_id,
    )
    curve = write_curve(result.evaluations_path, args.out / "curve.csv")
    last = curve[-1] if curve else None
    print(
        f"trained {args.algo} for {result.total_timesteps} throws in "
        f"{result.wall_time_s:.0f} s; wrote {args.out}"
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
