"""A resumable learning-from-throws run: its folder, its rounds and its learning curve.

The folder of a run holds (every file written atomically, :mod:`baselines.outputs`):

- ``settings.json``: the run's :class:`~.learning.LearningSettings` and the synthesizer's
  settings (:func:`~.learning.synthesizer_settings`, the env's knots included);
- ``start_library.npz``: the designed start examples (:class:`MovementLibrary`);
- ``throws.npz``: every learning throw executed so far (:class:`~.learning.ThrowLog`);
- ``examples.npz``: the relabeled examples (:class:`synthesis.examples.SplineExamples`);
- ``state.json``: how many throws and rounds are done and the learning curve. It is
  written last in every round, so it is the run's commit: a run killed part-way resumes
  from the last ``state.json`` and ignores any throws written after it;
- ``curve.csv``: the curve, rewritten every round; ``learning_curve.png``: its figure,
  drawn when the run reaches its throws (a figure per round cost more than a small round).

:func:`load_learned` refits the grown synthesizer from the folder (no pickle anywhere);
:func:`grow` also returns the one the run grew.
"""

from __future__ import annotations

import functools
import io
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from baselines.experiments import learning as lr
from baselines.experiments.aim_model import AimedSynthesizer
from baselines.experiments.formats import csv_text, markdown
from baselines.experiments.learning_active import active_baskets
from baselines.outputs import (
    output_lock,
    remove_temporaries,
    write_bytes,
    write_json,
    write_text,
)
from synthesis.examples import SplineExamples
from synthesis.library import MovementLibrary
from synthesis.lwr import LWRSynthesizer
from throw_env.task import PAPER_AREA

__all__ = [
    "CURVE_FIELDS",
    "LearningRunError",
    "curve_csv",
    "grow",
    "load_learned",
    "pending_throws",
    "run_learning",
    "runs_markdown",
]

Learned = LWRSynthesizer | AimedSynthesizer
"""A learning run's synthesizer: extended by relabeled throws, or aimed by an aim model."""

CURVE_FIELDS = (
    "round",
    "throws",
    "examples",
    "mean_cm",
    "median_cm",
    "max_cm",
    "success_rate",
    "extend_s",
    "round_s",
)
"""Columns of ``curve.csv``: errors on the held-out baskets in cm, times in s."""


class LearningRunError(ValueError):
    """The output folder holds a run with other settings, or a damaged one."""


def curve_csv(rows: list[dict[str, Any]]) -> str:
    """The learning curve as CSV text (:data:`CURVE_FIELDS`)."""
    return csv_text(rows, CURVE_FIELDS, extrasaction="ignore")


def _save_log(path: Path, log: lr.ThrowLog) -> None:
    buffer = io.BytesIO()
    np.savez(buffer, allow_pickle=False, **log.arrays())
    write_bytes(path, buffer.getvalue())


def _load_log(path: Path, n: int) -> lr.ThrowLog:
    try:
        with np.load(path, allow_pickle=False) as data:
            log = lr.ThrowLog(**{k: data[k] for k in lr.ThrowLog.__dataclass_fields__})
    except (OSError, ValueError, KeyError) as exc:
        raise LearningRunError(f"{path}: not a readable log of throws ({exc})") from None
    if len(log) < n:
        raise LearningRunError(f"{path} holds {len(log)} throws, state.json counts {n}")
    return log.head(n)


RECORD_FILES = ("state.json", "settings.json", "curve.csv", "learning_curve.png")
"""A run's record (small text files and its figure); its data files are the ``.npz``."""


def missing_data(out: str | Path) -> list[str]:
    """The data files that the run recorded in ``out`` needs and ``out`` lacks (none for a
    folder without a run)."""
    out = Path(out)
    if not (out / "state.json").exists():
        return []
    throws = json.loads((out / "state.json").read_text()).get("throws", 0)
    needed = ["start_library.npz"] + (["throws.npz", "examples.npz"] if throws else [])
    return [name for name in needed if not (out / name).exists()]


def pending_throws(out: str | Path, settings: lr.LearningSettings, throws: int) -> int:
    """The throws that :func:`run_learning` ``(out, settings, throws)`` has its executor
    still simulate: the learning throws not made yet, and ``settings.n_held_out`` held-out
    throws for each curve row not written yet (one per round, and the start's); a folder
    without a run, or without its data files, counts from the start."""
    out = Path(out)
    done, rows = 0, 0
    if (out / "state.json").exists() and not missing_data(out):
        state = json.loads((out / "state.json").read_text())
        done, rows = int(state["throws"]), len(state["curve"])
    left = max(0, int(throws) - done)
    rounds = -(-left // settings.round_size)
    return left + (rounds + (0 if rows else 1)) * settings.n_held_out


def load_learned(out: str | Path) -> Learned:
    """The grown synthesizer of the run in ``out``, refitted from its files: the start
    library, the synthesizer's settings and the relabeled examples (``learn_by="relabel"``)
    or the throws that make its aim model (``"aim"``)."""
    out = Path(out)
    record = json.loads((out / "settings.json").read_text())
    settings = lr.LearningSettings.from_dict(record["learning"])
    library = MovementLibrary.load(out / "start_library.npz")
    if settings.learn_by == "relabel":
        examples = SplineExamples.load(out / "examples.npz")
        return lr.fitted_synthesizer(record["synthesizer"], library, examples)
    throws = json.loads((out / "state.json").read_text())["throws"]
    log = _load_log(out / "throws.npz", throws) if throws else _empty_log(settings, record, library)
    return lr.learned_synthesizer(settings, record["synthesizer"], library, log)


def _empty_log(
    settings: lr.LearningSettings, record: dict[str, Any], library: MovementLibrary
) -> lr.ThrowLog:
    """The log of a run before its first throw."""
    n_basis = len(record["synthesizer"]["knots"]) - 6
    return lr.ThrowLog.empty(len(settings.relabel_offsets), n_basis, library.n_dof)


def _next_baskets(
    synthesizer: Learned, log: lr.ThrowLog, settings: lr.LearningSettings, index: int
) -> np.ndarray:
    if not settings.active:
        return lr.round_baskets(settings, index, PAPER_AREA)
    return active_baskets(
        synthesizer.goals,
        log.aimed,
        log.error_m,
        log.kernel_radius_m,
        PAPER_AREA,
        np.random.default_rng([settings.seed, 2, index]),
        settings.round_size,
        settings.n_candidates,
    )


@functools.cache
def _coached_start(grid: float, robot: str, robot_seed: int, seed: int) -> tuple[Any, Any]:
    """The start examples of the paper's ``grid`` (m) coached on instance ``robot_seed`` of
    ``robot`` with the run's ``seed``, and the coaching's report: made once per process (the
    runs of one instance, a relabeling and an aim run, start alike; nothing writes them)."""
    from throw_env.codec import DEFAULT_KNOTS
    from throw_env.demos import make_library
    from throw_env.demos.coaching import coach_library

    return coach_library(
        make_library(grid, space="joint"), DEFAULT_KNOTS, robot, robot_seed=robot_seed, seed=seed
    )


def _start(out: Path, settings: lr.LearningSettings) -> dict[str, Any]:
    """A new run's files; its state (no throws yet)."""
    from throw_env.codec import DEFAULT_KNOTS
    from throw_env.demos import make_library

    coaching = None
    if not settings.on_robot:
        library = make_library(settings.start_grid, space="joint")
    else:
        library, report = _coached_start(
            settings.start_grid, settings.robot, settings.robot_seed, settings.seed
        )
        coaching = {
            "throws": report.total_throws,
            "converged": int(report.converged.sum()),
            "duration_scale": report.duration_scale.tolist(),
        }
    library.save(out / "start_library.npz")
    record = {
        "learning": settings.to_dict(),
        "synthesizer": lr.synthesizer_settings(settings, DEFAULT_KNOTS),
        "held_out": f"PAPER_AREA.sample(np.random.default_rng({settings.seed}), "
        f"{settings.n_held_out})",
        "start_examples": f"make_library({settings.start_grid}, space='joint')"
        + ("" if coaching is None else f", coached on {settings.robot} #{settings.robot_seed}"),
        "coaching": coaching,
    }
    write_json(out / "settings.json", record)
    return {"throws": 0, "rounds": 0, "curve": [], "wall_s": 0.0}


def run_learning(
    out: str | Path,
    settings: lr.LearningSettings,
    throws: int,
    execute: lr.Executor | None = None,
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Run (or continue) the learning run in ``out`` until ``throws`` learning throws are
    done; return its state (the learning curve under ``"curve"``). The arguments and
    errors are :func:`grow`'s."""
    return grow(out, settings, throws, execute, progress)[0]


def grow(
    out: str | Path,
    settings: lr.LearningSettings,
    throws: int,
    execute: lr.Executor | None = None,
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> tuple[dict[str, Any], Learned]:
    """Run (or continue) the learning run in ``out`` until ``throws`` learning throws are
    done; return its state (the learning curve under ``"curve"``) and its grown
    synthesizer (the one :func:`load_learned` refits from the folder, not refitted).

    A folder that already holds a run is continued: its throws are kept, and the next
    rounds are exactly those an uninterrupted run would make. Holds the folder's lock.

    Args:
        out: the run's folder.
        settings: the run's settings; they must equal those of a run being continued.
        throws: total learning throws (held-out evaluations are not counted).
        execute: physics of movements (default :func:`~.learning.physics_executor`).
        progress: called with every new curve row.

    Raises:
        LearningRunError: if ``out`` holds a run with other settings or damaged files.
    """
    out = Path(out)
    execute = execute or lr.physics_executor(robot=settings.robot, robot_seed=settings.robot_seed)
    with output_lock(out):
        remove_temporaries(out)
        missing = missing_data(out)
        if missing:
            raise LearningRunError(
                f"{out} holds a run's record but not its data files {missing} (e.g. a "
                f"checkout that keeps only the records): remove the folder to make the run anew"
            )
        if (out / "state.json").exists():
            state = json.loads((out / "state.json").read_text())
            record = json.loads((out / "settings.json").read_text())
            if lr.LearningSettings.from_dict(record["learning"]) != settings:
                raise LearningRunError(
                    f"{out} holds a run with other settings ({record['learning']}); use "
                    f"another folder or the same settings"
                )
        else:
            state = _start(out, settings)
            record = json.loads((out / "settings.json").read_text())
        library = MovementLibrary.load(out / "start_library.npz")
        synth_settings = record["synthesizer"]
        knots = np.asarray(synth_settings["knots"])
        if state["throws"]:
            log = _load_log(out / "throws.npz", state["throws"])
        else:
            log = _empty_log(settings, record, library)
        synthesizer = lr.learned_synthesizer(settings, synth_settings, library, log)
        held_out = PAPER_AREA.sample(np.random.default_rng(settings.seed), settings.n_held_out)
        if not state["curve"]:
            row = {"round": 0, "throws": 0, "examples": len(synthesizer.goals)}
            row |= lr.evaluate(synthesizer, held_out, execute, settings, 0)
            row |= {"extend_s": 0.0, "round_s": 0.0}
            _commit(out, state, row, log, knots, library, progress, 0.0)
        while state["throws"] < throws:
            t0 = time.perf_counter()
            index = state["rounds"]
            count = min(settings.round_size, throws - state["throws"])
            baskets = _next_baskets(synthesizer, log, settings, index)[:count]
            if isinstance(synthesizer, AimedSynthesizer):
                start, model = synthesizer.synthesizer, synthesizer.model
                new = lr.throw_round(start, baskets, index, settings, execute, model).throws
                t1 = time.perf_counter()
                log = log.appended(new)
                synthesizer = AimedSynthesizer(start, log.aim_model(settings.aim_bandwidth))
            else:
                new = lr.throw_round(synthesizer, baskets, index, settings, execute).throws
                t1 = time.perf_counter()
                synthesizer.extend(new.examples(knots, library.dof_names))
                log = log.appended(new)
            extend_s = time.perf_counter() - t1
            state["throws"] += count
            state["rounds"] += 1
            row = {"round": state["rounds"], "throws": state["throws"]}
            row |= {"examples": len(synthesizer.goals)}
            row |= lr.evaluate(synthesizer, held_out, execute, settings, state["rounds"])
            row |= {"extend_s": extend_s, "round_s": time.perf_counter() - t0}
            _commit(out, state, row, log, knots, library, progress, row["round_s"])
        state["area_check"] = area_check(synthesizer, state["throws"])
        if settings.on_robot:
            state["noise_floor"] = _noise_floor(synthesizer, held_out, settings, state)
        write_json(out / "state.json", state)
        _draw_curve(state["curve"], out / "learning_curve.png")
        return state, synthesizer


FLOOR_REPEATS = 4
"""Executions of each held-out command that measure a robot run's noise floor."""


def _noise_floor(
    synthesizer: Learned,
    held_out: np.ndarray,
    settings: lr.LearningSettings,
    state: dict[str, Any],
) -> dict[str, Any]:
    """The robot's noise floor (:func:`baselines.experiments.robot.noise_floor`) at the
    held-out baskets (m) for the grown synthesizer's commands, in cm, measured once per
    throw count and estimator (kept in ``state``)."""
    from baselines.experiments.robot import FLOOR_ESTIMATOR, noise_floor

    known = state.get("noise_floor")
    if (
        known
        and known.get("throws") == state["throws"]
        and known.get("estimator") == FLOOR_ESTIMATOR
    ):
        return known

    batch = synthesizer.synthesize_batch(held_out)
    floor = noise_floor(
        batch.coefficients, batch.durations, batch.release_phases, batch.knots, held_out,
        settings.robot, settings.robot_seed, repeats=FLOOR_REPEATS, seed=settings.seed + 5,
        bounds=(PAPER_AREA.low, PAPER_AREA.high),
    )  # fmt: skip
    return {
        "throws": state["throws"],
        "repeats": FLOOR_REPEATS,
        "estimator": FLOOR_ESTIMATOR,
        "mean_cm": 100 * floor.mean(),
    }


def area_check(synthesizer: Learned, throws: int) -> dict[str, Any]:
    """Whether every basket of the paper's 2.5 cm test grid (edges included) can be
    synthesized, after ``throws`` throws."""
    goals = PAPER_AREA.test_grid()
    try:
        synthesizer.synthesize_batch(goals)
    except ValueError as exc:
        return {"throws": throws, "n_goals": len(goals), "synthesizable": False, "why": str(exc)}
    return {"throws": throws, "n_goals": len(goals), "synthesizable": True}


def _commit(
    out: Path,
    state: dict[str, Any],
    row: dict[str, Any],
    log: lr.ThrowLog,
    knots: np.ndarray,
    library: MovementLibrary,
    progress: Callable[[dict[str, Any]], None] | None,
    seconds: float,
) -> None:
    """Write the round's files, ``state.json`` last."""
    state["curve"].append(row)
    state["wall_s"] += seconds
    state.pop("area_check", None)
    if len(log):
        _save_log(out / "throws.npz", log)
        log.examples(knots, library.dof_names).save(out / "examples.npz")
    write_json(out / "state.json", state)
    write_text(out / "curve.csv", curve_csv(state["curve"]))
    if progress is not None:
        progress(row)


def _draw_curve(curve: list[dict[str, Any]], path: Path) -> None:
    """The learning curve's figure at ``path``; nothing without matplotlib (the plots extra)."""
    try:
        from baselines.experiments.learning_plot import learning_curve_figure

        learning_curve_figure(curve, path)
    except ImportError:
        pass


def runs_markdown(runs: list[Path], targets_cm: tuple[float, ...] = ()) -> str:
    """A markdown table of finished runs (their folders): the start, the last curve row
    (held-out physics errors, cm), the learning throws after which the mean first reached
    each of ``targets_cm`` (cm), and whether the whole test grid was synthesizable."""
    header = ["start", "baskets", "seed", "throws", "start mean / max (cm)"]
    header += ["mean / median / max (cm)", "success"]
    header += [f"throws to <= {t:g} cm" for t in targets_cm]
    header += ["test grid synthesizable", "rounds' wall time (s)"]
    rows = []
    for run in runs:
        state = json.loads((Path(run) / "state.json").read_text())
        settings = json.loads((Path(run) / "settings.json").read_text())["learning"]
        first, last = state["curve"][0], state["curve"][-1]
        offsets = settings.get("relabel_offsets", [0.0])
        choice = "active" if settings["active"] else "random"
        if offsets != [0.0]:
            choice += f", relabeled at {', '.join(f'{o:+g}' for o in offsets)} m"
        reach = [
            next((str(r["throws"]) for r in state["curve"] if r["mean_cm"] <= t), "not reached")
            for t in targets_cm
        ]
        check = state.get("area_check", {})
        rows.append(
            [
                f"{first['examples']} examples",
                choice,
                str(settings["seed"]),
                str(last["throws"]),
                f"{first['mean_cm']:.2f} / {first['max_cm']:.2f}",
                f"{last['mean_cm']:.3f} / {last['median_cm']:.3f} / {last['max_cm']:.2f}",
                f"{100 * last['success_rate']:.1f} %",
                *reach,
                {True: "yes", False: "NO"}.get(check.get("synthesizable"), "?"),
                f"{state['wall_s']:.0f}",
            ]
        )
    return markdown(header, rows, "lllrllr" + "r" * len(targets_cm) + "lr")
