"""docs/robustness.md's generated leaderboard is current.

Regenerating it takes minutes (``ums-control leaderboard --readme docs/robustness.md``),
so this test does not rerun it: the section records a digest of everything the table
depends on besides the kernels' code (the rows, their files' text, the perturbation set,
run lengths, disturbance: ``leaderboard.inputs_digest``), and its rows must be the
systems' ``leaderboard`` data. Whoever adds a row, changes a file's gains or the set
regenerates the section with that command.
"""

from __future__ import annotations

import re

from _repo import REPO

from ums_control.analysis.sections import check_section
from ums_control.studies import leaderboard as lb

PAGE = REPO / "docs" / "robustness.md"


def _section(text: str | None = None) -> str:
    if text is None:
        doc, start, stop = check_section(PAGE, lb.BEGIN, lb.END)
        return doc[start : stop + len(lb.END)]
    start, stop = text.find(lb.BEGIN), text.find(lb.END)
    assert start >= 0 and stop > start, "no generated leaderboard section"
    return text[start : stop + len(lb.END)]


def problems(section: str) -> list[str]:
    """What makes a committed section stale or incomplete (empty: current)."""
    out = []
    found = re.search(r"<!-- inputs ([0-9a-f]{16}) -->", section)
    if found is None:
        return ["no inputs digest: regenerate the section"]
    if found.group(1) != lb.inputs_digest():
        out.append("stale: the rows, files or perturbation set changed since it was generated")
    listed = re.findall(r"^\| [^|]+ \| [^|]+ \| `([^`]+)` \|", section, re.MULTILINE)
    want = [r.scenario for r in lb.rows()]
    if listed != want:
        out.append(f"rows {listed} are not the systems' leaderboard {want}")
    return out


def test_the_committed_leaderboard_is_current() -> None:
    assert problems(_section()) == []


def test_a_stale_or_incomplete_section_is_found() -> None:
    section = _section()
    digest = re.search(r"<!-- inputs ([0-9a-f]{16}) -->", section).group(1)  # type: ignore[union-attr]
    stale = section.replace(digest, "0" * 16)
    assert any("stale" in p for p in problems(stale))
    one_row = "\n".join(line for line in section.splitlines() if "`fjm_tuned`" not in line)
    assert any("rows" in p for p in problems(one_row))
    assert problems(section.replace(f"<!-- inputs {digest} -->", "")) != []


def test_the_page_is_linked_from_the_index_and_the_readme() -> None:
    assert "(robustness.md)" in (REPO / "docs" / "index.md").read_text(encoding="utf-8")
    assert "(docs/robustness.md)" in (REPO / "README.md").read_text(encoding="utf-8")
