"""The study's method registry: name -> :class:`Method` (what one trial runs, and its curve).

A trial is one (method, seed, budget): :attr:`Method.run` trains or learns in the trial's
run folder until ``budget`` env throws are done, calling ``report`` with one row after
each evaluation, and continues the folder's run when it already holds one (each method's
own resumable run: :func:`baselines.rl.train.train` with ``resume=True`` from its
hash-verified checkpoints, or :func:`~baselines.experiments.learning_run.run_learning`
from its last round). :attr:`Method.curve` reads the evaluations back from the folder, so
the study's tidy CSV does not depend on what reached Ray Tune before an interruption.

A row is ``{"throws", "mean_error_cm", "median_error_cm", "success_rate"}``: env throws
done (learning throws for learning from throws; training throws for RL) and the errors
(cm) and success rate on the method's evaluation baskets (:attr:`Method.evaluation`).

Adding a method is one entry in :data:`METHODS`: an RL method is :func:`rl_method` with
the :func:`~baselines.rl.train.train` keyword arguments that make it (``sac_her``:
``env_id=GOAL_ENV_ID``; ``residual``: ``hyperparams=<ppo_residual.yml>``), learning from
throws is :func:`learning_method`; anything else is a :class:`Method` whose ``run``
continues its own run folder and whose ``curve`` reads the rows back from it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from baselines.rl.curves import read_evaluations
from baselines.rl.defaults import GOAL_ENV_ID
from baselines.rl.json_files import read_json

__all__ = [
    "METHODS",
    "ROW_FIELDS",
    "Method",
    "Reporter",
    "get_method",
    "learning_method",
    "rl_method",
]

ROW_FIELDS = ("throws", "mean_error_cm", "median_error_cm", "success_rate")
"""The fields of a curve row."""

Reporter = Callable[[dict[str, float]], None]
"""Called with each new curve row of a running trial (the study reports it to Ray Tune)."""


@dataclass(frozen=True)
class Method:
    """One method of the study.

    Attributes:
        name: its key in :data:`METHODS`.
        description: one line for the report.
        budget: default env throws per seed.
        run: ``run(folder, seed, budget, options, report)`` runs (or continues) one trial;
            ``options`` are the method's keyword arguments for this study (e.g. ``eval_freq``
            for RL, ``n_held_out`` for learning from throws).
        curve: ``curve(folder)`` -> the trial's rows so far, fewest throws first.
        evaluation: the baskets the rows are measured on.
        algo: the SB3 algorithm of an RL method (its hyperparameter file), else None.
    """

    name: str
    description: str
    budget: int
    run: Callable[[Path, int, int, Mapping[str, Any], Reporter], None]
    curve: Callable[[Path], list[dict[str, float]]]
    evaluation: str
    algo: str | None = None


# ------------------------------------------------------------------------- RL
def _rl_complete(folder: Path, budget: int) -> bool:
    """Whether the training run in ``folder`` finished with ``budget`` requested throws."""
    try:
        record = read_json(folder / "train_meta.json")
    except (OSError, ValueError):
        return False
    segments = record.get("segments") or [{}]
    return bool(segments[-1].get("complete")) and record.get("requested_timesteps") == budget


def _rl_curve(folder: Path) -> list[dict[str, float]]:
    """The rows of ``folder/evaluations.npz`` (rewards = -error in m)."""
    path = folder / "evaluations.npz"
    if not path.exists():
        return []
    data = read_evaluations(path)
    throws, errors_m = data["timesteps"], -data["results"]
    successes = data["successes"] if "successes" in data else np.zeros_like(errors_m)
    return [
        {
            "throws": int(t),
            "mean_error_cm": float(100 * e.mean()),
            "median_error_cm": float(100 * np.median(e)),
            "success_rate": float(np.mean(s)),
        }
        for t, e, s in zip(throws, errors_m, successes, strict=True)
    ]


def rl_method(
    name: str,
    algo: str,
    budget: int,
    description: str,
    interior_knots: int = 16,
    **train_kwargs: Any,
) -> Method:
    """The Stable-Baselines3 method ``name``: :func:`baselines.rl.train.train` of ``algo`` on the
    action of ``interior_knots`` interior knots (:func:`baselines.rl.config.coarse_knots`;
    0: the env's own knots), with ``train_kwargs`` (the study's options are added to them:
    ``eval_freq``, ``n_eval_baskets``, ``hyperparams``, ``overrides``, ...). Torch and the
    vector env run on one thread each: a trial takes one core."""

    def run(
        folder: Path, seed: int, budget: int, options: Mapping[str, Any], report: Reporter
    ) -> None:
        if _rl_complete(folder, budget):
            return
        from baselines.rl.train import TrainConfig, coarse_knots, train

        kwargs: dict[str, Any] = {"env_threads": 1, "torch_threads": 1, **train_kwargs}
        kwargs.update(options)
        eval_freq = int(kwargs.get("eval_freq", 10_000))
        if budget % eval_freq:
            raise ValueError(
                f"{name}: the budget ({budget} throws) must be a multiple of eval_freq "
                f"({eval_freq}), so that the final row is an evaluation at the budget"
            )
        knots = coarse_knots(interior_knots) if interior_knots else None
        train(
            TrainConfig(
                algo,
                budget,
                seed,
                folder,
                resume=True,
                knots=knots,
                progress_bar=False,
                command=f"baselines.study trial {algo} seed {seed} budget {budget}",
                **kwargs,
            ),
            on_evaluation=report,
        )

    knots_text = f"{interior_knots} interior knots" if interior_knots else "the env's knots"
    return Method(
        name=name,
        description=f"{description} ({knots_text})",
        budget=int(budget),
        run=run,
        curve=_rl_curve,
        evaluation="the training run's fixed evaluation baskets (baselines.rl.config."
        "eval_baskets: 200, seed 12345, the same for every seed)",
        algo=algo,
    )


# --------------------------------------------------------- learning from throws
def _learning_curve(folder: Path) -> list[dict[str, float]]:
    """The rows of the learning run's ``state.json`` (its committed rounds)."""
    try:
        state = read_json(folder / "state.json")
    except (OSError, ValueError):
        return []
    return [_learning_row(row) for row in state["curve"]]


def learning_method(name: str, start_grid: float, budget: int, description: str) -> Method:
    """The method ``name``: learning from throws
    (:func:`~baselines.experiments.learning_run.run_learning`) from the designed examples
    of ``start_grid`` (m) at random baskets. Options: the fields of
    :class:`~baselines.experiments.learning.LearningSettings` (``n_held_out``,
    ``round_size``, ``active``, ...) and ``workers`` (physics threads, default 1)."""

    def run(
        folder: Path, seed: int, budget: int, options: Mapping[str, Any], report: Reporter
    ) -> None:
        from baselines.experiments.learning import LearningSettings, physics_executor
        from baselines.experiments.learning_run import run_learning

        options = dict(options)
        execute = physics_executor(int(options.pop("workers", 1)))
        settings = LearningSettings(start_grid=start_grid, seed=seed, **options)
        seen = {row["throws"] for row in _learning_curve(folder)}

        def forward(row: dict[str, Any]) -> None:
            if row["throws"] not in seen:
                report(_learning_row(row))

        run_learning(folder, settings, budget, execute, progress=forward)

    return Method(
        name=name,
        description=description,
        budget=int(budget),
        run=run,
        curve=_learning_curve,
        evaluation="the run's n_held_out held-out baskets (default 500, "
        "PAPER_AREA.sample(default_rng(seed), n_held_out): one set per seed)",
    )


def _learning_row(row: Mapping[str, Any]) -> dict[str, float]:
    """A learning run's curve row as a study row."""
    return {
        "throws": int(row["throws"]),
        "mean_error_cm": float(row["mean_cm"]),
        "median_error_cm": float(row["median_cm"]),
        "success_rate": float(row["success_rate"]),
    }


METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        rl_method("ppo", "ppo", 300_000, "PPO, packaged hyperparameters, LibraryBox"),
        rl_method(
            "ppo338",
            "ppo",
            300_000,
            "PPO, packaged hyperparameters, LibraryBox",
            interior_knots=0,
        ),
        rl_method("sac_her", "sac", 50_000, "SAC + HER on BasketThrowGoal-v0", env_id=GOAL_ENV_ID),
        rl_method("td3_her", "td3", 50_000, "TD3 + HER on BasketThrowGoal-v0", env_id=GOAL_ENV_ID),
        rl_method(
            "residual",
            "ppo",
            100_000,
            "residual PPO on the paper's LWR (ppo_residual.yml)",
            interior_knots=0,
            hyperparams=str(Path(__file__).parents[1] / "hyperparams" / "ppo_residual.yml"),
        ),
        learning_method("learn15", 1.0, 500, "learning from throws, from 15 examples"),
        learning_method("learn45", 0.5, 1000, "learning from throws, from 45 examples"),
    )
}
"""The study's methods by name (default budgets in env throws per seed: those of the
shipped agents)."""


def get_method(name: str) -> Method:
    """The method ``name`` of :data:`METHODS`.

    Raises:
        ValueError: if there is none; the message lists them.
    """
    if name not in METHODS:
        raise ValueError(f"unknown method {name!r}; the study's methods are {sorted(METHODS)}")
    return METHODS[name]
