"""Fuzzing the public entry points with random and hostile inputs, counted.

    basket-throw fuzz --n 2000 --seed 0 --out results/fuzz.json

Every entry point gets ``--n`` tries (library fits ``--n / 20``: each selects common
knots). A try ends in one of three ways:

- accepted, and the result is checked (finite numbers, observations inside
  ``observation_space``, durations > 0, release phases in (0, 1), every example's fit
  within 1 cm of the true movement between its samples);
- refused with one of the entry point's documented exceptions, counted by type;
- a failure: any other exception, a result that breaks those checks, an input that must be
  refused but was accepted (a goal outside the hull, a basket outside the area, a
  duplicated goal, one example), or one that must be accepted but was refused (an in-box
  action, a goal inside the hull).

Prints the figures and writes them as JSON (with the peak resident memory); exits with
status 1 if anything failed. (``python scripts/fuzz.py`` takes the same flags.)
"""

from __future__ import annotations

import argparse
from pathlib import Path

from baselines.cli.errors import FAILED, CommandError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``basket-throw fuzz``."""
    parser.add_argument("--n", type=int, default=1000, help="tries per entry point (fits: n/20)")
    parser.add_argument("--seed", type=int, default=0, help="seed of every random draw")
    parser.add_argument("--out", type=Path, default=None, help="JSON file for the figures")


def run(args: argparse.Namespace) -> int:
    """Fuzz, print and write the figures; return 1 if anything failed, else 0."""
    import json
    import resource
    import tempfile
    import time

    import numpy as np

    from baselines.cli.fuzzing import fuzz_env, fuzz_fits, fuzz_library_files, fuzz_synthesizers
    from baselines.cli.fuzzing_agents import fuzz_agent_files

    if args.n < 1:
        raise CommandError("--n must be positive")
    streams = np.random.default_rng(args.seed).spawn(5)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as folder, np.errstate(all="ignore"):
        tallies = fuzz_library_files(streams[0], args.n, Path(folder))
        after_files = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        tallies += fuzz_env(streams[1], args.n)
        tallies += fuzz_synthesizers(streams[2], args.n)
        tallies += fuzz_fits(streams[3], max(1, args.n // 20))
        tallies += fuzz_agent_files(streams[4], args.n, Path(folder))
    figures = {
        "command": args.command_line,
        "seconds": round(time.perf_counter() - started, 1),
        "peak_rss_mib_after_library_files": round(after_files, 1),
        "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "entry_points": {t.name: t.figures() for t in tallies},
    }
    print(f"{'entry point':42s} {'tried':>6s} {'accepted':>8s} {'failures':>8s}  refused")
    for t in tallies:
        refused = ", ".join(f"{k} {v}" for k, v in sorted(t.refused.items())) or "-"
        print(f"{t.name:42s} {t.tried:6d} {t.accepted:8d} {len(t.failures):8d}  {refused}")
        for failure in t.failures[:5]:
            print(f"    FAILURE {failure}")
    print(f"{figures['seconds']} s; peak RSS {figures['peak_rss_mib']} MiB "
          f"({after_files:.0f} MiB after the library files)")  # fmt: skip
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(figures, indent=2) + "\n")
    return FAILED if any(t.failures for t in tallies) else 0
