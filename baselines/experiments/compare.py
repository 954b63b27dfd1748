"""Compare the synthesizers (fitted on 45 examples) with RL agents, all in physics.

Every policy maps the same baskets to actions of an env's own action space; the actions
are decoded by that action space's codec (``codec.decode_batch``: the env's,
``env.unwrapped.codec``, or an agent's own, ``agent.codec``) and executed by
:func:`throw_env.batch.evaluate_movements`, which runs exactly what ``env.step`` runs
(same controller, flight, error clip and success). So: same goals, same env, same judge.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import throw_env  # noqa: F401  (registers BasketThrow-v0)
from baselines.experiments.progress import SILENT, Progress
from baselines.experiments.robot_trial import (
    RobotTrial,
    coached_library,
    instance_means,
    policy_actions,
)
from baselines.experiments.throw_errors import physics_errors
from baselines.policies import SynthesisPolicy
from baselines.rl.defaults import DEFAULT_GRID
from baselines.synthesizers import PAPER_LWR, TUNED_NAME, interior_knots, method_named
from throw_env.codec import SplineActionCodec
from throw_env.task import PAPER_AREA

__all__ = [
    "COMPARE_GRID",
    "COMPARE_SEED",
    "CSV_FIELDS",
    "PolicyResult",
    "agent_name",
    "answer_line",
    "comparison_goals",
    "evaluate_policy_physics",
    "judged",
    "load_agents",
    "planned_throws",
    "run_comparison",
    "seconds_per_decision",
    "synthesizers",
]

COMPARE_SEED = 2007
"""Seed of the comparison's random baskets (the agents' training evaluation uses another)."""
COMPARE_GRID = DEFAULT_GRID
"""Training-grid side (m) of the synthesizers' joint-space library: 45 examples."""
CSV_FIELDS = (
    "policy",
    "mean_error_cm",
    "median_error_cm",
    "max_error_cm",
    "success_rate",
    "learned_from",
    "n_examples",
    "n_env_throws",
    "fit_or_train_time_s",
    "s_per_decision",
    "n_goals",
    "prior_knowledge",
    "notes",
)
"""Columns of :meth:`PolicyResult.row`: errors in cm, times in s, success as a fraction."""
_SYNTHESIZERS = (
    ("LWR (paper, Eq. 6, constant)", PAPER_LWR.name),
    (TUNED_NAME, TUNED_NAME),
    ("Eq. 5 coefficient interpolation", "Eq. 5 coefficient interpolation"),
    ("nearest example", "nearest example"),
)
"""(row label, the method of :data:`~baselines.synthesizers.METHODS` it is)."""


@dataclass
class PolicyResult:
    """One policy's row of the comparison (errors in m per goal, summary in cm)."""

    policy: str
    errors_m: np.ndarray
    success: np.ndarray
    learned_from: str
    n_examples: int | None
    n_env_throws: int | None
    fit_or_train_time_s: float
    s_per_decision: float
    prior_knowledge: str = ""
    notes: str = ""
    extra: dict[str, Any] = field(default_factory=dict)
    example_goals: np.ndarray | None = None
    """(K, 2) baskets (m) of the examples the policy interpolates, drawn on its error map;
    None for a policy that interpolates none (an RL agent's own policy)."""

    def row(self) -> dict[str, Any]:
        """The CSV row (:data:`CSV_FIELDS`)."""
        e = self.errors_m * 100.0
        return {
            "policy": self.policy,
            "mean_error_cm": float(e.mean()),
            "median_error_cm": float(np.median(e)),
            "max_error_cm": float(e.max()),
            "success_rate": float(self.success.mean()),
            "learned_from": self.learned_from,
            "n_examples": self.n_examples,
            "n_env_throws": self.n_env_throws,
            "fit_or_train_time_s": float(self.fit_or_train_time_s),
            "s_per_decision": float(self.s_per_decision),
            "n_goals": len(e),
            "prior_knowledge": self.prior_knowledge,
            "notes": self.notes,
        }


def comparison_goals(
    n_goals: int = 2000, grid: bool = False, seed: int = COMPARE_SEED
) -> np.ndarray:
    """Baskets (Q, 2) (x, z) (m): the paper's 13041-goal test grid if ``grid``, else
    ``n_goals`` drawn uniformly over the paper's area from ``seed``."""
    if grid:
        return PAPER_AREA.test_grid()
    if int(n_goals) < 1:
        raise ValueError(f"n_goals must be a positive integer, got {n_goals}")
    return PAPER_AREA.sample(np.random.default_rng(seed), int(n_goals))


def synthesizers(knots: np.ndarray) -> list[tuple[str, Callable[[], Any]]]:
    """(row label, factory) of the compared synthesizers, all on ``knots`` (the env's)."""
    methods = [(label, method_named(name)) for label, name in _SYNTHESIZERS]
    return [(label, partial(method.make, True, knots)) for label, method in methods]


def seconds_per_decision(policy: Any, goals: np.ndarray, repeats: int = 50) -> float:
    """Mean wall time (s) of one ``predict`` on a single observation."""
    obs = np.asarray(goals[: max(1, min(repeats, len(goals)))], dtype=np.float32)
    policy.predict(obs[0], deterministic=True)  # warm-up
    t = time.perf_counter()
    for o in obs:
        policy.predict(o, deterministic=True)
    return (time.perf_counter() - t) / len(obs)


def evaluate_policy_physics(
    policy: Any,
    codec: SplineActionCodec,
    goals: np.ndarray,
    layout: str = "paper",
    n_threads: int = 2,
    chunk: int = 1024,
) -> tuple[np.ndarray, np.ndarray]:
    """Errors (Q,) (m) and success flags (Q,) of ``policy`` on baskets (Q, 2) (m).

    The policy's batched actions (``predict(observations (B, 2))``, ``chunk`` at a time)
    are decoded by ``codec`` (the action space the policy acts on) and executed in the
    ``layout`` by :func:`throw_env.batch.evaluate_movements` (what ``env.step`` runs).
    """
    goals = np.asarray(goals, dtype=np.float64)
    actions = policy_actions(policy, codec, goals, chunk)
    errors = physics_errors(codec.decode_batch(actions), goals, layout, n_threads)
    return errors.error_m, errors.is_success


def judged(
    policy_for: Callable[[int | None], Any],
    codec_of: Callable[[Any], SplineActionCodec],
    goals: np.ndarray,
    layout: str,
    n_threads: int,
    robot: RobotTrial | None = None,
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Errors (Q,) (m), success flags (Q,) and extra facts of the policy ``policy_for(i)``
    (i: the robot instance; None on the ideal robot), whose actions ``codec_of(policy)``
    decodes, at baskets ``goals`` (Q, 2) (m): on the ideal robot by
    :func:`evaluate_policy_physics`, on a robot by :meth:`RobotTrial.evaluate` (the extra
    facts then hold each instance's mean error, m)."""
    if robot is None:
        policy = policy_for(None)
        return (*evaluate_policy_physics(policy, codec_of(policy), goals, layout, n_threads), {})

    def with_codec(instance: int) -> tuple[Any, SplineActionCodec]:
        policy = policy_for(instance)
        return policy, codec_of(policy)

    trial = robot.evaluate(with_codec, goals, n_threads)
    return trial.error_m, trial.is_success, {"instance_mean_m": trial.instance_mean_m.tolist()}


def _provenance(meta: dict[str, Any]) -> str:
    """Which model of its run an agent is and what made it (its record's facts)."""
    picked = meta.get("selected_by")
    if picked:
        finals = ", ".join(f"{e:.2f}" for e in picked["final_mean_error_cm"].values())
        return (
            f"the median seed of {len(picked['final_mean_error_cm'])} at its final "
            f"evaluation ({picked['budget_throws']:,} throws; study `{picked['method']}`, "
            f"final mean errors {finals} cm on the training evaluation baskets); made by "
            f"`{'; '.join(picked.get('commands') or ['?'])}`"
        )
    made_by = f"; made by `{meta.get('command') or '?'}`"
    if meta.get("run_model") == "final_model":
        return "its run's final model" + made_by
    best_at = meta.get("best_model_timesteps")
    return (
        "best evaluated model" + (f" (saved after {best_at:,} throws)" if best_at else "") + made_by
    )


def _same_knots(a: SplineActionCodec, b: SplineActionCodec) -> bool:
    return a.knots.shape == b.knots.shape and bool(
        np.allclose(a.knots, b.knots, rtol=0.0, atol=1e-12)
    )


def _agent_result(
    name: str,
    agent: Any,
    env_codec: SplineActionCodec,
    goals: np.ndarray,
    layout: str,
    n_threads: int,
    robot: RobotTrial | None = None,
) -> PolicyResult:
    """An agent's row: its actions decoded by its own codec (``agent.codec``); on a
    robot, ``robot``'s instances throw them."""
    meta = agent.metadata
    errors, success, extra = judged(
        lambda _: agent, lambda a: a.codec, goals, layout, n_threads, robot
    )
    prior = (
        "action box narrowed to the 45 examples' coefficient range (LibraryBox)"
        if meta.get("narrow")
        else "none (raw action box)"
    )
    if meta.get("residual"):
        spec = meta["residual"]
        prior = (
            f"a residual (entries: {spec['entries']}, scale {spec['scale']}) on "
            f"{spec['method']} fitted on the {spec['grid']} m grid's examples"
        )
    if not _same_knots(agent.codec, env_codec):
        prior += (
            f"; its {interior_knots(agent.codec.knots)} interior knots "
            f"({agent.codec.size} action dims) selected from the examples"
        )
    wall = meta.get("wall_time_s_total")
    wall = meta.get("wall_time_s_this_run") if wall is None else wall
    wall = float("nan") if wall is None else float(wall)
    throws = int(meta.get("total_timesteps") or 0) or None
    notes = f"{meta.get('algo', '?').upper()}, seed {meta.get('seed', '?')}, "
    notes += f"{throws or 0:,} training throws in {wall:.0f} s, " + _provenance(meta)
    trained = meta.get("robot") or {}
    trained_on = trained.get("robot", "ideal")
    if trained.get("domain_randomization"):
        trained_on += " (a new instance every episode)"
    if robot is not None:
        notes += (
            f"; trained on the {trained_on} robot, here thrown by {robot.robot} instances: "
            f"{instance_means(extra['instance_mean_m'])}"
        )
    return PolicyResult(
        name,
        errors,
        success,
        f"{throws or 0:,} env throws",
        None,
        throws,
        wall,
        seconds_per_decision(agent, goals),
        prior_knowledge=prior,
        notes=notes,
        extra={"best_model_timesteps": meta.get("best_model_timesteps"), **extra},
        example_goals=agent_example_goals(agent),
    )


def agent_example_goals(agent: Any) -> np.ndarray | None:
    """(K, 2) baskets (m) of the examples an RL agent interpolates: a residual agent's LWR
    examples (the paper's grid of its record's ``residual.grid``), else None (a
    ``LibraryBox`` uses the examples' range as prior knowledge, not as examples)."""
    spec = agent.metadata.get("residual")
    return PAPER_AREA.grid(float(spec["grid"])) if spec else None


def agent_name(agent: Any, label: str) -> str:
    """Row label of an agent: algorithm, action size and where it comes from."""
    algo = agent.metadata.get("algo", "rl").upper()
    if getattr(agent, "goal_conditioned", False):
        algo += "+HER"
    residual = agent.metadata.get("residual")
    if residual:
        return f"{algo} residual agent on LWR, entries {residual['entries']} ({label})"
    return f"{algo} agent, {agent.codec.size} action dims ({label})"


RUN_MODELS = ("best_model", "final_model")
"""The models a training run folder holds (``basket-throw train``)."""


def _file_label(path: Path) -> str:
    """An agent file's row label: its name, or its run folder's and which model it is."""
    if path.stem in RUN_MODELS:
        return f"{path.parent.name}, {path.stem.replace('_', ' ')}"
    return path.stem


def load_agents(
    agent: str | Path | None = None, extras: Sequence[str | Path] = (), trusted: bool = False
) -> tuple[list[tuple[str, Any]], dict[str, list[dict[str, float]]]]:
    """The agents to compare, (row label, :class:`baselines.rl.agent.ThrowAgent`), the main
    one first, and each one's training curve by label.

    Args:
        agent: the main agent's path (its ``.pt`` weights); None: the package's default
            agent, followed by the package's other shipped agents unless ``extras`` are
            given.
        extras: further agents' paths, labelled by their file (or run folder) name.
        trusted: also load SB3 zips (:func:`baselines.rl.agent.load`: this runs code from
            the files).
    """
    from baselines.rl.agent import load, shipped_agent_paths

    if agent is None:
        main = [(None, "shipped")]
        others = [(Path(p), "shipped") for p in shipped_agent_paths()[1:]] if not extras else []
    else:
        main = [(Path(agent), _file_label(Path(agent)))]
        others = []
    others += [(Path(p), _file_label(Path(p))) for p in extras]
    agents, curves = [], {}
    for path, label in main + others:
        loaded = load(path, trusted=trusted)
        if path is not None and path.stem in RUN_MODELS:
            loaded.metadata["run_model"] = path.stem  # which of its run's models it is
        name = agent_name(loaded, label)
        agents.append((name, loaded))
        curves[name] = list(loaded.metadata.get("curve") or [])
    return agents, curves


def planned_throws(n_goals: int, n_agents: int, robot: RobotTrial | None = None) -> int:
    """The throws :func:`run_comparison` simulates for ``n_goals`` baskets and ``n_agents``
    agents: one per basket and row (on a ``robot``, the coached rows too; the coaching's
    own throws, which stop when the examples converge, are not known beforehand)."""
    rows = len(_SYNTHESIZERS) * (1 if robot is None else 2) + int(n_agents)
    return rows * int(n_goals)


def run_comparison(
    goals: np.ndarray,
    agents: Sequence[tuple[str, Any]],
    n_threads: int = 2,
    progress: Progress = SILENT,
    robot: RobotTrial | None = None,
) -> list[PolicyResult]:
    """Fit the synthesizers on the 45-example joint-space library and evaluate them and the
    ``agents`` ((row label, :class:`baselines.rl.agent.ThrowAgent`)) on baskets ``goals``
    (Q, 2) (m) of ``BasketThrow-v0``; ``progress`` is told each policy's phase and its
    throws (:func:`planned_throws` in all). On a ``robot`` its instances throw, and the
    synthesizers are also fitted on the examples coached on each instance (rows
    "(coached)")."""
    env = gym.make("BasketThrow-v0")
    try:
        return _run(goals, agents, env, n_threads, progress, robot)
    finally:
        env.close()


def _run(
    goals: np.ndarray,
    agents: Sequence[tuple[str, Any]],
    env: gym.Env,
    n_threads: int,
    progress: Progress,
    robot: RobotTrial | None,
) -> list[PolicyResult]:
    from throw_env.demos import make_library

    codec, layout = env.unwrapped.codec, env.unwrapped.task.name
    progress.phase("the 45-example joint-space library")
    library = make_library(COMPARE_GRID, space="joint")
    libraries = {None: library}
    coaching: dict[int, int] = {}
    if robot is not None:
        progress.phase(f"coaching the 45 examples on {len(robot.instances)} {robot.robot} robots")
        for instance in robot.instances:
            libraries[instance], coaching[instance] = coached_library(
                robot.robot, instance, COMPARE_GRID, n_threads
            )
    results = []
    for name, factory in synthesizers(codec.knots):
        for coached in (False, True) if robot is not None else (False,):
            label = f"{name} (coached)" if coached else name
            progress.phase(f"{label}: fitting, then throwing at {len(goals)} baskets")
            t = time.perf_counter()
            fitted = {k: SynthesisPolicy(factory().fit(lib), env) for k, lib in libraries.items()
                      if coached == (k is not None)}  # fmt: skip
            fit_time = (time.perf_counter() - t) / len(fitted)
            errors, success, extra = judged(
                lambda i, fitted=fitted, coached=coached: fitted[i if coached else None],
                lambda p: p.codec, goals, layout, n_threads, robot,
            )  # fmt: skip
            progress.throws(len(goals))
            throws = round(np.mean(list(coaching.values()))) if coached else None
            clipped = sum(p.n_clipped for p in fitted.values())
            notes = f"{clipped} actions clipped to the box" if clipped else ""
            if robot is not None:
                spread = "instances' means " + instance_means(extra["instance_mean_m"])
                notes = f"{notes}; {spread}" if notes else spread
            results.append(
                PolicyResult(
                    label,
                    errors,
                    success,
                    f"{len(library.goals)} examples"
                    + (f" coached with {throws:,} throws" if coached else ""),
                    len(library.goals),
                    throws,
                    fit_time,
                    seconds_per_decision(next(iter(fitted.values())), goals),
                    notes=notes,
                    extra=extra,
                    example_goals=library.goals,
                )
            )
    for name, agent in agents:
        progress.phase(f"{name}: throwing at {len(goals)} baskets")
        results.append(_agent_result(name, agent, codec, goals, layout, n_threads, robot))
        progress.throws(len(goals))
    return results


def answer_line(
    results: Sequence[PolicyResult],
    curve: Sequence[dict[str, float]] | None,
    agent_name: str | None,
) -> str:
    """One line: how many throws the agent needs to match 45 examples, and does it ever.

    ``curve``: the agent's training evaluations (rows with ``timesteps`` and
    ``mean_error_cm``), or None.
    """
    synth = [r for r in results if r.n_examples]
    agent = next((r for r in results if r.policy == agent_name), None)
    if not synth or agent is None:
        return "No agent evaluated: nothing to compare the 45 examples with."
    paper = synth[0]
    target = paper.errors_m.mean() * 100
    a_mean = agent.errors_m.mean() * 100
    throws = agent.n_env_throws
    matched = None
    if curve:
        matched = next((c["timesteps"] for c in curve if c["mean_error_cm"] <= target), None)
    if a_mean <= target:
        when = (
            f"its training evaluation first reached that level after {matched:,} throws"
            if matched
            else ""
        )
        return (
            f"Yes: the agent ({throws:,} env throws) matches {paper.n_examples} examples "
            f"of {paper.policy} ({a_mean:.2f} vs {target:.2f} cm mean error){'; ' + when}."
        )
    best = min(curve, key=lambda c: c["mean_error_cm"]) if curve else None
    tail = (
        f" (its best training evaluation: {best['mean_error_cm']:.1f} cm at "
        f"{best['timesteps']:,} throws)"
        if best
        else ""
    )
    ratio = a_mean / target if target > 0 else float("inf")
    return (
        f"No: after {throws:,} env throws the agent still misses by {a_mean:.1f} cm on "
        f"average{tail}, {ratio:.1f}x the {target:.2f} cm that {paper.policy} gets from "
        f"{paper.n_examples} examples: it does not match them within this budget."
    )
