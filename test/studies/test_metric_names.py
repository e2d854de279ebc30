"""A study names its metrics in the system's units (studies/metric_names.py).

The FJM's are rad and N·m; a class-(1) file's come from its ``system.state_units`` and
``system.effort_unit`` (the two-mass: m and N), never the FJM's, in ``summary.json``,
the figures' axes and the printed summary.
"""

from __future__ import annotations

import json
from pathlib import Path

from ums_control.config import load_scenario
from ums_control.studies import Backend, montecarlo
from ums_control.studies.metric_names import METRIC_AXES, metric_axes, metric_label
from ums_control.studies.outputs import axis_label, write_study


def test_a_class1_files_metrics_carry_its_units() -> None:
    sf = load_scenario("twomass_pbsmo_pbhsmc")
    axes = metric_axes(sf.model, sf.scenario)
    assert axes["e3_rms"] == ("e3 RMS", "m") and axes["iae"][1] == "m·s"
    assert axes["peak_effort"] == ("peak |u|", "N") and axes["effort_tv_ss"][1] == "N"
    assert axes["overshoot_pct"] == ("overshoot of x3", "%")
    assert axes["observer_rms_dq_m"] == ("x̃2 RMS", "m/s")
    assert axis_label("e3_rms", axes) == "e3 RMS [m]"
    assert metric_label("peak_effort", axes) == "peak_effort [N]"


def test_a_dimensionless_coordinate_shows_no_unit() -> None:
    sf = load_scenario("tora_pbsmo_pbhsmc")  # x3 is the normalised cart position
    axes = metric_axes(sf.model, sf.scenario)
    assert axes["e3_rms"] == ("e3 RMS", "") and axes["iae"][1] == "s"
    assert axis_label("e3_rms", axes) == "e3 RMS"
    assert axes["peak_effort"][1] == "rad/s^2"


def test_the_fjms_stay_rad_and_newton_metres() -> None:
    sf = load_scenario("fjm_pbsmo_pbhsmc")
    assert metric_axes(sf.model, sf.scenario) == METRIC_AXES
    assert axis_label("peak_effort") == "peak |u| [N·m]"


def test_a_class1_studys_summary_names_its_units(tmp_path: Path) -> None:
    sf = load_scenario("twomass_pbsmo_pbhsmc")
    res = montecarlo(sf, range(2), backend=Backend(workers=0), duration=0.2)
    write_study(res, tmp_path, figures=False)
    doc = json.loads((tmp_path / "summary.json").read_text(encoding="utf-8"))
    assert doc["metric_axes"]["e3_rms"] == ["e3 RMS", "m"]
    assert doc["metric_axes"]["peak_effort"] == ["peak |u|", "N"]
    assert "N·m" not in json.dumps(doc["metric_axes"], ensure_ascii=False)
