"""Packaging: one version, the extras and their errors, numba's cache outside the package,
and the wheel installed in a fresh venv running ``basket-throw compare`` outside the
checkout."""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import pytest

import baselines
import synthesis
import throw_env
from baselines import extras

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
PACKAGES = [ROOT / name for name in ("synthesis", "throw_env", "baselines")]


def test_one_version_for_the_three_packages():
    assert PYPROJECT["project"]["dynamic"] == ["version"]
    assert PYPROJECT["tool"]["setuptools"]["dynamic"]["version"] == {
        "attr": "synthesis.__version__"
    }
    assert baselines.__version__ == throw_env.__version__ == synthesis.__version__
    assert synthesis.__version__.count(".") == 2
    with pytest.raises(AttributeError):
        baselines.no_such_attribute  # noqa: B018


def test_the_command_and_the_extras_are_declared():
    project = PYPROJECT["project"]
    assert project["scripts"] == {"basket-throw": "baselines.cli:main"}
    declared = project["optional-dependencies"]
    assert set(extras.EXTRA_MODULES) <= set(declared)
    assert any(dep.startswith("rl_zoo3") for dep in declared["zoo"])
    assert "requests" in declared["zoo"]


def test_a_missing_extra_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "rliable", None)
    with pytest.raises(extras.MissingExtraError, match=r'pip install "basket-throw\[study\]"'):
        extras.require("study", needed_for="studies")
    with pytest.raises(ValueError, match="unknown extra"):
        extras.require("gpu")
    error = extras.missing_extra(ModuleNotFoundError("No module named 'torch'", name="torch.nn"))
    assert isinstance(error, ModuleNotFoundError) and "basket-throw[rl]" in str(error)
    assert extras.missing_extra(ModuleNotFoundError("x", name="not_an_extra")) is None


def _numba_files() -> dict[Path, float]:
    return {
        p: p.stat().st_mtime_ns
        for folder in PACKAGES
        for pattern in ("*.nbi", "*.nbc")
        for p in folder.rglob(pattern)
    }


def _python(code: str, **env: str) -> subprocess.Popen:
    """Start ``python -c code`` on the checkout, with ``env`` added and no NUMBA_CACHE_DIR
    unless given; :func:`_output` waits for it."""
    clean = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR",)}
    return subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(code)],
        env={**clean, "PYTHONPATH": str(ROOT), **env},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _output(proc: subprocess.Popen) -> str:
    """The standard output of ``proc``, once it has exited 0."""
    try:
        out, err = proc.communicate(timeout=600)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        raise
    assert proc.returncode == 0, err[-3000:]
    return out


KERNELS = """
    from synthesis import _compiled
    from throw_env import control, dynamics
    loops = [control.servo_steps, dynamics.inverse_dynamics_loop]
    kernels = [*map(dynamics.compiled_kernel, loops), _compiled.solve_lanes]
    for k in kernels:
        print(type(k._cache).__name__, getattr(k._cache, "_cache_path", ""))
"""


def test_numba_caches_in_the_user_cache_folder_never_in_the_packages(tmp_path):
    """A throw on the default cache folder writes nothing beside the sources, and the
    kernels cache where BASKET_THROW_CACHE or NUMBA_CACHE_DIR say, or nowhere. (The four
    interpreters run side by side: each has its own cache folder.)"""
    before = _numba_files()
    throw = _python(
        """
        import gymnasium as gym
        import numpy as np
        import throw_env
        from throw_env import control
        control.WARM_UP_THROWS = 0  # the first throw compiled
        env = gym.make("BasketThrow-v0")
        env.reset(seed=0)
        env.step(np.zeros(env.action_space.shape, np.float32))
        """
    )  # a throw, on the default cache folder
    ours = _python(KERNELS, BASKET_THROW_CACHE=str(tmp_path / "cache"))
    numba = _python(KERNELS, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    off = _python(KERNELS, BASKET_THROW_CACHE="OFF")
    _output(throw)
    lines = _output(ours).splitlines()
    assert all(line.startswith(f"FunctionCache {tmp_path / 'cache' / 'numba'}") for line in lines)
    lines = _output(numba).splitlines()
    assert all(line.startswith(f"FunctionCache {tmp_path / 'numba'}") for line in lines)
    lines = _output(off).splitlines()
    assert lines and all(line.strip() == "NullCache" for line in lines)
    assert _numba_files() == before  # nothing new or rewritten beside the sources


@pytest.mark.slow
def test_the_wheel_in_a_fresh_venv_runs_the_comparison_outside_the_checkout(tmp_path):
    """The wheel (built without its dependencies) in a venv that sees this Python's
    packages, run from a folder outside the checkout with no PYTHONPATH: the installed
    ``basket-throw`` imports the installed package and writes its results there."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    run = dict(env=env, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    source, dist = tmp_path / "source", tmp_path / "dist"  # a copy: no build/ in the checkout
    skip = shutil.ignore_patterns("__pycache__")
    for package in PACKAGES:
        shutil.copytree(package, source / package.name, ignore=skip)
    for name in ("pyproject.toml", "README.md", "LICENSE", "MANIFEST.in"):
        shutil.copy(ROOT / name, source / name)
    pip_wheel = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation"]
    built = subprocess.run([*pip_wheel, "-w", str(dist), str(source)], **run)
    assert built.returncode == 0, built.stderr[-3000:]
    (wheel,) = dist.glob("basket_throw-*.whl")
    venv = tmp_path / "venv"
    # no pip of its own (ensurepip alone takes seconds): the venv runs the pip it sees in
    # this Python's packages, which installs into the venv
    venv_cmd = [sys.executable, "-m", "venv", "--system-site-packages", "--without-pip"]
    subprocess.run([*venv_cmd, str(venv)], check=True)
    bin_ = venv / "bin"
    installed = subprocess.run(
        [str(bin_ / "python"), "-m", "pip", "install", "--no-deps", "--no-index", str(wheel)],
        **run,
    )
    assert installed.returncode == 0, installed.stderr[-3000:]
    where = subprocess.run(
        [str(bin_ / "python"), "-c", "import baselines, throw_env; print(baselines.__file__)"],
        **run,
    )
    assert Path(where.stdout.strip()).is_relative_to(venv), where.stdout + where.stderr
    argv = ["compare", "--n-goals", "5", "--threads", "1", "--no-agent", "--no-learning"]
    result = subprocess.run([str(bin_ / "basket-throw"), *argv, "--out", "cmp"], **run)
    assert result.returncode == 0, result.stderr[-3000:]
    with open(tmp_path / "cmp" / "compare.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 and all(0 <= float(r["mean_error_cm"]) < 100 for r in rows)
    assert all(int(r["n_goals"]) == 5 for r in rows)
    for name in ("compare.md", "compare.json", "error_maps.png", "budget.png"):
        assert (tmp_path / "cmp" / name).stat().st_size > 0
    version = subprocess.run([str(bin_ / "basket-throw"), "--version"], **run)
    assert version.stdout.strip() == f"basket-throw {synthesis.__version__}"
