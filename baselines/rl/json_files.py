"""JSON records read as untrusted files: a regular file within a size, then JSON.

The one reader of the agent records (:mod:`baselines.rl.record`), the runs' records and
the study's (``study.json``, ``search.json``, ``state.json``); light to import (no torch).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from synthesis.npz_io import UntrustedFileError, read_regular_file

__all__ = ["MAX_JSON_BYTES", "read_json"]

MAX_JSON_BYTES = 16 * 2**20
"""Largest JSON record read (16 MiB)."""


def read_json(path: str | Path, max_bytes: int = MAX_JSON_BYTES) -> Any:
    """The JSON value in the regular file ``path`` of at most ``max_bytes`` bytes.

    Raises:
        ValueError: naming the file, for a device, pipe or folder (``/dev/zero`` is never
            read), a larger file, or text that is not JSON (nested too deep included).
        OSError: if the file cannot be opened (missing, no permission).
    """
    path = Path(path)
    try:
        return json.loads(read_regular_file(path, max_bytes))
    except UntrustedFileError as exc:
        raise ValueError(f"{path}: {exc} (the JSON record limit)") from None
    except (ValueError, RecursionError) as exc:  # JSONDecodeError, UnicodeDecodeError
        raise ValueError(f"{path}: not a JSON record ({exc})") from None
