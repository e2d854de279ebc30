"""docs/parameters.md's table of every parameter is the one ``ums-control params-table`` renders.

The table is generated from :data:`ums_control.params.SCHEMA` (one row per parameter);
a row added, dropped or changed in the code without ``ums-control params-table --readme
docs/parameters.md`` fails here.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from _repo import REPO

from ums_control.cli.main import main
from ums_control.params import SCHEMA, render

DOC = REPO / "docs" / "parameters.md"


def committed_section(path: Path) -> str:
    """The text of ``path`` from the BEGIN marker to the END marker, both included."""
    doc = path.read_text(encoding="utf-8")
    start = doc.index(render.BEGIN.split(" (")[0])
    stop = doc.index(render.END) + len(render.END)
    return doc[start:stop]


def test_committed_table_is_the_generated_one() -> None:
    """Regenerate with ``ums-control params-table --readme docs/parameters.md``."""
    assert committed_section(DOC) == render.render_table(), (
        "docs/parameters.md is stale: run `ums-control params-table --readme docs/parameters.md`"
    )


def test_every_row_is_one_table_line() -> None:
    """One line per row of the table, in its order, each naming the parameter first."""
    lines = [ln for ln in render.render_table().splitlines() if ln.startswith("| `")]
    assert [ln.split("`")[1] for ln in lines] == [s.name for s in SCHEMA]


def test_write_rewrites_only_the_section(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--readme`` replaces a stale table between the markers; the rest stays."""
    doc = tmp_path / "p.md"
    doc.write_text(f"# before\n\n{render.BEGIN}\n| stale |\n{render.END}\n\nafter\n")
    assert main(["params-table", "--readme", str(doc)]) == 0
    text = doc.read_text(encoding="utf-8")
    assert text == f"# before\n\n{render.render_table()}\n\nafter\n"
    assert capsys.readouterr().out == f"updated {doc}\n"


def test_write_without_markers_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    doc = tmp_path / "p.md"
    doc.write_text("# no markers\n")
    assert main(["params-table", "--readme", str(doc)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "markers" in err and str(doc) in err
    assert doc.read_text() == "# no markers\n"
