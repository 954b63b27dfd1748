"""Hostile agent and training files, crafted: the resource bombs a user can be handed.

Each function writes one file (or symlink) into a folder and returns its path: an agent
``.pt`` or ``.json`` that is a symlink to ``/dev/zero``, a record whose network needs far
more parameters than its weights store (many critics, huge layers), a ``.pt`` holding an
expanded tensor, an ``evaluations.npz`` whose headers declare gigabytes, and a
billion-laughs YAML file. The inputs of ``tests/baselines/test_untrusted_files.py`` and
``tests/test_properties.py``, and of the fuzz script (:data:`BOMBS`: name -> maker, each
taking the folder and a shipped agent's ``.pt``); nothing of the package uses it.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np

from synthesis import hostile_files as hostile

__all__ = [
    "BOMBS",
    "alias_bomb_yaml",
    "critics_record",
    "dev_zero_link",
    "evaluations_bomb",
    "expanded_weights",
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
