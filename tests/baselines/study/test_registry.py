"""The study's method registry, and that importing it (and the env) imports no Ray."""

import subprocess
import sys

import pytest

from baselines.study.registry import METHODS, get_method


def test_importing_the_package_and_env_does_not_import_ray():
    code = (
        "import sys, throw_env, baselines, baselines.study, baselines.study.registry, "
        "baselines.study.tidy, baselines.rl.train; "
        "print(sorted(m for m in ('ray', 'rliable', 'optuna') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_unknown_method_is_refused_with_the_list():
    with pytest.raises(ValueError, match="learn15"):
        get_method("nope")
    assert {"ppo", "learn15", "learn45"} <= set(METHODS)
