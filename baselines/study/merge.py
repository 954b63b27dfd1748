"""One report for several studies: their methods gathered into one study folder.

A study is run in parts that fit a machine (``scripts/study.py --methods ...`` into one
folder per part); :func:`merge_studies` gathers chosen methods of several such folders
(their ``study.json`` and ``study.csv`` only) into one folder whose report
(``scripts/study.py --report``) puts every method in one table. Each method comes from one
folder; the merged record keeps every source's parts (command, wall time) and says which
methods it gave.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from baselines.outputs import write_json
from baselines.rl.json_files import read_json
from baselines.study.tidy import read_tidy, write_tidy

__all__ = ["Source", "merge_studies"]


Source = str | Path | tuple[str | Path, Sequence[str]]
"""A study folder, or a study folder and the methods to take from it."""


def merge_studies(
    sources: Sequence[Source], out: str | Path, methods: Sequence[str] | None = None
) -> list[dict[str, Any]]:
    """Gather ``methods`` (default: all) of the study folders ``sources`` (each a folder,
    or ``(folder, its methods to take)``) into ``out`` (``study.json``, ``study.csv``);
    return the merged tidy rows.

    Raises:
        ValueError: if a method is in two sources, a wanted method is in none, or a source
            is not a study folder (its message names the file).
    """
    rows: list[dict[str, Any]] = []
    taken: dict[str, str] = {}
    spec: dict[str, Any] = {"methods": [], "seeds": [], "budgets": {}, "options": {}}
    parts = []
    for item in sources:
        source, own = (
            (Path(item[0]), set(item[1])) if isinstance(item, tuple) else (Path(item), None)
        )
        try:
            record = read_json(source / "study.json")
            source_rows = read_tidy(source / "study.csv")
        except (OSError, ValueError) as exc:
            raise ValueError(f"{source} is not a study folder: {exc}") from None
        given = [
            m
            for m in record["spec"]["methods"]
            if (methods is None or m in methods) and (own is None or m in own)
        ]
        if own is not None and not own <= set(record["spec"]["methods"]):
            raise ValueError(f"{source} holds no {sorted(own - set(record['spec']['methods']))}")
        for method in given:
            if method in taken:
                raise ValueError(f"method {method!r} is in both {taken[method]} and {source}")
            taken[method] = str(source)
            spec["budgets"][method] = record["spec"]["budgets"][method]
            if method in record["spec"].get("options", {}):
                spec["options"][method] = record["spec"]["options"][method]
        if not given:
            continue
        spec["methods"] += given
        spec["seeds"] = sorted({*spec["seeds"], *record["spec"]["seeds"]})
        rows += [r for r in source_rows if r["method"] in given]
        parts += [{**part, "source": str(source), "gave": given} for part in record["parts"]]
    missing = sorted(set(methods or ()) - set(taken))
    if missing:
        raise ValueError(f"no source study holds {missing}")
    out = Path(out)
    write_json(out / "study.json", {"spec": spec, "parts": parts})
    write_tidy(out / "study.csv", rows)
    return rows
