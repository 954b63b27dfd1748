"""The study's JSON records (``study.json``, ``search.json``, the runs' ``train_meta.json``
and ``state.json``), read as untrusted files: a regular file within a size, then JSON."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from synthesis.npz_io import read_regular_file

__all__ = ["MAX_RECORD_BYTES", "read_json"]

MAX_RECORD_BYTES = 16 * 2**20
"""Largest JSON record of a study read (16 MiB)."""


def read_json(path: str | Path) -> Any:
    """The JSON value of the regular file ``path`` of at most :data:`MAX_RECORD_BYTES`.

    Raises:
        ValueError: for a device, pipe or folder (never read), a larger file, or text that
            is not JSON (nested too deep included).
        OSError: if the file cannot be opened (missing, no permission).
    """
    raw = read_regular_file(path, MAX_RECORD_BYTES)
    try:
        return json.loads(raw)
    except RecursionError:
        raise ValueError("JSON nested too deep") from None
