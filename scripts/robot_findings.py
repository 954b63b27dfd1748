"""``basket-throw robot-findings`` (baselines/cli/robot_findings.py), with the same flags."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's packages
from baselines.cli import script_main

main = script_main("robot-findings")

if __name__ == "__main__":
    raise SystemExit(main())
