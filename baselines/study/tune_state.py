"""Ray Tune's experiment state, restored only when this project wrote it.

``Tuner.restore`` unpickles the experiment folder's state files (``tuner.pkl``, the
searcher's and the trials' state, written by Ray's cloudpickle), so a crafted folder
would run code. A study (or a search) records the SHA-256 of every file at the top of its
Tune experiment folder in its own JSON record (:func:`state_hashes`), every few seconds
while Tune runs and when it stops; a resume restores Tune's state only if the folder
holds exactly those files with those hashes (:func:`is_verified`), symlinks, devices and
other entries refused.
"""

from __future__ import annotations

import stat
from pathlib import Path

from baselines.outputs import sha256_file

__all__ = ["TuneStateError", "is_verified", "restore_tuner", "set_aside", "state_hashes"]


class TuneStateError(ValueError):
    """Tune could not restore the (verified) state of an experiment folder."""


def state_hashes(experiment: str | Path) -> dict[str, str] | None:
    """File name -> SHA-256 of each regular file directly in the Tune experiment folder
    ``experiment``; None if it is missing or holds a top-level entry that is neither a
    regular file nor a folder (a symlink, a device: never read)."""
    folder = Path(experiment)
    if not folder.is_dir():
        return None
    hashes = {}
    for entry in sorted(folder.iterdir()):
        mode = entry.lstat().st_mode
        if stat.S_ISDIR(mode):
            continue
        if not stat.S_ISREG(mode):
            return None
        hashes[entry.name] = sha256_file(entry)
    return hashes


def is_verified(experiment: str | Path, recorded: object) -> bool:
    """Whether the Tune experiment folder ``experiment`` holds exactly the state files that
    ``recorded`` (:func:`state_hashes` as written in a record) names, with their hashes."""
    if not isinstance(recorded, dict) or not recorded:
        return False
    return state_hashes(experiment) == recorded


def set_aside(experiment: str | Path) -> Path:
    """Rename the experiment folder ``experiment`` to the first free
    ``<name>.unverified-<n>`` beside it (kept, never read); return the new path."""
    folder = Path(experiment)
    n = 1
    while (target := folder.with_name(f"{folder.name}.unverified-{n}")).exists():
        n += 1
    return folder.rename(target)


def restore_tuner(experiment: str | Path, trainable: object) -> object:
    """Ray Tune's ``Tuner`` restored from the experiment folder ``experiment`` (its state
    verified by the caller), continuing unfinished and errored trials.

    Raises:
        TuneStateError: (a ValueError) naming the folder, if Tune cannot restore it (a Ray
            version that reads it otherwise, a damaged file).
    """
    from ray import tune

    try:
        return tune.Tuner.restore(
            str(experiment), trainable, resume_unfinished=True, resume_errored=True
        )
    except Exception as exc:  # Ray raises many kinds on a state it cannot read
        raise TuneStateError(
            f"{experiment}: Tune could not restore its state ({type(exc).__name__}: {exc}); "
            f"remove the folder to start Tune anew"
        ) from None
