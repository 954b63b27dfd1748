"""Shipping a study's agent by its stated rule: the median seed, the weights its final
evaluation measured.

The luckiest checkpoint of one seed flatters a method; the study instead ships, for an RL
method, the seed whose final mean error is the median of the trials that reached the
budget (:func:`baselines.study.report.median_seed`; the lower middle one of an even
count), and of that seed exactly the weights its final row measured: those saved at the
budget's evaluation. A run ends at whole rollouts, past its budget, and one update can
move the mean error a lot (how much: ``docs/design_notes.md``, "Shipping by rule"); runs
now evaluate the model they end with (their last row), but runs made before did not
(their last row is at the budget, one update earlier). So the weights kept by the run
(``final_model.pt``, ``best_model.pt``) are searched for the ones saved at the final row's
throw count, and shipping refuses when neither is. The agent's record says all this in
``selected_by``.
"""

from __future__ import annotations

from pathlib import Path

from baselines.rl.json_files import read_json
from baselines.study.registry import get_method
from baselines.study.report import finished_trials, median_seed
from baselines.study.tidy import read_tidy, run_folder

__all__ = ["SELECTION_RULE", "ship_selected"]

SELECTION_RULE = (
    "the median seed by final mean error (lower middle of an even count), with the weights "
    "its final evaluation measured"
)
"""The rule, as the agent's record states it."""


def ship_selected(
    out: str | Path, method: str, name: str, dest_dir: str | Path | None = None
) -> Path:
    """Export the selected trial of ``method`` in the study folder ``out`` as the agent
    ``name`` (``<name>.pt``, ``.json``, ``_curve.csv`` in ``dest_dir``, default the
    package's agents folder); return the weights' path.

    Raises:
        ValueError: if ``method`` is not an RL method (nothing to ship), or no trial of it
            reached its budget.
        FileNotFoundError: if the selected trial's weights at the budget are not kept.
    """
    from baselines.rl.agent_save import export_agent

    if get_method(method).algo is None:
        raise ValueError(f"{method!r} learns no network: there is no agent to ship")
    out = Path(out)
    rows = read_tidy(out / "study.csv")
    budget, _, done = finished_trials(rows, method)
    if not done:
        raise ValueError(f"no trial of {method!r} reached its budget ({budget} throws) yet")
    finals = {s: float(rs[-1]["mean_error_cm"]) for s, rs in sorted(done.items())}
    seed = median_seed(list(finals), list(finals.values()))
    folder = run_folder(out / "runs", method, seed)
    evaluated_at = int(done[seed][-1]["throws"])
    model = _weights_at(folder, evaluated_at)
    parts = read_json(out / "study.json")["parts"]
    selected_by = {
        "rule": SELECTION_RULE,
        "study": str(out),
        "method": method,
        "budget_throws": budget,
        "seed": seed,
        "evaluated_at_throws": evaluated_at,
        "final_mean_error_cm": {str(s): e for s, e in finals.items()},
        "commands": [part["command"] for part in parts if part.get("command")],
    }
    return export_agent(folder, dest_dir, name=name, model=model, selected_by=selected_by)


def _weights_at(folder: Path, throws: int) -> str:
    """The name of the weights in the run ``folder`` saved after ``throws`` env throws.

    Raises:
        FileNotFoundError: if the run or such weights are missing.
    """
    try:
        weights = read_json(folder / "train_meta.json")["weights"]
    except (OSError, ValueError, KeyError):
        raise FileNotFoundError(f"{folder} holds no finished run: rerun the study") from None
    for name in ("final_model", "best_model"):
        entry = weights.get(f"{name}.pt")
        if entry and int(entry["timesteps"]) == throws and (folder / f"{name}.pt").exists():
            return name
    kept = {k: v["timesteps"] for k, v in weights.items()}
    raise FileNotFoundError(
        f"{folder}: the weights its final evaluation measured ({throws} throws) were not "
        f"kept (kept: {kept}); ship another way or rerun with an evaluation at the run's end"
    )
