"""Speed benchmarks, printed as figures with the machine they ran on.

    basket-throw benchmark --synthesis --out results/benchmark
    basket-throw benchmark --train --train-rounds 2 --out results/benchmark

--synthesis: LWR ``fit`` (common knots included) on 45 and 153 Cartesian examples, one
``synthesize`` call, ``synthesize_batch`` over the 13041 test goals (with the compiled
kernels when numba is installed, and with the numpy engine for comparison), and a
brute-force sparse solve of Eq. 6 (what the paper did in Matlab) for the ratio. The
compiled kernels are compiled (or loaded from numba's cache) before timing.

--env: the physical limit, a bare loop of ``mj_step`` in C (``mujoco.batch``, one thread)
over the same throws (LWR-synthesized for random baskets), each from its own start posture
for its own number of steps, on the env's model (ball held) and on the arm alone (the model
the executor steps, equal to it bit for bit); the single env (reset + step) on one core; the
batched executor on one thread; each as milliseconds per throw and as a ratio to the
limit; the feed-forward per point (``mj_inverse`` in the compiled and the Python loop, and
batched forward passes M qdd + bias - passive with their difference to ``mj_inverse``); the
native vector env's throws per second on all cores; the 13041-throw grid through
``evaluate_movements`` on all cores.

--train: PPO ``learn()`` throws per second on the 16-knot action (156 entries, the packaged
``ppo.yml``: n_envs 2, n_steps 1024, batch 256, 10 epochs, LibraryBox; one torch thread;
TensorBoard logs, no evaluation) on the native vector env, on ``SubprocVecEnv`` and on the
vector env with 16 and 64 sub-envs (n_steps 128 and 32: the same 2048 throws per rollout),
the vector env on the training default's threads and on every core or one thread, each
with the fraction of ``learn()`` spent collecting rollouts; and the set-up time of
``basket-throw train --interior-knots 16`` (its start to ``learn()``, from its record).

The load average is printed before and after: on a machine shared with other work the
figures are slower than the machine's own.

Writes --out/benchmark.json atomically; a second run on the same --out refuses while the
first one runs (its timings would disturb each other). (``python scripts/benchmark.py``
takes the same flags.)
"""

from __future__ import annotations

import argparse
from pathlib import Path

from baselines.cli.errors import CommandError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``basket-throw benchmark``."""
    parser.add_argument("--synthesis", action="store_true", help="benchmark the synthesizer")
    parser.add_argument("--env", action="store_true", help="benchmark the environment")
    parser.add_argument("--train", action="store_true", help="benchmark PPO training")
    parser.add_argument(
        "--train-throws", type=int, default=8192, help="throws per --train measurement"
    )
    parser.add_argument(
        "--train-rounds", type=int, default=1, help="--train rounds (fastest of each kept)"
    )
    parser.add_argument("--repeats", type=int, default=5, help="timings per figure (fastest kept)")
    parser.add_argument("--out", type=Path, default=Path("results/benchmark"), help="output folder")


def run(args: argparse.Namespace) -> int:
    """Benchmark under the lock of --out; return the exit code."""
    if not (args.synthesis or args.env or args.train):
        raise CommandError("choose at least one benchmark: --synthesis, --env and/or --train")
    from baselines.outputs import output_lock

    if args.train:
        from baselines.extras import require

        require("rl", needed_for="--train")
    with output_lock(args.out):
        return benchmark(args)


def benchmark(args: argparse.Namespace) -> int:
    """Run the benchmarks the parsed ``args`` choose, print and write them; return 0."""
    from baselines.cli.benchmarks import (
        env_benchmark,
        machine,
        synthesis_benchmark,
        train_benchmark,
    )
    from baselines.outputs import write_json

    report = {"machine": machine()}
    if args.synthesis:
        report["synthesis"] = synthesis_benchmark(args.repeats)
    if args.env:
        report["env"] = env_benchmark(repeats=args.repeats)
    if args.train:
        report["train"] = train_benchmark(args.train_throws, args.train_rounds)
    print(f"machine: {report['machine']}")
    for section, figures in report.items():
        if section == "machine":
            continue
        print(f"[{section}]")
        for name, value in figures.items():
            print(f"  {name:48s} {value:12.4g}")
    path = write_json(args.out / "benchmark.json", report)
    print(f"wrote {path}")
    return 0
