#!/usr/bin/env python
"""Speed benchmarks, printed as figures with the machine they ran on.

    python scripts/benchmark.py --synthesis --out results/benchmark

--synthesis: LWR ``fit`` (common knots included) on 45 and 153 Cartesian examples, one
``synthesize`` call, ``synthesize_batch`` over the 13041 test goals (with the compiled
kernels when numba is installed, and with the numpy engine for comparison), and a
brute-force sparse solve of Eq. 6 (what the paper did in Matlab) for the ratio. The
compiled kernels are compiled (or loaded from numba's cache) before timing.

--env: ``BasketThrow-v0`` throws per second on one core (reset + step of LWR-synthesized
actions), the same number of bare ``mj_step`` calls on the env's own model (the physical
limit), their ratio, and the 13041-throw physics evaluation on all cores.

Writes --out/benchmark.json atomically; a second run on the same --out refuses while the
first one runs (its timings would disturb each other).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from collections.abc import Callable
from importlib import metadata
from pathlib import Path

import numpy as np
import scipy

from baselines.outputs import run_locked, write_json
from synthesis._reference import brute_force_lwr
from synthesis.engine import compiled_kernels
from synthesis.lwr import LWRSynthesizer
from throw_env.demos import make_library
from throw_env.task import PAPER_AREA


def machine() -> dict:
    """CPU model, core count and library versions."""
    model = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    engine = "numpy" if compiled_kernels() is None else f"numba {metadata.version('numba')}"
    return {
        "cpu": model,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "batch_engine": engine,
    }


def best_of(fn: Callable[[], object], repeats: int) -> float:
    """Fastest wall time (s) of ``repeats`` calls (the least disturbed by other load)."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def synthesis_benchmark(repeats: int = 5) -> dict:
    """Timings of the synthesizer (s), see the module docstring."""
    results: dict[str, float] = {}
    goals = PAPER_AREA.test_grid()
    rng = np.random.default_rng(0)
    singles = PAPER_AREA.sample(rng, 500)
    for grid in (0.5, 0.25):
        library = make_library(grid=grid)
        k = library.n_examples
        results[f"fit_{k}_s"] = best_of(lambda lib=library: LWRSynthesizer().fit(lib), 3)
        for local in ("constant", "linear"):
            lwr = LWRSynthesizer(local).fit(library)
            lwr.synthesize(singles[0])
            per_call = best_of(lambda s=lwr: [s.synthesize(q) for q in singles], repeats)
            results[f"synthesize_{local}_{k}_us"] = per_call / len(singles) * 1e6
            lwr.synthesize_batch(goals[:1])  # compile the kernels (or load them from the cache)
            results[f"batch_{local}_{k}_13041_ms"] = (
                best_of(lambda s=lwr: s.synthesize_batch(goals), repeats) * 1e3
            )
            results[f"batch_{local}_{k}_13041_numpy_engine_ms"] = (
                best_of(lambda s=lwr: s.synthesize_batch(goals, engine="numpy"), repeats) * 1e3
            )
        plain = LWRSynthesizer(velocities=False).fit(library)
        brute = best_of(
            lambda s=plain, lib=library: [
                brute_force_lwr(lib, s.knots, s.weights(q)) for q in singles[:20]
            ],
            1,
        )
        results[f"brute_force_{k}_us"] = brute / 20 * 1e6
        single_plain = best_of(lambda s=plain: [s.synthesize(q) for q in singles], repeats)
        results[f"brute_force_ratio_{k}"] = brute / 20 / (single_plain / len(singles))
    return results


def env_benchmark(n_throws: int = 300) -> dict:
    """Env cost per throw against a bare ``mj_step`` loop, and the 13041-throw evaluation."""
    import gymnasium as gym
    import mujoco

    import throw_env  # noqa: F401  (registers the env)
    from throw_env.batch import evaluate_movements
    from throw_env.control import load_model

    library = make_library(grid=0.5, space="joint")
    lwr = LWRSynthesizer().fit(library)
    env = gym.make("BasketThrow-v0").unwrapped
    goals = PAPER_AREA.sample(np.random.default_rng(0), n_throws)
    actions = [env.codec.encode(lwr.synthesize(goal)) for goal in goals]

    def run_env() -> None:
        for goal, action in zip(goals, actions, strict=True):
            env.reset(options={"basket": tuple(goal)})
            env.step(action)

    run_env()
    env_s = best_of(run_env, 3)
    batch = lwr.synthesize_batch(goals)
    n_steps = int(
        evaluate_movements(
            goals,
            batch.coefficients,
            batch.durations,
            batch.release_phases,
            batch.knots,
            n_workers=1,
        ).n_steps.sum()
    )
    model = load_model()
    data = mujoco.MjData(model)

    def bare() -> None:
        mujoco.mj_resetData(model, data)
        for _ in range(n_steps):
            mujoco.mj_step(model, data)

    bare_s = best_of(bare, 3)
    grid = PAPER_AREA.test_grid()
    full = lwr.synthesize_batch(grid)
    start = time.perf_counter()
    evaluate_movements(grid, full.coefficients, full.durations, full.release_phases, full.knots)
    grid_s = time.perf_counter() - start
    return {
        "env_throws_per_s_one_core": n_throws / env_s,
        "env_ms_per_throw": env_s / n_throws * 1e3,
        "steps_per_throw": n_steps / n_throws,
        "bare_mj_step_ms_per_throw": bare_s / n_throws * 1e3,
        "env_over_bare_mj_step": env_s / bare_s,
        "physics_13041_throws_s": grid_s,
    }


def main(argv: list[str] | None = None) -> int:
    """Parse arguments and benchmark under the lock of --out; return the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--synthesis", action="store_true", help="benchmark the synthesizer")
    parser.add_argument("--env", action="store_true", help="benchmark the environment")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", type=Path, default=Path("results/benchmark"))
    args = parser.parse_args(argv)
    if not (args.synthesis or args.env):
        parser.error("choose at least one benchmark: --synthesis and/or --env")
    return run_locked(args.out, lambda: benchmark(args))


def benchmark(args: argparse.Namespace) -> int:
    """Run the benchmarks the parsed ``args`` choose, print and write them; return 0."""
    report = {"machine": machine()}
    if args.synthesis:
        report["synthesis"] = synthesis_benchmark(args.repeats)
    if args.env:
        report["env"] = env_benchmark()
    print(f"machine: {report['machine']}")
    for section, figures in report.items():
        if section == "machine":
            continue
        print(f"[{section}]")
        for name, value in figures.items():
            print(f"  {name:36s} {value:12.3f}")
    path = write_json(args.out / "benchmark.json", report)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
