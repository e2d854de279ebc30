"""``ums-control run`` when the plant diverges, and its end-of-run timing line (issue 23).

* :func:`last_error` finds the ERROR line a node logged before it exited, and
  :func:`timing_line` turns the plant's last ``/diagnostics`` values into the one line
  a realtime run ends with (pure, no ROS).
* A realtime USV run whose plant diverges: the run ends with exit status 1, one
  ``error:`` line quoting the plant's "diverged" line (no traceback, no FATAL), the
  bag closed, and the timing line last.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
import yaml
from _repo import REPO

from ums_control.system.launcher import last_error, timing_line

ROOT = REPO


def test_last_error_is_the_last_error_line(tmp_path: Path) -> None:
    log = tmp_path / "plant.log"
    log.write_text(
        "[INFO] [1.0] [plant]: starting at sample 0\n"
        "[ERROR] [2.0] [boat1.plant]: first\n"
        "[WARN] [3.0] [plant]: rejected cmd_wrench: ...\n"
        "[ERROR] [4.5] [plant]: simulation diverged at t = 3.1 s\n"
        "[INFO] [5.0] [plant]: after\n"
    )
    assert last_error(log) == "simulation diverged at t = 3.1 s"
    log.write_text("[INFO] [1.0] [plant]: nothing wrong\n")
    assert last_error(log) == ""
    assert last_error(tmp_path / "missing.log") == ""


def test_timing_line() -> None:
    values = {
        "achieved_rate_hz": "402.3",
        "rate_target_hz": "1000",
        "ticks": "87518",
        "deadline_misses": "50696",
        "worst_latency_ms": "35.25",
    }
    assert timing_line(values) == (
        "real time: 402.3 Hz achieved of 1000 Hz, 50696 of 87518 samples missed their "
        "deadline (57.9 %), worst latency 35.2 ms"
    )
    assert timing_line({k: v for k, v in values.items() if k != "ticks"}) is None
    assert timing_line({**values, "ticks": "n/a"}) is None


@pytest.mark.ros
@pytest.mark.skipif(importlib.util.find_spec("rclpy") is None, reason="rclpy not installed")
def test_a_diverging_realtime_run_fails_with_one_error_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from ums_control.bag import topic_counts
    from ums_control.system.launcher import run_system

    raw = yaml.safe_load((ROOT / "config" / "usv_pbhsmc.yaml").read_text())
    raw["/**/plant"]["ros__parameters"]["initial_state"] = [0.0, 0.0, 0.0, 1e200, 1e200, 1e200]
    scenario = tmp_path / "usv_diverging.yaml"
    scenario.write_text(yaml.safe_dump(raw))
    bag = tmp_path / "bag"
    res = run_system(
        scenario,
        mode="realtime",
        duration=2.0,
        bag=bag,
        namespace="boat1",
        progress=False,
        work_parent=tmp_path,
    )
    err = capsys.readouterr().err
    assert res.exit_code == 1, err
    assert res.failed_node == "plant" and res.exit_codes["plant"] == 1, err
    errors = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert len(errors) == 1, err
    assert "node 'plant'" in errors[0] and "exited with code 1" in errors[0], err
    assert "simulation diverged at t = 0.000000 s (sample 0)" in errors[0], err
    assert "Traceback" not in err and "FATAL" not in err, err
    assert sum("diverged" in ln for ln in err.splitlines()) == 1, err  # said once
    assert (bag / "metadata.yaml").is_file(), err  # the bag was closed
    assert topic_counts(bag)["/boat1/odom"] >= 1
    assert res.timing is not None and res.timing["state"] == "diverged", res.timing
    assert err.rstrip().splitlines()[-1].startswith("real time: "), err
