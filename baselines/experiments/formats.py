"""Rows as text: markdown tables and CSV (the experiments' and the study's reports)."""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

__all__ = ["csv_text", "markdown"]


def markdown(header: Sequence[str], rows: Iterable[Sequence[str]], align: str = "") -> str:
    """A markdown table (ends with a newline); ``align``: one letter per column, ``"r"``
    right-aligns it, anything else (or a missing letter) leaves the default."""
    rule = "".join("---:|" if a == "r" else "---|" for a in align.ljust(len(header)))
    lines = ["| " + " | ".join(header) + " |", "|" + rule]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def csv_text(
    rows: Iterable[Mapping[str, Any]],
    fields: Sequence[str],
    *,
    lineterminator: str = "\r\n",
    extrasaction: str = "raise",
) -> str:
    """CSV of dict rows under the header ``fields`` (``csv.DictWriter``: None is an empty
    cell; ``extrasaction="ignore"`` drops keys not in ``fields``, ``"raise"`` refuses them
    with a ValueError)."""
    buffer = io.StringIO(newline="")
    writer = csv.DictWriter(
        buffer, fieldnames=list(fields), lineterminator=lineterminator, extrasaction=extrasaction
    )
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()
