"""The ``basket-throw`` command line: its subcommands and their help, the scripts that call
it, and its one error path (one line, a documented exit code, a traceback only with
--debug)."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from baselines import cli, outputs
from baselines.cli import errors

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = {
    "compare_policies": "compare",
    "train_rl": "train",
    "learn_from_throws": "learn",
    "study": "study",
    "reproduce_tables": "reproduce",
    "render_throw": "render",
    "benchmark": "benchmark",
    "fuzz": "fuzz",
    "probe_residual": "probe-residual",
}
DEFAULTS = {  # a flag's default each subcommand's --help must show
    "compare": "(default: 2000)",
    "learn": "(default: 50)",
    "study": "(default: [0, 1, 2, 3, 4])",
    "reproduce": "(default: cartesian)",
    "render": "(default: 640)",
    "benchmark": "(default: 8192)",
    "fuzz": "(default: 1000)",
    "probe-residual": "(default: 1500)",
    "train": "(default 20000)",
}
HEAVY = ("numpy", "scipy", "mujoco", "gymnasium", "torch", "numba")


def _script(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _help(command: list[str], capsys) -> str:
    with pytest.raises(SystemExit) as exit_:
        cli.main([*command, "--help"])
    assert exit_.value.code == 0
    return capsys.readouterr().out


def test_the_top_help_lists_every_command_and_the_exit_codes_and_imports_nothing_heavy():
    code = (
        "import sys\nfrom baselines.cli import build_parser\nbuild_parser().format_help()\n"
        f"print([m for m in {HEAVY!r} if m in sys.modules])"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    result = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    assert result.stdout.strip() == "[]"
    result = subprocess.run(
        [sys.executable, "-m", "baselines", "--help"], env=env, capture_output=True, text=True
    )
    assert result.returncode == 0
    for command in cli.COMMANDS:
        assert f"    {command}" in result.stdout
    for code, meaning in errors.EXIT_CODES.items():
        assert f"{code:3d}  {meaning}" in result.stdout


@pytest.mark.parametrize("command", sorted(DEFAULTS))
def test_each_subcommand_help_shows_its_defaults(command, capsys):
    if command == "train":
        pytest.importorskip("stable_baselines3")
    text = _help([command], capsys)
    assert text.startswith(f"usage: basket-throw {command}")
    assert DEFAULTS[command] in " ".join(text.split())
    assert "exit codes:" in text and "--debug" in text


@pytest.mark.parametrize("name", sorted(set(SCRIPTS) - {"train_rl"}))
def test_the_scripts_are_the_subcommands(name, capsys):
    with pytest.raises(SystemExit) as exit_:
        _script(name).main(["--help"])
    assert exit_.value.code == 0
    assert capsys.readouterr().out.startswith(f"usage: basket-throw {SCRIPTS[name]}")


def test_the_exit_codes_are_the_documented_ones():
    assert errors.OUTPUT_BUSY == outputs.LOCKED_EXIT_STATUS
    documented = (ROOT / "docs" / "cli.md").read_text()
    for code, meaning in errors.EXIT_CODES.items():
        assert f"| {code} | {meaning} |" in documented
    assert errors.exit_code(RuntimeError("a bug")) is None


def _one_line(err: str, command: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"basket-throw {command}: error: "), err
    return lines[0]


def test_a_bad_agent_file_is_one_line_and_exit_3_and_debug_adds_the_traceback(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    (tmp_path / "agent.pt").write_bytes(b"not a weights file")
    (tmp_path / "agent.json").write_text("{not json")
    argv = ["compare", "--agent", str(tmp_path / "agent.pt"), "--out", str(tmp_path / "o")]
    argv += ["--n-goals", "2", "--no-learning"]
    assert cli.main(argv) == errors.BAD_FILE
    line = _one_line(capsys.readouterr().err, "compare")
    assert "agent" in line and "Traceback" not in line
    assert cli.main(["--debug", *argv]) == errors.BAD_FILE
    err = capsys.readouterr().err
    assert err.startswith("Traceback") and err.strip().splitlines()[-1] == line


def test_an_output_folder_that_cannot_be_written_is_one_line_and_exit_4(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the output folder's parent should be")
    argv = ["compare", "--no-agent", "--no-learning", "--n-goals", "2"]
    assert cli.main([*argv, "--out", str(blocker / "out")]) == errors.OUTPUT_UNWRITABLE
    assert str(blocker) in _one_line(capsys.readouterr().err, "compare")
    read_only = tmp_path / "read_only"
    read_only.mkdir()
    read_only.chmod(0o500)
    try:
        if os.access(read_only, os.W_OK):  # root writes anyway
            pytest.skip("this user can write to read-only folders")
        assert cli.main([*argv, "--out", str(read_only)]) == errors.OUTPUT_UNWRITABLE
        assert "Permission denied" in _one_line(capsys.readouterr().err, "compare")
    finally:
        read_only.chmod(0o700)


def test_a_corrupt_library_file_is_one_line_and_exit_3(tmp_path, capsys):
    from baselines.experiments.learning import LearningSettings

    out = tmp_path / "run"
    out.mkdir()
    settings = LearningSettings(start_grid=1.0, seed=0, round_size=50, n_held_out=500)
    (out / "settings.json").write_text(json.dumps({"learning": settings.to_dict()}))
    (out / "state.json").write_text(json.dumps({"throws": 0, "rounds": 0, "curve": []}))
    (out / "start_library.npz").write_bytes(b"PK\x03\x04 cut short")
    argv = ["learn", "--throws", "50", "--out", str(out), "--threads", "1"]
    assert cli.main(argv) == errors.BAD_FILE
    assert "start_library.npz" in _one_line(capsys.readouterr().err, "learn")


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    assert cli.main(["probe-residual", "--n-goals", "0", "--out", str(tmp_path)]) == 2
    assert "--n-goals" in _one_line(capsys.readouterr().err, "probe-residual")
    assert cli.main(["fuzz", "--n", "0"]) == errors.BAD_INPUT
    _one_line(capsys.readouterr().err, "fuzz")
    pytest.importorskip("stable_baselines3")
    argv = ["train", "--timesteps", "0", "--out", str(tmp_path / "t")]
    assert cli.main(argv) == errors.BAD_INPUT  # TrainConfig's own check
    assert "total_timesteps" in _one_line(capsys.readouterr().err, "train")


def _failing(monkeypatch, error: BaseException) -> None:
    """Make ``probe-residual``'s job raise ``error``."""

    def run(args):
        raise error

    monkeypatch.setattr("baselines.cli.probe_residual.run", run)


def test_a_missing_extra_names_the_extra_to_install(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "torch", None)  # import torch fails

    def run(args):
        import torch  # noqa: F401

    monkeypatch.setattr("baselines.cli.probe_residual.run", run)
    assert cli.main(["probe-residual", "--out", str(tmp_path)]) == errors.MISSING_EXTRA
    line = _one_line(capsys.readouterr().err, "probe-residual")
    assert 'pip install "basket-throw[rl]"' in line
    # checked before any work: the comparison's figures need the plots extra
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    argv = ["compare", "--no-agent", "--out", str(tmp_path / "c")]
    assert cli.main(argv) == errors.MISSING_EXTRA
    assert '"basket-throw[plots]"' in _one_line(capsys.readouterr().err, "compare")
    assert not (tmp_path / "c").exists()


def test_interrupts_locks_and_bugs(monkeypatch, tmp_path, capsys):
    _failing(monkeypatch, KeyboardInterrupt())
    assert cli.main(["probe-residual"]) == errors.INTERRUPTED
    assert _one_line(capsys.readouterr().err, "probe-residual").endswith("error: interrupted")
    _failing(monkeypatch, outputs.OutputLockedError("results is in use by another run"))
    assert cli.main(["probe-residual"]) == errors.OUTPUT_BUSY
    _one_line(capsys.readouterr().err, "probe-residual")
    _failing(monkeypatch, RuntimeError("a bug"))  # not a project error: its traceback
    with pytest.raises(RuntimeError, match="a bug"):
        cli.main(["probe-residual"])


def test_fuzz_refuses_every_hostile_agent_file(tmp_path):
    """The bombs of baselines.rl.hostile_agents are in the fuzz run, and all refused."""
    out = tmp_path / "fuzz.json"
    assert cli.main(["fuzz", "--n", "20", "--seed", "1", "--out", str(out)]) == 0
    figures = json.loads(out.read_text())["entry_points"]
    bombs = figures["hostile agent files (bombs)"]
    assert bombs["tried"] == 6 and bombs["refused"] == {"ValueError": 6}
    assert all(entry["failures"] == 0 for entry in figures.values())
