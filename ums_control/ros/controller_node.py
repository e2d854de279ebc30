"""The controllers as a ROS 2 node (docs/design.md §7): HSMC/PBHSMC or the USV's PBHSMC.

A thin adapter around the core laws the offline simulator calls: the scenario's
:class:`~ums_control.core.joint_loop.JointLoop` (FJM: ``controllers.fjm_control``, class (1):
``class1_laws.class1_control``), the vessel's :func:`~ums_control.core.usv.usv_control`.

* FJM and class (1): on each ``joint_states/estimate`` sample (x̂ stamped t)
  computes u at t − t0 and publishes it on ``effort_controller/commands``
  (Float64MultiArray, one value).
* USV: on each ``odom`` sample (full state; heading unwrapped for continuity)
  computes (τu, τr) at t − t0 and publishes ``cmd_wrench`` with the odometry's
  stamp (force.x = τu, torque.z = τr).
* Both publish ``controller/status`` (Float64MultiArray; ``layout.dim[0].label`` =
  the comma-joined field names of :mod:`ums_control.interface`).
* FJM with ``reference_source`` ``setpoint`` or ``trajectory`` (docs/design.md §1.4):
  ``controller/setpoint`` (Float64MultiArray, one value) and
  ``controller/joint_trajectory`` (trajectory_msgs/JointTrajectory, the unactuated joint
  named as in ``joint_names``) feed a :class:`~ums_control.core.commanded.CommandedReference`
  — the object the offline simulator steps — through a
  :class:`~.reference_inbox.ReferenceInbox`. Before the first command the reference holds
  x̂3 of the first sample; a trajectory stamped t (simulated time) applies from the first sample
  at or after t (stamp 0, or a time already passed: from the next sample, counted from it); a
  setpoint from the next sample. A trajectory the reference refuses (a jump, a limit) is
  logged and the current one kept. Commands are queued from configuration on (also before
  activation).
* USV with ``reference_source`` ``path``: ``controller/path`` (nav_msgs/Path in ``odom``)
  feeds a :class:`~ums_control.core.usv_path.PathFollower` through a
  :class:`~.reference_inbox.PathInbox` (segment by segment, zero surge with the heading held
  before the first path and after the last waypoint). The handlers: :mod:`.controller_commands`.

Time (docs/design.md §7.1): the reference is evaluated at t − t0, t0 = the stamp of the first
accepted sample unless ``time_origin`` fixes it. Our plant stamps t_k = k·dt from
0, so t − t0 = k·dt, the offline simulator's time, bit for bit. Stamps from another
clock (a robot's wall clock, a simulator's ``/clock``) may be jittered, off the
grid, at another rate: any increasing stamp is used; z and the rate of d̂_l step by
the interval since the previous sample (dt after a reset). The node measures the rate it
actually receives and warns when the discrete boundary-layer check of docs/design.md §5
fails at that rate (ρ ≥ 1: S alternates sign every sample; ρ ≥ 2: unstable;
:mod:`.controller_rate`).

A repeated stamp (the plant's start-up re-send) is answered with the stored
command; an older stamp, a first stamp (or one after a pause longer than
``max_gap``) more than ``max_stamp_lead`` ahead of the node's clock, NaN/Inf, wrong
lengths or missing joints (``joint_names``) are rejected (counted, throttled
warning) and never reach the controller. A non-finite computed effort (or a math
error on absurd inputs) is replaced by zero (counted as ``nonfinite_outputs``);
the status row then reports the zero that was commanded. Watchdog zero commands
are published without a status row.

A lifecycle node (:class:`~.managed.UmsLifecycleNode`; ``autostart`` configures and
activates it at start-up): configure builds the publishers, the subscription and
the watchdog from validated parameters; inputs are answered only while active;
deactivate publishes one zero command, then nothing; a stop while commanding
(SIGINT / SIGTERM) publishes one zero command too. Activated again, the first input
more than ``max_gap`` after the last one is no gap (said at INFO, not warned).

The watchdog (zero effort when the input goes stale): :mod:`.controller_watchdog`.
"""

from __future__ import annotations

import math
import sys
import time
from collections import deque
from collections.abc import Sequence
from typing import Any

from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from nav_msgs.msg import Path as NavPath
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory

from ..core.joint_loop import JointController, JointLoop
from ..core.scenario import USVScenario
from ..core.usv import usv_control
from ..core.usv_ilos import line_guidance
from ..interface import (
    FJM_STATUS_FIELDS,
    NS_PER_S,
    TOPIC_CMD_WRENCH,
    TOPIC_EFFORT_COMMANDS,
    TOPIC_ESTIMATE,
    TOPIC_JOINT_TRAJECTORY,
    TOPIC_ODOM,
    TOPIC_PATH,
    TOPIC_RUN_DONE,
    TOPIC_SETPOINT,
    TOPIC_STATUS,
    USV_STATUS_FIELDS,
    MessageRejected,
    StampTracker,
    decode_estimate,
    decode_estimate_disturbance,
    decode_odometry,
    fill_effort_command,
    fill_status,
    fill_status_layout,
    fill_wrench_ns,
    fjm_status_values,
    unwrap_angle,
    usv_status_values,
)
from ..systems import system_for
from .controller_commands import ReferenceCommands
from .controller_rate import (
    RATE_CHECK_PERIOD,
    RATE_WINDOW,
    ReceivedRateCheck,
)
from .controller_watchdog import ControllerWatchdog
from .params import NodeConfig
from .reference_inbox import PathInbox, ReferenceInbox
from .runner import diagnostic_level, input_tracker, node_main

STOP_ACK_TIMEOUT = 0.5
"""Longest wait for the readers to acknowledge the zero command of a stop [s]."""


class ControllerNode(ReferenceCommands, ControllerWatchdog, ReceivedRateCheck):
    """HSMC / PBHSMC (FJM) or the USV PBHSMC as a node (docs/design.md §7).

    Parameters
    ----------
    node_name : str
        Default ``controller`` (its parameter-file section).
    **kwargs
        :class:`rclpy.node.Node` keyword arguments.

    Attributes
    ----------
    last_index : int or None
        Sample index (on the grid of t0) of the last input used, if on it.
    tripped : bool
        The watchdog is publishing zero effort.
    stamps : StampTracker
        Order, time origin and timing of the input stamps.
    """

    def __init__(
        self, node_name: str = "controller", *, estimate_by_call: bool = False, **kwargs: Any
    ) -> None:
        self._by_call = estimate_by_call  # fused (:mod:`.fuse`): no estimate subscription
        super().__init__(node_name, "controller", **kwargs)

    def on_configured(self, cfg: NodeConfig) -> None:
        """Configure: publishers, the input subscription, watchdog and state."""
        scn = self.config.scenario
        self._scenario = scn
        self._loop = self._joint_loop(scn)
        self._controller: JointController | None = (
            None if self._loop is None else self._loop.controller(self.dt)
        )
        self.stamps: StampTracker = input_tracker(self.dt_ns, self.dt, self.config.ros)
        self.joint_names: tuple[str, str] = tuple(self.config.ros["joint_names"])
        self._intervals: deque[int] = deque(maxlen=RATE_WINDOW)
        self._interval: float | None = None  # this sample's measured interval [s]; None: dt
        self._was_reset = False  # z, d̂'s rate restarted: the next sample steps by dt
        self.input_rate: float | None = None
        self.boundary_layer_ratio: float | None = None
        self._rate_warned_at = -math.inf
        self._last_stamp_ns = 0
        self._psi: float | None = None
        self.tripped = False
        self._status = Float64MultiArray()
        qos = self.qos
        fields: tuple[str, ...]
        if self._loop is not None:
            fields = FJM_STATUS_FIELDS
            self._cmd: Any = Float64MultiArray()
            self._cmd_pub = self.create_publisher(Float64MultiArray, TOPIC_EFFORT_COMMANDS, qos)
            self._sub = None
            if not self._by_call:
                self._sub = self.create_subscription(
                    JointState, TOPIC_ESTIMATE, self.when_active(self._on_estimate), self.input_qos
                )
            kind = scn.controller.kind  # type: ignore[union-attr]
            self._inbox = ReferenceInbox(scn, self.dt, self.dt_ns)
            self._setpoint_sub = self.create_subscription(
                Float64MultiArray, TOPIC_SETPOINT, self._on_setpoint, 10
            )
            self._trajectory_sub = self.create_subscription(
                JointTrajectory, TOPIC_JOINT_TRAJECTORY, self._on_trajectory, 10
            )
            self.health.extra["reference_commands"] = 0
            self.health.extra["refused_commands"] = 0
        else:
            fields = USV_STATUS_FIELDS
            self._cmd = WrenchStamped()
            self._cmd_pub = self.create_publisher(WrenchStamped, TOPIC_CMD_WRENCH, qos)
            self._sub = self.create_subscription(
                Odometry, TOPIC_ODOM, self.when_active(self._on_odom), self.input_qos
            )
            kind = "pbhsmc"
            self._paths = PathInbox(scn, self.dt, self.dt_ns)
            self._ilos = line_guidance(scn)  # extension (not in the paper), design §2.1
            self._path_sub = self.create_subscription(NavPath, TOPIC_PATH, self._on_path, 10)
            self.health.extra["reference_commands"] = 0
            self.health.extra["refused_commands"] = 0
        self._fields = fields
        fill_status_layout(self._status, fields, MultiArrayDimension)
        self._status_pub = self.create_publisher(Float64MultiArray, TOPIC_STATUS, qos)
        for key in (
            "duplicates",
            "restarts",
            "gaps",
            "nonfinite_outputs",
            "watchdog_trips",
            "watchdog_zero_commands",
        ):
            self.health.extra[key] = 0
        self._watchdog_timeout = float(self.config.values["watchdog_timeout"])
        self._watchdog = self.wall_timer(self._watchdog_period(), self._check_watchdog)
        self.wall_timer(RATE_CHECK_PERIOD, self.check_input_rate)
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

    def _joint_loop(self, scenario: object) -> JointLoop | None:
        """The scenario's loop (a system on ``joint_states``), None for the USV."""
        make_loop = system_for(self.model).joint_loop
        return None if make_loop is None else make_loop(scenario)

    # ------------------------------------------------------------------ inputs

    @property
    def last_index(self) -> int | None:
        """Sample index (on the grid of t0) of the last input used, if on it."""
        last = self.stamps.last_ns
        return None if last is None else self.stamps.grid_index(last)

    def _now_ns(self) -> int:
        return int(self.get_clock().now().nanoseconds)

    def _sample_time(self, stamp_ns: int) -> float | None:
        """Time t − t0 of a new sample, or None when it was a duplicate (answered again);
        ``_interval`` the time since the previous sample when that is not dt (off the grid).

        Raises
        ------
        MessageRejected
            Older, or too far ahead of the node's clock (see
            :class:`~ums_control.interface.StampTracker`).
        """
        verdict = self.stamps.check(stamp_ns, self._now_ns)
        self._interval = None
        if verdict.kind == "duplicate":
            self.health.count("duplicates")
            self._cmd_pub.publish(self._cmd)
            self._status_pub.publish(self._status)
            return None
        if verdict.kind == "restart":
            self.get_logger().warning("the input stream restarted (stamps went back)")
            self.health.count("restarts")
            self._psi = None
            self._intervals.clear()
            self._reset_controller()
            if self._loop is not None:
                self._inbox.restart(self._scenario)
            else:
                self._paths.restart(self._scenario)
        elif verdict.kind == "resume":  # activated again after a deactivate: no fault
            self._reset_controller()
            self.get_logger().info(
                f"active again after {verdict.interval_ns / NS_PER_S:.3f} s without input"
            )
        elif verdict.kind == "gap":
            self._reset_controller()
            self.health.count("gaps")
            self.get_logger().warning(
                f"no input for {verdict.interval_ns / NS_PER_S:.3f} s (more than max_gap)",
                throttle_duration_sec=1.0,
            )
        elif verdict.kind == "next":
            self._intervals.append(verdict.interval_ns)
            if verdict.interval_ns != self.dt_ns and not self._was_reset:  # off the grid
                self._interval = verdict.interval_ns / NS_PER_S
        self._was_reset = False
        return self.stamps.time_of(stamp_ns)  # before the first accept: t0 = this stamp

    def _on_estimate(self, msg: JointState) -> None:
        t0 = time.perf_counter()
        try:
            est = decode_estimate(msg, self.joint_names)
            d_hat = decode_estimate_disturbance(msg, self.joint_names)
            if d_hat is None and self._compensates:
                raise MessageRejected(
                    "no effort: disturbance_compensation needs the disturbance observer's "
                    "(d_m_hat, d_l_hat) in the estimate's effort (docs/design.md §1.6)"
                )
            t = self._sample_time(est.stamp_ns)
        except MessageRejected as exc:
            self.reject(TOPIC_ESTIMATE, exc.reason)
            return
        if t is None:
            return
        ctl = self._controller
        assert ctl is not None
        try:
            ref = self._reference_at(t, est.stamp_ns, est.state[2])
            out = ctl.control(est.state, t, ref, d_hat, self._interval)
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
        self._publish(est.stamp_ns, t0)

    def take_estimate(self, msg: JointState) -> None:
        """An estimate handed over by a call (observer and controller fused, :mod:`.fuse`):
        answered as one received on ``joint_states/estimate``, while active."""
        if self.is_active:
            self._on_estimate(msg)

    @property
    def _compensates(self) -> bool:
        """The controller uses the disturbance observer's d̂ (docs/design.md §1.6)."""
        ctl = getattr(self._scenario, "controller", None)
        return bool(getattr(ctl, "disturbance_compensation", False))

    def _reset_controller(self) -> None:
        """z = 0 of the integral surface (extension, docs/design.md §1.5), if any."""
        self._was_reset = True
        if self._controller is not None:
            self._controller.reset()
        ilos = getattr(self, "_ilos", None)
        if ilos is not None:
            ilos.guidance.stop()

    def _on_odom(self, msg: Odometry) -> None:
        t0 = time.perf_counter()
        try:
            od = decode_odometry(msg)
            t = self._sample_time(od.stamp_ns)
        except MessageRejected as exc:
            self.reject(TOPIC_ODOM, exc.reason)
            return
        if t is None:
            return
        scn = self._scenario
        assert isinstance(scn, USVScenario)
        x, y, psi, u, v, r = od.state
        psi = unwrap_angle(psi, self._psi)
        self._psi = psi
        try:
            if self._paths.follower is None and self._ilos is not None:
                out = self._ilos.control((x, y, psi, u, v, r), t, scn.controller, scn.params)
            elif self._paths.follower is None:
                out = usv_control((x, y, psi, u, v, r), t, scn.controller, scn.params, scn.path)
            else:
                origin = self.stamps.origin_ns
                out, refusals = self._paths.control(
                    (x, y, psi, u, v, r),
                    t,
                    od.stamp_ns if origin is None else origin,
                    scn.controller,
                    scn.params,
                )
                for reason in refusals:
                    self.health.count("refused_commands")
                    self.get_logger().warning(reason)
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
        fill_wrench_ns(self._cmd, od.stamp_ns, tau_u, tau_r)
        fill_status(self._status, self._fields, row)
        self._publish(od.stamp_ns, t0)

    def _nonfinite(self, what: str) -> None:
        self.health.count("nonfinite_outputs")
        self.get_logger().warning(
            f"non-finite control output {what}: publishing zero effort",
            throttle_duration_sec=1.0,
        )

    def _publish(self, stamp_ns: int, t0: float) -> None:
        self.await_subscribers()
        self._cmd_pub.publish(self._cmd)
        self._status_pub.publish(self._status)
        self.stamps.accept(stamp_ns)
        self._last_stamp_ns = stamp_ns
        h = self.health
        h.samples += 1
        h.last_input = time.monotonic()
        if h.last_input - t0 > self.dt:
            h.deadline_misses += 1
        if self.tripped:
            self.tripped = False
            self.get_logger().info("input is back: watchdog released")

    def on_activated(self) -> None:
        """Active: the watchdog re-arms with the first input from now on; after a
        deactivate, the first input beyond ``max_gap`` is no gap (said at INFO)."""
        self.health.last_input = None
        self.tripped = False
        self._reset_controller()
        if self.stamps.last_ns is not None:
            self.stamps.resume()

    def on_deactivating(self) -> None:
        """Deactivated: one zero command, then nothing (no commands, no watchdog)."""
        self._cmd_pub.publish(self._zero_command())

    def on_stop(self) -> None:
        """Stopped while commanding: one zero command, so the robot does not hold u.

        Not after the input went stale: then the watchdog has zeroed the effort
        already (wall time), or the loop is paused or over (sim time; e.g. a
        finished lock-step run, whose bag thus holds one command per sample). Waits
        (at most :data:`STOP_ACK_TIMEOUT`) for the readers to acknowledge it: the
        publisher is destroyed right after, which would drop an unsent sample.
        """
        if self.is_active and self.is_commanding():
            self._cmd_pub.publish(self._zero_command())
            self._cmd_pub.wait_for_all_acked(Duration(seconds=STOP_ACK_TIMEOUT))

    # ------------------------------------------------------------------ parameters

    def on_config(self, cfg: NodeConfig) -> None:
        """New gains, model parameters and watchdog timeout from the next sample."""
        self._scenario = cfg.scenario
        self._loop = self._joint_loop(cfg.scenario)
        if self._loop is not None:  # new gains (k_i too) from the next sample, z kept
            self._controller = self._loop.controller(self.dt, self._controller)
        self.stamps.max_gap_ns = round(float(cfg.ros["max_gap"]) * NS_PER_S)
        self.stamps.max_lead_ns = round(float(cfg.ros["max_stamp_lead"]) * NS_PER_S)
        self._rate_warned_at = -math.inf  # re-check the received rate with the new gains
        timeout = float(cfg.values["watchdog_timeout"])
        if timeout != self._watchdog_timeout:
            self._watchdog_timeout = timeout
            self._watchdog.cancel()
            self.destroy_timer(self._watchdog)
            self._watchdog = self.wall_timer(self._watchdog_period(), self._check_watchdog)

    def diagnostic_values(self) -> dict[str, Any]:
        """Watchdog state, last sample index, time origin, received rate and ρ."""
        origin = self.stamps.origin_ns
        return {
            "sample_index": -1 if self.last_index is None else self.last_index,
            "watchdog": "tripped" if self.tripped else "ok",
            "time_origin_s": "none" if origin is None else f"{origin / NS_PER_S:.9f}",
            "input_rate_hz": "none" if self.input_rate is None else f"{self.input_rate:.1f}",
            "boundary_layer_rho": "none"
            if self.boundary_layer_ratio is None
            else f"{self.boundary_layer_ratio:.4g}",
        }

    def diagnostic_level(self) -> tuple[int, str]:
        """WARN while the watchdog holds zero effort."""
        if self.tripped:
            return diagnostic_level("WARN"), "watchdog: no fresh input, zero effort"
        if self.last_index is None:
            return diagnostic_level("OK"), "waiting for the first input"
        return diagnostic_level("OK"), "running"


SUMMARY = (
    "Controller of ums_control (docs/design.md §7): HSMC / PBHSMC on joint_states/estimate\n"
    "-> effort_controller/commands, or the USV PBHSMC on odom -> cmd_wrench; internals\n"
    "on controller/status; wall-clock watchdog."
)


def main(args: Sequence[str] | None = None) -> int:
    """``ros2 run ums_control controller_node --ros-args --params-file SCENARIO.yaml``."""
    return node_main(ControllerNode, "controller_node", "controller", SUMMARY, args)


if __name__ == "__main__":
    sys.exit(main())
