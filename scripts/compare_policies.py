"""Compare the shipped RL agent with the synthesizers fitted on 45 example throws.

    python scripts/compare_policies.py                      # defaults: a few minutes
    python scripts/compare_policies.py --grid               # the paper's 13041 baskets
    python scripts/compare_policies.py --train --timesteps 400000   # a fresh agent

Every policy (LWR paper / locally linear / Eq. 5 interpolation / nearest example / the
agent) acts on BasketThrow-v0's own action space for the same baskets; the actions are
executed in MuJoCo by the env's own controller and judged by its error. Writes under
--out: compare.csv (one row per policy), compare.md (table + the one-line answer),
compare.json, error_maps.png (Fig. 3 for every policy) and learning_curve.png.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def agent_name(agent, label: str) -> str:
    """Row label of an agent: algorithm, action size and where it comes from."""
    env = agent.make_env()
    n_actions = env.action_space.shape[0]
    env.close()
    return f"{agent.metadata.get('algo', 'rl').upper()} agent, {n_actions} action dims ({label})"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--out", type=Path, default=Path("results/compare"))
    p.add_argument(
        "--n-goals",
        type=int,
        default=2000,
        help="random baskets over the paper's area (default 2000)",
    )
    p.add_argument(
        "--grid", action="store_true", help="the paper's 2.5 cm test grid (13041 baskets) instead"
    )
    p.add_argument(
        "--seed",
        type=int,
        default=None,
        help="seed of the random baskets (default: baselines.compare.COMPARE_SEED)",
    )
    p.add_argument(
        "--agent",
        type=Path,
        default=None,
        help="an agent zip (default: the one shipped in the package)",
    )
    p.add_argument(
        "--extra-agent",
        type=Path,
        action="append",
        default=[],
        help="further agent zips to compare (repeatable), e.g. a raw-box agent; by default "
        "the package's other shipped agents",
    )
    p.add_argument("--no-agent", action="store_true", help="compare the synthesizers only")
    p.add_argument("--train", action="store_true", help="train a fresh agent first")
    p.add_argument("--algo", choices=("ppo", "sac", "td3"), default="ppo")
    p.add_argument("--timesteps", type=int, default=None, help="with --train: env throws")
    p.add_argument("--train-seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=2, help="physics worker processes")
    args = p.parse_args(argv)

    from tqdm import tqdm

    from baselines import compare, sb3
    from throw_env.demos import PAPER_AREA

    t0 = time.perf_counter()
    args.out.mkdir(parents=True, exist_ok=True)
    seed = compare.COMPARE_SEED if args.seed is None else args.seed
    goals = compare.comparison_goals(args.n_goals, args.grid, seed)
    goals_desc = (
        "the paper's 13041-basket 2.5 cm test grid"
        if args.grid
        else f"{len(goals)} random baskets over the paper's area (seed {seed})"
    )

    agents, curves = [], {}
    if not args.no_agent:
        if args.train:
            run = args.out / f"train_{args.algo}"
            hp_steps = int(float(sb3.load_hyperparams(args.algo)["n_timesteps"]))
            steps = args.timesteps or hp_steps
            freq = max(256, min(10_000, steps // 10))  # about ten evaluations at least
            result = sb3.train(
                args.algo,
                steps,
                args.train_seed,
                run,
                eval_freq=freq,
                checkpoint_freq=max(freq, 20_000),
                command="python scripts/compare_policies.py " + " ".join(sys.argv[1:]),
            )
            agent = sb3.load(result.best_model_path, algo=args.algo)
            agent.metadata = result.metadata
            curves_src = result.evaluations_path
            name = f"{args.algo.upper()} agent (fresh)"
            curves[name] = sb3.read_curve(curves_src)
        else:
            agent = sb3.load(args.agent)
            name = agent_name(agent, "shipped" if args.agent is None else args.agent.stem)
            curves[name] = agent.metadata.get("curve") or []
        agents.append((name, agent))
        extras = args.extra_agent
        if not extras and args.agent is None and not args.train:
            extras = sb3.shipped_extra_agent_paths()
        for extra in extras:
            a = sb3.load(extra)
            label = extra.parent.name if extra.stem in ("best_model", "final_model") else extra.stem
            if not args.extra_agent:
                label = "shipped"
            n = agent_name(a, label)
            curves[n] = a.metadata.get("curve") or []
            agents.append((n, a))

    steps = 4 + len(agents)
    bar = tqdm(total=steps, desc="policies", unit="policy")

    started: list[str] = []

    def progress(msg: str) -> None:
        if msg.startswith(("fitting", "evaluating")):
            if started:  # the previous policy is done
                bar.update(1)
            started.append(msg)
        bar.set_postfix_str(msg[:60])

    results = compare.run_comparison(goals, agents, n_workers=args.workers, progress=progress)
    bar.update(steps - bar.n)
    bar.close()

    main_agent = agents[0][0] if agents else None
    answer = compare.answer_line(results, curves.get(main_agent), main_agent)
    wall = time.perf_counter() - t0
    compare.write_csv(results, args.out / "compare.csv")
    compare.write_json(results, answer, args.out / "compare.json")
    example_goals = PAPER_AREA.grid(0.5)  # the 45 examples' baskets
    compare.plot_error_maps(results, goals, example_goals, args.out / "error_maps.png", args.grid)
    if main_agent is not None:
        compare.plot_learning_curve(curves, results, args.out / "learning_curve.png")
    wall = time.perf_counter() - t0
    (args.out / "compare.md").write_text(compare.markdown_table(results, answer, goals_desc, wall))
    print(compare.markdown_table(results, answer, goals_desc, wall))
    print(answer)
    print(
        f"wrote {args.out}/compare.csv, compare.md, compare.json, error_maps.png"
        + (", learning_curve.png" if main_agent else "")
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
