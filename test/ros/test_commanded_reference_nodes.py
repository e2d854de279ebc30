"""A lock-step run that receives a trajectory on ``controller/joint_trajectory`` equals
``ums-control simulate --reference`` of the same trajectory bit for bit (issue 26,
docs/design.md §1.4), and records it in the bag: the FJM (``model: fjm``) and a system of
class (1) (the two-mass benchmark, x1d from the commanded x3d by docs/design.md §9's rule)."""

from __future__ import annotations

import importlib.util
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from _commanding import run_receiving
from _inprocess import capture, controller_in_process, ros_context
from _repo import REPO

pytestmark = [
    pytest.mark.ros,
    pytest.mark.skipif(importlib.util.find_spec("rclpy") is None, reason="rclpy not installed"),
]

DURATION = 5.0
"""Run length [s]: the trajectory (1.25 s long) is sent by ~2 s on an idle machine, later
under load (the path test's message came at 3.3 s in 2 of 5 runs at a load average of 6-8)."""


CASES = {
    # file, joint names, the signals compared (the unactuated coordinate's reference first)
    "fjm": ("fjm_pbsmo_pbhsmc", ["motor", "link"],
            ("q_l_ref", "q_m", "q_l", "q_l_hat", "u", "S", "dq_l_ref", "q_m_ref")),
    "class1": ("twomass_pbsmo_pbhsmc", ["mass1", "mass2"],
               ("x3d", "x1", "x3", "x3_hat", "u", "S", "x1d")),
}  # fmt: skip


def _scenario(tmp: Path, name: str = "fjm_pbsmo_pbhsmc") -> Path:
    """The shipped file with ``reference_source: trajectory`` (a text edit: a YAML dump would
    unquote ``effort_unit: "N"``, which ROS 2 then reads as a boolean)."""
    head = "/**/controller:\n  ros__parameters:\n"
    text = (REPO / "config" / f"{name}.yaml").read_text("utf-8")
    assert text.count(head) == 1
    path = tmp / f"{name}_trajectory.yaml"
    path.write_text(text.replace(head, head + "    reference_source: trajectory\n"), "utf-8")
    return path


def _reference_file(tmp: Path, stamp: float, joints: list[str]) -> Path:
    path = tmp / "ref.yaml"
    pts = [
        {"time_from_start": 0.5, "positions": [0.7, 0.2], "velocities": [0.0, 0.4]},
        {"time_from_start": 1.25, "positions": [0.0, 0.3]},
    ]
    doc = {"joint_names": joints, "trajectories": [{"stamp": stamp, "points": pts}]}
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


def _trajectory(stamp: float, joints: list[str]) -> Any:
    """The JointTrajectory a user sends: two points, stamped ``stamp`` [s]."""
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    msg = JointTrajectory()
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp), round(stamp % 1 * 1e9)
    msg.joint_names = joints
    for tfs, pos, vel in ((0.5, [0.7, 0.2], [0.0, 0.4]), (1.25, [0.0, 0.3], [])):
        pt = JointTrajectoryPoint()
        pt.positions, pt.velocities = pos, vel
        pt.time_from_start = Duration(sec=int(tfs), nanosec=round((tfs % 1) * 1e9))
        msg.points.append(pt)
    return msg


_RUNS: dict[str, tuple[Path, Path, float]] = {}


def _recorded(case: str, factory: pytest.TempPathFactory) -> tuple[Path, Path, float]:
    """(scenario file, bag, stamp sent) of the lock-step run of ``case`` receiving the
    trajectory; run once per session (the equality and the replay tests share it)."""
    if case not in _RUNS:
        from trajectory_msgs.msg import JointTrajectory

        name, joints, _ = CASES[case]
        work = factory.mktemp(f"commanded_{case}")
        scn, bag = _scenario(work, name), work / "bag"
        _, stamp = run_receiving(
            scn, bag, work, DURATION, "/controller/joint_trajectory", JointTrajectory,
            lambda t: _trajectory(t, joints),
        )  # fmt: skip
        _RUNS[case] = (scn, bag, stamp)
    return _RUNS[case]


@pytest.mark.parametrize("case", sorted(CASES))
def test_lockstep_run_receiving_a_trajectory_equals_simulate_reference(
    tmp_path: Path, tmp_path_factory: pytest.TempPathFactory, case: str
) -> None:
    from ums_control import cli
    from ums_control.bag import topic_counts
    from ums_control.bag.signals import signals_from_bag
    from ums_control.core.sim_result import SimResult

    _, joints, keys = CASES[case]
    scn, bag, stamp = _recorded(case, tmp_path_factory)
    assert stamp < DURATION - 1.25, f"sent too late: stamp {stamp} s"
    ref = _reference_file(tmp_path, stamp, joints)
    out = tmp_path / "off.npz"
    code = cli.main(["simulate", str(scn), "--duration", str(DURATION), "--reference", str(ref),
                     "--out", str(out), "-q"])  # fmt: skip
    assert code == 0
    off = SimResult.load_npz(out)
    run = signals_from_bag(bag)
    assert off.meta["reference_source"] == "trajectory"
    for k in keys:
        np.testing.assert_array_equal(run.signals[k], off.signals[k], err_msg=k)
    ref_x3 = off.signals[keys[0]]
    k0 = round(stamp * 1000.0)
    assert np.all(ref_x3[: k0 + 1] == 0.0) and ref_x3[k0 + 600] != 0.0  # held, then followed
    assert topic_counts(bag)["/controller/joint_trajectory"] == 1
    # reobserve of the commanded run: its own observer on its measurements gives back the
    # recorded estimates exactly (the observer does not see the reference)
    from ums_control.analysis.reobserve import reobserve

    again = reobserve(bag, scn)
    assert again.rms_vs_recorded == [0.0, 0.0, 0.0, 0.0] and not again.incomplete


def test_replay_of_a_commanded_bag_republishes_the_trajectory(
    tmp_path_factory: pytest.TempPathFactory,
) -> None:
    """``ums-control replay`` of the FJM's commanded bag publishes ``controller/joint_trajectory``
    again, the message the run received (stamp, joints, points) (issue 26: replay of a
    commanded bag); the bag's signals carry the commanded x3d that ``report`` plots as the
    reference (its Fig. 3 draws ``q_l_ref``): held at 0, then the trajectory's 0.2 rad at
    0.5 s after the stamp."""
    import subprocess
    import sys
    import threading

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from trajectory_msgs.msg import JointTrajectory

    from ums_control.bag.signals import signals_from_bag

    scn, bag, stamp = _recorded("fjm", tmp_path_factory)
    got: list[Any] = []
    with ros_context() as ctx:
        node = rclpy.create_node("listener", context=ctx)
        node.create_subscription(JointTrajectory, "/controller/joint_trajectory", got.append, 10)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        spin = threading.Thread(target=ex.spin, daemon=True)
        spin.start()
        proc = subprocess.run(
            [sys.executable, "-m", "ums_control.cli", "replay", str(bag), "--rate", "4",
             "--topics", "/controller/joint_trajectory",
             "--wait-for", "/controller/joint_trajectory"],
            capture_output=True, text=True, timeout=120, env=os.environ.copy(),
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        deadline = time.monotonic() + 5.0
        while not got and time.monotonic() < deadline:
            time.sleep(0.05)
        ex.shutdown()
    assert len(got) == 1, f"{len(got)} trajectories republished"
    msg, want = got[0], _trajectory(stamp, ["motor", "link"])
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (
        want.header.stamp.sec,
        want.header.stamp.nanosec,
    )
    assert list(msg.joint_names) == ["motor", "link"]
    assert [list(p.positions) for p in msg.points] == [list(p.positions) for p in want.points]
    assert [p.time_from_start.nanosec for p in msg.points] == [500_000_000, 250_000_000]
    sig = signals_from_bag(bag).signals
    k0 = round(stamp * 1000.0)
    assert np.all(sig["q_l_ref"][: k0 + 1] == 0.0)
    assert sig["q_l_ref"][k0 + 500] == pytest.approx(0.2, abs=1e-12)


def _estimate(k: int, x3: float) -> Any:
    from sensor_msgs.msg import JointState

    from ums_control import interface as itf

    m = JointState()
    itf.fill_estimate(m, k, 1_000_000, (0.0, 0.0, x3, 0.0))
    return m


def test_node_holds_takes_a_setpoint_and_rejects_the_other_source() -> None:
    """In process: the controller holds x̂3 of its first sample (0.05 rad), a setpoint
    received after sample 2 moves x3d from sample 3 on exactly as CommandedReference does, a
    trajectory to a setpoint controller and a two-value setpoint are rejected with the reason."""
    from std_msgs.msg import Float64MultiArray
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from ums_control.config import load_scenario
    from ums_control.core.commanded import CommandedReference, SetpointCommand
    from ums_control.interface import decode_status

    sf = load_scenario("fjm_pbsmo_pbhsmc")
    values = {**sf.sections["controller"], "reference_source": "setpoint", "rate": 1000.0}
    with controller_in_process("controller_ref", values) as node:
        rows = capture(node._status_pub, decode_status)
        for k in range(3):
            node._on_estimate(_estimate(k, 0.05 if k == 0 else 0.5))
        node._on_setpoint(Float64MultiArray(data=[0.3]))
        for k in range(3, 200):
            node._on_estimate(_estimate(k, 0.5))
        bad = JointTrajectory(joint_names=["link"], points=[JointTrajectoryPoint()])
        bad.points[0].positions = [0.1]
        bad.points[0].time_from_start.sec = 1
        node._on_trajectory(bad)
        assert "reference_source is 'setpoint'" in node.health.last_reason
        node._on_setpoint(Float64MultiArray(data=[0.3, 0.1]))
        assert "2 values, expected 1" in node.health.last_reason
        assert node.health.rejected == 2 and node.health.extra["reference_commands"] == 1
        applied = list(node._inbox.applied)
    want = CommandedReference(sf.scenario.reference.__class__("setpoint"), 0.001)
    expected = []
    for k in range(200):
        if k == 3:
            want.schedule(SetpointCommand(None, 0.3))
        expected.append(want.at(k * 0.001, 0.05)[0])
    got = [r["x3d"] for r in rows]
    assert got[:4] == [0.05] * 4 and got[10] > 0.05
    assert got == expected
    # the determinism rule (docs/design.md §1.4): the unstamped setpoint applied from the
    # first sample after its arrival, t_3, which the node reports (and logs); a setpoint
    # file naming that time (simulate --reference) gives the same reference bit for bit
    assert applied == [("setpoint", 0.003, 0.3)]
    replay = CommandedReference(sf.scenario.reference.__class__("setpoint"), 0.001)
    replay.schedule(SetpointCommand(applied[0][1], 0.3))
    assert [replay.at(k * 0.001, 0.05)[0] for k in range(200)] == got


def _trajectory_msg(names: list[str], points: list[dict[str, Any]], stamp_ns: int = 0) -> Any:
    from types import SimpleNamespace as Msg

    def pt(p: dict[str, Any]) -> Any:
        ns = round(p["t"] * 1e9)
        return Msg(
            positions=p["pos"],
            velocities=p.get("vel", []),
            accelerations=p.get("acc", []),
            time_from_start=Msg(sec=ns // 10**9, nanosec=ns % 10**9),
        )

    stamp = Msg(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
    return Msg(header=Msg(stamp=stamp), joint_names=names, points=[pt(p) for p in points])


def test_joint_trajectory_decoding_picks_the_unactuated_joint_and_refuses_bad_points() -> None:
    from ums_control.interface import MessageRejected, decode_joint_trajectory

    msg = _trajectory_msg(
        ["motor", "link"],
        [{"t": 0.5, "pos": [9.0, 0.2], "vel": [9.0, 0.4]}, {"t": 1.25, "pos": [9.0, 0.3]}],
        stamp_ns=1_200_000_000,
    )
    stamp, pts = decode_joint_trajectory(msg, "link")
    assert stamp == 1_200_000_000
    assert [tuple(p) for p in pts] == [(0.5, 0.2, 0.4, None), (1.25, 0.3, None, None)]
    assert (
        decode_joint_trajectory(_trajectory_msg(["link"], [{"t": 1, "pos": [0.1]}]), "link")[0]
        is None
    )  # stamp 0: from the next sample
    for names, points, says in (
        (["motor"], [{"t": 1, "pos": [0.1]}], "unactuated joint 'link'"),
        (["link", "link"], [{"t": 1, "pos": [0.1, 0.1]}], "once"),
        (["link"], [], "no points"),
        (["link", "motor"], [{"t": 1, "pos": [0.1]}], "1 positions for 2 joints"),
        (["link"], [{"t": 1, "pos": [0.1], "acc": [0.0, 1.0]}], "2 accelerations"),
        (["link"], [{"t": 1, "pos": [float("nan")]}], "not finite"),
    ):
        with pytest.raises(MessageRejected, match=says):
            decode_joint_trajectory(_trajectory_msg(names, points), "link")
