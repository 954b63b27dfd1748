"""The README and docs/ against the files they cite: the headline table equals the main
job's committed output, the curve and fuzz tables equal the files they come from, every
relative link resolves, and the README stays a front door (short, no in-house history, the
CI's test command verbatim)."""

import csv
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))
COMPARE_CSV = ROOT / "docs" / "results" / "compare" / "compare.csv"
ROBOT_COMPARE = ROOT / "docs" / "results" / "compare_robot"
AGENTS = ROOT / "baselines" / "agents"
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
TEST_COMMAND = 'pip install -e ".[rl,plots,fast,dev,study]" && MUJOCO_GL=egl python -m pytest -q'


def table_after(text: str, marker: str) -> list[list[str]]:
    """The cells of the markdown table that follows the line holding ``marker`` (header
    and separator rows dropped)."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if marker in line) + 1
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        rows.append([cell.strip() for cell in line.strip().strip("|").split("|")])
    assert len(rows) > 2, f"no table after {marker!r}"
    return rows[2:]


def csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def test_the_headline_table_is_the_committed_comparison():
    rows = table_after(README.read_text(), "headline table: docs/results/compare/compare.csv")
    committed = csv_rows(COMPARE_CSV)
    assert [r[0] for r in rows] == [c["policy"] for c in committed]
    on_robot = {
        c["policy"]: float(c["mean_error_cm"]) for c in csv_rows(ROBOT_COMPARE / "compare.csv")
    }
    for row, c in zip(rows, committed, strict=True):
        mean, success, learned_from, robot = row[1:]
        assert float(mean) == round(float(c["mean_error_cm"]), 2), row
        assert success == f"{float(c['success_rate']) * 100:.1f} %", row
        assert learned_from == c["learned_from"], row
        # the robot's column: as designed / coached for a synthesizer, else the same policy
        cells = [on_robot[c["policy"]]]
        if f"{c['policy']} (coached)" in on_robot:
            cells.append(on_robot[f"{c['policy']} (coached)"])
        assert robot == " / ".join(f"{v:.2f}" for v in cells), row


def test_the_readme_states_the_robots_committed_noise_floor():
    floor = json.loads((ROBOT_COMPARE / "compare.json").read_text())["noise_floor_cm"]
    assert f"noise floor of {floor:.2f} cm" in README.read_text()


def test_the_shipped_agents_curve_table_is_their_curve_files():
    rows = table_after((ROOT / "docs" / "her.md").read_text(), "curve table:")
    header = ["5k", "10k", "15k", "20k", "25k", "30k", "35k", "40k", "45k", "50k"]
    throws = [int(h[:-1]) * 1000 for h in header]
    for row in rows:
        agent = row[0].strip("`")
        curve = {
            int(r["timesteps"]): float(r["mean_error_cm"])
            for r in csv_rows(AGENTS / f"{agent}_curve.csv")
        }
        for t, cell in zip(throws, row[1:], strict=True):
            if cell:
                assert float(cell) == round(curve[t], 1), (agent, t, cell)
            else:
                assert t not in curve, (agent, t)
    assert len(rows) == 3


def test_the_fuzz_table_is_the_committed_fuzz_run():
    rows = table_after((ROOT / "docs" / "fuzz.md").read_text(), "fuzz table:")
    committed = json.loads((ROOT / "docs" / "results" / "fuzz.json").read_text())
    entry_points = committed["entry_points"]
    assert [r[0].strip("`") for r in rows] == list(entry_points)
    for name, tried, accepted, refused, failures in rows:
        e = entry_points[name.strip("`")]
        assert (int(tried), int(accepted), int(failures)) == (
            e["tried"],
            e["accepted"],
            e["failures"],
        ), name
        assert refused == (", ".join(f"{k} {v}" for k, v in e["refused"].items()) or "-")


def heading_anchors(path: Path) -> set[str]:
    """GitHub's anchors of a markdown file's headings."""
    anchors = set()
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            title = line.lstrip("#").strip().lower()
            anchors.add(re.sub(r"[^\w\- ]", "", title).replace(" ", "-"))
    return anchors


@pytest.mark.parametrize("page", [README, *DOCS], ids=lambda p: p.name)
def test_every_relative_link_points_to_an_existing_file(page):
    broken = []
    for target in LINK.findall(page.read_text()):
        if re.match(r"[a-z]+:", target):
            continue  # http(s), mailto: not the repository's
        file, _, anchor = target.partition("#")
        path = (page.parent / file).resolve() if file else page
        if not path.exists():
            broken.append(target)
        elif anchor and path.suffix == ".md" and anchor not in heading_anchors(path):
            broken.append(target)
    assert not broken, f"{page.name}: {broken}"


def test_the_readme_is_a_short_front_door():
    text = README.read_text()
    lines = text.splitlines()
    assert len(lines) <= 250
    long = [i + 1 for i, line in enumerate(lines) if len(line) > 100 and not line.startswith("|")]
    assert not long, f"README lines over 100 characters: {long}"
    assert TEST_COMMAND in lines  # .ci/run runs it verbatim
    assert TEST_COMMAND in (ROOT / ".ci" / "run").read_text()
    assert not re.search(r"\b[0-9a-f]{7,40}\b", text), "a commit hash"
    assert not re.search(r"moonshot|the issue", text, re.IGNORECASE)
    images = re.findall(r"!\[", text)
    assert len(images) <= 1
