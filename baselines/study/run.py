"""The study on Ray Tune: one trial per (method, seed), locally or on a Ray cluster.

Layout of a study folder ``out``:

- ``study.json``: the study (methods, seeds, budgets, options) and its parts (each
  invocation: command, start, wall time); a resumed study must be the same study;
- ``tune/study/``: Ray Tune's experiment directory (trial results, ``experiment_state``);
- ``runs/<method>/seed_<seed>/``: each trial's run folder (the method's own resumable run);
- ``study.csv``: the tidy CSV (:mod:`~baselines.study.tidy`), rewritten at the end of
  every part.

Checkpoints: a trial's run folder is its checkpoint. Each method already resumes its own
run from the folder (PPO from its newest hash-verified SB3 checkpoint, every
``checkpoint_freq`` throws; learning from throws from its last committed round), so a
trial that Tune restarts after an interruption (``--resume``), or after a failure
(``FailureConfig``), continues where the folder stands and loses at most the work since
that checkpoint. Copying the folder into Tune's checkpoints as well would double every
SB3 zip on disk for nothing. On a cluster the study folder must be on storage that
every node sees (NFS or the like), as Ray Tune's own ``storage_path`` must be for
multi-node runs; trials that Tune moves to another node then find their folders.

Resume and Tune's state: Tune's experiment state is Ray's own pickle, so it is restored
only when it is the one this study wrote: ``study.json`` records the SHA-256 of its files
every few seconds while Tune runs and when a part ends (:mod:`~baselines.study.tune_state`).
Any other state (changed, crafted, or written after the last record when a part was
killed) is never read: it is moved aside (``tune/study.unverified-<n>``) and a new
``Tuner`` runs the same trials, each continuing from its run folder (finished ones stay
finished), so nothing but Tune's own bookkeeping is lost.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from baselines.outputs import output_lock, write_json
from baselines.rl.json_files import read_json
from baselines.study.registry import get_method
from baselines.study.tidy import run_folder, study_rows, write_tidy
from baselines.study.tune_state import is_verified, restore_tuner, set_aside, state_hashes

__all__ = ["EXPERIMENT", "StudyError", "StudySpec", "run_study", "run_trial", "start_ray"]

EXPERIMENT = "study"
"""Name of the Tune experiment under ``out/tune``."""


class StudyError(ValueError):
    """The study folder holds another study, or resuming is asked where none is."""


@dataclass(frozen=True)
class StudySpec:
    """A study: every method of ``methods`` with every seed of ``seeds``.

    Attributes:
        methods: method names (:data:`baselines.study.registry.METHODS`).
        seeds: seeds (the same for every method).
        budgets: env throws per trial by method (missing: the method's default).
        options: the methods' keyword arguments by method (see :class:`~.methods.Method`).
    """

    methods: tuple[str, ...]
    seeds: tuple[int, ...]
    budgets: dict[str, int] = field(default_factory=dict)
    options: dict[str, dict[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.methods or not self.seeds:
            raise ValueError("a study needs at least one method and one seed")
        for name in (*self.methods, *self.budgets, *self.options):
            get_method(name)
        if len(set(self.seeds)) != len(self.seeds) or len(set(self.methods)) != len(self.methods):
            raise ValueError(f"methods {self.methods} and seeds {self.seeds} must not repeat")
        bad = {m: b for m, b in self.budgets.items() if int(b) < 1}
        if bad:
            raise ValueError(f"budgets must be at least 1 throw, got {bad}")

    def budget(self, method: str) -> int:
        """Env throws per trial of ``method``."""
        return int(self.budgets.get(method, get_method(method).budget))

    def trials(self) -> list[dict[str, Any]]:
        """The trials, method-major: ``{"method", "seed", "budget", "options"}``."""
        return [
            {
                "method": m,
                "seed": int(s),
                "budget": self.budget(m),
                "options": self.options.get(m, {}),
            }
            for m in self.methods
            for s in self.seeds
        ]

    def to_dict(self) -> dict[str, Any]:
        """JSON form (budgets resolved)."""
        d = asdict(self)
        d.update(methods=list(self.methods), seeds=list(self.seeds))
        d["budgets"] = {m: self.budget(m) for m in self.methods}
        return d


def run_trial(config: Mapping[str, Any]) -> None:
    """Ray Tune's trainable: run (or continue) the trial ``config["trial"]`` in its run
    folder under ``config["runs"]``, reporting every new evaluation row to Tune."""
    from ray import tune

    trial = config["trial"]
    method = get_method(trial["method"])
    folder = run_folder(config["runs"], trial["method"], trial["seed"])
    method.run(folder, int(trial["seed"]), int(trial["budget"]), trial["options"], tune.report)


def start_ray(address: str | None, num_cpus: int | None = None) -> bool:
    """Connect to the Ray cluster at ``address``, or start a Ray of its own on this machine's
    cores (``num_cpus``, default all) when ``address`` is None, even if a Ray cluster already
    runs on the machine (pass its address to use it); a no-op if Ray is already up.
    Return whether this call started or connected (and so should shut down)."""
    import ray

    if ray.is_initialized():
        return False
    if address:
        ray.init(address=address, log_to_driver=True)
    else:  # "local": a Ray of its own, even when a cluster already runs on this machine
        ray.init(
            address="local",
            num_cpus=num_cpus or os.cpu_count(),
            include_dashboard=False,
            object_store_memory=200 * 2**20,
        )
    return True


def _check_spec(out: Path, spec: StudySpec, resume: bool) -> dict[str, Any]:
    """The study record of ``out`` (new, or the existing one for ``resume``).

    Raises:
        StudyError: if ``out`` holds another study, or holds one and ``resume`` is not set.
    """
    path = out / "study.json"
    if not path.exists():
        return {"spec": spec.to_dict(), "parts": []}
    try:
        record = read_json(path)
    except (OSError, ValueError) as exc:
        raise StudyError(f"{path}: not a study record ({exc})") from None
    if not isinstance(record, dict) or not isinstance(record.get("parts"), list):
        raise StudyError(f"{path}: not a study record (no list of parts)")
    if record.get("spec") != spec.to_dict():
        raise StudyError(
            f"{out} holds another study ({record.get('spec')}); use another --out or the "
            f"same methods, seeds, budgets and options"
        )
    if not resume:
        raise StudyError(f"{out} already holds this study: add --resume to continue it")
    return record


def _restorable(experiment: Path, record: dict[str, Any]) -> bool:
    """Whether Tune's state in ``experiment`` is the one ``record`` names; any other state
    is moved aside unread (the trials then continue from their run folders)."""
    if not experiment.exists():
        return False
    if is_verified(experiment, record.get("tune_state")):
        return True
    moved = set_aside(experiment)
    print(
        f"{experiment}: Tune's state is not the one this study recorded (the SHA-256 in "
        f"study.json: changed, or written after the last record of a killed part); it is "
        f"not read (moved to {moved.name}); every trial continues from its run folder"
    )
    return False


def _tuner(spec: StudySpec, out: Path, restore: bool, cpus_per_trial: float, verbose: int) -> Any:
    """The study's ``Tuner``: restored from ``out/tune`` if ``restore`` (its state verified),
    else new."""
    from ray import tune

    trainable = tune.with_resources(run_trial, {"cpu": cpus_per_trial})
    experiment = out / "tune" / EXPERIMENT
    if restore and tune.Tuner.can_restore(str(experiment)):
        return restore_tuner(experiment, trainable)
    return tune.Tuner(
        trainable,
        param_space={"trial": tune.grid_search(spec.trials()), "runs": str(out / "runs")},
        run_config=tune.RunConfig(
            name=EXPERIMENT,
            storage_path=str(out / "tune"),
            failure_config=tune.FailureConfig(max_failures=1),
            verbose=verbose,
        ),
    )


def run_study(
    spec: StudySpec,
    out: str | Path,
    *,
    address: str | None = None,
    resume: bool = False,
    cpus_per_trial: float = 1,
    num_cpus: int | None = None,
    command: str | None = None,
    verbose: int = 1,
) -> list[dict[str, Any]]:
    """Run the study ``spec`` into ``out`` on Ray Tune; return its tidy rows (also written
    to ``out/study.csv``).

    Args:
        spec: the study.
        out: the study folder (see the module's docstring).
        address: a Ray cluster's head (``"ray://host:10001"`` or ``"host:6379"``); None:
            Ray on this machine's cores.
        resume: continue the study in ``out`` (finished trials stay finished; unfinished
            and failed ones continue from their run folders); Tune's state is restored only
            if its hashes match the study record's (see the module's docstring).
        cpus_per_trial: Ray CPUs each trial reserves (a PPO trial uses one core; learning
            from throws ``workers`` physics threads): at most ``cores / cpus_per_trial``
            trials run at once.
        num_cpus: CPUs of a local Ray (default: all cores); ignored with ``address``.
        command: the command line to record.
        verbose: Tune's verbosity (0 silent, 1 status table, 2 every result).

    Raises:
        StudyError: see :func:`_check_spec` (an unreadable ``study.json`` too); a Ray
            ``TuneError`` if Tune itself fails. If Ray does not start, ``study.json`` is left
            as it was (a rerun is not blocked).
        TuneStateError: (a ValueError) if Tune cannot restore its verified state.
        RuntimeError: if a trial failed (after Tune's retry); its error is named.
    """
    out = Path(out).resolve()
    started, t0 = time.time(), time.perf_counter()
    with output_lock(out):
        record = _check_spec(out, spec, resume)
        own_ray = start_ray(address, num_cpus)  # a failed start writes nothing
        try:
            record["parts"].append({"command": command, "started_unix": started, "wall_s": 0.0})
            write_json(out / "study.json", record)
            experiment = out / "tune" / EXPERIMENT
            restore = resume and _restorable(experiment, record)
            with _wall_clock(out / "study.json", record, t0, experiment):
                results = _tuner(spec, out, restore, cpus_per_trial, verbose).fit()
        finally:
            if own_ray:
                import ray

                ray.shutdown()
        rows = study_rows(out / "runs", spec.trials())
        write_tidy(out / "study.csv", rows)
    failed = [r for r in results if r.error is not None]
    if failed:
        raise RuntimeError(f"{len(failed)} trial(s) failed; the first: {failed[0].error}")
    return rows


@contextlib.contextmanager
def _wall_clock(
    path: Path, record: dict[str, Any], t0: float, experiment: Path, every_s: float = 10.0
) -> Iterator[None]:
    """For the block, write this part's wall time (s since ``t0``) and the hashes of Tune's
    state in ``experiment`` (``tune_state``) into the study record at ``path`` every
    ``every_s`` seconds and at the end, so that a killed part's time counts up to its last
    write."""
    stop = threading.Event()

    def tick() -> None:
        record["parts"][-1]["wall_s"] = time.perf_counter() - t0
        record["tune_state"] = state_hashes(experiment)
        write_json(path, record)

    def loop() -> None:
        while not stop.wait(every_s):
            tick()

    thread = threading.Thread(target=loop, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()
        tick()


def study_wall_s(out: str | Path) -> float:
    """Seconds that every part of the study in ``out`` ran, summed."""
    record = read_json(Path(out) / "study.json")
    return float(sum(p["wall_s"] or 0.0 for p in record["parts"]))


def parse_assignments(items: Sequence[str], what: str) -> dict[str, str]:
    """``["a=1", "b=2"]`` -> ``{"a": "1", "b": "2"}``.

    Raises:
        ValueError: for an item without ``=``; the message names ``what``.
    """
    pairs = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"{what}: expected NAME=VALUE, got {item!r}")
        pairs[key] = value
    return pairs
