"""A class-(1) plug-in through the plant, observer and controller processes (issue 27, item 4).

``ums-control run --mode lockstep`` of a file naming the plug-in (``model: twomass_code``),
in a child process whose nodes find the plug-in only as an installed distribution on
their ``PYTHONPATH`` (``_plugin.install_plugin``): the bag equals ``simulate`` of the same
file BIT FOR BIT, with the file's disturbance d2, and carries the plug-in's name and units.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _plugin import NAME, SCENARIO, child_env, installed

from ums_control.config import load_scenario
from ums_control.core.simulate import simulate

pytestmark = [
    pytest.mark.ros,
    pytest.mark.skipif(importlib.util.find_spec("rclpy") is None, reason="rclpy not installed"),
]


def test_lockstep_plugin_run_equals_offline_bit_for_bit(
    tmp_path: Path, ros_env: dict[str, str]
) -> None:
    from ums_control.bag.signals import signals_from_bag

    bag = tmp_path / "plugin"
    with installed(tmp_path / "site") as paths:
        env = child_env(paths)
        env["ROS_DOMAIN_ID"] = ros_env["ROS_DOMAIN_ID"]
        proc = subprocess.run(
            [sys.executable, "-m", "ums_control.cli", "run", str(SCENARIO), "--mode", "lockstep",
             "--duration", "1", "--disturbance", "nominal", "--bag", str(bag), "-q"],
            env=env, capture_output=True, text=True, timeout=300,
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr[-2000:]
        run = signals_from_bag(bag)
        off = simulate(load_scenario(SCENARIO).scenario, duration=1.0, disturbance="nominal")
    assert run.model == off.model == NAME
    assert len(off.signals["t"]) == 1001
    for k, v in off.signals.items():
        np.testing.assert_array_equal(run.signals[k], v, err_msg=k)
    assert not run.meta["incomplete"]
    assert run.meta["system"] == NAME and run.meta["effort_unit"] == "N"
    assert run.meta["state_units"] == ["m", "m/s", "m", "m/s"]
