#!/usr/bin/env python
"""Speed benchmarks, printed as figures with the machine they ran on.

    python scripts/benchmark.py --synthesis --out results/benchmark

--synthesis: LWR ``fit`` (common knots included) on 45 and 153 Cartesian examples, one
``synthesize`` call, ``synthesize_batch`` over the 13041 test goals, and a brute-force
sparse solve of Eq. 6 (what the paper did in Matlab) for the ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import scipy

from synthesis.lwr import LWRSynthesizer, brute_force_lwr
from throw_env.demos import PAPER_AREA, make_library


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
    return {"cpu": model, "cores": os.cpu_count(), "python": platform.python_version(),
            "numpy": np.__version__, "scipy": scipy.__version__}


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
    singles = rng.uniform([1.2, 0.1], [5.2, 2.1], size=(500, 2))
    for grid in (0.5, 0.25):
        library = make_library(grid=grid)
        k = library.n_examples
        results[f"fit_{k}_s"] = best_of(lambda lib=library: LWRSynthesizer().fit(lib), 3)
        for local in ("constant", "linear"):
            lwr = LWRSynthesizer(local).fit(library)
            lwr.synthesize(singles[0])
            per_call = best_of(lambda s=lwr: [s.synthesize(q) for q in singles], repeats)
            results[f"synthesize_{local}_{k}_us"] = per_call / len(singles) * 1e6
            results[f"batch_{local}_{k}_13041_ms"] = (
                best_of(lambda s=lwr: s.synthesize_batch(goals), repeats) * 1e3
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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--synthesis", action="store_true", help="benchmark the synthesizer")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", type=Path, default=Path("results/benchmark"))
    args = parser.parse_args(argv)
    if not args.synthesis:
        parser.error("choose at least one benchmark: --synthesis")
    report = {"machine": machine()}
    if args.synthesis:
        report["synthesis"] = synthesis_benchmark(args.repeats)
    print(f"machine: {report['machine']}")
    for section, figures in report.items():
        if section == "machine":
            continue
        print(f"[{section}]")
        for name, value in figures.items():
            print(f"  {name:36s} {value:12.3f}")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "benchmark.json"
    path.write_text(json.dumps(report, indent=2))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
