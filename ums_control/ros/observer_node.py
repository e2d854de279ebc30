"""The state observer (SMO, Eq. 4, or PBSMO, Eqs. 22-24) as a ROS 2 node (docs/design.md §7).

A thin adapter around the observer the scenario's
:class:`~ums_control.core.joint_loop.JointLoop` builds — the FJM's
:class:`~ums_control.core.steppers.FJMObserver`, a class-(1) file's
:class:`~ums_control.core.class1_sim.Class1Observer` (explicit Euler, design.md §3 step 3;
intervals of any length, design.md §7.1) —, the object the offline simulator runs.

Data flow (docs/design.md §7): on a ``joint_states`` sample j (measurement y_j stamped t_j)
the node advances x̂_{j-1} → x̂_j over Δ = t_j − t_{j-1} with the *stored* y_{j-1}
and the effort u applied over that interval, stores y_j, and publishes x̂_j
stamped t_j on ``joint_states/estimate`` (positions x̂1, x̂3; velocities x̂2, x̂4);
fused with the controller in one process (:mod:`.fuse`) it first hands x̂_j to the
controller by a call.
On the first sample it publishes the initial estimate. With our plant
(t_k = k·dt, effort field u_{k-1}) this is the offline scheme exactly: Δ = dt, one
Euler step at t_{k-1} = (k−1)·dt.

Plants we did not write (docs/design.md §7.1): stamps from any clock, jittered, off the
grid, at another rate, samples lost. Δ is integrated in n = ceil(Δ/dt) equal
substeps, the measurement interpolated linearly from y_{j-1} to y_j over them; a
pause longer than ``max_gap`` re-initialises x̂ from the measurement (measured
positions, zero velocities; counted as ``reinitialisations``), with a warning, or,
after a ``deactivate`` / ``activate`` (a pause asked for), at INFO. Time
t in r(t) is taken from the time origin (``time_origin``; default the first stamp).
The effort u (``effort_source``): the motor joint's effort field (our plant's
convention; a torque sensor), or the last command on ``effort_controller/commands``
(robots whose ``joint_states`` have no effort); ``auto`` decides on the first
sample (a finite effort field → the field, else the command) and reports the
choice on ``/diagnostics``. Joint names are parameters (``joint_names``); other
joints are ignored, velocity fields may be present or empty.

A lifecycle node (:class:`~.managed.UmsLifecycleNode`; ``autostart`` configures and
activates it at start-up): configure builds the core observer and the topics from
validated parameters; measurements are processed only while active.

Robustness: a message with NaN/Inf positions, wrong array lengths, missing or
duplicated joints, an older stamp, a first stamp (or one after a pause) more than
``max_stamp_lead`` ahead of the node's clock, a missing or non-finite effort where
the effort field is the source, or values so large that the Euler step is not
finite, is rejected (counted, throttled warning) and never touches the observer
state. A repeated stamp (the plant's start-up re-send) is answered with the stored
estimate. Ten consecutive older samples in order among themselves mean the source
started a new run: the observer re-initialises (``restarts``).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ..core.joint_loop import JointLoop, JointObserver
from ..interface import (
    NS_PER_S,
    TOPIC_EFFORT_COMMANDS,
    TOPIC_ESTIMATE,
    TOPIC_JOINT_STATES,
    MessageRejected,
    StampTracker,
    decode_effort_command,
    decode_measurement,
    fill_estimate_ns,
)
from ..systems import system_for
from .managed import UmsLifecycleNode
from .params import NodeConfig
from .runner import all_finite, diagnostic_level, input_tracker, node_main


class ObserverNode(UmsLifecycleNode):
    """SMO / PBSMO on ``joint_states`` → ``joint_states/estimate`` (docs/design.md §7).

    Parameters
    ----------
    node_name : str
        Default ``observer`` (its parameter-file section).
    **kwargs
        :class:`rclpy.node.Node` keyword arguments.

    Attributes
    ----------
    observer : JointObserver
        The core observer; ``observer.estimate`` is x̂ of the last published sample.
    last_index : int or None
        Sample index of the last accepted measurement.
    hand_estimate : callable or None
        Fused with the controller in one process (:mod:`.fuse`): the controller's input,
        called with each estimate message before it is published (None: published only).
    """

    hand_estimate: Callable[[JointState], None] | None = None

    def __init__(self, node_name: str = "observer", **kwargs: Any) -> None:
        super().__init__(node_name, "observer", **kwargs)

    def on_configured(self, cfg: NodeConfig) -> None:
        """Configure: the core observer, publisher, subscriptions and state."""
        scn = self.config.scenario
        ros = self.config.ros
        self._loop = self._joint_loop(scn)
        self.observer: JointObserver = self._loop.observer(self.dt)
        self.stamps: StampTracker = input_tracker(self.dt_ns, self.dt, ros)
        self.joint_names: tuple[str, str] = tuple(ros["joint_names"])
        self.effort_source: str = str(ros["effort_source"])
        self.effort_in_use: str | None = (
            None if self.effort_source == "auto" else self.effort_source
        )
        self._command: float = 0.0
        self._y: tuple[float, float] = (0.0, 0.0)
        self._t_prev = 0.0
        self._msg = JointState()
        self._pub = self.create_publisher(JointState, TOPIC_ESTIMATE, self.qos)
        self._sub = self.create_subscription(
            JointState, TOPIC_JOINT_STATES, self.when_active(self._on_sample), self.input_qos
        )
        self._cmd_sub: Any = None
        if self.effort_in_use != "joint_states":
            self._cmd_sub = self.create_subscription(
                Float64MultiArray, TOPIC_EFFORT_COMMANDS, self._on_command, self.qos
            )
        for key in (
            "duplicates",
            "missed_samples",
            "restarts",
            "reinitialisations",
            "commands",
        ):
            self.health.extra[key] = 0
        self.get_logger().info(
            f"{self.observer.gains.kind} observer, dt = {self.dt:g} s, joints "
            f"{list(self.joint_names)}, effort from {self.effort_source}"
        )

    def _joint_loop(self, scenario: object) -> JointLoop:
        make_loop = system_for(self.model).joint_loop
        assert make_loop is not None  # a system with an observer runs on joint_states
        return make_loop(scenario)

    @property
    def last_index(self) -> int | None:
        """Sample index (on the grid of t0) of the last accepted measurement, if on it."""
        last = self.stamps.last_ns
        return None if last is None else self.stamps.grid_index(last)

    def _now_ns(self) -> int:
        return int(self.get_clock().now().nanoseconds)

    # ------------------------------------------------------------------ inputs

    def _on_command(self, msg: Float64MultiArray) -> None:
        """The controller's last command: the effort when ``effort_source`` is command."""
        try:
            self._command = decode_effort_command(msg)
        except MessageRejected as exc:
            self.reject(TOPIC_EFFORT_COMMANDS, exc.reason)
            return
        self.health.count("commands")

    def _effort(self, effort_field: float | None) -> float:
        """The effort u applied over the interval ending at this sample (docs/design.md §7.1).

        Raises
        ------
        MessageRejected
            The effort field is the source and this sample has none, or not a finite one.
        """
        source = self.effort_in_use
        if source is None:  # auto: decided by the first sample, then kept
            finite = effort_field is not None and math.isfinite(effort_field)
            source = "joint_states" if finite else "command"
            self.effort_in_use = source
            what = "effort field of joint_states" if finite else f"last {TOPIC_EFFORT_COMMANDS}"
            self.get_logger().info(f"effort_source auto: using the {what}")
            if finite and self._cmd_sub is not None:
                self.destroy_subscription(self._cmd_sub)
                self._cmd_sub = None
        if source == "command":
            return self._command
        if effort_field is None:
            raise MessageRejected(
                f"no effort field for joint {self.joint_names[0]!r} (effort_source "
                f"{self.effort_source}: the field is the source)"
            )
        if not math.isfinite(effort_field):
            raise MessageRejected(f"effort of joint {self.joint_names[0]!r} is not finite")
        return effort_field

    def _on_sample(self, msg: JointState) -> None:
        t0 = time.perf_counter()
        try:
            m = decode_measurement(msg, self.joint_names)
            verdict = self.stamps.check(m.stamp_ns, self._now_ns)
            if verdict.kind == "duplicate":
                self.health.count("duplicates")
                self._emit()
                return
            u = self._effort(m.effort)
        except MessageRejected as exc:
            self.reject(TOPIC_JOINT_STATES, exc.reason)
            return
        kind = verdict.kind
        if kind == "restart":
            self.get_logger().warning(
                "the measurement stream restarted (stamps went back): observer re-initialised"
            )
            self.health.count("restarts")
            self._reset()
        elif kind in ("gap", "resume"):
            self.health.count("reinitialisations")
            pause = verdict.interval_ns / NS_PER_S
            if kind == "resume":  # activated again after a deactivate: asked for, no fault
                self.get_logger().info(
                    f"active again after {pause:.3f} s without measurements: the estimate "
                    "restarts from the measurement"
                )
            else:
                self.get_logger().warning(
                    f"no measurement for {pause:.3f} s (more than max_gap): observer "
                    "re-initialised from the measurement",
                    throttle_duration_sec=1.0,
                )
            self.observer.estimate = (m.y1, 0.0, m.y3, 0.0)
        elif kind == "next" and not self._advance(
            verdict.stamp_ns, verdict.interval_ns, u, (m.y1, m.y3)
        ):
            self.reject(
                TOPIC_JOINT_STATES,
                f"stamp {m.stamp_ns / NS_PER_S:.9f} s: the observer step is not finite "
                "(inputs out of range)",
            )
            return
        self.stamps.accept(m.stamp_ns)
        self._y = (m.y1, m.y3)
        self._t_prev = self.stamps.time_of(m.stamp_ns)
        fill_estimate_ns(
            self._msg,
            m.stamp_ns,
            self.observer.estimate,  # type: ignore[arg-type]
            self.joint_names,
            self.observer.disturbance_torques(),  # type: ignore[arg-type]
        )
        self.await_subscribers()
        self._emit()
        h = self.health
        h.samples += 1
        h.last_input = time.monotonic()
        if h.last_input - t0 > self.dt:
            h.deadline_misses += 1

    def _emit(self) -> None:
        """The estimate to the fused controller's call (its command goes out first), then
        published (the recorder, tools; the controller's input when not fused)."""
        hand = self.hand_estimate
        if hand is not None:
            hand(self._msg)
        self._pub.publish(self._msg)

    def _advance(
        self, stamp_ns: int, interval_ns: int, effort: float, y_end: tuple[float, float]
    ) -> bool:
        """x̂_{j-1} → x̂_j from the stored y; on a non-finite result keep x̂ and say False.

        On the grid of t0 (our plant) one Euler step per sample period at t = k·dt,
        exactly the offline scheme (a lost sample: one more step with the held y);
        otherwise the observer's ``advance_interval`` over the real interval, the
        measurement interpolated linearly from y_{j-1} to ``y_end`` = y_j over its substeps.
        """
        saved = self.observer.estimate
        saved_d = getattr(self.observer, "disturbance", None)  # d̂ (docs/design.md §1.6)
        y1, y3 = self._y
        st = self.stamps
        k = st.grid_index(stamp_ns)
        k_prev = None if st.last_ns is None else st.grid_index(st.last_ns)
        try:
            if k is not None and k_prev is not None:
                dt = self.dt
                for j in range(k_prev, k):
                    self.observer.advance(y1, y3, effort, j * dt)
                if k - k_prev > 1:
                    self.health.count("missed_samples", k - k_prev - 1)
            else:
                self.observer.advance_interval(
                    y1, y3, effort, self._t_prev, interval_ns / NS_PER_S, y_end
                )
            ok = all_finite(self.observer.estimate)
        except (ArithmeticError, ValueError):
            ok = False
        if not ok:
            self.observer.estimate = saved
            if saved_d is not None:
                setattr(self.observer, "disturbance", saved_d)  # noqa: B010
        return ok

    def on_activated(self) -> None:
        """Active again after a deactivate: the first measurement beyond ``max_gap`` is no
        gap (no warning); the estimate restarts from it (said at INFO)."""
        if self.stamps.last_ns is not None:
            self.stamps.resume()

    def _reset(self) -> None:
        xh0 = [float(v) for v in self.config.scenario.initial_estimate]  # type: ignore[union-attr]
        self.observer.estimate = (xh0[0], xh0[1], xh0[2], xh0[3])
        if hasattr(self.observer, "disturbance"):  # d̂ = 0 (docs/design.md §1.6), if any
            setattr(self.observer, "disturbance", (0.0, 0.0))  # noqa: B010

    def on_config(self, cfg: NodeConfig) -> None:
        """New gains / model parameters from the next sample; x̂(0) before the first."""
        scn = cfg.scenario
        self._loop = self._joint_loop(scn)
        self._loop.retune_observer(self.observer)
        self.stamps.max_gap_ns = round(float(cfg.ros["max_gap"]) * NS_PER_S)
        self.stamps.max_lead_ns = round(float(cfg.ros["max_stamp_lead"]) * NS_PER_S)
        if self.stamps.last_ns is None:
            self.observer.estimate = self._loop.observer(self.dt).estimate

    def diagnostic_values(self) -> dict[str, Any]:
        """Last sample index, observer kind, effort source and time origin."""
        origin = self.stamps.origin_ns
        used = self.effort_in_use or "undecided"
        return {
            "observer": self.observer.gains.kind,
            "sample_index": -1 if self.last_index is None else self.last_index,
            "effort_source": used
            + (" (auto)" if self.effort_source == "auto" and used != "undecided" else ""),
            "time_origin_s": "none" if origin is None else f"{origin / NS_PER_S:.9f}",
        }

    def diagnostic_level(self) -> tuple[int, str]:
        """WARN before the first sample."""
        if self.stamps.last_ns is None:
            return diagnostic_level("WARN"), "no measurement yet"
        return diagnostic_level("OK"), "running"


SUMMARY = (
    "Observer of ums_control (docs/design.md §7): SMO (Eq. 4) or PBSMO (Eqs. 22-24) on\n"
    "joint_states, publishing joint_states/estimate stamped with the sample time."
)


def main(args: Sequence[str] | None = None) -> int:
    """``ros2 run ums_control observer_node --ros-args --params-file SCENARIO.yaml``."""
    return node_main(ObserverNode, "observer_node", "observer", SUMMARY, args)


if __name__ == "__main__":
    sys.exit(main())
