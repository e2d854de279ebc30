"""A class-(1) file's own tuning targets (``system.targets``, docs/design.md §9).

``ums-control tune`` scores a class-(1) file against the targets the file states (the
two-mass: the ACC benchmark's 15 s and |u| <= 1 N), the FJM's where it states none
(``fjm_class1``); the schema refuses an unknown or non-positive target with one line.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from ums_control.config import ConfigError, load_scenario
from ums_control.core.tuning_targets import FJMTargets

REPO = Path(__file__).resolve().parents[2]


def _metrics(**values: float) -> dict[str, np.ndarray]:
    base = {"settling_time": 3.0, "overshoot_pct": 4.0, "peak_effort": 0.8, "e3_max": 0.001,
            "e3_rms": 0.001, "effort_tv_ss": 1.0}  # fmt: skip
    base.update(values)
    return {k: np.array([v]) for k, v in base.items()}


def _file_targets(name: str) -> dict[str, float]:
    doc = yaml.safe_load((REPO / "config" / f"{name}.yaml").read_text(encoding="utf-8"))
    return dict(doc["/**"]["ros__parameters"]["system"].get("targets", {}))


@pytest.mark.parametrize("name", ["twomass_pbsmo_pbhsmc", "tora_pbsmo_pbhsmc",
                                  "ballbeam_pbsmo_pbhsmc"])  # fmt: skip
def test_a_class1_tune_scores_against_the_files_targets(name: str) -> None:
    from ums_control.studies.tune import _tuning_for

    stated = _file_targets(name)
    assert set(stated) == {"settling_time", "overshoot", "peak_effort", "effort_tv_rate"}
    sf = load_scenario(name)
    spec = _tuning_for(sf)
    ratios = spec.ratios(_metrics(), 30.0, 1e-3)
    assert float(ratios["settling"][0]) == pytest.approx(3.0 / stated["settling_time"])
    assert float(ratios["overshoot"][0]) == pytest.approx(4.0 / stated["overshoot"])
    assert float(ratios["peak_effort"][0]) == pytest.approx(0.8 / stated["peak_effort"])
    assert spec.targets().effort_tv_rate == stated["effort_tv_rate"]
    # the first-command check uses the file's peak target too
    check = spec.constraints(sf.scenario, sf.scenario.controller, sf.scenario.observer, True)
    over = abs(check["first_command"]) > stated["peak_effort"]
    assert any("first command" in f for f in check["failed"]) == over


def test_the_chattering_preference_uses_the_files_rate() -> None:
    from ums_control.studies.tune import _score, _tuning_for

    sf = load_scenario("twomass_pbsmo_pbhsmc")
    spec = _tuning_for(sf)
    (cond,) = spec.conditions(range(1))[:1]
    rate = _file_targets("twomass_pbsmo_pbhsmc")["effort_tv_rate"]
    # TV over [5 s, 30 s] at 2x the file's rate: 0.1 * (2 - 1) above the targets' ratio
    run = {k: float(v[0]) for k, v in _metrics(effort_tv_ss=2 * rate * 25.0).items()}
    ev = _score(spec, [cond], [[run]], 30.0, 1e-3)
    assert ev.score == pytest.approx(ev.targets + 0.1)


def test_without_targets_a_class1_file_has_the_fjms() -> None:
    from ums_control.studies.tune import _tuning_for

    sf = load_scenario("fjm_class1")
    assert sf.scenario.targets == FJMTargets()
    ratios = _tuning_for(sf).ratios(_metrics(), 30.0, 1e-3)
    assert float(ratios["peak_effort"][0]) == pytest.approx(0.8 / 25.0)


def _with_targets(tmp_path: Path, targets: dict[str, object]) -> Path:
    doc = yaml.safe_load((REPO / "config" / "fjm_class1.yaml").read_text(encoding="utf-8"))
    doc["/**"]["ros__parameters"]["system"]["targets"] = targets
    path = tmp_path / "with_targets.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


def test_a_file_states_its_targets_nested_as_ros_reads_them(tmp_path: Path) -> None:
    sf = load_scenario(_with_targets(tmp_path, {"settling_time": 7.0, "peak_effort": 3.0}))
    assert sf.scenario.targets == FJMTargets(settling=7.0, peak_effort=3.0)


@pytest.mark.parametrize(
    ("targets", "message"),
    [
        ({"settling": 7.0}, "system.targets.settling: unknown common parameter"),
        ({"peak_effort": 0.0}, "system.targets.peak_effort: must be > 0"),
        ({"overshoot": "small"}, "system.targets.overshoot: expected a number"),
    ],
)
def test_a_bad_target_is_one_line_naming_the_key(
    tmp_path: Path, targets: dict[str, object], message: str
) -> None:
    with pytest.raises(ConfigError) as info:
        load_scenario(_with_targets(tmp_path, targets))
    text = str(info.value)
    assert message in text and "\n" not in text
    if "unknown" in message:
        assert "did you mean" in text and "system.targets.settling_time" in text


def test_the_first_command_check_uses_the_files_peak_target() -> None:
    import dataclasses

    from ums_control.studies.tune import _tuning_of

    sf = load_scenario("twomass_pbsmo_pbhsmc")
    scn, ctl, obs = sf.scenario, sf.scenario.controller, sf.scenario.observer
    bind = _tuning_of("class1").bind
    assert bind is not None
    u0 = abs(bind(scn).constraints(scn, ctl, obs, True)["first_command"])  # type: ignore[misc]
    assert u0 > 0.0
    for peak, fails in ((u0 / 2, True), (2 * u0, False)):
        mine = dataclasses.replace(scn, targets=FJMTargets(peak_effort=peak))
        check = bind(mine).constraints(mine, ctl, obs, True)  # type: ignore[misc]
        assert any(f.startswith("first command") for f in check["failed"]) == fails, check
