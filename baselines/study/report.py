"""The study's report, with rliable: interquartile means (IQM) over seeds and 95 %
stratified-bootstrap confidence intervals (CIs).

Per method, from the trials that reached their budget (a final row, their last one, at or
past the budget: a run ends at whole rollouts and evaluates the model it ends with):

- the IQM of the final mean error (cm) and of the final success rate, with CIs
  (``rliable.library.get_interval_estimates``, percentile bootstrap over seeds);
- the performance profile: the fraction of seeds whose final mean error is at most tau,
  for tau on a log grid (``rliable.library.create_performance_profile``), with CIs;
- the learning curve: the IQM of the mean error (and success rate) at each evaluated
  throw count that every seed has, with pointwise CIs (bands), on a log throws axis;
- the throws to reach a mean error of 5 / 2 / 1 / 0.5 cm: per seed the first evaluation at
  or below it, their IQM with CIs, and how many seeds reached it; a seed that never did
  counts as more than any budget, and an IQM or CI end beyond the budget reads "not
  reached";
- the selected trial: the median seed by final mean error (the lower of the two middle
  ones for an even count), whose weights at its final evaluation a study ships.

One task (the basket throw) and a handful of seeds: the stratified bootstrap resamples
seeds. rliable draws its resamples from numpy's global RNG; :func:`interval` seeds it for
the call and restores it afterwards, so the same ``seed`` gives the same intervals.
Outputs (:func:`write_report`): ``report.md``, ``final.csv``, ``reach.csv``,
``curves.csv``, ``curves.png``, ``profiles.png``, each written atomically.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from baselines.experiments.formats import csv_text, markdown
from baselines.outputs import save_figure, write_text

__all__ = [
    "REACH_CM",
    "MethodSummary",
    "finished_trials",
    "interval",
    "median_seed",
    "summarize",
    "throws_to_reach",
    "unfinished_methods",
    "write_report",
]

REACH_CM = (5.0, 2.0, 1.0, 0.5)
"""Mean errors (cm) whose throws-to-reach the report gives."""

CONFIDENCE = 0.95
"""The intervals' confidence."""

TAUS_CM = np.logspace(-2, 2, 81)
"""The performance profiles' error thresholds (cm)."""

_NEVER = 1e18
"""Throws to reach a target that a seed never reached, in the bootstrap."""


@contextlib.contextmanager
def _global_seed(seed: int) -> Iterator[None]:
    """numpy's global RNG seeded ``seed`` for the block, its state restored after."""
    # rliable's StratifiedBootstrap draws with np.random.choice: only the legacy global
    # RNG reaches it
    state = np.random.get_state()  # noqa: NPY002
    np.random.seed(seed)  # noqa: NPY002
    try:
        yield
    finally:
        np.random.set_state(state)  # noqa: NPY002


def interval(
    scores: np.ndarray,
    func: Callable[[np.ndarray], Any] | None = None,
    reps: int = 5000,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """(``func(scores)``, its 95 % CI of shape (2, ...)) by rliable's stratified bootstrap
    of ``scores`` (runs x tasks [x frames]) with ``reps`` resamples, seeded ``seed``;
    ``func`` defaults to the interquartile mean (``rliable.metrics.aggregate_iqm``)."""
    from rliable import library, metrics

    func = metrics.aggregate_iqm if func is None else func

    with _global_seed(seed):
        point, ci = library.get_interval_estimates(
            {"m": scores}, func, reps=reps, confidence_interval_size=CONFIDENCE
        )
    return np.asarray(point["m"]), np.asarray(ci["m"])


def throws_to_reach(throws: np.ndarray, errors_cm: np.ndarray, target_cm: float) -> float:
    """The first of ``throws`` (ascending) whose ``errors_cm`` is at most ``target_cm``;
    infinity if none is."""
    hit = np.flatnonzero(np.asarray(errors_cm) <= target_cm)
    return float(throws[hit[0]]) if hit.size else float("inf")


def finished_trials(
    rows: Sequence[Mapping[str, Any]], method: str
) -> tuple[int, dict[int, list[Mapping[str, Any]]], dict[int, list[Mapping[str, Any]]]]:
    """``(budget, by_seed, done)`` of ``method`` in the tidy ``rows``: its budget (env
    throws), every seed's rows (fewest throws first) and those of the seeds that reached
    it. A run ends at whole rollouts, past its budget, and its last evaluation is the
    final model's (``ThrowEvalCallback.evaluate_final``): a seed's final row is its last
    one, at or past the budget.

    Raises:
        ValueError: if ``method`` has no rows, or trials with different budgets.
    """
    mine = [r for r in rows if r["method"] == method]
    budgets = {int(r["budget"]) for r in mine}
    if not budgets:
        raise ValueError(f"the study has no rows of method {method!r}")
    if len(budgets) != 1:
        raise ValueError(f"method {method!r} has trials with budgets {sorted(budgets)}")
    budget = budgets.pop()
    by_seed: dict[int, list[Mapping[str, Any]]] = {}
    for r in sorted(mine, key=lambda r: (r["seed"], r["throws"])):
        by_seed.setdefault(int(r["seed"]), []).append(r)
    done = {s: rs for s, rs in by_seed.items() if rs[-1]["throws"] >= budget}
    return budget, by_seed, done


def median_seed(seeds: Sequence[int], final_errors_cm: Sequence[float]) -> int:
    """The seed whose final error is the median (the lower middle one of an even count;
    ties by seed)."""
    order = sorted(zip(final_errors_cm, seeds, strict=True))
    return int(order[(len(order) - 1) // 2][1])


@dataclass
class MethodSummary:
    """What the report says of one method (errors in cm, rates in [0, 1], throws)."""

    method: str
    budget: int
    seeds: list[int]
    incomplete: list[int]
    final_mean_cm: np.ndarray
    final_success: np.ndarray
    error_iqm: tuple[float, float, float]
    success_iqm: tuple[float, float, float]
    reach: dict[float, tuple[float, float, float, int]]
    curve_throws: np.ndarray
    curve_error: np.ndarray
    curve_success: np.ndarray
    profile: tuple[np.ndarray, np.ndarray]
    selected_seed: int


def _triple(scores: np.ndarray, seed: int, reps: int) -> tuple[float, float, float]:
    """(IQM, CI low, CI high) of per-seed ``scores``."""
    point, ci = interval(scores.reshape(-1, 1), reps=reps, seed=seed)
    low, high = np.ravel(ci)
    return float(point), float(low), float(high)


def _iqm_per_frame(scores: np.ndarray) -> np.ndarray:
    """The IQM of runs x tasks ``scores`` at each frame (last axis)."""
    from rliable import metrics

    return np.array([metrics.aggregate_iqm(scores[..., f]) for f in range(scores.shape[-1])])


def _curves(
    by_seed: Mapping[int, list[Mapping[str, Any]]], seed: int, reps: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(throws every seed evaluated at, IQM and CI of the mean error (3 x n), of the
    success rate (3 x n))."""
    common = sorted(
        set.intersection(*({int(r["throws"]) for r in rows} for rows in by_seed.values()))
    )
    out = []
    for key in ("mean_error_cm", "success_rate"):
        table = np.array(
            [
                [next(r[key] for r in rows if r["throws"] == t) for t in common]
                for rows in by_seed.values()
            ]
        )
        point, ci = interval(table[:, None, :], _iqm_per_frame, reps, seed)
        out.append(np.vstack([point, ci]))
    return np.asarray(common), out[0], out[1]


def summarize(
    rows: Sequence[Mapping[str, Any]], seed: int = 0, reps: int = 5000
) -> list[MethodSummary]:
    """Per method (in order of first appearance in the tidy ``rows``), its summary;
    bootstraps seeded ``seed`` with ``reps`` resamples.

    Methods none of whose trials reached the budget are left out
    (:func:`unfinished_methods`).

    Raises:
        ValueError: if a method has trials with different budgets.
    """
    from rliable import library

    methods = list(dict.fromkeys(r["method"] for r in rows))
    summaries = []
    for method in methods:
        budget, by_seed, done = finished_trials(rows, method)
        if not done:  # listed by unfinished_methods
            continue
        seeds = sorted(done)
        final_err = np.array([done[s][-1]["mean_error_cm"] for s in seeds])
        final_success = np.array([done[s][-1]["success_rate"] for s in seeds])
        reach = {}
        for target in REACH_CM:
            t = np.array(
                [
                    throws_to_reach(
                        np.array([r["throws"] for r in done[s]]),
                        np.array([r["mean_error_cm"] for r in done[s]]),
                        target,
                    )
                    for s in seeds
                ]
            )
            # a seed that never got there counts as a number beyond any budget (infinity
            # would turn percentile interpolation into NaN); ends beyond the budget: never
            triple = _triple(np.where(np.isfinite(t), t, _NEVER), seed, reps)
            never = tuple(v if v <= budget else float("inf") for v in triple)
            reach[target] = (*never, int(np.isfinite(t).sum()))
        with _global_seed(seed):
            profile, profile_ci = library.create_performance_profile(
                {"m": final_err.reshape(-1, 1)},
                TAUS_CM,
                custom_profile_func=lambda s, taus: np.array([np.mean(s <= t) for t in taus]),
                reps=reps // 5,
                confidence_interval_size=CONFIDENCE,
            )
        throws, curve_error, curve_success = _curves(done, seed, reps // 5)
        summaries.append(
            MethodSummary(
                method=method,
                budget=budget,
                seeds=seeds,
                incomplete=sorted(set(by_seed) - set(done)),
                final_mean_cm=final_err,
                final_success=final_success,
                error_iqm=_triple(final_err, seed, reps),
                success_iqm=_triple(final_success, seed, reps),
                reach=reach,
                curve_throws=throws,
                curve_error=curve_error,
                curve_success=curve_success,
                profile=(np.asarray(profile["m"]), np.asarray(profile_ci["m"])),
                selected_seed=median_seed(seeds, final_err),
            )
        )
    return summaries


def unfinished_methods(rows: Sequence[Mapping[str, Any]]) -> dict[str, tuple[int, int, int]]:
    """Methods of the tidy ``rows`` none of whose trials reached the budget yet: method ->
    (trials with rows, the most throws any of them evaluated at, budget)."""
    out = {}
    for method in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == method]
        budget = max(int(r["budget"]) for r in mine)
        if all(r["throws"] < int(r["budget"]) for r in mine):
            seeds = {r["seed"] for r in mine}
            out[method] = (len(seeds), max(int(r["throws"]) for r in mine), budget)
    return out


# ----------------------------------------------------------------------- outputs
def _ci_text(triple: tuple[float, ...], fmt: str, scale: float = 1.0) -> str:
    point, low, high = (scale * v for v in triple[:3])
    return f"{point:{fmt}} [{low:{fmt}}, {high:{fmt}}]"


def _reach_text(entry: tuple[float, float, float, int], n: int) -> str:
    point, low, high, reached = entry
    if not np.isfinite(point):
        return f"not reached ({reached}/{n} seeds)"
    high_text = f"{high:,.0f}" if np.isfinite(high) else "not reached"
    return f"{point:,.0f} [{low:,.0f}, {high_text}] ({reached}/{n})"


def _csv(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """CSV of list ``rows`` under ``header`` (``\\n`` line ends)."""
    return csv_text((dict(zip(header, r, strict=True)) for r in rows), header, lineterminator="\n")


def report_markdown(summaries: Sequence[MethodSummary], descriptions: Mapping[str, str]) -> str:
    """The report's tables as markdown: the final IQMs with CIs, throws to reach each of
    :data:`REACH_CM`, and the selected (median) seed of each method."""
    header = ["method", "budget (throws)", "seeds", "IQM mean error (cm) [95% CI]"]
    header += ["IQM success [95% CI]", "median seed (selected)", "per-seed final mean error (cm)"]
    rows = [
        [
            f"{s.method}: {descriptions.get(s.method, '')}",
            f"{s.budget:,}",
            f"{len(s.seeds)}" + (f" (+{len(s.incomplete)} unfinished)" if s.incomplete else ""),
            _ci_text(s.error_iqm, ".3f"),
            _ci_text(s.success_iqm, ".1f", 100) + " %",
            str(s.selected_seed),
            ", ".join(f"{e:.3f}" for e in s.final_mean_cm),
        ]
        for s in summaries
    ]
    final = markdown(header, rows, "lrrllrl")
    header = ["method", *(f"throws to <= {t:g} cm: IQM [95% CI] (seeds)" for t in REACH_CM)]
    rows = [
        [s.method, *(_reach_text(s.reach[t], len(s.seeds)) for t in REACH_CM)] for s in summaries
    ]
    reach = markdown(header, rows, "l" + "r" * len(REACH_CM))
    return f"{final}\n{reach}"


def _figures(summaries: Sequence[MethodSummary], out: Path) -> list[Path]:
    """``curves.png`` (IQM with CI bands against env throws, log axes) and
    ``profiles.png`` (performance profiles of the final mean error), drawn by
    ``rliable.plot_utils``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rliable import plot_utils

    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colors = {s.method: cycle[i % len(cycle)] for i, s in enumerate(summaries)}
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, label, key in zip(
        axes, ("IQM mean error (cm)", "IQM success rate (%)"), ("error", "success"), strict=True
    ):
        for s in summaries:
            curve = s.curve_error if key == "error" else s.curve_success * 100
            on = s.curve_throws > 0  # the log axis has no 0 (curves.csv has the start)
            name = f"{s.method} ({len(s.seeds)} seeds)"
            plot_utils.plot_sample_efficiency_curve(
                s.curve_throws[on],
                {name: curve[0, on]},
                {name: curve[1:, on]},
                colors={name: colors[s.method]},
                ax=ax,
                xlabel="env throws (learning throws; RL: training throws)",
                ylabel=label,
                labelsize="medium",
                ticklabelsize="small",
                marker="",
                linewidth=1.5,
            )
        ax.set_xscale("log")
    axes[0].set_yscale("log")
    axes[0].legend(fontsize=8)
    fig.suptitle("Learning curves: IQM over seeds, 95% stratified-bootstrap CI bands")
    fig.tight_layout()
    paths = [save_figure(fig, out / "curves.png", dpi=110)]
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 4.2))
    plot_utils.plot_performance_profiles(
        {s.method: s.profile[0] for s in summaries},
        TAUS_CM,
        {s.method: s.profile[1] for s in summaries},
        ax=ax,
        colors=colors,
        alpha=0.25,
        xlabel="tau: final mean error (cm)",
        ylabel="fraction of seeds with error <= tau",
        labelsize="medium",
        ticklabelsize="small",
        legend=True,
        legendsize=8,
    )
    ax.set_xscale("log")
    ax.set_title("Performance profiles (95% CI bands)")
    fig.tight_layout()
    paths.append(save_figure(fig, out / "profiles.png", dpi=110))
    plt.close(fig)
    return paths


def write_report(
    rows: Sequence[Mapping[str, Any]],
    out: str | Path,
    descriptions: Mapping[str, str] | None = None,
    header: str = "",
    seed: int = 0,
    figures: bool = True,
    reps: int = 5000,
) -> list[Path]:
    """Write the report of the tidy ``rows`` into ``out``: ``report.md`` (``header``, then
    :func:`report_markdown`), ``final.csv`` (per method and seed: final mean error,
    success), ``reach.csv``, ``curves.csv`` and, with ``figures``, ``curves.png`` and
    ``profiles.png``; bootstraps of ``reps`` resamples seeded ``seed``. Return the paths
    written."""
    out = Path(out)
    summaries = summarize(rows, seed=seed, reps=reps)
    text = report_markdown(summaries, descriptions or {})
    waiting = unfinished_methods(rows)
    if waiting:
        text += (
            "\nNot finished yet (no trial at its budget): "
            + "; ".join(
                f"{m}: {n} trial(s), furthest at {t:,} of {b:,} throws"
                for m, (n, t, b) in waiting.items()
            )
            + ".\n"
        )
    paths = [write_text(out / "report.md", f"{header}{text}")]
    final = [
        [s.method, seed_, f"{e:.6g}", f"{p:.6g}", int(seed_ == s.selected_seed)]
        for s in summaries
        for seed_, e, p in zip(s.seeds, s.final_mean_cm, s.final_success, strict=True)
    ]
    paths.append(
        write_text(
            out / "final.csv",
            _csv(
                ["method", "seed", "final_mean_error_cm", "final_success_rate", "selected"], final
            ),
        )
    )
    reach = [
        [s.method, t, *(f"{v:.6g}" for v in s.reach[t][:3]), s.reach[t][3], len(s.seeds)]
        for s in summaries
        for t in REACH_CM
    ]
    head = ["method", "target_cm", "iqm_throws", "ci_low", "ci_high", "seeds_reached", "seeds"]
    paths.append(write_text(out / "reach.csv", _csv(head, reach)))
    curves = [
        [s.method, int(t), *(f"{v:.6g}" for v in (*s.curve_error[:, i], *s.curve_success[:, i]))]
        for s in summaries
        for i, t in enumerate(s.curve_throws)
    ]
    head = ["method", "throws", "iqm_mean_error_cm", "ci_low", "ci_high"]
    head += ["iqm_success_rate", "success_ci_low", "success_ci_high"]
    paths.append(write_text(out / "curves.csv", _csv(head, curves)))
    if figures:
        paths += _figures(summaries, out)
    return paths
