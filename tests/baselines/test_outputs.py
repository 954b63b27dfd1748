"""Result files are written atomically, and one run at a time holds an output folder."""

import importlib.util
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from baselines import outputs

ROOT = Path(__file__).resolve().parents[2]


def _holder(out: Path) -> subprocess.Popen:
    """A second process that takes the lock of ``out`` and holds it until its stdin closes."""
    code = textwrap.dedent(
        f"""
        import sys
        from baselines.outputs import output_lock
        with output_lock({str(out)!r}):
            print("held", flush=True)
            sys.stdin.read()
        """
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code],
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout.readline().strip() == "held"
    return proc


def _script(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_failed_write_leaves_the_old_file_and_no_temporary_file(tmp_path):
    path = outputs.write_json(tmp_path / "a" / "r.json", {"x": 1})
    assert path.read_text() == '{\n  "x": 1\n}\n'
    with pytest.raises(RuntimeError), outputs.atomic_path(path) as tmp:
        tmp.write_text("half")
        raise RuntimeError("killed while writing")
    assert path.read_text() == '{\n  "x": 1\n}\n'
    # what a killed writer leaves is recognised by its name, and nothing else
    left = outputs._temp_name(path)
    left.write_text("cut short")
    (tmp_path / "a" / ".hidden").write_text("the user's")
    assert outputs.remove_temporaries(path.parent) == [left] and not left.exists()
    (tmp_path / "a" / ".hidden").unlink()
    outputs.write_bytes(path, b"new")
    assert sorted(p.name for p in path.parent.iterdir()) == ["r.json"]
    assert path.read_bytes() == b"new"
    assert outputs.sha256_file(path) == (
        "11507a0e2f5e69d5dfa40a62a1bd7b6ee57e6bcd85c67c9b8431b36fff21c437"
    )


def test_figures_are_saved_atomically_in_the_format_of_their_suffix(tmp_path):
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot(np.arange(3))
    png = outputs.save_figure(fig, tmp_path / "f.png", dpi=50)
    pdf = outputs.save_figure(fig, tmp_path / "f.pdf")
    plt.close(fig)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and pdf.read_bytes()[:4] == b"%PDF"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.pdf", "f.png"]


def test_a_second_process_on_the_same_folder_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    proc = _holder(out)
    try:
        with (
            pytest.raises(outputs.OutputLockedError, match=f"pid {proc.pid}"),
            outputs.output_lock(out),
        ):
            pass
        status = outputs.run_locked(out, lambda: pytest.fail("ran while another run held out"))
        assert status == outputs.LOCKED_EXIT_STATUS
        assert f"{out} is in use by another run (pid {proc.pid}" in capsys.readouterr().err
        # the scripts refuse before they do anything, with a non-zero exit
        for name, argv in (
            ("compare_policies", ["--no-agent", "--n-goals", "2"]),
            ("train_rl", ["--timesteps", "64"]),
        ):
            assert _script(name).main([*argv, "--out", str(out)]) == outputs.LOCKED_EXIT_STATUS
        assert "in use by another run" in capsys.readouterr().err
        assert sorted(p.name for p in out.iterdir()) == [outputs.LOCK_NAME]
    finally:
        proc.communicate("")
    with outputs.output_lock(out) as lock:  # released: free again, and re-entrant
        with outputs.output_lock(out):
            assert lock.exists()
        assert lock.exists()
    assert not lock.exists()


def test_the_lock_of_a_killed_run_is_taken_over(tmp_path, capsys):
    out = tmp_path / "out"
    proc = _holder(out)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert (out / outputs.LOCK_NAME).exists()
    with outputs.output_lock(out):
        assert f"taking over the lock left by pid {proc.pid}" in capsys.readouterr().err
