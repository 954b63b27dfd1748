"""What a fresh interpreter imports: the cold-start tests' probe."""

import json
import subprocess
import sys


def imported_packages(code: str, packages: tuple[str, ...]) -> list[str]:
    """Which of the top-level ``packages`` a fresh interpreter has imported after running
    ``code`` (sorted)."""
    probe = (
        f"{code}\nimport json, sys\n"
        f"print(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}} & {set(packages)!r})))"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)
