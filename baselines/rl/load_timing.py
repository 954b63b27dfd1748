"""How long a shipped agent takes to load and to act in a fresh process.

``python -m baselines.rl.load_timing`` prints, per shipped agent, the seconds of
``import torch``, of importing :mod:`baselines.rl.agent` and loading the agent (after
torch), of its first ``predict`` of one basket, and the process's peak RSS, each agent in
a fresh Python process, then the steps of loading the default agent
(:func:`import_split`); ``docs/rl.md`` reports them, with the load average.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

__all__ = ["import_split", "load_timings", "main"]

_PROBE = """
import json, resource, sys, time
c0, t0 = time.process_time(), time.perf_counter()
import torch
c1, t1 = time.process_time(), time.perf_counter()
import numpy as np
from baselines.rl import agent
a = agent.load(sys.argv[1])
c2, t2 = time.process_time(), time.perf_counter()
a.predict(np.array([[3.0, 1.0]], dtype=np.float32))
c3, t3 = time.process_time(), time.perf_counter()
print(json.dumps(dict(torch_s=t1 - t0, load_s=t2 - t1, first_predict_s=t3 - t2,
                      torch_cpu_s=c1 - c0, load_cpu_s=c2 - c1, first_predict_cpu_s=c3 - c2,
                      rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                      sb3="stable_baselines3" in sys.modules, numba="numba" in sys.modules,
                      mujoco="mujoco" in sys.modules)))
"""


_SPLIT = """
import json, sys, time
def now(): return time.perf_counter(), time.process_time()
marks = [now()]
import torch
marks.append(now())
import gymnasium, numpy
marks.append(now())
import throw_env.codec
marks.append(now())
from baselines.rl import agent
marks.append(now())
agent.load(sys.argv[1])
marks.append(now())
steps = ["import torch", "gymnasium, numpy", "throw_env.codec (scipy, synthesis)",
         "the rest of baselines.rl.agent", "load()"]
print(json.dumps({s: [b[0] - a[0], b[1] - a[1]] for s, a, b in zip(steps, marks, marks[1:])}))
"""


def _env() -> dict[str, str]:
    root = str(Path(__file__).parents[2])
    return {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")])),
    }


def import_split(path: str | Path) -> dict[str, list[float]]:
    """(wall, CPU) seconds of each step of loading the agent ``path`` in a fresh process:
    ``import torch``, Gymnasium and numpy, ``throw_env.codec`` (which imports scipy and the
    ``synthesis`` package), the rest of :mod:`baselines.rl.agent`, ``load()``."""
    out = subprocess.run(
        [sys.executable, "-c", _SPLIT, str(path)],
        capture_output=True,
        text=True,
        env=_env(),
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def load_timings(repeats: int = 1) -> list[dict]:
    """One row per shipped agent and repeat: its name, ``torch_s`` (``import torch``),
    ``load_s`` (importing the loader and ``load()``, after torch), ``first_predict_s``
    (one basket), each in wall-clock seconds and as ``*_cpu_s`` (the process's CPU time,
    ``time.process_time``: less dependent on what else the machine runs), ``rss_mb`` (peak
    RSS) and whether SB3, numba or MuJoCo were imported."""
    from baselines.rl.agent import shipped_agent_paths

    root = str(Path(__file__).parents[2])
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")])),
    }
    rows = []
    for _ in range(repeats):
        for path in shipped_agent_paths():
            out = subprocess.run(
                [sys.executable, "-c", _PROBE, str(path)],
                capture_output=True,
                text=True,
                env=env,
                check=True,
            )
            rows.append({"agent": path.stem, **json.loads(out.stdout.strip().splitlines()[-1])})
    return rows


def main() -> int:
    """Print :func:`load_timings` (3 repeats) as a markdown table, with the load average."""
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(
        "| agent | import torch: wall / CPU (s) | import + load: wall / CPU (s) | "
        "first predict: wall / CPU (s) | peak RSS (MB) |"
    )
    print("|---|---|---|---|---|")
    for r in load_timings(3):
        print(
            f"| {r['agent']} | {r['torch_s']:.2f} / {r['torch_cpu_s']:.2f} | {r['load_s']:.2f} / "
            f"{r['load_cpu_s']:.2f} | {r['first_predict_s']:.3f} / {r['first_predict_cpu_s']:.3f} "
            f"| {r['rss_mb']:.0f} |"
            + (" (SB3/numba/MuJoCo imported)" if r["sb3"] or r["numba"] or r["mujoco"] else "")
        )
    from baselines.rl.agent import shipped_agent_path

    print(f"\nthe steps of loading {shipped_agent_path().name} (wall / CPU s), 3 runs:")
    for _ in range(3):
        split = import_split(shipped_agent_path())
        print(" | ".join(f"{k} {w:.2f} / {c:.2f}" for k, (w, c) in split.items()))
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
