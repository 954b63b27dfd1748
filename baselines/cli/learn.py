"""Learn from throws: a synthesizer whose every executed throw becomes an example.

    basket-throw learn --start-grid 1.0 --throws 500 --out results/learn_15
    basket-throw learn --start-grid 0.5 --throws 1000 --out results/learn_45
    basket-throw learn --start-grid 1.0 --throws 500 --active --out ...
    basket-throw learn --plot RUN [RUN ...] --out FIGURE_FOLDER

(``python scripts/learn_from_throws.py`` takes the same flags.) Starts from the designed
examples of a grid (1.0 m: 15, 0.5 m: 45) and locally linear LWR with the
k-nearest-neighbour kernel radius on the env's knots; throws in rounds of --round-size at
random baskets (or, with --active, where the expected error is largest), executes them in
MuJoCo (BasketThrow-v0's controller), relabels every throw with the basket it reached (at
the aimed basket's height) and adds it to the synthesizer. After every round the
synthesizer is judged in physics on a fixed held-out set of baskets (--held-out baskets
drawn from --seed; never learned from). With --robot (e.g. realistic) the run is the one
a real robot can make: coached start examples, throws relabeled with their measured landing,
held-out baskets thrown at as the robot perceives them, and at the end the robot's noise
floor on the held-out baskets (docs/robot.md). --learn-by aim keeps the start examples
and learns, from throws at random baskets, their systematic miss as a smooth aim offset
(local linear, --aim-bandwidth), which averages a robot's spread over many throws.

Writes under --out: curve.csv and learning_curve.png (held-out error vs learning throws),
settings.json (the run's and the synthesizer's settings), start_library.npz,
examples.npz (the relabeled examples), throws.npz (every learning throw) and state.json.
Rerunning with the same folder and settings continues the run (a larger --throws adds
rounds; a killed run loses at most the round it was in). A second run on the same --out
refuses while the first one runs. Refit the grown synthesizer with
baselines.experiments.learning_run.load_learned(out). --plot draws the curves of finished
runs into one figure, <out>/learning_curves.png, and their table, <out>/learning.md.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from baselines.cli.errors import CommandError


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of ``basket-throw learn``."""
    p.add_argument(
        "--start-grid",
        type=float,
        choices=(1.0, 0.5),
        default=1.0,
        help="the designed examples' grid (m): 1.0 (15 examples) or 0.5 (45)",
    )
    p.add_argument("--throws", type=int, default=None, help="total learning throws")
    p.add_argument("--out", type=Path, required=True, help="the run's folder")
    p.add_argument("--seed", type=int, default=0, help="seed of the baskets drawn")
    p.add_argument("--active", action="store_true", help="baskets of largest expected error")
    p.add_argument("--round-size", type=int, default=50, help="throws per round")
    p.add_argument("--held-out", type=int, default=500, help="held-out baskets")
    p.add_argument(
        "--kernel-scale",
        type=float,
        default=None,
        help="kernel radius scale (default: LearningSettings')",
    )
    p.add_argument("--neighbours", type=int, default=None, help="k of the kernel radius")
    p.add_argument(
        "--relabel-offsets",
        type=float,
        nargs="+",
        default=None,
        help="relabel each throw at these heights relative to the aimed basket's (m); "
        "default 0 (the aimed height only)",
    )
    p.add_argument(
        "--robot",
        default="ideal",
        help="who throws: a throw_env.robot.PRESETS name; on a robot the start examples are "
        "coached on it and every throw is relabeled with its measured landing",
    )
    p.add_argument("--robot-seed", type=int, default=0, help="which instance of --robot")
    p.add_argument(
        "--timing-smoothing",
        type=float,
        default=None,
        help="smoothing of the timing model's fit (default: LearningSettings'; larger for a "
        "robot's noisy measured examples)",
    )
    p.add_argument(
        "--learn-by",
        default="relabel",
        help="relabel (the default): every throw becomes an example; aim: keep the start "
        "examples and learn their systematic miss as a smooth aim offset (random baskets; for "
        "a robot's noisy landings)",
    )
    p.add_argument(
        "--aim-bandwidth",
        type=float,
        default=None,
        help="--learn-by aim: the aim model's kernel bandwidth (m; default: LearningSettings')",
    )
    p.add_argument("--threads", type=int, default=2, help="physics threads")
    p.add_argument(
        "--plot", type=Path, nargs="+", default=None, help="draw these finished runs' curves"
    )
    p.add_argument(
        "--targets", type=float, nargs="*", default=(), help="--plot: reference lines (cm)"
    )
    p.add_argument("--table-only", action="store_true", help="--plot: the table, no figure")


def run(args: argparse.Namespace) -> int:
    """Draw finished runs (--plot), or run (or continue) the learning run under the lock of
    --out; return the exit code."""
    if args.plot:
        return plot(args)
    if args.throws is None or args.throws < 0:
        raise CommandError("--throws N (N >= 0) is needed unless --plot is given")

    from baselines.outputs import output_lock

    with output_lock(args.out):
        return learn(args)


def plot(args: argparse.Namespace) -> int:
    """Write the table (and figure) of the finished runs ``args.plot``; return 0."""
    from baselines.experiments.learning_run import runs_markdown
    from baselines.outputs import write_text

    table = runs_markdown(args.plot, tuple(args.targets))
    write_text(args.out / "learning.md", table)
    print(table)
    print(f"wrote {args.out / 'learning.md'}")
    if not args.table_only:
        from baselines.experiments.learning_plot import runs_figure

        figure = runs_figure(args.plot, args.out / "learning_curves.png", args.targets)
        print(f"wrote {figure}")
    return 0


def learn(args: argparse.Namespace) -> int:
    """Run the learning of the parsed ``args``; return the exit code."""
    from baselines.experiments.learning import LearningSettings, physics_executor
    from baselines.experiments.learning_run import run_learning

    defaults = LearningSettings()
    settings = LearningSettings(
        start_grid=args.start_grid,
        seed=args.seed,
        round_size=args.round_size,
        n_held_out=args.held_out,
        active=args.active,
        kernel_scale=args.kernel_scale or defaults.kernel_scale,
        radius_neighbours=args.neighbours or defaults.radius_neighbours,
        relabel_offsets=tuple(args.relabel_offsets or defaults.relabel_offsets),
        timing_smoothing=args.timing_smoothing or defaults.timing_smoothing,
        robot=args.robot,
        robot_seed=args.robot_seed,
        learn_by=args.learn_by,
        aim_bandwidth=args.aim_bandwidth or defaults.aim_bandwidth,
    )

    def show(row: dict) -> None:
        print(
            f"{row['throws']:6d} throws, {row['examples']:5d} examples: held-out mean "
            f"{row['mean_cm']:.3f} cm, max {row['max_cm']:.2f} cm ({row['round_s']:.1f} s)",
            flush=True,
        )

    execute = physics_executor(args.threads, settings.robot, settings.robot_seed)
    state = run_learning(args.out, settings, args.throws, execute, progress=show)
    last = state["curve"][-1]
    check = state["area_check"]
    print(
        f"after {last['throws']} throws: {last['examples']} examples, held-out mean "
        f"{last['mean_cm']:.3f} cm, max {last['max_cm']:.2f} cm; whole test grid "
        f"({check['n_goals']} baskets) synthesizable: {check['synthesizable']}; "
        f"{state['wall_s']:.0f} s in all"
    )
    if "noise_floor" in state:
        floor = state["noise_floor"]["mean_cm"]
        print(f"the robot's noise floor on the held-out baskets: {floor:.3f} cm; the learned "
              f"mean is {last['mean_cm'] / floor:.2f}x it")  # fmt: skip
    print(f"wrote {args.out}/curve.csv, learning_curve.png, settings.json, examples.npz")
    return 0
