"""A multi-seed study on Ray Tune, reported with rliable (needs the `study` extra).

    basket-throw study                                   # ppo, learn15, learn45 x seeds 0-4
    basket-throw study --methods learn15 learn45 --seeds 0 1 2 3 4 --out results/study
    basket-throw study --resume --out results/study      # after an interruption (same args)
    basket-throw study --address HEAD:6379 ...           # on a Ray cluster
    basket-throw study --report --out results/study      # the report from study.csv only
    basket-throw study --tune ppo --trials 8 --budget ppo=20000 --out results/search
    basket-throw study --ship ppo=ppo_basket_throw --out results/study_ppo  # ship by rule
    basket-throw study --merge results/study=learn15,learn45 results/study_ppo \
        --out docs/results/studies                           # one report of several studies

Each (method, seed) is one Ray Tune trial that runs the method until its budget of env
throws (--budget METHOD=THROWS; defaults: the shipped agents' budgets, ppo and ppo338
300000, residual 100000, sac_her and td3_her 50000; learn15 500, learn45 1000) in its run
folder <out>/runs/<method>/seed_<seed>, reporting each evaluation to Tune. Without
--address Ray starts on this machine's cores (no set-up); with --address the same
command runs on a Ray cluster (its head's address; <out> must then be on storage every
node sees, and the package installed on every node). Kill the study at any time and rerun
the same command with --resume: finished trials stay finished, the others continue from
their run folders' last checkpoint (PPO: every --option ppo:checkpoint_freq throws,
default 20000; learning from throws: every round).

Writes <out>/study.csv (the tidy CSV: method, seed, budget, throws, mean/median error
(cm), success rate), <out>/study.json (the study and its parts' wall times),
<out>/tune/study (Ray Tune's experiment) and the report under <out>/report (report.md,
final.csv, reach.csv, curves.csv, curves.png, profiles.png: IQM and 95 %
stratified-bootstrap CIs over seeds).

--tune METHOD searches METHOD's hyperparameters with Optuna through Ray Tune (--trials
trials of --seeds' first seed at METHOD's --budget) and writes the best as
baselines/hyperparams/<algo>_tuned.yml (RL Zoo format; --tuned-out to write elsewhere);
with --resume it continues an interrupted search in --out (same arguments).

--ship METHOD=AGENT exports the study's selected trial of METHOD, the median seed by final
mean error with the weights its final evaluation measured (baselines.study.ship), as
baselines/agents/AGENT.pt with its record (which states the rule, the seed and every
seed's final error).

(``python scripts/study.py`` takes the same flags.)
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from baselines.cli.errors import BAD_INPUT, CommandError

DEFAULT_METHODS = ("ppo", "learn15", "learn45")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The flags of ``basket-throw study``."""
    p.add_argument(
        "--methods", nargs="+", default=None, help=f"default: {' '.join(DEFAULT_METHODS)}"
    )
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4], help="seeds per method")
    p.add_argument(
        "--budget", nargs="*", default=[], metavar="METHOD=THROWS", help="env throws per method"
    )
    p.add_argument(
        "--option",
        nargs="*",
        default=[],
        metavar="METHOD:NAME=VALUE",
        help="a setting of a method's runs (value as JSON, else a string)",
    )
    p.add_argument("--out", type=Path, default=Path("results/study"), help="the study's folder")
    p.add_argument("--address", default=None, help="a Ray cluster's head; default: local")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the study in --out; Ray Tune's pickled state is restored only when its "
        "SHA-256 matches the one study.json recorded (other state is set aside unread and the "
        "trials continue from their run folders; a search refuses it)",
    )
    p.add_argument("--report", action="store_true", help="only the report, from study.csv")
    p.add_argument("--cpus-per-trial", type=float, default=1.0, help="Ray CPUs per trial")
    p.add_argument("--num-cpus", type=int, default=None, help="local Ray's CPUs (default all)")
    p.add_argument("--tune", default=None, metavar="METHOD", help="search METHOD's hyperparameters")
    p.add_argument("--trials", type=int, default=8, help="--tune: trials")
    p.add_argument("--tuned-out", type=Path, default=None, help="--tune: the yml to write")
    p.add_argument("--no-figures", action="store_true", help="report tables and CSVs only")
    p.add_argument(
        "--merge",
        nargs="+",
        default=None,
        metavar="STUDY[=METHOD,...]",
        help="gather --methods (default: all) of these study folders (or only the methods "
        "named after =) into --out, then report",
    )
    p.add_argument(
        "--ship",
        nargs="*",
        default=[],
        metavar="METHOD=AGENT",
        help="export METHOD's selected trial (the median seed, the weights its final "
        "evaluation measured) of the study in --out as baselines/agents/AGENT.pt",
    )


def _options(items: list[str]) -> dict[str, dict]:
    """``["ppo:eval_freq=5000"]`` -> ``{"ppo": {"eval_freq": 5000}}`` (values as JSON,
    else strings)."""
    from baselines.study.run import parse_assignments

    options: dict[str, dict] = {}
    for key, value in parse_assignments(items, "--option").items():
        method, sep, name = key.partition(":")
        if not sep or not name:
            raise ValueError(f"--option: expected METHOD:NAME=VALUE, got {key}={value}")
        try:
            parsed = json.loads(value)
        except ValueError:
            parsed = value
        options.setdefault(method, {})[name] = parsed
    return options


def run(args: argparse.Namespace) -> int:
    """Run, resume or report the study, or search; return the exit code. A failure of Ray
    itself (a ``RuntimeError``: it could not start, a cluster it should not use) ends in
    one line and exit code 2 too."""
    from baselines.extras import require
    from baselines.outputs import OutputLockedError

    require("study", needed_for="studies")
    try:
        return study(args)
    except OutputLockedError:
        raise
    except RuntimeError as exc:
        raise CommandError(f"Ray: {exc}", BAD_INPUT) from exc


def study(args: argparse.Namespace) -> int:
    """The job of ``run``."""
    from baselines.study.registry import get_method
    from baselines.study.run import StudySpec, parse_assignments, run_study

    budgets = {m: int(v) for m, v in parse_assignments(args.budget, "--budget").items()}
    options = _options(args.option)
    if args.report:
        return report(args.out, args.no_figures)
    if args.merge:
        from baselines.study.merge import merge_studies

        sources = [
            (Path(folder), own.split(",")) if sep else Path(folder)
            for folder, sep, own in (str(item).partition("=") for item in args.merge)
        ]
        merge_studies(sources, args.out, args.methods)
        return report(args.out, args.no_figures)
    if args.ship:
        from baselines.study.ship import ship_selected

        for method, name in parse_assignments(args.ship, "--ship").items():
            print(f"wrote {ship_selected(args.out, method, name)}")
        return 0
    if args.tune:
        from baselines.study.search import tune_hyperparams

        path = tune_hyperparams(
            args.tune,
            args.out,
            n_trials=args.trials,
            budget=budgets.get(args.tune, get_method(args.tune).budget),
            seed=args.seeds[0],
            options=options.get(args.tune, {}),
            address=args.address,
            cpus_per_trial=args.cpus_per_trial,
            num_cpus=args.num_cpus,
            tuned_out=args.tuned_out,
            command=args.command_line,
            resume=args.resume,
        )
        print(f"wrote {path}")
        return 0
    spec = StudySpec(tuple(args.methods or DEFAULT_METHODS), tuple(args.seeds), budgets, options)
    run_study(
        spec,
        args.out,
        address=args.address,
        resume=args.resume,
        cpus_per_trial=args.cpus_per_trial,
        num_cpus=args.num_cpus,
        command=args.command_line,
    )
    print(f"wrote {args.out / 'study.csv'}")
    return report(args.out, args.no_figures)


def report(out: Path, no_figures: bool) -> int:
    """Write the report of the study in ``out`` from its ``study.csv``; return 0."""
    from baselines.study.registry import get_method
    from baselines.study.report import write_report
    from baselines.study.run import study_wall_s
    from baselines.study.tidy import read_tidy

    rows = read_tidy(out / "study.csv")
    record = json.loads((out / "study.json").read_text())
    methods = record["spec"]["methods"]
    commands = [
        f"`{part['command']}` ({part['wall_s']:.0f} s"
        + (f"; gave {', '.join(part['gave'])}" if "gave" in part else "")
        + ")"
        for part in record["parts"]
        if part["command"]
    ]
    header = (
        f"Study: methods {', '.join(methods)}; seeds {record['spec']['seeds']}; budgets "
        f"{record['spec']['budgets']} env throws; {len(record['parts'])} part(s), whose wall "
        f"times add up to {study_wall_s(out):.0f} s; commands (wall time): "
        + "; ".join(commands)
        + ".\n\nEvaluation: "
        + "; ".join(f"{m}: {get_method(m).evaluation}" for m in methods)
        + ".\n\n"
    )
    descriptions = {m: get_method(m).description for m in methods}
    paths = write_report(rows, out / "report", descriptions, header, figures=not no_figures)
    print((out / "report" / "report.md").read_text())
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0
