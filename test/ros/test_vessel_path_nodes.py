"""A lock-step run that receives a path on ``controller/path`` equals ``ums-control simulate
--reference`` of the same path bit for bit (issue 26, docs/design.md §1.4), and records it in
the bag; the node's decoding of nav_msgs/Path."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from _commanding import run_receiving
from _inprocess import capture, controller_in_process
from _repo import REPO

pytestmark = [
    pytest.mark.ros,
    pytest.mark.skipif(importlib.util.find_spec("rclpy") is None, reason="rclpy not installed"),
]

DURATION = 7.0
"""Run length [s]: the path is sent by ~2 s on an idle machine (its stamp came at 3.3 s in
2 of 5 runs at a load average of 6-8), and its switch (acceptance radius 0.5 m) comes about
1.5 s after its stamp."""
WAYPOINTS = ((0.0, 0.0), (2.0, 0.0), (3.0, 1.5))
"""Short segments, so that the switch to the second comes within the run."""


def _scenario(tmp: Path) -> Path:
    raw = yaml.safe_load((REPO / "config" / "usv_pbhsmc.yaml").read_text("utf-8"))
    ctl = raw["/**/controller"]["ros__parameters"]
    ctl.update(reference_source="path", path_speed=1.0, path_acceptance_radius=0.5)
    raw["/**/plant"]["ros__parameters"]["initial_state"] = [0.0, 0.2, 0.0, 1.0, 0.0, 0.0]
    path = tmp / "usv_path.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return path


def _path_msg(waypoints: Any, stamp: float, frame: str = "odom") -> Any:
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path as NavPath

    msg = NavPath()
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp), round(stamp % 1 * 1e9)
    for x, y in waypoints:
        ps = PoseStamped()
        ps.header.frame_id = frame
        ps.pose.position.x, ps.pose.position.y = x, y
        ps.pose.orientation.w = 1.0
        msg.poses.append(ps)
    return msg


def test_lockstep_run_receiving_a_path_equals_simulate_reference(tmp_path: Path) -> None:
    from nav_msgs.msg import Path as NavPath

    from ums_control import cli
    from ums_control.bag import topic_counts
    from ums_control.bag.signals import signals_from_bag
    from ums_control.core.sim_result import SimResult

    scn, bag = _scenario(tmp_path), tmp_path / "bag"
    _, stamp = run_receiving(
        scn, bag, tmp_path, DURATION, "/controller/path", NavPath,
        lambda stamp: _path_msg(WAYPOINTS, stamp),
    )  # fmt: skip
    assert stamp < DURATION - 2.0, f"sent too late: stamp {stamp} s"
    ref = tmp_path / "path.yaml"
    ref.write_text(
        yaml.safe_dump({"paths": [{"stamp": stamp, "poses": [list(w) for w in WAYPOINTS]}]})
    )
    out = tmp_path / "off.npz"
    code = cli.main(["simulate", str(scn), "--duration", str(DURATION), "--reference", str(ref),
                     "--out", str(out), "-q"])  # fmt: skip
    assert code == 0
    off = SimResult.load_npz(out)
    run = signals_from_bag(bag)
    for k in ("x", "y", "psi", "tau_u", "tau_r", "S1", "S2", "z1e", "z2e", "z3e"):
        np.testing.assert_array_equal(run.signals[k], off.signals[k], err_msg=k)
    # held (zero surge: S2 = u) before the stamp, the first segment after it
    s2 = off.signals["S2"]
    k0 = round(stamp / 1e-3)
    np.testing.assert_array_equal(s2[:k0], off.signals["surge"][:k0])
    assert not np.array_equal(s2[k0 + 1 :], off.signals["surge"][k0 + 1 :])
    assert off.signals["y_d"][k0 - 1] == 0.2 and off.signals["y_d"][-1] > 0.5  # second segment
    assert topic_counts(bag)["/controller/path"] == 1


def test_path_decoding_takes_odom_waypoints_and_refuses_the_rest() -> None:
    from ums_control.interface import MessageRejected
    from ums_control.ros.reference_inbox import decode_path

    stamp, wps = decode_path(_path_msg(WAYPOINTS, 0.0))
    assert stamp is None and wps == WAYPOINTS
    assert decode_path(_path_msg(WAYPOINTS, 2.25))[0] == 2_250_000_000
    assert decode_path(_path_msg((), 0.0))[1] == ()  # a stop
    for bad, why in (
        (_path_msg(WAYPOINTS, 0.0, frame="map"), "frame 'map'"),
        (_path_msg(WAYPOINTS[:1], 0.0), "two waypoints"),
        (_path_msg(((0.0, 0.0), (0.0, 0.0)), 0.0), "coincide"),
        (_path_msg(((0.0, float("nan")), (1.0, 0.0)), 0.0), "not finite"),
    ):
        with pytest.raises(MessageRejected, match=why):
            decode_path(bad)


def test_a_path_to_a_controller_of_the_paper_line_is_rejected() -> None:
    from ums_control.config import load_scenario
    from ums_control.ros.reference_inbox import PathInbox

    inbox = PathInbox(load_scenario("usv_pbhsmc").scenario, 1e-3, 1_000_000)
    assert inbox.source == "paper"
    assert inbox.offer(None, WAYPOINTS) == "a path, but reference_source is 'paper'"


def test_node_holds_takes_a_path_and_rejects_a_bad_one() -> None:
    """In process: the vessel's controller holds (zero surge, heading of its first sample), a
    path received after sample 2 is followed from sample 3 on exactly as PathFollower does; a
    path in another frame and one of a single waypoint are rejected with the reason."""
    from nav_msgs.msg import Odometry

    from ums_control import interface as itf
    from ums_control.config import load_scenario
    from ums_control.core.usv_path import PathCommand, PathFollower, PathSettings

    sf = load_scenario("usv_pbhsmc")
    values = {
        **sf.sections["controller"],
        "reference_source": "path",
        "path_acceptance_radius": 0.5,
        "rate": 1000.0,
    }
    states = [(0.01 * k, 0.2, 0.05, 1.0, 0.0, 0.01) for k in range(50)]
    with controller_in_process("controller_path", values) as node:
        cmds = capture(node._cmd_pub, lambda m: (m.wrench.force.x, m.wrench.torque.z))
        for k, s in enumerate(states):
            if k == 3:
                node._on_path(_path_msg(WAYPOINTS, 0.0))
            m = Odometry()
            itf.fill_odometry(m, k, 1_000_000, s)
            node._on_odom(m)
        node._on_path(_path_msg(WAYPOINTS, 0.0, frame="map"))
        assert "frame 'map'" in node.health.last_reason
        node._on_path(_path_msg(WAYPOINTS[:1], 0.0))
        assert "two waypoints" in node.health.last_reason
        assert node.health.rejected == 2 and node.health.extra["reference_commands"] == 1
    sc = sf.scenario
    want = PathFollower(PathSettings("path", 1.0, 0.5), 0.001)
    expected = []
    for k, s in enumerate(states):
        if k == 3:
            want.schedule(PathCommand(None, WAYPOINTS))
        out = want.control(s, k * 0.001, sc.controller, sc.params)
        expected.append((out.tau_u, out.tau_r))
    assert cmds == expected
    assert cmds[0][0] < 0.0 and cmds[3] != cmds[2]  # braking while held, then the segment
