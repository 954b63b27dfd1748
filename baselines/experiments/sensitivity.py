"""Why some throws are less sensitive to the robot than others: each kind of command's
noise floor on the realistic robot, effect by effect, and what its throws look like.

    python -m baselines.experiments.sensitivity --out docs/results/robot

The noise floor (:func:`baselines.experiments.robot.noise_floor`) is a property of the
*commands*, not of the task: the spread of one command's landings, repeated on one robot
instance, plus the perception noise. Here the same baskets (the RL evaluation's 200, shared
by instances 0-4 as in :class:`~baselines.experiments.robot_trial.RobotTrial`) are thrown by
several kinds of command, each aimed at the true basket: LWR (paper) from the examples
coached on each instance (the floor the comparison reports) and from the designed examples,
and the shipped agents trained on the ideal arm. For the first two kinds and the 156-dim
PPO agent the floor is also measured with one random effect at a time (the others off;
each instance's systematic effects unchanged), and every kind's throws are described by
their timing sensitivity (how far the landing moves when the hand opens later, on the
ideal arm), release speed, flight time to the rim plane, duration T and release phase. The best
floor per basket over the kinds is a floor that depends less on one family of throws.
Writes ``sensitivity.json`` and ``sensitivity.md`` under ``--out`` (atomically).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from baselines.experiments.formats import markdown
from baselines.experiments.robot import noise_floor
from baselines.experiments.robot_trial import RobotTrial, coached_library, policy_actions
from baselines.outputs import write_json, write_text
from synthesis.lwr import SynthesisBatch
from throw_env.codec import DEFAULT_KNOTS
from throw_env.robot import RANDOM_EFFECTS, get_robot
from throw_env.task import PAPER_AREA

__all__ = ["CommandKind", "command_kinds", "kind_floors", "main"]

GRID = 0.5
"""The paper's example grid (m) of the synthesizers' libraries."""
REPEATS = 4
"""Executions of each command in a floor (as the comparison's floor)."""
TIMING_STEP = 0.001
"""Release-time step (s) of the timing sensitivity, d(landing) / d(release time)."""
LOOKS = ("timing", "speed", "flight", "duration", "phase")
"""What a kind's throws are described by (:func:`kind_floors`)."""
SPLIT = ("LWR (paper), coached examples", "LWR (paper), designed examples", "ppo_basket_throw")
"""The kinds whose floor is split effect by effect."""


@dataclass(frozen=True)
class CommandKind:
    """A kind of command: its name and the commands it gives robot ``instance`` for baskets
    (Q, 2) (m), as a :class:`synthesis.lwr.SynthesisBatch`."""

    name: str
    commands: Callable[[int, np.ndarray], SynthesisBatch]


def command_kinds(robot: str) -> list[CommandKind]:
    """LWR (paper) from the coached and from the designed examples, and the shipped agents
    (their deterministic actions, decoded by their codecs)."""
    from baselines.rl.agent import load, shipped_agent_paths
    from baselines.synthesizers import PAPER_LWR
    from throw_env.demos import make_library

    def lwr(coached: bool) -> Callable[[int, np.ndarray], SynthesisBatch]:
        def commands(instance: int, goals: np.ndarray) -> SynthesisBatch:
            library = (
                coached_library(robot, instance, GRID)[0]
                if coached
                else make_library(GRID, space="joint")
            )
            return PAPER_LWR.fitted(True, DEFAULT_KNOTS, library).synthesize_batch(goals)

        return commands

    def agent(path: Path) -> Callable[[int, np.ndarray], SynthesisBatch]:
        policy = load(path)

        def commands(instance: int, goals: np.ndarray) -> SynthesisBatch:
            return policy.codec.decode_batch(policy_actions(policy, policy.codec, goals))

        return commands

    kinds = [CommandKind(SPLIT[0], lwr(True)), CommandKind(SPLIT[1], lwr(False))]
    return kinds + [CommandKind(Path(p).stem, agent(Path(p))) for p in shipped_agent_paths()]


def kind_floors(
    kind: CommandKind,
    trial: RobotTrial,
    goals: np.ndarray,
    effects: tuple[str, ...] = (),
    n_threads: int = 2,
) -> dict[str, Any]:
    """One kind's floor (m) at ``goals`` (Q, 2) on the trial's instances: with every effect
    (``"all"``) and with only each of ``effects`` (random effects) on, per basket; and its
    throws' mean timing sensitivity (m/s: how far the landing moves per second of a later
    release, on the ideal arm), release speed (m/s), flight time (s), T (s) and release
    phase."""
    from throw_env.batch import evaluate_movements

    model = get_robot(trial.robot)
    robots = {"all": model} | {
        e: model.without(*(o for o in RANDOM_EFFECTS if o != e)) for e in effects
    }
    floors = {name: np.zeros(len(goals)) for name in robots}
    looks = {k: np.zeros(len(goals)) for k in LOOKS}
    bounds = (np.asarray(PAPER_AREA.low), np.asarray(PAPER_AREA.high))
    for instance, index in trial.shares(len(goals)):
        batch = kind.commands(instance, goals[index])
        args = (batch.coefficients, batch.durations, batch.release_phases, batch.knots)
        for name, robot in robots.items():
            floors[name][index] = noise_floor(
                *args, goals[index], robot, instance, repeats=REPEATS,
                seed=trial.seed + instance, n_threads=n_threads, bounds=bounds,
            )  # fmt: skip
        ideal = evaluate_movements(goals[index], *args, n_threads=n_threads)
        shifted = [
            batch.release_phases + step / batch.durations for step in (TIMING_STEP, -TIMING_STEP)
        ]
        late, early = (
            evaluate_movements(goals[index], *args[:2], phases, args[3], n_threads=n_threads)
            for phases in shifted
        )
        moved = late.crossing_point - early.crossing_point
        looks["timing"][index] = np.linalg.norm(moved, axis=1) / (2 * TIMING_STEP)
        velocity = ideal.release_velocity
        looks["speed"][index] = np.linalg.norm(velocity, axis=1)
        gone = ideal.crossing_point[:, 0] - ideal.release_position[:, 0]
        looks["flight"][index] = gone / velocity[:, 0]
        looks["duration"][index] = batch.durations
        looks["phase"][index] = batch.release_phases
    return {"floor_m": floors, **{k: float(v.mean()) for k, v in looks.items()}}


def report(results: dict[str, dict[str, Any]], trial: RobotTrial, seconds: float) -> str:
    """The Markdown report of :func:`main`'s results."""
    effects = [e for e in RANDOM_EFFECTS if any(e in r["floor_m"] for r in results.values())]
    header = ["command", "floor (cm)", *(f"{e} alone" for e in effects),
              "timing (cm/ms)", "release speed (m/s)", "flight (s)", "T (s)", "s_r"]  # fmt: skip
    rows = []
    for name, r in results.items():
        floors = r["floor_m"]
        alone = [f"{100 * np.mean(floors[e]):.2f}" if e in floors else "" for e in effects]
        looks = [f"{r['timing'] / 10:.2f}", f"{r['speed']:.2f}", f"{r['flight']:.3f}",
                 f"{r['duration']:.3f}", f"{r['phase']:.3f}"]  # fmt: skip
        rows.append([name, f"{100 * np.mean(floors['all']):.2f}", *alone, *looks])
    best = np.min([r["floor_m"]["all"] for r in results.values()], axis=0)
    return (
        "# The noise floor by kind of command\n\n"
        f"Made by `python -m baselines.experiments.sensitivity --out DIR` in {seconds:.0f} s: "
        f"{trial.describe('the RL evaluation baskets (200, seed 12345)')}; each command "
        f"aimed at the true basket and executed {REPEATS} times. 'alone': only that random "
        "effect on (the instances' systematic effects kept).\n\n"
        + markdown(header, rows, "l" + "r" * (len(header) - 1))
        + f"\nThe best kind's floor at each basket, averaged: {100 * best.mean():.2f} cm.\n"
    )


def main(argv: list[str] | None = None) -> int:
    """Measure every kind's floor and write the report (see the module)."""
    from baselines.rl.config import eval_baskets

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--robot", default="realistic", help="a throw_env.robot.PRESETS name")
    args = p.parse_args(argv)
    trial, goals, start = RobotTrial(args.robot, seed=12345), eval_baskets(), time.perf_counter()
    results = {}
    for kind in command_kinds(args.robot):
        split = RANDOM_EFFECTS if kind.name in SPLIT else ()
        results[kind.name] = kind_floors(kind, trial, goals, split)
        print(
            f"{kind.name}: {100 * results[kind.name]['floor_m']['all'].mean():.2f} cm", flush=True
        )
    seconds = time.perf_counter() - start
    as_json = {
        name: {**r, "floor_m": {k: v.tolist() for k, v in r["floor_m"].items()}}
        for name, r in results.items()
    }
    args.out.mkdir(parents=True, exist_ok=True)
    write_json(args.out / "sensitivity.json", {"robot": args.robot, "seconds": seconds,
                                               "kinds": as_json})  # fmt: skip
    write_text(args.out / "sensitivity.md", report(results, trial, seconds))
    print(f"wrote {args.out / 'sensitivity.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
