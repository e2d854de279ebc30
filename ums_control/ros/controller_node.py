"""The controllers as a ROS 2 node (SPEC §7): FJM HSMC/PBHSMC or USV PBHSMC.

A thin adapter around the core control laws
(:func:`~ums_control.core.controllers.fjm_control`,
:func:`~ums_control.core.usv.usv_control`), the functions the offline simulator
calls.

* FJM: on ``joint_states/estimate`` sample k (x̂_k stamped t_k) computes u_k at
  t_k = k·dt and publishes it on ``effort_controller/commands``
  (Float64MultiArray, one value).
* USV: on ``odom`` sample k (full state; heading unwrapped for continuity) computes
  (τu, τr) and publishes ``cmd_wrench`` stamped t_k (force.x = τu, torque.z = τr).
* Both publish ``controller/status`` (Float64MultiArray; ``layout.dim[0].label`` =
  the comma-joined field names of :mod:`ums_control.interface`).

A repeated stamp (the plant's start-up re-send) is answered with the stored
command; an older or off-grid stamp, a jump of more than ``max_sample_gap``
samples (a far-future stamp), NaN/Inf, wrong lengths or wrong joint names are
rejected (counted, throttled warning) and never reach the controller. A
non-finite computed effort (or a math error on absurd inputs) is replaced by zero
(counted as ``nonfinite_outputs``); the status row then reports the zero that was
commanded. Watchdog zero commands are published without a status row.

Watchdog (steady clock, armed by the first valid input): when the last valid input
is older than ``watchdog_timeout`` in wall time — and, when the node runs on sim
time, also in sim time — the node publishes zero effort every half timeout with a
throttled warning, until data returns. The sim-time condition keeps a lock-step
run (where sim time only advances with the loop, and stops at the end of the
run) from tripping merely because the loop is paused. Nor does it trip when the
inputs stopped because the run ended: our plant announces the stamp of its last
sample on ``plant/done`` (transient local), and an input stream whose last sample
is that one is finished, not stale (also on wall time, e.g. ``ros2 run`` without
``use_sim_time``). A plant that stops anywhere else still trips it.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from typing import Any

from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from ..core.controllers import fjm_control
from ..core.scenario import FJMScenario, USVScenario
from ..core.usv import usv_control
from ..interface import (
    FJM_STATUS_FIELDS,
    TOPIC_CMD_WRENCH,
    TOPIC_EFFORT_COMMANDS,
    TOPIC_ESTIMATE,
    TOPIC_ODOM,
    TOPIC_RUN_DONE,
    TOPIC_STATUS,
    USV_STATUS_FIELDS,
    MessageRejected,
    decode_estimate,
    decode_odometry,
    fill_effort_command,
    fill_status,
    fill_status_layout,
    fill_wrench,
    fjm_status_values,
    index_from_ns,
    stamp_to_ns,
    unwrap_angle,
    usv_status_values,
)
from .params import CONTROLLER_ROS, NodeConfig
from .runner import SampleOrder, UmsNode, diagnostic_level, node_main


class ControllerNode(UmsNode):
    """HSMC / PBHSMC (FJM) or the USV PBHSMC as a node (SPEC §7).

    Parameters
    ----------
    node_name : str
        Default ``controller`` (its parameter-file section).
    **kwargs
        :class:`rclpy.node.Node` keyword arguments.

    Attributes
    ----------
    last_index : int or None
        Sample index of the last input used.
    tripped : bool
        The watchdog is publishing zero effort.
    """

    def __init__(self, node_name: str = "controller", **kwargs: Any) -> None:
        super().__init__(node_name, "controller", CONTROLLER_ROS, **kwargs)
        try:
            self._setup()
        except BaseException:
            self.destroy_node()
            raise

    def _setup(self) -> None:
        scn = self.config.scenario
        self._scenario = scn
        self._order = SampleOrder(int(self.config.ros["max_sample_gap"]))
        self._last_stamp_ns = 0
        self._psi: float | None = None
        self.tripped = False
        self._status = Float64MultiArray()
        qos = self.qos
        fields: tuple[str, ...]
        if isinstance(scn, FJMScenario):
            fields = FJM_STATUS_FIELDS
            self._cmd: Any = Float64MultiArray()
            self._cmd_pub = self.create_publisher(Float64MultiArray, TOPIC_EFFORT_COMMANDS, qos)
            self._sub = self.create_subscription(
                JointState, TOPIC_ESTIMATE, self._on_estimate, qos
            )
            kind = scn.controller.kind
        else:
            fields = USV_STATUS_FIELDS
            self._cmd = WrenchStamped()
            self._cmd_pub = self.create_publisher(WrenchStamped, TOPIC_CMD_WRENCH, qos)
            self._sub = self.create_subscription(Odometry, TOPIC_ODOM, self._on_odom, qos)
            kind = "pbhsmc"
        self._fields = fields
        fill_status_layout(self._status, fields, MultiArrayDimension)
        self._status_pub = self.create_publisher(Float64MultiArray, TOPIC_STATUS, qos)
        for key in (
            "duplicates",
            "restarts",
            "nonfinite_outputs",
            "watchdog_trips",
            "watchdog_zero_commands",
        ):
            self.health.extra[key] = 0
        self._watchdog_timeout = float(self.config.values["watchdog_timeout"])
        self._watchdog = self.wall_timer(self._watchdog_period(), self._check_watchdog)
        self._run_done_ns: int | None = None
        latched = QoSProfile(  # type: ignore[no-untyped-call]
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self._done_sub = self.create_subscription(
            TimeMsg, TOPIC_RUN_DONE, self._on_run_done, latched
        )
        self.get_logger().info(
            f"{self.model} {kind} controller, dt = {self.dt:g} s, "
            f"watchdog {self._watchdog_timeout:g} s"
        )

    def _watchdog_period(self) -> float:
        return min(max(0.5 * self._watchdog_timeout, 0.001), 0.5)

    # ------------------------------------------------------------------ inputs

    @property
    def last_index(self) -> int | None:
        """Sample index of the last input used."""
        return self._order.last

    def _sample_index(self, stamp_ns: int) -> int | None:
        """Index of a new sample, or None when it was a duplicate (answered again).

        Raises
        ------
        MessageRejected
            Off-grid, older, or too far ahead (see :class:`~.runner.SampleOrder`).
        """
        k = index_from_ns(stamp_ns, self.dt_ns)
        order = self._order.check(k)
        if order == "duplicate":
            self.health.count("duplicates")
            self._cmd_pub.publish(self._cmd)
            self._status_pub.publish(self._status)
            return None
        if order == "restart":
            self.get_logger().warning(f"the input stream restarted at sample {k}")
            self.health.count("restarts")
            self._psi = None
        return k

    def _on_estimate(self, msg: JointState) -> None:
        t0 = time.perf_counter()
        try:
            est = decode_estimate(msg)
            k = self._sample_index(est.stamp_ns)
        except MessageRejected as exc:
            self.reject(TOPIC_ESTIMATE, exc.reason)
            return
        if k is None:
            return
        scn = self._scenario
        assert isinstance(scn, FJMScenario)
        t = k * self.dt
        try:
            out = fjm_control(est.state, t, scn.controller, scn.params)
            row = [float(v) for v in fjm_status_values(t, out)]
        except (ArithmeticError, ValueError):  # e.g. math.sin(inf) on absurd estimates
            row = [t] + [math.nan] * (len(self._fields) - 1)
        u, u_raw = row[-1], row[-2]
        if not math.isfinite(u):
            self._nonfinite(f"u = {u}")
            u = 0.0
        elif u != u_raw:
            self.health.saturations += 1
        row[-1] = u  # the status reports the torque actually commanded
        fill_effort_command(self._cmd, u)
        fill_status(self._status, self._fields, row)
        self._publish(k, est.stamp_ns, t0)

    def _on_odom(self, msg: Odometry) -> None:
        t0 = time.perf_counter()
        try:
            od = decode_odometry(msg)
            k = self._sample_index(od.stamp_ns)
        except MessageRejected as exc:
            self.reject(TOPIC_ODOM, exc.reason)
            return
        if k is None:
            return
        scn = self._scenario
        assert isinstance(scn, USVScenario)
        x, y, psi, u, v, r = od.state
        psi = unwrap_angle(psi, self._psi)
        self._psi = psi
        t = k * self.dt
        try:
            out = usv_control((x, y, psi, u, v, r), t, scn.controller, scn.params, scn.path)
            row = [float(v) for v in usv_status_values(t, out)]
        except (ArithmeticError, ValueError):
            row = [t] + [math.nan] * (len(self._fields) - 1)
        tau_u, tau_r = row[-2], row[-1]
        if not (math.isfinite(tau_u) and math.isfinite(tau_r)):
            self._nonfinite(f"tau = ({tau_u}, {tau_r})")
            tau_u = tau_r = 0.0
        elif (tau_u, tau_r) != (row[-4], row[-3]):
            self.health.saturations += 1
        row[-2], row[-1] = tau_u, tau_r
        fill_wrench(self._cmd, k, self.dt_ns, tau_u, tau_r)
        fill_status(self._status, self._fields, row)
        self._publish(k, od.stamp_ns, t0)

    def _nonfinite(self, what: str) -> None:
        self.health.count("nonfinite_outputs")
        self.get_logger().warning(
            f"non-finite control output {what}: publishing zero effort",
            throttle_duration_sec=1.0,
        )

    def _publish(self, k: int, stamp_ns: int, t0: float) -> None:
        self._cmd_pub.publish(self._cmd)
        self._status_pub.publish(self._status)
        self._order.accept(k)
        self._last_stamp_ns = stamp_ns
        h = self.health
        h.samples += 1
        h.last_input = time.monotonic()
        if h.last_input - t0 > self.dt:
            h.deadline_misses += 1
        if self.tripped:
            self.tripped = False
            self.get_logger().info("input is back: watchdog released")

    # ------------------------------------------------------------------ watchdog

    def _on_run_done(self, msg: TimeMsg) -> None:
        """The plant's run ended with the sample stamped ``msg`` (t_N)."""
        try:
            self._run_done_ns = stamp_to_ns(msg)
        except MessageRejected:
            return
        self.get_logger().info(f"the plant's run ended at t = {self._run_done_ns * 1e-9:g} s")

    def input_is_stale(self, now: float | None = None) -> bool:
        """Watchdog condition (see the module docstring); False before the first input."""
        last = self.health.last_input
        if last is None:
            return False
        if self._run_done_ns is not None and self._last_stamp_ns == self._run_done_ns:
            return False  # the last input was the run's last sample: finished, not stale
        now = time.monotonic() if now is None else now
        if now - last <= self._watchdog_timeout:
            return False
        clock = self.get_clock()
        if getattr(clock, "ros_time_is_active", False):
            sim_age = (clock.now().nanoseconds - self._last_stamp_ns) * 1e-9
            if sim_age <= self._watchdog_timeout:
                return False
        return True

    def _check_watchdog(self) -> None:
        if not self.input_is_stale():
            return
        if not self.tripped:
            self.tripped = True
            self.health.count("watchdog_trips")
        self.get_logger().warning(
            f"no fresh input for more than {self._watchdog_timeout:g} s: zero effort",
            throttle_duration_sec=1.0,
        )
        if isinstance(self._cmd, WrenchStamped):
            k = self.last_index or 0
            zero: Any = WrenchStamped()
            fill_wrench(zero, k, self.dt_ns, 0.0, 0.0)
        else:
            zero = Float64MultiArray()
            fill_effort_command(zero, 0.0)
        self.health.count("watchdog_zero_commands")
        self._cmd_pub.publish(zero)

    # ------------------------------------------------------------------ parameters

    def on_config(self, cfg: NodeConfig) -> None:
        """New gains, model parameters and watchdog timeout from the next sample."""
        self._scenario = cfg.scenario
        self._order.max_gap = int(cfg.ros["max_sample_gap"])
        timeout = float(cfg.values["watchdog_timeout"])
        if timeout != self._watchdog_timeout:
            self._watchdog_timeout = timeout
            self._watchdog.cancel()
            self.destroy_timer(self._watchdog)
            self._watchdog = self.wall_timer(self._watchdog_period(), self._check_watchdog)

    def diagnostic_values(self) -> dict[str, Any]:
        """Watchdog state and last sample index."""
        return {
            "sample_index": -1 if self.last_index is None else self.last_index,
            "watchdog": "tripped" if self.tripped else "ok",
        }

    def diagnostic_level(self) -> tuple[int, str]:
        """WARN while the watchdog holds zero effort."""
        if self.tripped:
            return diagnostic_level("WARN"), "watchdog: no fresh input, zero effort"
        if self.last_index is None:
            return diagnostic_level("OK"), "waiting for the first input"
        return diagnostic_level("OK"), "running"


SUMMARY = (
    "Controller of ums_control (SPEC §7): FJM HSMC / PBHSMC on joint_states/estimate\n"
    "-> effort_controller/commands, or the USV PBHSMC on odom -> cmd_wrench; internals\n"
    "on controller/status; wall-clock watchdog."
)


def main(args: Sequence[str] | None = None) -> int:
    """``ros2 run ums_control controller_node --ros-args --params-file SCENARIO.yaml``."""
    return node_main(
        ControllerNode, "controller_node", "controller", SUMMARY, CONTROLLER_ROS, args
    )


if __name__ == "__main__":
    sys.exit(main())
