"""Shipping a study's agent by its stated rule: the median seed's final model.

The luckiest checkpoint of one seed flatters a method (a PPO run's best evaluation can
sit several cm below where it ends); the study instead ships, for an RL method, the final
model of the seed whose final mean error is the median of the trials that reached the
budget (:func:`baselines.study.report.selected_seed`; the lower middle one of an even
count). The agent's record says so in ``selected_by``.
"""

from __future__ import annotations

import json
from pathlib import Path

from baselines.study.methods import get_method
from baselines.study.report import selected_seed
from baselines.study.tidy import read_tidy, run_folder

__all__ = ["SELECTION_RULE", "ship_selected"]

SELECTION_RULE = (
    "the final model of the median seed by final mean error (lower middle of an even count)"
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
        FileNotFoundError: if the selected trial's ``final_model.pt`` is missing.
    """
    from baselines.rl.agent import export_agent

    if get_method(method).algo is None:
        raise ValueError(f"{method!r} learns no network: there is no agent to ship")
    out = Path(out)
    rows = read_tidy(out / "study.csv")
    seed, finals = selected_seed(rows, method)
    folder = run_folder(out / "runs", method, seed)
    if not (folder / "final_model.pt").exists():
        raise FileNotFoundError(f"{folder / 'final_model.pt'} is missing: rerun the study")
    budget = next(int(r["budget"]) for r in rows if r["method"] == method)
    parts = json.loads((out / "study.json").read_text())["parts"]
    selected_by = {
        "rule": SELECTION_RULE,
        "study": str(out),
        "method": method,
        "budget_throws": budget,
        "seed": seed,
        "final_mean_error_cm": {str(s): e for s, e in finals.items()},
        "commands": [part["command"] for part in parts if part.get("command")],
    }
    return export_agent(folder, dest_dir, name=name, model="final_model", selected_by=selected_by)
