"""docs/systems.md's table of the shipped systems is what its command generates.

The section between ``<!-- BEGIN systems table`` and ``<!-- END systems table -->`` must
equal, character for character, what
``ums-control systems-table --readme docs/systems.md`` would write: four
offline runs of 30 s (about 4 s of CPU; the full duration, because the steady window of
docs/design.md §4 is [5 s, T]). Whoever changes a shipped file's gains, a plant or a metric
regenerates it with that command.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from _repo import REPO

from ums_control import cli
from ums_control.analysis import systems_table as st
from ums_control.analysis.sections import check_section

PAGE = REPO / "docs" / "systems.md"


def test_committed_table_equals_the_generated_one() -> None:
    doc, start, stop = check_section(PAGE, st.BEGIN, st.END)
    committed = doc[start : stop + len(st.END)]
    assert committed == st.render(st.systems_table())


def test_table_has_a_row_per_file_and_the_simulators_metric_names() -> None:
    rows = st.systems_table(["tora_pbsmo_pbhsmc"])
    text = st.render(rows)
    assert text.startswith(st.BEGIN) and text.endswith(st.END)
    assert text.count("| `") == 1 and "| `tora_pbsmo_pbhsmc` | tora |" in text
    assert {k for k, _ in st.COLUMNS} <= set(rows[0])
    assert set(st.FILES) == {
        "fjm_pbsmo_pbhsmc",
        *(p.stem for p in (REPO / "config").glob("*_pbsmo_pbhsmc.yaml") if "fjm" not in p.stem),
    }


def test_the_command_rewrites_only_its_section(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(st, "FILES", ("ballbeam_pbsmo_pbhsmc",))  # one run, not four
    page = tmp_path / "page.md"
    page.write_text(f"before\n{st.BEGIN}\nold\n{st.END}\nafter\n", encoding="utf-8")
    assert cli.main(["systems-table", "--readme", str(page)]) == 0
    text = page.read_text(encoding="utf-8")
    assert text.startswith("before\n" + st.BEGIN) and text.endswith(st.END + "\nafter\n")
    assert "old" not in text and "| `ballbeam_pbsmo_pbhsmc` |" in text
    capsys.readouterr()
    page.write_text("no markers\n", encoding="utf-8")
    assert cli.main(["systems-table", "--readme", str(page)]) == 2  # before any run
    assert capsys.readouterr().err.startswith(f"error: {page}: markers")
