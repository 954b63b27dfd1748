"""Hyperparameter search on the study's engine: Optuna's sampler through Ray Tune.

:func:`tune_hyperparams` runs ``n_trials`` trials of one RL method, each with a set of
hyperparameters from :data:`SEARCH_SPACES` written into a copy of the method's packaged
YAML file (RL Zoo format) and trained at the method's budget, every trial with the same
seed (so the trials differ by their hyperparameters only); Tune's ``OptunaSearch`` picks
each next set from the final mean errors so far (minimized). The best trial's YAML file
is written as ``baselines/hyperparams/<algo>_tuned.yml`` with a header saying how it was
found; :func:`baselines.rl.hyperparams.load_hyperparams` reads it
(``train_rl.py --hyperparams``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from baselines.outputs import output_lock, write_json, write_text
from baselines.rl.json_files import read_json
from baselines.study.registry import get_method
from baselines.study.tune_state import is_verified, restore_tuner, state_hashes

__all__ = ["SEARCH_SPACES", "search_trial", "tune_hyperparams", "tuned_entry", "tuned_yaml"]

SEARCH_SPACES: dict[str, dict[str, tuple[str, float, float]]] = {
    "ppo": {"learning_rate": ("log", 5e-5, 2e-3), "log_std_init": ("uniform", -3.0, -0.5)},
}
"""Per method: hyperparameter -> (``"log"`` or ``"uniform"``, low, high). Keys of
``policy_kwargs`` (``log_std_init``) go into the YAML file's ``policy_kwargs`` string."""

_POLICY_KWARGS = ("log_std_init",)
SEARCH_EXPERIMENT = "search"
"""Name of the search's Tune experiment under ``out/tune``."""
SEARCH_RECORD = "search.json"
"""The search's record in ``out``: the SHA-256 of its Tune state (``tune_state``), written
when the search stops; a resume restores only that state."""


def tuned_entry(entry: Mapping[str, Any], params: Mapping[str, float]) -> dict[str, Any]:
    """The YAML entry ``entry`` (:func:`~baselines.rl.hyperparams.load_hyperparams`) with
    ``params`` set: ``policy_kwargs`` keys inside its ``policy_kwargs`` string."""
    from baselines.rl.hyperparams import format_policy_kwargs, parse_policy_kwargs

    out = dict(entry)
    policy_kwargs = parse_policy_kwargs(out.get("policy_kwargs", "dict()"))
    for key, value in params.items():
        if key in _POLICY_KWARGS:
            policy_kwargs[key] = float(value)
        else:
            out[key] = float(value)
    out["policy_kwargs"] = format_policy_kwargs(policy_kwargs)
    return out


def tuned_yaml(entry: Mapping[str, Any], comment: str = "") -> str:
    """The RL Zoo YAML text of the ``BasketThrow-v0`` entry ``entry``, after ``comment``
    (each line prefixed ``# ``)."""
    import yaml

    from baselines.rl.hyperparams import ENV_ID

    head = "".join(f"# {line}\n" for line in comment.splitlines())
    return head + yaml.safe_dump({ENV_ID: dict(entry)}, sort_keys=False, width=1000)


def search_trial(config: Mapping[str, Any]) -> None:
    """Ray Tune's trainable of a search: write the trial's YAML file into its run folder
    (``config["runs"]/<trial id>``) and run the method with it, reporting to Tune."""
    from ray import tune

    from baselines.rl.hyperparams import load_hyperparams

    method = get_method(config["method"])
    folder = Path(config["runs"]) / tune.get_context().get_trial_id()
    folder.mkdir(parents=True, exist_ok=True)
    entry = tuned_entry(load_hyperparams(config["algo"]), config["params"])
    path = write_text(folder / "hyperparams.yml", tuned_yaml(entry))
    options = {**config["options"], "hyperparams": str(path)}
    method.run(folder / "run", int(config["seed"]), int(config["budget"]), options, tune.report)


def _space(method: str) -> dict[str, Any]:
    """Tune's search space of ``method`` (:data:`SEARCH_SPACES`)."""
    from ray import tune

    if method not in SEARCH_SPACES:
        raise ValueError(
            f"no search space for {method!r}; spaces exist for {sorted(SEARCH_SPACES)}"
        )
    kinds = {"log": tune.loguniform, "uniform": tune.uniform}
    return {k: kinds[kind](low, high) for k, (kind, low, high) in SEARCH_SPACES[method].items()}


def _new_tuner(
    trainable: Any, param_space: Mapping[str, Any], n_trials: int, seed: int, out: Path
) -> Any:
    """A new search's ``Tuner`` in ``out/tune``: ``n_trials`` samples of ``param_space``
    drawn by Optuna's sampler (seeded with ``seed``), minimizing the final mean error."""
    from ray import tune
    from ray.tune.search.optuna import OptunaSearch

    return tune.Tuner(
        trainable,
        param_space=dict(param_space),
        tune_config=tune.TuneConfig(
            search_alg=OptunaSearch(seed=seed),
            metric="mean_error_cm",
            mode="min",
            num_samples=n_trials,
        ),
        run_config=tune.RunConfig(
            name=SEARCH_EXPERIMENT, storage_path=str(out / "tune"), verbose=1
        ),
    )


def _require_verified(experiment: Path, record_path: Path) -> None:
    """Refuse to restore the search's Tune state in ``experiment`` unless its hashes are
    the ones its record at ``record_path`` holds (Tune's state is Ray's pickle).

    Raises:
        StudyError: naming the folder and the way out.
    """
    from baselines.study.run import StudyError

    try:
        recorded = read_json(record_path)["tune_state"]
    except (OSError, ValueError, KeyError, TypeError):
        recorded = None
    if not is_verified(experiment, recorded):
        raise StudyError(
            f"{experiment}: Tune's state is not the one this search recorded (the SHA-256 in "
            f"{record_path.name}: missing, changed, or written after the record of a killed "
            f"search); resuming would unpickle it. Remove {experiment} to start the search "
            f"over (the trials' run folders stay in {experiment.parent.parent / 'runs'})"
        )


def tune_hyperparams(
    method: str,
    out: str | Path,
    *,
    n_trials: int,
    budget: int,
    seed: int = 0,
    options: Mapping[str, Any] | None = None,
    address: str | None = None,
    cpus_per_trial: float = 1,
    num_cpus: int | None = None,
    tuned_out: str | Path | None = None,
    command: str | None = None,
    resume: bool = False,
) -> Path:
    """Search ``method``'s hyperparameters (``n_trials`` trials at ``budget`` env throws,
    seed ``seed``, the method's ``options``) with Optuna through Ray Tune in ``out``;
    write the best trial's YAML file to ``tuned_out`` (default
    ``baselines/hyperparams/<algo>_tuned.yml``) and return its path.

    ``resume``: continue the interrupted search in ``out`` (Tune's experiment state,
    Optuna's sampler included): finished trials stay finished, the unfinished ones continue
    from their run folders' last checkpoint, and the search draws only the trials still
    missing. Without a search there, a new one starts. Tune's state is restored only if
    its hashes match the ones :data:`SEARCH_RECORD` holds (written when the search stops).

    Raises:
        ValueError: for a method without a search space or ``n_trials < 1``.
        StudyError: (a ValueError) on ``resume``, for Tune state that is not the one the
            search recorded.
        RuntimeError: if no trial reported a result.
    """
    from ray import tune

    from baselines.rl.hyperparams import hyperparams_path
    from baselines.study.run import start_ray

    space = _space(method)
    if n_trials < 1:
        raise ValueError(f"n_trials must be at least 1, got {n_trials}")
    algo = get_method(method).algo
    if algo is None:
        raise ValueError(f"{method!r} is not an RL method: it has no hyperparameter file")
    out = Path(out).resolve()
    with output_lock(out):
        experiment = out / "tune" / SEARCH_EXPERIMENT
        restore = resume and tune.Tuner.can_restore(str(experiment))
        if restore:
            _require_verified(experiment, out / SEARCH_RECORD)
        own_ray = start_ray(address, num_cpus)
        try:
            trainable = tune.with_resources(search_trial, {"cpu": cpus_per_trial})
            if restore:
                tuner = restore_tuner(experiment, trainable)
            else:
                param_space = {
                    "params": space,
                    "method": method,
                    "algo": algo,
                    "budget": int(budget),
                    "seed": int(seed),
                    "options": dict(options or {}),
                    "runs": str(out / "runs"),
                }
                tuner = _new_tuner(trainable, param_space, n_trials, seed, out)
            try:
                results = tuner.fit()
            finally:
                write_json(out / SEARCH_RECORD, {"tune_state": state_hashes(experiment)})
        finally:
            if own_ray:
                import ray

                ray.shutdown()
    scored = [
        r for r in results if r.metrics and math.isfinite(r.metrics.get("mean_error_cm", math.nan))
    ]
    if not scored:
        raise RuntimeError(f"no trial of the search in {out} reported a result")
    best = min(scored, key=lambda r: r.metrics["mean_error_cm"])
    params = best.config["params"]
    comment = (
        f"{algo.upper()} on BasketThrow-v0, tuned: the best of {len(scored)} trials "
        f"(Optuna's TPE sampler through Ray Tune, seed {seed}) at {budget} env throws each,\n"
        f"final mean error {best.metrics['mean_error_cm']:.3f} cm on the evaluation baskets;\n"
        f"searched {dict(SEARCH_SPACES[method])}, found "
        f"{ {k: float(v) for k, v in params.items()} }; the trials' other options: "
        f"{dict(options or {})}.\n"
        f"Made by: {command or 'baselines.study.search.tune_hyperparams'}"
    )
    path = Path(tuned_out) if tuned_out else hyperparams_path(algo).with_name(f"{algo}_tuned.yml")
    from baselines.rl.hyperparams import load_hyperparams

    write_text(path, tuned_yaml(tuned_entry(load_hyperparams(algo), params), comment))
    return path
