"""Compare the shipped RL agents with the synthesizers fitted on 45 example throws.

    basket-throw compare                      # defaults: a few minutes
    basket-throw compare --grid               # the paper's 13041 baskets
    basket-throw compare --agent results/agents/ppo_k16_s1/best_model.pt

(``python scripts/compare_policies.py`` takes the same flags.) Every policy (LWR paper /
locally linear / Eq. 5 interpolation / nearest example, LWR learning from its own throws
from 15 and from 45 examples, the agents) acts on BasketThrow-v0's own action space (an
agent on the one it was trained on) for the same baskets; the actions are executed in
MuJoCo by the env's own controller and judged by its error. The learning-from-throws runs
are made (or continued, or found done) under --out/learning/ exactly as ``basket-throw
learn`` makes them (about a minute the first time; --no-learning leaves them out). Writes
under --out: compare.csv (one row per policy), compare.md (table, the one-line answer and
the "throws to reach 5 / 2 / 1 / 0.5 cm" table), reach.csv (that table), compare.json,
error_maps.png (Fig. 3 for every policy, logarithmic colour scale) and budget.png (every
method's mean error against the throws it learned from, examples + env throws, log axis).
A fresh agent is trained by ``basket-throw train``.

Agents are read in the safe format (``<name>.pt`` weights and their JSON record); an SB3
zip needs --trust-agent, because loading one runs code from the file (SB3 zips hold
cloudpickled objects). A second run on the same --out refuses while the first one runs.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from baselines.cli.errors import BAD_FILE, CommandError

STUDIES = Path(__file__).resolve().parents[2] / "docs" / "results" / "studies"
"""The repository's merged studies (absent from an installed package: no appendix then)."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of ``basket-throw compare``."""
    p.add_argument("--out", type=Path, default=Path("results/compare"), help="output folder")
    p.add_argument("--n-goals", type=int, default=2000, help="random baskets over the paper's area")
    p.add_argument(
        "--grid", action="store_true", help="the paper's 2.5 cm test grid (13041 baskets) instead"
    )
    p.add_argument(
        "--seed",
        type=int,
        default=None,
        help="seed of the random baskets (default: baselines.experiments.compare.COMPARE_SEED)",
    )
    p.add_argument(
        "--agent",
        type=Path,
        default=None,
        help="an agent's weights <name>.pt with its record (default: the one shipped in the "
        "package)",
    )
    p.add_argument(
        "--extra-agent",
        type=Path,
        action="append",
        default=[],
        help="further agents to compare (repeatable), e.g. a raw-box agent; by default "
        "the package's other shipped agents",
    )
    p.add_argument(
        "--trust-agent",
        action="store_true",
        help="also load SB3 zips; this runs code from the files (SB3 zips hold cloudpickled "
        "objects): only for files you trust",
    )
    p.add_argument("--no-agent", action="store_true", help="leave the RL agents out")
    p.add_argument(
        "--no-learning", action="store_true", help="leave the learning-from-throws runs out"
    )
    p.add_argument(
        "--robot",
        default="ideal",
        help="who throws: a throw_env.robot.PRESETS name; on a robot other than ideal its "
        "instances share the baskets, the synthesizers are also fitted on examples coached on "
        "each, the learning runs (and two aim-model runs, --learn-by aim) are made on each, "
        "and the robot's noise floor is measured (docs/robot.md)",
    )
    p.add_argument(
        "--instances", type=int, default=5, help="--robot: robot instances (robot seeds 0..N-1)"
    )
    p.add_argument("--threads", type=int, default=2, help="physics threads")
    p.add_argument(
        "--study",
        type=Path,
        default=STUDIES,
        help="a multi-seed study's folder (basket-throw study) whose report (IQM over seeds, "
        "95%% CIs) is added to compare.md (default: the repository's docs/results/studies, "
        "every study of the README merged)",
    )


def run(args: argparse.Namespace) -> int:
    """Run the comparison under the lock of --out; return the exit code."""
    from baselines.extras import require
    from baselines.outputs import output_lock

    require("plots", needed_for="the comparison's figures")
    if not args.no_agent:
        require("rl", needed_for="the RL agents (--no-agent leaves them out)")
    with output_lock(args.out):
        return compare_policies(args)


def _load_agents(args: argparse.Namespace) -> tuple[list, dict]:
    """The agents of ``args`` and their curves; a file that cannot be read is a bad file
    (exit 3), an SB3 zip without --trust-agent bad input (exit 2)."""
    from baselines.experiments import compare
    from baselines.rl.agent import UntrustedAgentError

    try:
        return compare.load_agents(args.agent, args.extra_agent, trusted=args.trust_agent)
    except UntrustedAgentError:
        raise
    except (ValueError, OSError) as exc:
        raise CommandError(f"cannot load the agents: {exc}", BAD_FILE) from exc


def _agent_curves(agents: list, curves: dict, results: list, on_robot: bool) -> list:
    """The agents' budget curves: their training evaluations on the ideal robot; on a robot
    (where those curves do not apply) each agent as a point at its final budget."""
    from baselines.experiments import budget

    if on_robot:
        rows = {r.policy: r for r in results}
        return [budget.synthesizer_point(rows[name]) for name, _ in agents]
    return [
        budget.agent_curve(name, curves[name], budget.agent_examples(agent))
        for name, agent in agents
        if curves.get(name)
    ]


def compare_policies(args: argparse.Namespace) -> int:
    """Run the comparison of the parsed ``args`` and write its files; return the exit code."""
    from baselines.experiments import budget, compare, compare_learned, plots, reports
    from baselines.experiments.progress import ThrowBar
    from baselines.experiments.robot_trial import (
        FLOOR_REPEATS,
        RobotTrial,
        instance_means,
        robot_noise_floor,
    )

    t0 = time.perf_counter()
    seed = compare.COMPARE_SEED if args.seed is None else args.seed
    goals = compare.comparison_goals(args.n_goals, args.grid, seed)
    goals_desc = (
        f"the paper's {len(goals)}-basket 2.5 cm test grid"
        if args.grid
        else f"{len(goals)} random baskets over the paper's area (seed {seed})"
    )
    agents, curves = ([], {}) if args.no_agent else _load_agents(args)
    robot = None
    if args.robot != "ideal":
        if args.instances < 2:
            raise CommandError("--instances must be at least 2 (a 95 % interval over them)")
        robot = RobotTrial(args.robot, tuple(range(args.instances)), seed)
        goals_desc = robot.describe(goals_desc)

    runs = () if args.no_learning else compare_learned.LEARNED_RUNS
    if runs and robot is not None:
        runs += compare_learned.AIM_RUNS
    learning = args.out / "learning"
    bar = ThrowBar(
        compare.planned_throws(len(goals), len(agents), robot)
        + compare_learned.planned_throws(runs, learning, len(goals), robot)
        + (0 if robot is None else FLOOR_REPEATS * len(goals))
    )
    results = compare.run_comparison(goals, agents, args.threads, bar, robot)
    learned, learned_curves = compare_learned.learned_results(
        runs, learning, goals, args.threads, bar, robot
    )
    n_synthesizers = sum(1 for r in results if r.n_examples)
    synthesizer_rows = results[:n_synthesizers]
    results[n_synthesizers:n_synthesizers] = learned  # before the agents
    facts, floor_cm = {}, None
    if robot is not None:
        bar.phase(f"the robot's noise floor: {FLOOR_REPEATS} throws at each basket")
        floor = robot_noise_floor(robot, goals, compare.COMPARE_GRID, args.threads)
        bar.throws(FLOOR_REPEATS * len(goals))
        floor_cm = 100 * float(floor.error_m.mean())
        facts = {
            "robot": args.robot,
            "instances": list(robot.instances),
            "noise_floor_cm": floor_cm,
            "noise_floor_instance_mean_cm": (100 * floor.instance_mean_m).tolist(),
        }
        goals_desc += (
            f". The robot's noise floor at these baskets (LWR (paper)'s commands from the "
            f"coached examples, each executed {FLOOR_REPEATS} times): "
            f"{instance_means(floor.instance_mean_m)}"
        )
    bar.phase("the error maps, the budget figure and the report")
    main_agent = agents[0][0] if agents else None
    answer = compare.answer_line(results, curves.get(main_agent), main_agent)
    args.out.mkdir(parents=True, exist_ok=True)
    plots.comparison_error_maps(results, goals, args.out / "error_maps.png", args.grid)
    method_curves = (
        [budget.synthesizer_point(r) for r in synthesizer_rows]
        + [budget.learning_run_curve(name, rows) for name, rows in learned_curves.items()]
        + _agent_curves(agents, curves, results, robot is not None)
    )
    title = None if robot is None else f"On the {args.robot} robot: mean error against budget"
    plots.budget_curves(method_curves, args.out / "budget.png", floor_cm=floor_cm, title=title)
    wall = time.perf_counter() - t0
    study = args.study / "report" / "report.md"
    appendix = ""
    if study.exists() and robot is None:  # the studies ran on the ideal robot
        appendix = f"\n## Multi-seed study (scripts/study.py)\n\n{study.read_text()}"
    reports.write_comparison(
        results, answer, goals_desc, args.out, wall, method_curves, appendix, facts
    )
    bar.close()
    print((args.out / "compare.md").read_text())
    print(answer)
    print(f"wrote {args.out}/compare.csv, compare.md, compare.json, reach.csv, error_maps.png, "
          "budget.png")  # fmt: skip
    return 0
