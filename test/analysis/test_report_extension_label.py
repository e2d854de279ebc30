"""A run with the integral surface is labelled "extension (not in the paper)" in the report
(table columns, figure legends, captions; issue 24 item 4), a paper run is not."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ums_control.analysis.report import EXTENSION_SUFFIX, report
from ums_control.config import load_scenario
from ums_control.core.sim_result import SimResult
from ums_control.core.simulate import simulate


def test_report_labels_the_extension(tmp_path: Path) -> None:
    scn = load_scenario("fjm_integral").scenario
    off = dataclasses.replace(
        scn,
        controller=dataclasses.replace(scn.controller, integral_gain=0.0),  # type: ignore[arg-type]
    )
    on_run = simulate(scn, duration=1.0)
    on_run.save_npz(tmp_path / "on.npz")  # as a user gives it: a file, its meta only
    res = report([tmp_path / "on.npz", simulate(off, duration=1.0)], tmp_path / "out")
    table = res.table_md.read_text(encoding="utf-8")
    assert f"on{EXTENSION_SUFFIX}" in table
    assert table.count(EXTENSION_SUFFIX) == 1  # the run without it is not labelled
    loaded = SimResult.load_npz(tmp_path / "on.npz")
    assert "extension (not in the paper)" in loaded.meta["extension"]
