"""A user commands our controller on a plant we did not write (docs/robots.md, issue 26).

``test/support/foreign_plant.py`` (a robot-like FJM: its own Eq. 48 and RK4, wall-clock
stamps; none lost, no pause: test_foreign_plant has those) closed with our observer and
controller node processes;
a client in this process publishes as ``ros2 topic pub`` would — header stamp 0 ("now"),
all of the robot's joints named — on ``controller/joint_trajectory`` or
``controller/setpoint``, at times it reads off the robot's ``joint_states``. The link must
come within 2 % of each commanded value after its settling time, and no command may be
non-finite.

The paper's scenario file, with the robot-side choices the other foreign-plant tests make
(a watchdog of 0.3 s) and the controller's ``reference_source`` (and, for setpoints, a
``reference_bandwidth`` of 5 rad/s: the 98 % settling time of the prefilter is 10.58/ω, 2.1 s,
where the default 2 rad/s would take 5.3 s per step and 12 s per run).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _repo import SUPPORT

rclpy = pytest.importorskip("rclpy")

from _procs import child_env, start_nodes, stop_processes  # noqa: E402
from _scenarios import tuned  # noqa: E402
from builtin_interfaces.msg import Duration  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from nav_msgs.msg import Path as NavPath  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

from ums_control import interface as itf  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.realtime]

FOREIGN = SUPPORT / "foreign_plant.py"
TOLERANCE = 0.02
"""The link within 2 % of each commanded value once settled."""


def trajectory_to(position: float, seconds: int) -> JointTrajectory:
    """``ros2 topic pub --once controller/joint_trajectory ... "{joint_names: [motor, link],
    points: [{positions: [0.0, position], time_from_start: {sec: seconds}}]}"``."""
    m = JointTrajectory()
    m.joint_names = ["motor", "link"]
    pt = JointTrajectoryPoint()
    pt.positions = [0.0, position]
    pt.time_from_start = Duration(sec=seconds)
    m.points = [pt]
    return m


def setpoint(value: float) -> Float64MultiArray:
    """``ros2 topic pub --once controller/setpoint std_msgs/msg/Float64MultiArray
    "{data: [value]}"``."""
    return Float64MultiArray(data=[value])


def run_commanded(
    tmp_path: Path,
    topic: str,
    msg_type: type,
    schedule: list[tuple[float, Callable[[], Any]]],
    duration: float,
    vessel: bool = False,
    **controller: Any,
) -> tuple[dict[str, Any], np.ndarray, list[float]]:
    """Our observer + controller processes, the foreign FJM (or our controller and the
    foreign vessel), and a client publishing ``schedule`` (robot time [s], message) on
    ``topic``.

    Returns the robot's summary, its log (t and its state per tick: FJM q_m, dq_m, q_l, dq_l;
    vessel x, y, ψ, u, v, r) and the robot times at which the client published: the stamp it
    had seen last, on the robot's own time axis (less the stamp of its first tick,
    ``start_stamp``). The client's schedule is in time since the first stamp it saw. The
    robot starts only once this client reads its measurements and the controller's
    reference subscription has matched the client's publisher: otherwise the client joined
    1.8–2.4 s after the robot's start, and its commands came too late for their windows."""
    env = child_env(tmp_path)
    scenario, nodes = (
        ("usv_pbhsmc", ("controller",))
        if vessel
        else ("fjm_pbsmo_pbhsmc", ("observer", "controller"))
    )
    controller = {"watchdog_timeout": 0.3, **controller} if not vessel else controller
    params = str(tuned(tmp_path, scenario, {"controller": controller}, f"{scenario}_commanded"))
    procs, logs = start_nodes(nodes, params, env, tmp_path)
    out, log = tmp_path / "summary.json", tmp_path / "robot.csv"
    ctx = Context()
    rclpy.init(
        context=ctx,
        domain_id=int(env["ROS_DOMAIN_ID"]),
        signal_handler_options=SignalHandlerOptions.NO,
    )
    node = rclpy.create_node("user", context=ctx, enable_rosout=False)
    stamps: list[int] = []

    def seen(m: Any) -> None:
        stamps.append(itf.stamp_to_ns(m.header.stamp))

    if vessel:
        node.create_subscription(Odometry, itf.TOPIC_ODOM, seen, 100)
    else:
        node.create_subscription(JointState, itf.TOPIC_JOINT_STATES, seen, 100)
    pub = node.create_publisher(msg_type, topic, 10)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    sent: list[float] = []
    plant = None
    try:
        # The controller's subscription to the reference topic first: matched ~2 s after
        # the robot started otherwise, and the first command went out that late.
        deadline = time.monotonic() + 60.0
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        plant = subprocess.Popen(
            [sys.executable, str(FOREIGN), "--duration", str(duration), "--pause", "0",
             "--window", "0", str(duration), "--out", str(out), "--log", str(log),
             "--measurement-readers", "2",  # the observer (or controller) and this client
             *(["--model", "usv", "--rate", "200", "--clock", "sim", "--drop", "0"] if vessel
               else ["--model", "fjm", "--drop", "0"])],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        )  # fmt: skip
        deadline = time.monotonic() + 120.0
        todo = list(schedule)
        while plant.poll() is None and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.005)
            if todo and stamps and pub.get_subscription_count() >= 1:
                now = (stamps[-1] - stamps[0]) / itf.NS_PER_S
                if now >= todo[0][0]:
                    pub.publish(todo.pop(0)[1]())
                    sent.append(stamps[-1] / itf.NS_PER_S)
        text = plant.communicate(timeout=30)[0]
    finally:
        if plant is not None and plant.poll() is None:
            plant.kill()
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        stop_processes(procs)
    node_logs = "\n".join(v.read_text(errors="replace") for v in logs.values())
    assert plant.returncode == 0, text + node_logs
    assert len(sent) == len(schedule), (sent, node_logs)
    summary, robot = json.loads(out.read_text()), np.loadtxt(log, delimiter=",")
    return summary, robot, [t - summary["start_stamp"] for t in sent]


def settled_errors(
    robot: np.ndarray, sent: list[float], finals: list[float], settle: float, end: float
) -> list[float]:
    """max |q_l − final| / |final| from ``settle`` s after each command to the next (or
    ``end``)."""
    t, q_l = robot[:, 0], robot[:, 3]
    out = []
    for i, final in enumerate(finals):
        hi = sent[i + 1] if i + 1 < len(sent) else end
        sel = (t >= sent[i] + settle) & (t <= hi)
        assert sel.sum() > 50, (sent, settle, hi)  # >= 100 Hz over >= 0.5 s
        out.append(float(np.max(np.abs(q_l[sel] - final)) / abs(final)))
    return out


def test_robot_follows_trajectories_a_user_publishes(tmp_path: Path) -> None:
    """0 → 0.3 rad in 2 s, hold, then → −0.2 rad in 2 s (each a JointTrajectory stamped 0):
    the link within 2 % of 0.3 from 1 s after the first trajectory's end to the second, and
    of −0.2 from 1 s after the second's end to the end of the 8 s run."""
    summary, robot, sent = run_commanded(
        tmp_path,
        itf.TOPIC_JOINT_TRAJECTORY,
        JointTrajectory,
        [(0.5, lambda: trajectory_to(0.3, 2)), (4.0, lambda: trajectory_to(-0.2, 2))],
        duration=8.0,
        reference_source="trajectory",
    )
    errors = settled_errors(robot, sent, [0.3, -0.2], settle=2.0 + 1.0, end=8.0)
    print(f"trajectories sent at {sent} s: settled |q_l - final|/|final| = {errors}; {summary}")
    assert summary["nonfinite_commands"] == 0 and not summary["diverged"], summary
    assert all(math.isfinite(v) for v in robot.ravel())
    assert max(errors) <= TOLERANCE, errors


def test_robot_follows_setpoints_a_user_publishes(tmp_path: Path) -> None:
    """Setpoints 0.3 then −0.2 rad through the prefilter at ω = 5 rad/s: the link within 2 %
    of each from 3 s after it was sent (98 % of a step in 10.58/ω = 2.1 s; −0.2 after a step
    of 0.5 needs 99.2 %) to the next, in an 8 s run."""
    summary, robot, sent = run_commanded(
        tmp_path,
        itf.TOPIC_SETPOINT,
        Float64MultiArray,
        [(0.5, lambda: setpoint(0.3)), (4.5, lambda: setpoint(-0.2))],
        duration=8.0,
        reference_source="setpoint",
        reference_bandwidth=5.0,
    )
    errors = settled_errors(robot, sent, [0.3, -0.2], settle=3.0, end=8.0)
    print(f"setpoints sent at {sent} s: settled |q_l - final|/|final| = {errors}; {summary}")
    assert summary["nonfinite_commands"] == 0 and not summary["diverged"], summary
    assert all(math.isfinite(v) for v in robot.ravel())
    assert max(errors) <= TOLERANCE, errors


VESSEL_PATH = ((0.0, 0.0), (8.0, 0.0), (16.0, 4.0))
"""Three waypoints, a turn of 26.6° at (8, 0); the foreign vessel starts at (2, 0), at rest."""


def vessel_path(waypoints: Any) -> NavPath:
    """``ros2 topic pub --once /controller/path nav_msgs/msg/Path "{header: {frame_id: odom},
    poses: [{pose: {position: {x: 0.0, y: 0.0}}}, ...]}"``."""
    m = NavPath()
    m.header.frame_id = "odom"
    for x, y in waypoints:
        ps = PoseStamped()
        ps.pose.position.x, ps.pose.position.y = x, y
        m.poses.append(ps)
    return m


def distance_to_path(x: np.ndarray, y: np.ndarray, waypoints: Any) -> np.ndarray:
    """Distance [m] of each (x, y) to the nearest segment of ``waypoints``."""
    out = []
    for (ax, ay), (bx, by) in zip(waypoints, waypoints[1:]):
        dx, dy = bx - ax, by - ay
        s = np.clip(((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
        out.append(np.hypot(x - (ax + s * dx), y - (ay + s * dy)))
    return np.min(np.array(out), axis=0)


def test_foreign_vessel_follows_a_path_a_user_publishes(tmp_path: Path) -> None:
    """The foreign vessel (odometry at 200 Hz on its own simulated clock, none lost; see
    test_foreign_plant's vessel test for why not the wall clock) with our controller,
    ``reference_source: path``, V = 1 m/s, R = 3 m: a nav_msgs/Path of three waypoints sent
    at 0.5 s; within 0.5 m of the path from 5 s on (offline, same gains, 5 ms: 0.26 m), and
    held at zero surge after the last waypoint."""
    summary, vessel, sent = run_commanded(
        tmp_path,
        itf.TOPIC_PATH,
        NavPath,
        [(0.5, lambda: vessel_path(VESSEL_PATH))],
        duration=16.0,
        vessel=True,
        reference_source="path",
        path_speed=1.0,
        path_acceptance_radius=3.0,
    )
    t, x, y, u = vessel[:, 0], vessel[:, 1], vessel[:, 2], vessel[:, 4]
    d = distance_to_path(x, y, VESSEL_PATH)
    worst = float(d[t >= 5.0].max())
    end = math.hypot(x[-1] - 16.0, y[-1] - 4.0)
    print(f"path sent at {sent} s: max distance from 5 s {worst:.3f} m, {end:.2f} m from the "
          f"last waypoint, surge {u[-1]:.2g} m/s at the end; {summary}")  # fmt: skip
    assert summary["nonfinite_commands"] == 0 and not summary["diverged"], summary
    assert worst <= 0.5, worst
    assert end <= 3.0 + 1.0 and abs(u[-1]) < 0.05, (end, u[-1])
