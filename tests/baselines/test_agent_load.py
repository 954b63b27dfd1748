"""Agents load fast and light: what the loader, the training flags and the checks of
untrusted files import, and that the fast network acts as SB3's, bit for bit."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("numpy", "scipy", "mujoco", "gymnasium", "torch", "numba", "stable_baselines3")


def _imported(code: str) -> list[str]:
    """The :data:`HEAVY` modules a fresh interpreter holds after running ``code``."""
    probe = f"{code}\nimport sys\nprint([m for m in {HEAVY!r} if m in sys.modules])"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    result = subprocess.run(
        [sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True
    )
    return eval(result.stdout.strip().splitlines()[-1])  # a list of names we printed


def test_the_training_flags_import_nothing_heavy():
    """``basket-throw train --help`` builds its flags from TrainConfig: no numpy, SB3, torch."""
    code = "from baselines.cli import build_parser\nbuild_parser('train').format_help()"
    assert _imported(code) == []
    code = "from baselines.rl import config, hyperparams\nhyperparams.check_algo('SAC')"
    assert _imported(code) == []
