"""A simulated plant's samples (docs/design.md §7): publish, advance, end the run.

The base of :class:`~.plant_node.PlantNode` that its lock-step (:mod:`.plant_lockstep`)
and realtime (:mod:`.plant_realtime`) halves share: the messages of sample k
(``/clock`` = t_k, the ground truth, the measurement, and every ``markers.rate``
stride the ``visualization/markers``), RK4 x_k → x_{k+1} holding a command (a command
that would make the state non-finite is rejected, the state kept), and the two ends
of a run: done (``plant/done`` with the stamp of t_N; with ``exit_on_done`` the
readers' acknowledgements, then exit 0) and diverged (no finite successor, not even
with zero effort: one ERROR line, exit 1).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import Point
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from .. import markers
from ..config import ConfigError
from ..core.joint_loop import JointLoop, JointPlant
from ..core.plants import FJMPlant
from ..core.steppers import USVPlant
from ..core.usv import LinePath
from ..interface import (
    FJM_MARKER_FRAME,
    TOPIC_MARKERS,
    TOPIC_RUN_DONE,
    USV_MARKER_FRAME,
    MessageRejected,
    fill_clock,
    fill_ground_truth,
    fill_measurement,
    fill_odometry,
    sample_stamp,
)
from ..systems import system_for
from .runner import UmsNode, all_finite

ACK_TIMEOUT = 10.0
"""Longest wait [s], before an ``exit_on_done`` exit, for the readers' acknowledgements."""


class PlantSampling(UmsNode):
    """What both modes of the plant node do with a sample (module docstring).

    The state is set up by :meth:`.plant_node.PlantNode._setup`; declared here for
    the halves that use it.
    """

    mode: str
    steps: int
    k: int
    plant: JointPlant | USVPlant
    u_prev: tuple[float, ...]
    started: bool
    done: bool
    waiting: bool
    diverged: str
    _loop: JointLoop | None
    _zero: tuple[float, ...]
    _joint_names: tuple[str, str]
    _clock_on: bool
    _clock_pub: Any
    _clock_msg: ClockMsg
    _meas_pub: Any
    _meas_msg: Any
    _gt_pub: Any
    _gt_msg: JointState
    _own_pubs: dict[str, Any]
    _cmd_topic: str
    _cmd_sub: Any
    _exit_on_done: bool
    _rt_timer: Any
    done_hooks: list[Callable[[int], None]]
    """Called with the stamp of t_N as the run is done (besides ``plant/done``)."""

    def _publish_sample(self, k: int, measurement_only: bool = False) -> None:
        dt_ns = self.dt_ns
        state = self.plant.state
        if not measurement_only and self._clock_on:
            fill_clock(self._clock_msg, k, dt_ns)
            self._clock_pub.publish(self._clock_msg)
        if self._loop is not None:
            u = self.u_prev[0]
            names = self._joint_names
            # ground truth only for a reader (2 µs to ask, 13 µs to publish to no one)
            if not measurement_only and self._gt_pub.get_subscription_count():
                fill_ground_truth(self._gt_msg, k, dt_ns, state, u, names)  # type: ignore[arg-type]
                self._gt_pub.publish(self._gt_msg)
            y1, y3 = self.plant.measure()  # type: ignore[union-attr]
            fill_measurement(self._meas_msg, k, dt_ns, y1, y3, u, names)  # type: ignore[arg-type]
        else:
            fill_odometry(self._meas_msg, k, dt_ns, state)  # type: ignore[arg-type]
        self._meas_pub.publish(self._meas_msg)
        self.health.samples += 1
        if not measurement_only and self._marker_stride and k % self._marker_stride == 0:
            self._publish_markers(k)

    def _advance(self, u: tuple[float, ...]) -> None:
        """RK4 x_k → x_{k+1} holding ``u``; k += 1.

        Raises
        ------
        MessageRejected
            ``u`` drives the state to non-finite values (e.g. a finite 1e308): the
            state is left at x_k.
        """
        k = self.k
        saved = self.plant.state
        try:
            if isinstance(self.plant, USVPlant):
                self.plant.advance(u[0], u[1], k)
            else:
                self.plant.advance(u[0], k)
            ok = all_finite(self.plant.state)
        except (ArithmeticError, ValueError):
            ok = False
        if not ok:
            self.plant.state = saved
            raise MessageRejected(f"command {list(u)} drives the simulated state to non-finite")
        self.u_prev = u
        self.k = k + 1

    def _finite_successor(self, u: tuple[float, ...]) -> bool:
        """Whether RK4 holding ``u`` advances x_k to a finite state (x_k is kept)."""
        saved = self.plant.state
        try:
            if isinstance(self.plant, USVPlant):
                self.plant.advance(u[0], u[1], self.k)
            else:
                self.plant.advance(u[0], self.k)
            return all_finite(self.plant.state)
        except (ArithmeticError, ValueError):
            return False
        finally:
            self.plant.state = saved

    def _diverge(self, u: tuple[float, ...]) -> None:
        """The state x_k has no finite successor, not even with zero effort: stop (exit 1)."""
        self.waiting = False
        if self._rt_timer is not None:
            self._rt_timer.cancel()
        state = ", ".join(f"{float(v):.6g}" for v in self.plant.state)
        self.diverged = (
            f"simulation diverged at t = {self.k * self.dt:.6f} s (sample {self.k}): "
            f"state [{state}] has no finite successor, not even with zero effort "
            f"(command {[float(v) for v in u]} rejected); stopping"
        )
        self.fail(self.diverged)

    def _finish(self) -> None:
        self.done = True
        self.waiting = False
        if self._rt_timer is not None:
            self._rt_timer.cancel()
        self.get_logger().info(f"run done: samples 0..{self.k} published")
        self._done_msg.sec, self._done_msg.nanosec = sample_stamp(self.k, self.dt_ns)
        self._done_pub.publish(self._done_msg)
        for hook in self.done_hooks:  # nodes of this process (:mod:`.compose`)
            hook(self.k * self.dt_ns)
        self.publish_diagnostics()  # the run's totals, also when diagnostics_period is long
        if self._exit_on_done:
            # a reader that lags (the recorder, over UDP, under load) would lose what it
            # has not yet received when the process exits: in hand-run trials on a loaded
            # machine a bag lost the last ~0.4 s of /clock and markers that way
            self.await_acks(ACK_TIMEOUT)
            self.exit_requested = True

    # ------------------------------------------------------------------ markers, done

    def _setup_markers(self) -> None:
        """The ``visualization/markers`` and ``plant/done`` publishers (module docstring)."""
        try:
            self._marker_stride = markers.marker_stride(
                1.0 / self.dt, float(self.config.ros["markers.rate"])
            )
        except ValueError as exc:
            raise ConfigError(f"{self.get_fully_qualified_name()}: markers.rate: {exc}") from None
        if not system_for(self.model).marker_frame:  # no geometry to draw
            self._marker_stride = 0
        self._marker_pub = self.create_publisher(MarkerArray, TOPIC_MARKERS, self.qos)
        self._marker_msg = MarkerArray()
        self._own_pubs[TOPIC_MARKERS] = self._marker_pub
        self._trace = markers.PathTrace()
        latched = QoSProfile(  # type: ignore[no-untyped-call]
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self._done_pub = self.create_publisher(TimeMsg, TOPIC_RUN_DONE, latched)
        self._done_msg = TimeMsg()

    def _publish_markers(self, k: int) -> None:
        t = k * self.dt
        state = [float(v) for v in self.plant.state]
        if isinstance(self.plant, FJMPlant):
            shapes = markers.fjm_shapes(t, state, self.plant.params)
            frame = FJM_MARKER_FRAME
        else:
            changed = self._trace.add(state[0], state[1])
            path = getattr(self.config.scenario, "path", LinePath())
            duration = self.steps * self.dt
            shapes = markers.usv_shapes(t, state, path, duration, self._trace, changed)
            frame = USV_MARKER_FRAME
        markers.fill_marker_array(self._marker_msg, shapes, k, self.dt_ns, frame, Marker, Point)
        self._marker_pub.publish(self._marker_msg)
