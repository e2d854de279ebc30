"""``model: class1`` through the plant, observer and controller processes (design: issue 27).

* ``ums-control run`` of a class-(1) file in lock-step records a bag whose samples equal
  ``simulate`` of the same file BIT FOR BIT (x, x̂, u, S, x1d, x3d), as the FJM's do
  (``test_ros_nodes.py::test_lockstep_processes_equal_offline``), on a file whose joints
  are renamed, whose true plant differs from the nominal model and with the file's
  disturbance expressions d1, d2: a node that ran the FJM's laws, ignored a value of the
  file or the joint names fails;
* a short real-time run closes the loop: every sample recorded, the link tracks as offline.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import yaml
from _repo import REPO

from ums_control.bag import read_messages, topic_counts
from ums_control.config import load_scenario
from ums_control.core.simulate import simulate

pytestmark = [
    pytest.mark.ros,
    pytest.mark.skipif(importlib.util.find_spec("rclpy") is None, reason="rclpy not installed"),
]

FILE = REPO / "config" / "fjm_class1.yaml"


def cartpole_file(tmp: Path) -> Path:
    """``fjm_class1.yaml`` with joints ``cart, pole``, a stiffer true spring (K = 11, the
    model keeps 10) and the file's nominal disturbance."""
    raw = yaml.safe_load(FILE.read_text(encoding="utf-8"))
    plant = raw["/**/plant"]["ros__parameters"]
    plant["joint_names"] = ["cart", "pole"]
    plant["true_values"] = [1.0, 2.0, 2.0, 11.0, 0.5, 0.5, 9.81]
    plant["disturbance"] = "nominal"
    path = tmp / "cartpole_class1.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return path


def test_lockstep_class1_run_equals_offline_bit_for_bit(tmp_path: Path) -> None:
    from ums_control.bag.signals import signals_from_bag
    from ums_control.system.launcher import run_system

    path = cartpole_file(tmp_path)
    bag = tmp_path / "class1"
    res = run_system(
        str(path), mode="lockstep", duration=2.0, bag=bag, progress=False, work_parent=tmp_path
    )
    assert res.exit_code == 0, res.message
    run = signals_from_bag(bag)
    off = simulate(load_scenario(path).scenario, duration=2.0)
    assert run.model == off.model == "class1"
    assert len(off.signals["t"]) == 2001
    for k, v in off.signals.items():
        np.testing.assert_array_equal(run.signals[k], v, err_msg=k)
    assert not run.meta["incomplete"]
    # the file's labels travel with the bag (reports and figures use them)
    assert run.meta["system"] == "fjm" and run.meta["effort_unit"] == "N m"
    assert run.meta["state_units"] == ["rad", "rad/s", "rad", "rad/s"]
    # the plant published the file's joints; a class-(1) plant draws no markers
    msg = next(iter(read_messages(bag, ["/joint_states"]))).decode()
    assert list(msg.name) == ["cart", "pole"]
    assert "/visualization/markers" not in topic_counts(bag)


@pytest.mark.realtime  # wall-clock paced: run alone (setup.cfg)
def test_realtime_class1_run_closes_the_loop(tmp_path: Path) -> None:
    from ums_control.bag.signals import signals_from_bag
    from ums_control.system.launcher import run_system

    bag = tmp_path / "rt"
    res = run_system(
        str(FILE), mode="realtime", duration=2.0, bag=bag, progress=False, work_parent=tmp_path
    )
    assert res.exit_code == 0, res.message
    counts = topic_counts(bag)
    assert counts["/joint_states"] == counts["/joint_states/ground_truth"] == 2001
    run = signals_from_bag(bag)
    off = simulate(load_scenario(FILE).scenario, duration=2.0)
    # closed loop: the controller's effort drove the link up towards x3d (1.3 rad at
    # t = 2 s; offline 1.15 rad). Not bit for bit: the plant holds the latest command,
    # which on a loaded machine is several samples old (measured at load 10 on 2 cores:
    # 131 Hz of 1000 Hz achieved, x3(2 s) = 0.89 rad)
    assert np.nanmax(np.abs(run["u"])) > 1.0
    assert float(run["x3"][-1]) > 0.5 and float(off["x3"][-1]) > 1.0
