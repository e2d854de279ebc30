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


def test_report_labels_the_disturbance_observer(tmp_path: Path) -> None:
    """The disturbance observer (docs/design.md §1.6): labelled from the run's meta, and from
    a recorded controller section that compensates (a bag's meta has no ``extension``)."""
    on_run = simulate(load_scenario("fjm_robust").scenario, duration=0.3)
    assert "disturbance observer" in on_run.meta["extension"]
    bag_like = SimResult(on_run.model, on_run.signals, {**on_run.meta})
    del bag_like.meta["extension"]
    on_run.save_npz(tmp_path / "dob.npz")
    bag_like.save_npz(tmp_path / "bag.npz")
    res = report([tmp_path / "dob.npz", tmp_path / "bag.npz"], tmp_path / "out")
    table = res.table_md.read_text(encoding="utf-8")
    assert f"dob{EXTENSION_SUFFIX}" in table and f"bag{EXTENSION_SUFFIX}" in table
