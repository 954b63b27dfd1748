"""Compare the synthesizers (fitted on 45 examples) with RL agents, all in physics.

Every policy maps the same baskets to actions of ``BasketThrow-v0``'s own action space;
the actions are decoded by the env's codec (``env.unwrapped.decode``) and executed by
:func:`throw_env.batch.evaluate_movements`, which runs exactly what ``env.step`` runs
(same controller, flight and error clip). So: same goals, same env, same judge.
"""

from __future__ import annotations

import csv
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import throw_env  # noqa: F401  (registers BasketThrow-v0)
from baselines.policies import SynthesisPolicy, decode_actions
from throw_env.demos import PAPER_AREA

__all__ = [
    "COMPARE_SEED",
    "PolicyResult",
    "answer_line",
    "comparison_goals",
    "evaluate_policy_physics",
    "markdown_table",
    "run_comparison",
    "synthesizers",
    "write_csv",
]

COMPARE_SEED = 2007
"""Seed of the comparison's random baskets (the agent's training evaluation uses another)."""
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

    def row(self) -> dict[str, Any]:
        """The CSV row."""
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
    a = PAPER_AREA
    rng = np.random.default_rng(seed)
    return rng.uniform([a.x_min, a.z_min], [a.x_max, a.z_max], size=(int(n_goals), 2))


def synthesizers(knots: np.ndarray) -> list[tuple[str, Callable[[], Any]]]:
    """(name, factory) of the compared synthesizers, all on the env's ``knots``."""
    from baselines.interpolation import CoefficientInterpolator, NearestExample
    from baselines.reproduce import TUNED_KERNEL_SCALE
    from synthesis.lwr import LWRSynthesizer

    return [
        ("LWR (paper, Eq. 6, constant)", lambda: LWRSynthesizer("constant", knots=knots)),
        (
            f"LWR locally linear, kernel {TUNED_KERNEL_SCALE}",
            lambda: LWRSynthesizer("linear", kernel_scale=TUNED_KERNEL_SCALE, knots=knots),
        ),
        ("Eq. 5 coefficient interpolation", lambda: CoefficientInterpolator(knots=knots)),
        ("nearest example", lambda: NearestExample(knots=knots)),
    ]


def seconds_per_decision(policy: Any, goals: np.ndarray, repeats: int = 50) -> float:
    """Mean wall time (s) of one ``predict`` on a single observation."""
    obs = np.asarray(goals[: max(1, min(repeats, len(goals)))], dtype=np.float32)
    policy.predict(obs[0], deterministic=True)  # warm-up
    t = time.perf_counter()
    for o in obs:
        policy.predict(o, deterministic=True)
    return (time.perf_counter() - t) / len(obs)


def evaluate_policy_physics(
    policy: Any, env: Any, goals: np.ndarray, n_workers: int = 2, chunk: int = 1024
) -> tuple[np.ndarray, np.ndarray]:
    """Errors (Q,) (m) and success flags (Q,) of ``policy`` on baskets (Q, 2) (m).

    The policy's batched actions are decoded by the env's codec and executed by
    :func:`throw_env.batch.evaluate_movements` (what ``env.step`` runs).
    """
    from throw_env.batch import evaluate_movements

    goals = np.asarray(goals, dtype=np.float64)
    actions = np.concatenate(
        [
            np.asarray(
                policy.predict(goals[s : s + chunk].astype(np.float32), deterministic=True)[0]
            ).reshape(-1, env.action_space.shape[0])
            for s in range(0, len(goals), chunk)
        ]
    )
    coef, durations, phases = decode_actions(env, actions)
    result = evaluate_movements(
        goals,
        coef,
        durations,
        phases,
        env.unwrapped.knots,
        layout=env.unwrapped.layout,
        n_workers=n_workers,
    )
    return result.error_m, result.is_success


def run_comparison(
    goals: np.ndarray,
    agents: list[tuple[str, Any]],
    n_workers: int = 2,
    progress: Callable[[str], None] | None = None,
) -> list[PolicyResult]:
    """Fit the synthesizers on the 45-example joint-space library and evaluate them and the
    ``agents`` ((name, :class:`baselines.sb3.ThrowAgent`)) on ``goals`` (Q, 2) (m)."""
    from throw_env.demos import make_library

    say = progress or (lambda s: None)
    env = gym.make("BasketThrow-v0")
    say("building the 45-example joint-space library")
    library = make_library(0.5, space="joint")
    results = []
    for name, factory in synthesizers(env.unwrapped.knots):
        say(f"fitting and evaluating {name}")
        t = time.perf_counter()
        synth = factory().fit(library)
        fit_time = time.perf_counter() - t
        policy = SynthesisPolicy(synth, env)
        errors, success = evaluate_policy_physics(policy, env, goals, n_workers)
        results.append(
            PolicyResult(
                name,
                errors,
                success,
                f"{len(library.goals)} examples",
                len(library.goals),
                None,
                fit_time,
                seconds_per_decision(policy, goals),
                notes=(
                    f"{policy.n_clipped} actions clipped to the box" if policy.n_clipped else ""
                ),
            )
        )
    for name, agent in agents:
        say(f"evaluating {name}")
        meta = agent.metadata
        agent_env = env if agent.knots is None else agent.make_env()
        errors, success = evaluate_policy_physics(agent, agent_env, goals, n_workers)
        prior = (
            "action box narrowed to the 45 examples' coefficient range (LibraryBox)"
            if meta.get("narrow")
            else "none (raw action box)"
        )
        if agent.knots is not None:
            n_actions = agent_env.action_space.shape[0]
            prior += (
                f"; its {len(agent.knots) - 12} interior knots ({n_actions} action dims) "
                "selected from the examples"
            )
            agent_env.close()
        wall = meta.get("wall_time_s_total", meta.get("wall_time_s_this_run", float("nan")))
        throws = int(meta.get("total_timesteps", 0)) or None
        best_at = meta.get("best_model_timesteps")
        notes = (
            f"{meta.get('algo', '?').upper()}, seed {meta.get('seed', '?')}, "
            f"{throws or 0:,} training throws in {float(wall):.0f} s, best evaluated "
            f"model"
            + (f" (saved after {best_at:,} throws)" if best_at else "")
            + f"; made by `{meta.get('command', '?')}`"
        )
        results.append(
            PolicyResult(
                name,
                errors,
                success,
                f"{throws or 0:,} env throws",
                None,
                throws,
                float(wall),
                seconds_per_decision(agent, goals),
                prior_knowledge=prior,
                notes=notes,
                extra={"best_model_timesteps": best_at},
            )
        )
    env.close()
    return results


def write_csv(results: list[PolicyResult], path: Path) -> Path:
    """One row per policy (see :data:`CSV_FIELDS`); errors in cm, times in s."""
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_FIELDS)
        w.writeheader()
        for r in results:
            w.writerow(r.row())
    return path


def answer_line(
    results: list[PolicyResult], curve: list[dict[str, float]] | None, agent_name: str | None
) -> str:
    """One line: how many throws the agent needs to match 45 examples, and does it ever."""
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


def markdown_table(
    results: list[PolicyResult], answer: str, goals_desc: str, wall_s: float | None = None
) -> str:
    """The comparison as a markdown table with the one-line answer above it."""
    lines = [
        f"**{answer}**",
        "",
        f"Physics errors (MuJoCo, `BasketThrow-v0`'s controller and flight) on "
        f"{goals_desc}; success = error < 8.5 cm (basket radius minus ball radius).",
        "",
        "| policy | mean (cm) | median (cm) | max (cm) | success | learned from | "
        "fit / train time (s) | s per decision | prior knowledge |",
        "|---|---:|---:|---:|---:|---|---:|---:|---|",
    ]
    for r in results:
        row = r.row()
        lines.append(
            f"| {row['policy']} | {row['mean_error_cm']:.2f} | {row['median_error_cm']:.2f} | "
            f"{row['max_error_cm']:.2f} | {row['success_rate']:.1%} | {row['learned_from']} | "
            f"{row['fit_or_train_time_s']:.3g} | {row['s_per_decision']:.2e} | "
            f"{row['prior_knowledge'] or 'the examples'} |"
        )
    for r in results:
        if r.n_env_throws:
            lines += ["", f"{r.policy}: {r.notes}."]
    if wall_s is not None:
        lines += ["", f"Wall time of this comparison: {wall_s:.0f} s."]
    return "\n".join(lines) + "\n"


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_error_maps(
    results: list[PolicyResult],
    goals: np.ndarray,
    example_goals: np.ndarray,
    path: Path,
    grid: bool,
) -> Path:
    """The paper's Fig. 3 for every policy side by side: error (cm) over the area.

    ``grid``: ``goals`` are the x-major test grid (drawn as an image); otherwise scattered
    baskets (drawn as dots). The colour scale is shared, set by the synthesizers' 99th
    percentile (the agent's larger errors saturate it).
    """
    plt = _pyplot()
    a = PAPER_AREA
    synth = [r for r in results if r.n_examples] or results
    vmax = max(float(np.percentile(r.errors_m * 100, 99)) for r in synth)
    ncols = min(3, len(results))
    nrows = -(-len(results) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 2.9 * nrows), squeeze=False)
    for ax in axes.ravel()[len(results) :]:
        ax.set_visible(False)
    xs, zs = np.unique(goals[:, 0]), np.unique(goals[:, 1])
    for ax, r in zip(axes.ravel(), results, strict=False):
        if grid:
            sc = ax.imshow(
                (r.errors_m * 100).reshape(len(xs), len(zs)).T,
                origin="lower",
                extent=(a.x_min, a.x_max, a.z_min, a.z_max),
                vmin=0,
                vmax=vmax,
                cmap="viridis",
            )
        else:
            sc = ax.scatter(
                goals[:, 0],
                goals[:, 1],
                c=r.errors_m * 100,
                s=6,
                cmap="viridis",
                vmin=0,
                vmax=vmax,
                linewidths=0,
            )
        ax.plot(
            example_goals[:, 0], example_goals[:, 1], "w.", ms=5, mec="k", mew=0.4, clip_on=False
        )
        ax.set_xlim(a.x_min, a.x_max)
        ax.set_ylim(a.z_min, a.z_max)
        ax.set_aspect("equal")
        ax.set_title(
            f"{r.policy}\nmean {r.errors_m.mean() * 100:.2f} cm, "
            f"max {r.errors_m.max() * 100:.1f} cm",
            fontsize=8,
        )
        ax.set_xlabel("basket distance x (m)")
        ax.set_ylabel("basket height z (m)")
        fig.colorbar(sc, ax=ax, label="error (cm)", shrink=0.8, extend="max")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_learning_curve(
    curves: dict[str, list[dict[str, float]]], results: list[PolicyResult], path: Path
) -> Path:
    """Each agent's mean error (cm) on its fixed evaluation baskets vs env throws (``curves``:
    agent name -> :func:`baselines.sb3.read_curve` rows), a star at its evaluated model's
    error on the comparison goals, and the synthesizers' mean errors there as lines."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    for (name, curve), color in zip(curves.items(), ["k", "C6", "C7", "C8"], strict=False):
        if curve:
            ax.plot(
                [c["timesteps"] for c in curve],
                [c["mean_error_cm"] for c in curve],
                ".-",
                color=color,
                ms=3,
                lw=1,
                label=f"{name}: training evaluation",
            )
        agent = next((r for r in results if r.policy == name), None)
        if agent is not None and agent.n_env_throws:
            at = agent.extra.get("best_model_timesteps") or agent.n_env_throws
            ax.plot([at], [agent.errors_m.mean() * 100], "*", color=color, mec="r", ms=12)
    ax.plot([], [], "k*", mec="r", ms=10, label="evaluated (best) model, comparison goals")
    colors = ["C0", "C1", "C2", "C3", "C4"]
    for c, r in zip(colors, [r for r in results if r.n_examples], strict=False):
        ax.axhline(
            r.errors_m.mean() * 100,
            color=c,
            ls="--",
            lw=1.2,
            label=f"{r.policy} ({r.n_examples} examples)",
        )
    ax.set_yscale("log")
    ax.set_xlim(left=0)
    ax.set_title(
        "Learning curve (training evaluation: 200 fixed baskets; lines: the comparison goals)",
        fontsize=9,
    )
    ax.set_xlabel("env throws")
    ax.set_ylabel("mean error (cm)")
    ax.axhline(8.5, color="0.3", ls=":", lw=1, label="success threshold (8.5 cm)")
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def write_json(results: list[PolicyResult], answer: str, path: Path) -> Path:
    """Summary rows and the answer as JSON."""
    path.write_text(json.dumps({"answer": answer, "rows": [r.row() for r in results]}, indent=2))
    return path
