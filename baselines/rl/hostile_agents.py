"""Hostile agent and training files, crafted: the resource bombs a user can be handed.

Each function writes one file (or symlink) into a folder and returns its path: an agent
``.pt`` or ``.json`` that is a symlink to ``/dev/zero``, a record whose network needs far
more parameters than its weights store (many critics, huge layers), a ``.pt`` holding an
expanded tensor, an ``evaluations.npz`` whose headers declare gigabytes, and a
billion-laughs YAML file. The inputs of ``tests/baselines/test_untrusted_files.py`` and
``tests/test_properties.py``, and of the fuzz script (:data:`BOMBS`: name -> maker, each
taking the folder and a shipped agent's ``.pt``); nothing of the package uses it.

:func:`measure_refusals` refuses each of them, and the library bombs of
:mod:`synthesis.hostile_files`, in a fresh process and reports the time and peak RSS:
``python -m baselines.rl.hostile_agents`` prints the table of ``docs/reliability.md``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from synthesis import hostile_files as hostile

__all__ = [
    "BOMBS",
    "LIBRARY_BOMBS",
    "alias_bomb_yaml",
    "critics_record",
    "dev_zero_link",
    "evaluations_bomb",
    "expanded_weights",
    "measure_refusals",
    "with_record",
]


def with_record(folder: Path, shipped: Path, edit: Callable[[dict], None] | None = None) -> Path:
    """A copy of the agent ``shipped`` (its ``.pt`` and ``.json``) as ``folder/agent.pt``,
    its record changed by ``edit`` and without the weights' SHA-256 (so that the loader
    itself must refuse what the record asks); return the ``.pt``."""
    folder.mkdir(parents=True, exist_ok=True)
    record = json.loads(shipped.with_suffix(".json").read_text())
    record.pop("weights", None)
    if edit is not None:
        edit(record)
    (folder / "agent.json").write_text(json.dumps(record))
    target = folder / "agent.pt"
    if not target.exists():
        shutil.copy(shipped, target)
    return target


def dev_zero_link(folder: Path, shipped: Path, suffix: str = ".pt") -> Path:
    """The agent of ``shipped`` whose ``.pt`` (or ``.json``, by ``suffix``) is a symlink to
    ``/dev/zero`` (read to the end, it never ends); return the ``.pt``."""
    weights = with_record(folder, shipped)
    link = weights.with_suffix(suffix)
    link.unlink()
    os.symlink("/dev/zero", link)
    return weights


def critics_record(folder: Path, shipped: Path, n_critics: int = 20_000) -> Path:
    """The off-policy agent ``shipped`` with ``n_critics`` critics in its record's
    ``policy_kwargs`` (its weights hold 2); return the ``.pt``."""

    def edit(record: dict) -> None:
        kwargs = record["policy"]["kwargs"]
        record["policy"]["kwargs"] = kwargs.replace("dict(", f"dict(n_critics={n_critics}, ", 1)

    return with_record(folder, shipped, edit)


def expanded_weights(folder: Path, shipped: Path, width: int = 1_000_000) -> Path:
    """The agent ``shipped`` with layers of ``width`` units in its record and a ``.pt`` whose
    one tensor is a 1-value storage expanded to ``width**2`` entries (1.5 kB on disk that
    would count as ``width**2`` stored values); return the ``.pt``."""
    import torch

    def edit(record: dict) -> None:
        kwargs = record["policy"]["kwargs"]
        record["policy"]["kwargs"] = kwargs.replace("256, 256", f"{width}, {width}")

    weights = with_record(folder, shipped, edit)
    torch.save({"x": torch.zeros(1).expand(width * width)}, weights)
    return weights


def evaluations_bomb(folder: Path, shipped: Path, declared_bytes: int = 3 * 10**9) -> Path:
    """A run folder ``folder`` with the agent ``shipped`` and an ``evaluations.npz`` whose
    ``results`` header declares ``declared_bytes`` of float64 (the member holding its
    header and 2.9 MB of data: a reader that trusts the header allocates the declared size);
    return the ``.pt`` (its record without a ``curve``, so that loading reads the file)."""
    weights = with_record(folder, shipped, lambda record: record.pop("curve", None))
    rows = declared_bytes // (8 * 64)
    results = hostile.npy_with_header(hostile.header("<f8", (rows, 64)), bytes(2_900_000))
    members = {
        "timesteps": hostile.npy(np.arange(rows, dtype=np.int64)[:2]),
        "results": results,
        "ep_lengths": hostile.npy(np.ones((2, 64), dtype=np.int64)),
    }
    (folder / "evaluations.npz").write_bytes(hostile.archive(members))
    return weights


def alias_bomb_yaml(folder: Path, shipped: Path | None = None, levels: int = 9) -> Path:
    """A 2 kB hyperparameter file (``BasketThrow-v0`` entry) whose ``callback`` is a
    billion-laughs list: ``levels`` levels of 9 aliases of the level below (9^levels
    strings once expanded); return its path (``shipped`` is not used)."""
    folder.mkdir(parents=True, exist_ok=True)
    lines = ["l0: &l0 [" + ", ".join(["lol"] * 9) + "]"]
    for level in range(1, levels):
        lines.append(f"l{level}: &l{level} [" + ", ".join([f"*l{level - 1}"] * 9) + "]")
    lines += [
        "BasketThrow-v0:",
        "  n_timesteps: 100",
        "  policy: MlpPolicy",
        f"  callback: *l{levels - 1}",
    ]
    path = folder / "bomb.yml"
    path.write_text("\n".join(lines) + "\n")
    return path


BOMBS: dict[str, Callable[[Path, Path], Path]] = {
    "weights symlink to /dev/zero": dev_zero_link,
    "record symlink to /dev/zero": lambda folder, shipped: dev_zero_link(folder, shipped, ".json"),
    "20000 critics": critics_record,
    "expanded tensor": expanded_weights,
    "evaluations.npz declaring 3 GB": evaluations_bomb,
    "billion-laughs YAML": alias_bomb_yaml,
}
"""Each bomb by name: a maker ``(folder, shipped agent .pt) -> path`` (the agent's ``.pt``
to load, or the YAML file for ``--hyperparams``). The critics bomb needs an off-policy
agent (``sac_her_basket_throw.pt``)."""


LIBRARY_BOMBS: dict[str, Callable[[Path], Path]] = {
    "library deflate bomb (1.6 GB declared)": lambda folder: _library_file(
        folder, hostile.deflate_bomb("goals", 1_600 << 20)
    ),
    "library 8 TB array declared in 200 bytes": lambda folder: _library_file(
        folder,
        hostile.archive({"goals": hostile.npy_with_header(hostile.header("<f8", (10**12,)))}),
    ),
}
"""Library files (``MovementLibrary.load``) whose headers declare gigabytes, by name: a
maker ``folder -> path``."""

_CALLS = {
    "agent": "from baselines.rl.agent import load as call",
    "yaml": "import yaml, synthesis.npz_io\nfrom baselines.rl.hyperparams import load_hyperparams"
    "\ndef call(p): return load_hyperparams('ppo', p)",
    "library": "from synthesis import MovementLibrary\ncall = MovementLibrary.load",
}
"""What each probe imports (its reader and what the reader imports when called) before
the clock starts."""
_PROBE = """
import json, resource, sys, time
{imports}
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
started = time.perf_counter()
try:
    call(sys.argv[1])
    refused = None
except ValueError as exc:
    refused = str(exc)[:200]
seconds = time.perf_counter() - started
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(dict(seconds=seconds, rss_before_mb=before, rss_after_mb=after,
                      refused=refused, torch="torch" in sys.modules)))
"""
_LAUNCHER = """
import json, subprocess, sys
for code, path in json.loads(sys.stdin.read()):
    out = subprocess.run([sys.executable, "-c", code, path], capture_output=True, text=True)
    if out.returncode:
        sys.exit(out.stderr)
    print(out.stdout.strip().splitlines()[-1], flush=True)
"""
"""Starts the probes from a small interpreter: Linux carries a process's peak RSS over
``fork`` and ``exec`` into ``ru_maxrss`` of the new program, so a probe started by a
process holding torch would report torch's memory as its own."""


def _library_file(folder: Path, raw: bytes) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "library.npz"
    path.write_bytes(raw)
    return path


def measure_refusals(
    agents: Path | None = None,
    library_bombs: dict[str, Callable[[Path], Path]] | None = None,
) -> list[dict]:
    """Make every bomb of :data:`BOMBS` (on the shipped agents in ``agents``, default the
    package's) and :data:`LIBRARY_BOMBS`, and refuse each in a fresh Python process that
    imports only its reader (``baselines.rl.agent.load``, ``load_hyperparams``,
    ``MovementLibrary.load``); return one row per bomb: its name, ``seconds`` from the
    call to the refusal, the process's peak RSS (MB, ``resource.getrusage``) after the
    imports and after the call, ``refused`` (the message, or None if it was accepted) and
    whether torch was imported. ``library_bombs`` replaces :data:`LIBRARY_BOMBS` (a
    smaller deflate bomb is quicker to make)."""
    agents = Path(agents) if agents is not None else Path(__file__).parents[1] / "agents"
    rows = []
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(
            [str(Path(__file__).parents[2]), *filter(None, [os.environ.get("PYTHONPATH")])]
        ),
    }
    with tempfile.TemporaryDirectory() as tmp:
        cases: list[tuple[str, Path, str]] = []
        for name, maker in BOMBS.items():
            shipped = agents / (
                "sac_her_basket_throw.pt" if "critics" in name else "ppo_basket_throw.pt"
            )
            path = maker(Path(tmp) / str(len(cases)), shipped)
            cases.append((name, path, "yaml" if path.suffix == ".yml" else "agent"))
        for name, maker in (LIBRARY_BOMBS if library_bombs is None else library_bombs).items():
            cases.append((name, maker(Path(tmp) / str(len(cases))), "library"))
        jobs = [(_PROBE.format(imports=_CALLS[kind]), str(path)) for _, path, kind in cases]
        result = subprocess.run(
            [sys.executable, "-c", _LAUNCHER],
            input=json.dumps(jobs),
            capture_output=True,
            text=True,
            env=env,
            check=True,
        )
        for (name, _, _), line in zip(cases, result.stdout.splitlines(), strict=True):
            rows.append({"bomb": name, **json.loads(line)})
    return rows


def main() -> int:
    """Print :func:`measure_refusals` as the table of ``docs/reliability.md``."""
    print("| Bomb | Refused in | Peak RSS after the imports / after the call | torch imported |")
    print("|---|---|---|---|")
    for row in measure_refusals():
        status = f"{row['seconds']:.3f} s" if row["refused"] else "ACCEPTED"
        print(
            f"| {row['bomb']} | {status} | {row['rss_before_mb']:.0f} / "
            f"{row['rss_after_mb']:.0f} MB | {'yes' if row['torch'] else 'no'} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
