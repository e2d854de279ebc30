"""``ums-control run --fuse``: observer and controller in one process, the estimate handed to
the controller by a function call and still published; the same bag.

The node table of a fused run (three processes: recorder, observer+controller, plant; or
two with ``--compose``), what the plant and the nodes wait for, and runs on ``fjm_changed``
(every section differs from the defaults) whose bags equal the offline simulator bit for bit
and, message by message (every topic but ``/diagnostics``: the raw CDR bytes and the log
times), the bag of the same run through the three separate node processes.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _scenarios import write_changed

from ums_control.config import ConfigError, load_scenario
from ums_control.core.simulate import simulate
from ums_control.system import nodes as system


def test_the_fused_node_table_is_recorder_observer_controller_and_plant(tmp_path: Path) -> None:
    plan = system.prepare_run("fjm_pbsmo_pbhsmc", tmp_path, mode="lockstep", fuse=True)
    assert [n.name for n in plan.nodes] == ["recorder", "controller", "plant"]
    fused = plan.nodes[1]
    assert fused.module == system.FUSE_MODULE
    assert fused.hosts == ("observer", "controller")
    assert "__node:=" not in " ".join(fused.ros_args())  # each node keeps its own name
    assert plan.nodes[2].module == "ums_control.ros.plant_node"
    doc = plan.parameters
    # the estimate's only subscriber is the recorder: the plant and the observer wait for it
    assert "joint_states/estimate:1:1" in doc["/**/plant"]["ros__parameters"]["wait_for"]
    assert doc["/**/observer"]["ros__parameters"]["wait_subscribers"] == [
        "joint_states/estimate:1"
    ]
    (tmp_path / "x").mkdir()
    separate = system.prepare_run("fjm_pbsmo_pbhsmc", tmp_path / "x", mode="lockstep")
    sep = separate.parameters
    assert "joint_states/estimate:2:1" in sep["/**/plant"]["ros__parameters"]["wait_for"]
    for key in sep:  # otherwise the same parameter file
        if key not in ("/**/plant", "/**/observer", "/**/recorder"):
            assert doc[key] == sep[key], key


def test_compose_and_fuse_is_one_loop_process_given_the_fuse_argument(tmp_path: Path) -> None:
    plan = system.prepare_run(
        "fjm_pbsmo_pbhsmc", tmp_path, mode="lockstep", compose=True, fuse=True
    )
    assert [n.name for n in plan.nodes] == ["recorder", "plant"]
    assert plan.nodes[1].module == system.COMPOSE_MODULE
    assert plan.nodes[1].arguments == (system.FUSE_ARGUMENT,)


def test_without_a_recorder_the_fused_plant_does_not_wait_for_an_estimate_reader() -> None:
    waits = system.plant_wait_for("fjm", "lockstep", recorder=False, fuse=True)
    assert waits == [
        "joint_states:1:0",
        "joint_states/estimate:0:1",
        "effort_controller/commands:0:1",
    ]


def test_a_system_without_an_observer_cannot_be_fused(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no observer"):
        system.prepare_run("usv_pbhsmc", tmp_path, mode="lockstep", fuse=True)


def _run(tmp: Path, scenario: Path, dom: int, tag: str, **kw: Any) -> Any:
    from ums_control.system.launcher import run_system

    res = run_system(
        scenario,
        mode="lockstep",
        duration=1.0,
        bag=tmp / f"bag_{tag}",
        domain_id=dom,
        progress=False,
        verbose=False,
        work_parent=tmp,
        **kw,
    )
    assert res.exit_code == 0, res.message
    return res


def _messages(bag: Path) -> dict[str, list[tuple[int, bytes]]]:
    from ums_control.bag import read_messages

    out: dict[str, list[tuple[int, bytes]]] = {}
    for m in read_messages(bag):
        if m.topic != "/diagnostics":
            out.setdefault(m.topic, []).append((m.timestamp_ns, bytes(m.rawdata)))
    return {k: sorted(v) for k, v in out.items()}


@pytest.fixture(scope="module")
def changed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_changed(tmp_path_factory.mktemp("fuse"), "fjm_changed")


@pytest.fixture(scope="module")
def separate_bag(
    changed: Path, tmp_path_factory: pytest.TempPathFactory
) -> dict[str, list[tuple[int, bytes]]]:
    dom = int(os.environ["ROS_DOMAIN_ID"])
    res = _run(tmp_path_factory.mktemp("separate"), changed, dom, "separate")
    return _messages(res.bag)


@pytest.mark.ros
@pytest.mark.parametrize(("compose", "profiled"), [(False, False), (True, False), (False, True)])
def test_a_fused_run_records_the_offline_simulation_and_the_separate_runs_bag(
    tmp_path: Path,
    ros_domain_id: int,
    changed: Path,
    separate_bag: dict[str, list[tuple[int, bytes]]],
    compose: bool,
    profiled: bool,
) -> None:
    """Fused (and composed, or under the loop profile), bit for bit: the signals equal the
    offline simulator's, every message equals the three separate processes' bag."""
    from ums_control.bag.signals import signals_from_bag
    from ums_control.ros.loop_profile import ENV, read_profiles

    env = dict(os.environ)
    if profiled:
        env[ENV] = str(tmp_path / "profile")
    res = _run(tmp_path, changed, ros_domain_id, "fused", fuse=True, compose=compose, env=env)
    assert set(res.exit_codes) == ({"recorder", "plant"} if compose else
                                   {"recorder", "controller", "plant"})  # fmt: skip
    got = signals_from_bag(res.bag)
    off = simulate(load_scenario(changed).scenario, duration=1.0)
    assert got.meta["missing"] == {} and got.meta["incomplete"] == []
    for k, v in off.signals.items():
        np.testing.assert_array_equal(got.signals[k], v, err_msg=k)  # bit for bit
    fused = _messages(res.bag)
    assert fused.keys() == separate_bag.keys()
    for topic, msgs in separate_bag.items():
        assert fused[topic] == msgs, topic  # raw bytes and log times, message by message
    if not profiled:
        return
    profiles = read_profiles(tmp_path / "profile")
    assert sorted(sorted(p["nodes"]) for p in profiles) == [["controller", "observer"], ["plant"]]
    calls = {k: v for p in profiles for k, v in p["callbacks"].items()}
    steps = round(1.0 / float(off.meta["dt"]))
    assert calls["controller joint_states/estimate"][0] == steps + 1  # handed over by call
    assert calls["observer joint_states"][0] == steps + 1
    # the controller's call is timed as its own and left out of the observer's time
    obs, ctl = calls["observer joint_states"], calls["controller joint_states/estimate"]
    pubs = {k: v for p in profiles for k, v in p["publishes"].items()}
    assert pubs["controller effort_controller/commands"][4] >= steps + 1  # in its callback
    assert obs[2] < pubs["observer joint_states/estimate"][1] + 1  # only its own publish
    assert ctl[2] >= pubs["controller effort_controller/commands"][1]
