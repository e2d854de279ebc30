"""The simulated plant as a ROS 2 node (docs/design.md §3, §7): FJM, class (1) or USV.

A thin adapter: messages ↔ numbers through :mod:`ums_control.interface`, the
integration and the disturbance by the very objects the offline simulator runs: for
a system on ``joint_states`` (the FJM, a ``model: class1`` file) the plant and
disturbance its scenario's :class:`~ums_control.core.joint_loop.JointLoop` builds
(:class:`~ums_control.core.plants.FJMPlant`, or MuJoCo's with ``engine: mujoco``;
:class:`~ums_control.core.class1_sim.Class1Plant`), for the USV
:class:`~ums_control.core.steppers.USVPlant` (classical RK4 with zero-order hold each).

Topics (relative, so ``-r __ns:=/robot1`` moves the system):

* FJM and class (1): publishes ``joint_states`` (joints ``motor``, ``link`` for the FJM,
  the file's ``joint_names`` for a class-(1) system; position = measured (x1, x3);
  effort = (u_{k-1}, 0), the effort applied over [t_{k-1}, t_k) per joint; velocity
  empty) and ``joint_states/ground_truth`` (full state, same effort); subscribes
  ``effort_controller/commands`` (Float64MultiArray, one value).
* USV: publishes ``odom`` (pose in ``odom`` with a yaw quaternion, twist u, v, r in
  ``base_link``; it is also the ground truth); subscribes ``cmd_wrench``
  (WrenchStamped: force.x = τu, torque.z = τr).
* ``/clock`` (rosgraph_msgs/Clock) with the sample time t_k: in lock-step always; in
  realtime only with ``realtime_clock: true`` (the nodes run on wall time there;
  off, the plant publishes one message less per sample).
* ``visualization/markers`` (visualization_msgs/MarkerArray): what the plant looks
  like (:mod:`ums_control.markers`), stamped with the sample time, every
  round(rate / ``markers.rate``) samples (default 30 Hz; 0 turns it off), counted in
  samples so lock-step bags hold the same frames every run. A system without a marker
  geometry (``SystemDescription.marker_frame`` empty: a class-(1) file) publishes none.
* ``plant/done`` (builtin_interfaces/Time, reliable, transient local): the stamp of
  the last sample t_N, published when the run is done, so the controller's watchdog
  knows the inputs stopped because the run ended.

Lock-step protocol (``mode: lockstep``; deterministic, equals the offline run):

1. Wait until ``wait_for`` holds (default ``auto``: the measurement topic has a
   matched subscriber, the FJM estimate topic has a publisher and a subscriber, the
   command topic has a matched publisher), then ``wait_settle`` more seconds, or
   until ``wait_timeout`` (then start anyway, with a warning).
2. Publish sample k: ``/clock`` = t_k, then the ground truth (FJM), then the
   measurement; its effort field is u_{k-1} (u_{-1} = 0).
3. Wait for the command of sample k. A WrenchStamped matches when its
   ``header.stamp`` equals t_k (others are counted as ``late_commands`` and
   dropped). A Float64MultiArray has no stamp: the first *valid* command received
   after publishing sample k is taken as u_k (commands arriving while nothing is
   awaited are counted as ``unexpected_commands``). Invalid commands (NaN, Inf,
   wrong length, or so large that the RK4 state would not be finite) are rejected
   and counted; the plant keeps waiting.
4. Advance x_k → x_{k+1} by RK4 holding u_k (``FJMPlant.advance(u, k)``), k += 1,
   go to 2. After sample N = duration/dt and its command, the run is done: the
   node idles (late subscribers still see its diagnostics) or, with
   ``exit_on_done``, the process exits with code 0 once every reliable reader (the
   recorder too) has acknowledged what it published (at most
   :data:`.plant_sampling.ACK_TIMEOUT` s).
5. Start-up handshake: if the command of sample 0 has not come within
   ``lockstep_resend`` seconds, sample 0's measurement is published again (the
   observer and controller answer a repeated stamp with their stored output). A
   WrenchStamped answer carries its stamp; for the unstamped Float64MultiArray the
   first answer is u_0 and further answers (one per publication of sample 0) are
   absorbed as ``duplicate_commands`` until they all came or two resend periods
   passed, so that none is taken for u_1.

Realtime (``mode: realtime``): a steady-clock timer at ``rate``; at tick k the node
publishes sample k, then advances holding the latest valid command (zero-order
hold). No command for ``command_timeout`` seconds → zero effort (counted as
``command_timeouts``); a tick without a command newer than the previous tick
(Float64MultiArray) or whose newest command is older than t_{k-1}
(WrenchStamped) counts as ``late_commands``; a non-finite command is rejected and
zero is held; a tick later than 1.5 periods counts as a deadline miss. The ticks' timing
goes to ``/diagnostics`` (:mod:`.timing`): the rate achieved and the misses over the last
second (level WARN above 1 % of the samples, ERROR above 10 %), and over the run the
achieved rate, the misses and the worst latency (how much later than one period after
the previous tick a tick came), published once more when the run is done.

Divergence (both modes): a state that no command, not even zero effort, advances to a
finite state is a simulator that has diverged. The node logs one ERROR line (time,
sample, state, "diverged"), reports it at level ERROR on ``/diagnostics``, stops
publishing and exits with code 1 (:meth:`~.runner.UmsNode.fail`): a launcher stops the
rest of the system in order and closes the bag.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import Any

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ..config import ConfigError
from ..core.disturbances import Disturbance
from ..core.joint_loop import JointLoop, JointPlant
from ..core.scenario import RunSettings, USVScenario
from ..core.steppers import USVPlant
from ..interface import (
    TOPIC_CLOCK,
    TOPIC_CMD_WRENCH,
    TOPIC_EFFORT_COMMANDS,
    TOPIC_GROUND_TRUTH,
    TOPIC_JOINT_STATES,
    TOPIC_ODOM,
    MessageRejected,
    decode_effort_command,
    decode_wrench,
)
from ..systems import system_for
from .params import NodeConfig
from .plant_lockstep import PlantLockstep
from .plant_realtime import PlantRealtime
from .runner import diagnostic_level, node_main
from .timing import DeadlineWindow

WaitCondition = tuple[str, int, int]
"""(topic, minimum subscribers, minimum publishers)."""


def parse_wait_for(entries: Sequence[str], model: str, mode: str) -> list[WaitCondition]:
    """The start conditions of ``wait_for`` (see the module docstring).

    ``auto`` expands, in lock-step, to the loop being connected: FJM
    ``joint_states:1``, ``joint_states/estimate:1:1``,
    ``effort_controller/commands:0:1``; USV ``odom:1``, ``cmd_wrench:0:1``. In
    realtime ``auto`` is empty.

    Raises
    ------
    ConfigError
        An entry that is not ``auto`` or ``topic:subs[:pubs]``.
    """
    out: list[WaitCondition] = []
    for entry in entries:
        e = entry.strip()
        if not e:
            continue
        if e == "auto":
            if mode != "lockstep":
                continue
            out += system_for(model).lockstep_waits
            continue
        parts = e.split(":")
        try:
            if len(parts) not in (2, 3) or not parts[0]:
                raise ValueError
            subs = int(parts[1])
            pubs = int(parts[2]) if len(parts) == 3 else 0
            if subs < 0 or pubs < 0:
                raise ValueError
        except ValueError:
            raise ConfigError(
                f"wait_for: {entry!r} is not 'auto' or 'topic:min_subscribers[:min_publishers]'"
            ) from None
        out.append((parts[0], subs, pubs))
    return out


class PlantNode(PlantLockstep, PlantRealtime):
    """The FJM or USV simulator node (docs/design.md §7).

    Parameters
    ----------
    node_name : str
        Default ``plant`` (its parameter-file section).
    **kwargs
        :class:`rclpy.node.Node` keyword arguments (``context``, ``cli_args``,
        ``parameter_overrides``, ``namespace``, ...).

    Attributes
    ----------
    k : int
        Index of the last published sample.
    plant : JointPlant or USVPlant
    done : bool
        The last sample N has been published and answered.
    """

    def __init__(self, node_name: str = "plant", **kwargs: Any) -> None:
        super().__init__(node_name, "plant", **kwargs)
        try:
            self._setup()
        except BaseException:
            self.destroy_node()
            raise

    def _setup(self) -> None:
        cfg = self.config
        scn = cfg.scenario
        run = scn.run
        self.mode = str(cfg.values["mode"])
        self.steps = run.steps
        self._command_timeout = float(cfg.values["command_timeout"])
        self._exit_on_done = bool(cfg.ros["exit_on_done"])
        self._settle = float(cfg.ros["wait_settle"])
        self._wait_timeout = float(cfg.ros["wait_timeout"])
        self._resend = float(cfg.ros["lockstep_resend"])
        self._clock_on = self.mode == "lockstep" or bool(cfg.ros["realtime_clock"])
        self._conditions = parse_wait_for(cfg.ros["wait_for"], self.model, self.mode)
        make_loop = system_for(self.model).joint_loop
        self._loop: JointLoop | None = None if make_loop is None else make_loop(scn)
        dist = self._disturbance(run)
        qos = self.qos
        self._clock_pub = self.create_publisher(ClockMsg, TOPIC_CLOCK, qos)
        self._clock_msg = ClockMsg()
        self._joint_names = ("", "")
        if self._loop is not None:
            self.plant = self._joint_plant(self._loop, dist)
            self._joint_names = self._loop.joint_names
            self._zero = (0.0,)
            self._meas_pub = self.create_publisher(JointState, TOPIC_JOINT_STATES, qos)
            self._gt_pub = self.create_publisher(JointState, TOPIC_GROUND_TRUTH, qos)
            self._meas_msg = JointState()
            self._gt_msg = JointState()
            self._cmd_sub = self.create_subscription(
                Float64MultiArray, TOPIC_EFFORT_COMMANDS, self._on_effort, qos
            )
            self._own_pubs = {
                TOPIC_JOINT_STATES: self._meas_pub,
                TOPIC_GROUND_TRUTH: self._gt_pub,
                TOPIC_CLOCK: self._clock_pub,
            }
            self._cmd_topic = TOPIC_EFFORT_COMMANDS
        else:
            assert isinstance(scn, USVScenario)
            self.plant = USVPlant(scn.params, dist, [float(v) for v in scn.initial_state], self.dt)
            self._zero = (0.0, 0.0)
            self._meas_pub = self.create_publisher(Odometry, TOPIC_ODOM, qos)
            self._meas_msg = Odometry()
            self._cmd_sub = self.create_subscription(
                WrenchStamped, TOPIC_CMD_WRENCH, self._on_wrench, qos
            )
            self._own_pubs = {TOPIC_ODOM: self._meas_pub, TOPIC_CLOCK: self._clock_pub}
            self._cmd_topic = TOPIC_CMD_WRENCH
        self.k = 0
        self.u_prev = self._zero
        self.started = False
        self.done = False
        self.waiting = False
        self._final = None
        self._answers0 = 0
        self._u0 = self._zero
        self._absorb_until = 0.0
        self._wait_since = 0.0
        self._created = time.monotonic()
        self._ok_since: float | None = None
        self._missing = ""
        # realtime: the latest valid command, when it came, which sample it refers to
        self._latest = None
        self._latest_wall = 0.0
        self._latest_stamp = None
        self._fresh = False
        self._timed_out = False
        self._last_tick = 0.0
        self.timing = DeadlineWindow(1.0 / self.dt)
        self.diverged = ""
        for key in (
            "late_commands",
            "command_timeouts",
            "unexpected_commands",
            "duplicate_commands",
            "resends",
        ):
            self.health.extra[key] = 0
        self.done_hooks = []
        self._start_timer = self.wall_timer(0.02, self._try_start)
        self._rt_timer = None
        self._resend_timer = None
        self._setup_markers()
        self.get_logger().info(
            f"{self.model} plant, {self.mode}, dt = {self.dt:g} s, N = {self.steps} samples, "
            f"disturbance {run.disturbance}"
        )

    def _joint_plant(self, loop: JointLoop, dist: Disturbance) -> JointPlant:
        """The plant the scenario's loop builds (the FJM's of the read-only ``engine``
        parameter, ``builtin`` | ``mujoco``).

        Raises
        ------
        ConfigError
            The engine cannot be built (``mujoco`` not installed: says what to install).
        """
        try:
            plant = loop.plant(dist, self.dt)
        except (ValueError, FileNotFoundError) as exc:
            raise ConfigError(f"{self.get_fully_qualified_name()}: engine: {exc}") from None
        if loop.engine != "builtin":
            where = getattr(plant, "model_path", "")
            self.get_logger().info(f"plant engine {loop.engine}: {where}")
        return plant

    def _disturbance(self, run: RunSettings) -> Disturbance:
        try:
            if self._loop is not None:
                return self._loop.disturbance()
            return system_for(self.model).make_disturbance(
                run.disturbance, scale=run.disturbance_scale, seed=run.seed
            )
        except ValueError as exc:
            raise ConfigError(f"{self.get_fully_qualified_name()}: disturbance: {exc}") from None

    # ------------------------------------------------------------------ start

    def _count(self, topic: str, subs: bool) -> int:
        pub = self._own_pubs.get(topic)
        if subs and pub is not None:
            return int(pub.get_subscription_count())
        if not subs and topic == self._cmd_topic:
            return int(self._cmd_sub.get_publisher_count())
        return int(self.count_subscribers(topic) if subs else self.count_publishers(topic))

    def start_conditions(self) -> tuple[bool, str]:
        """Whether ``wait_for`` holds, and what is missing."""
        missing = []
        for topic, subs, pubs in self._conditions:
            ns, np_ = self._count(topic, True), self._count(topic, False)
            if ns < subs or np_ < pubs:
                missing.append(f"{topic} ({ns}/{subs} subscribers, {np_}/{pubs} publishers)")
        return not missing, ", ".join(missing)

    def _try_start(self) -> None:
        if self.started:
            return
        now = time.monotonic()
        ok, self._missing = self.start_conditions()
        if ok:
            if self._ok_since is None:
                self._ok_since = now
            if now - self._ok_since < self._settle:
                return
        else:
            self._ok_since = None
            if not (self._wait_timeout > 0.0 and now - self._created > self._wait_timeout):
                return
            self.get_logger().warning(
                f"starting after {self._wait_timeout:g} s without: {self._missing}"
            )
        self._start()

    def _start(self) -> None:
        self.started = True
        self._start_timer.cancel()
        self.destroy_timer(self._start_timer)
        self.get_logger().info("starting at sample 0")
        if self.mode == "lockstep":
            self._publish_sample(0)
            self.waiting = True
            self._wait_since = time.monotonic()
            if self._resend > 0.0:
                self._resend_timer = self.wall_timer(min(0.05, self._resend), self._check_resend)
        else:
            self._last_tick = time.monotonic()
            self._rt_timer = self.wall_timer(self.dt, self._tick)

    # ------------------------------------------------------------------ commands

    def _on_effort(self, msg: Float64MultiArray) -> None:
        try:
            u = decode_effort_command(msg)
        except MessageRejected as exc:
            self._rejected_command(exc.reason)
            return
        if self.mode == "lockstep":
            self._lockstep_command((u,))
        else:
            self._realtime_command((u,), None)

    def _on_wrench(self, msg: WrenchStamped) -> None:
        try:
            w = decode_wrench(msg)
        except MessageRejected as exc:
            self._rejected_command(exc.reason)
            return
        if self.mode == "lockstep":
            if not self.waiting:
                self.health.count("unexpected_commands")
                return
            if w.stamp_ns != self.k * self.dt_ns:
                self.health.count("late_commands")
                return
            self._lockstep_command((w.tau_u, w.tau_r))
        else:
            self._realtime_command((w.tau_u, w.tau_r), w.stamp_ns)

    def _rejected_command(self, reason: str) -> None:
        self.reject(self._cmd_topic, reason)
        if self.mode == "realtime":
            self._realtime_command(self._zero, None)

    # ------------------------------------------------------------------ parameters

    def on_config(self, cfg: NodeConfig) -> None:
        """Apply accepted changes: model parameters, duration, disturbance scale, timeouts."""
        scn = cfg.scenario
        make_loop = system_for(self.model).joint_loop
        if make_loop is not None:
            self._loop = make_loop(scn)
            self._loop.retune_plant(self.plant)  # type: ignore[arg-type]
        else:
            self.plant.params = scn.params  # type: ignore[union-attr]
        self.plant.disturbance = self._disturbance(scn.run)
        self._command_timeout = float(cfg.values["command_timeout"])
        self._exit_on_done = bool(cfg.ros["exit_on_done"])
        self._clock_on = self.mode == "lockstep" or bool(cfg.ros["realtime_clock"])
        self.steps = scn.run.steps
        if self.done and self.k < self.steps:
            self.done = False
            self.get_logger().info(f"duration extended: continuing to sample {self.steps}")
            if self.mode == "lockstep" and self._final is not None:
                self.waiting = True
                final, self._final = self._final, None
                self._step(final)
            elif self._rt_timer is not None:
                self._last_tick = time.monotonic()  # the pause was not a missed deadline
                self._rt_timer.reset()

    # ------------------------------------------------------------------ diagnostics

    def diagnostic_values(self) -> dict[str, Any]:
        """Mode, sample index, run state; in realtime the ticks' timing (module docstring)."""
        if self.diverged:
            state = "diverged"
        else:
            state = "done" if self.done else ("running" if self.started else "waiting")
        values: dict[str, Any] = {
            "mode": self.mode,
            "sample_index": self.k,
            "sample_time_s": f"{self.k * self.dt:.6f}",
            "state": state,
        }
        if not self.started:
            values["waiting_for"] = self._missing
        if self.mode == "realtime":
            values.update(self._timing_values())
        return values

    def diagnostic_level(self) -> tuple[int, str]:
        """ERROR once diverged; the timing's level in realtime; WARN while waiting to start
        or while commands time out. A command timeout is always in the message, first:
        on a loaded machine it comes with missed deadlines (both WARN), and the timing's
        message alone hid it."""
        if self.diverged:
            return diagnostic_level("ERROR"), self.diverged
        if not self.started:
            return diagnostic_level("WARN"), f"waiting for: {self._missing or 'settle'}"
        level, message = "OK", "run done" if self.done else "running"
        if self.mode == "realtime":
            level, message = self._timing_level(message)
        if self._timed_out:
            timeout = "command timeout: zero effort"
            if level == "OK":
                return diagnostic_level("WARN"), timeout
            return diagnostic_level(level), f"{timeout}; {message}"
        return diagnostic_level(level), message


SUMMARY = (
    "Simulated FJM / class-(1) / USV plant of ums_control (docs/design.md §7): publishes the\n"
    "measurement (joint_states or odom), the ground truth on joint_states and /clock; applies\n"
    "the commands (effort_controller/commands or cmd_wrench); mode lockstep or realtime."
)


def main(args: Sequence[str] | None = None) -> int:
    """``ros2 run ums_control plant_node --ros-args --params-file SCENARIO.yaml``."""
    return node_main(PlantNode, "plant_node", "plant", SUMMARY, args)


if __name__ == "__main__":
    sys.exit(main())
