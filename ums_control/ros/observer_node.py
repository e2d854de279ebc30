"""The FJM state observer (SMO, Eq. 4, or PBSMO, Eqs. 22-24) as a ROS 2 node (SPEC §7).

A thin adapter around the core :class:`~ums_control.core.simulate.FJMObserver`
(explicit Euler, SPEC §3 step 3), the object the offline simulator runs.

Data flow (SPEC §7): on sample k of ``joint_states`` (measurement y_k, effort
field u_{k-1}) the node advances x̂_{k-1} → x̂_k with the *stored* y_{k-1},
t_{k-1} and that u_{k-1}, stores y_k, and publishes x̂_k stamped t_k on
``joint_states/estimate`` (positions x̂1, x̂3; velocities x̂2, x̂4). On the first
sample it publishes the initial estimate. So the estimate used at t_k is built
from measurements and efforts up to t_{k-1}, exactly as offline.

Robustness: a message with NaN/Inf, wrong array lengths, unknown/missing joint
names, an off-grid or older stamp, a jump of more than ``max_sample_gap`` samples,
or values so large that the Euler step is not finite, is rejected (counted,
throttled warning) and never touches the observer state; joints in another order
are mapped by name. A repeated stamp (the plant's start-up re-send) is answered
with the stored estimate. A gap of m ≤ ``max_sample_gap`` samples advances m Euler
steps with the stored y and the new effort (counted as ``missed_samples``).
Ten consecutive out-of-order samples in order among themselves mean the plant
started a new run: the observer re-initialises (``restarts``).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from typing import Any

from sensor_msgs.msg import JointState

from ..core.scenario import FJMScenario
from ..core.simulate import FJMObserver
from ..interface import (
    TOPIC_ESTIMATE,
    TOPIC_JOINT_STATES,
    MessageRejected,
    decode_measurement,
    fill_estimate,
    index_from_ns,
)
from .params import OBSERVER_ROS, NodeConfig
from .runner import (
    SampleOrder,
    UmsNode,
    all_finite,
    diagnostic_level,
    node_main,
)


class ObserverNode(UmsNode):
    """SMO / PBSMO on ``joint_states`` → ``joint_states/estimate`` (SPEC §7).

    Parameters
    ----------
    node_name : str
        Default ``observer`` (its parameter-file section).
    **kwargs
        :class:`rclpy.node.Node` keyword arguments.

    Attributes
    ----------
    observer : FJMObserver
        The core observer; ``observer.estimate`` is x̂ of the last published sample.
    last_index : int or None
        Sample index of the last accepted measurement.
    """

    def __init__(self, node_name: str = "observer", **kwargs: Any) -> None:
        super().__init__(node_name, "observer", OBSERVER_ROS, **kwargs)
        try:
            scn = self.config.scenario
            assert isinstance(scn, FJMScenario)
            self.observer = FJMObserver(
                scn.observer, scn.params, [float(v) for v in scn.initial_estimate], self.dt
            )
            self._order = SampleOrder(int(self.config.ros["max_sample_gap"]))
            self._y: tuple[float, float] = (0.0, 0.0)
            self._msg = JointState()
            self._pub = self.create_publisher(JointState, TOPIC_ESTIMATE, self.qos)
            self._sub = self.create_subscription(
                JointState, TOPIC_JOINT_STATES, self._on_sample, self.qos
            )
            for key in ("duplicates", "missed_samples", "restarts"):
                self.health.extra[key] = 0
            self.get_logger().info(f"{scn.observer.kind} observer, dt = {self.dt:g} s")
        except BaseException:
            self.destroy_node()
            raise

    @property
    def last_index(self) -> int | None:
        """Sample index of the last accepted measurement."""
        return self._order.last

    def _on_sample(self, msg: JointState) -> None:
        t0 = time.perf_counter()
        try:
            m = decode_measurement(msg)
            k = index_from_ns(m.stamp_ns, self.dt_ns)
            order = self._order.check(k)
        except MessageRejected as exc:
            self.reject(TOPIC_JOINT_STATES, exc.reason)
            return
        if order == "duplicate":
            self.health.count("duplicates")
            self._pub.publish(self._msg)
            return
        if order == "restart":
            self.get_logger().warning(
                f"the measurement stream restarted at sample {k}: observer re-initialised"
            )
            self.health.count("restarts")
            self._reset()
        last = self._order.last
        if order == "next" and last is not None:
            if not self._advance(last, k, m.effort):
                self.reject(
                    TOPIC_JOINT_STATES,
                    f"sample {k}: the observer step is not finite (inputs out of range)",
                )
                return
            if k - last > 1:
                self.health.count("missed_samples", k - last - 1)
                self.get_logger().warning(
                    f"samples {last + 1}..{k - 1} missing: observer advanced with the held "
                    "measurement",
                    throttle_duration_sec=1.0,
                )
        self._order.accept(k)
        self._y = (m.y1, m.y3)
        fill_estimate(self._msg, k, self.dt_ns, self.observer.estimate)  # type: ignore[arg-type]
        self._pub.publish(self._msg)
        h = self.health
        h.samples += 1
        h.last_input = time.monotonic()
        if h.last_input - t0 > self.dt:
            h.deadline_misses += 1

    def _advance(self, last: int, k: int, effort: float) -> bool:
        """x̂_last → x̂_k with the stored y; on a non-finite result keep x̂ and say False."""
        saved = self.observer.estimate
        y1, y3 = self._y
        dt = self.dt
        try:
            for j in range(last, k):
                self.observer.advance(y1, y3, effort, j * dt)
            ok = all_finite(self.observer.estimate)
        except (ArithmeticError, ValueError):
            ok = False
        if not ok:
            self.observer.estimate = saved
        return ok

    def _reset(self) -> None:
        xh0 = [float(v) for v in self.config.scenario.initial_estimate]  # type: ignore[union-attr]
        self.observer.estimate = (xh0[0], xh0[1], xh0[2], xh0[3])
        self._order = SampleOrder(self._order.max_gap)

    def on_config(self, cfg: NodeConfig) -> None:
        """New gains / model parameters from the next sample; x̂(0) before the first."""
        scn = cfg.scenario
        assert isinstance(scn, FJMScenario)
        self.observer.gains = scn.observer
        self.observer.params = scn.params
        self._order.max_gap = int(cfg.ros["max_sample_gap"])
        if self.last_index is None:
            xh0 = [float(v) for v in scn.initial_estimate]
            self.observer.estimate = (xh0[0], xh0[1], xh0[2], xh0[3])

    def diagnostic_values(self) -> dict[str, Any]:
        """Last sample index and observer kind."""
        return {
            "observer": self.observer.gains.kind,
            "sample_index": -1 if self.last_index is None else self.last_index,
        }

    def diagnostic_level(self) -> tuple[int, str]:
        """WARN before the first sample."""
        if self.last_index is None:
            return diagnostic_level("WARN"), "no measurement yet"
        return diagnostic_level("OK"), "running"


SUMMARY = (
    "FJM observer of ums_control (SPEC §7): SMO (Eq. 4) or PBSMO (Eqs. 22-24) on\n"
    "joint_states, publishing joint_states/estimate stamped with the sample time."
)


def main(args: Sequence[str] | None = None) -> int:
    """``ros2 run ums_control observer_node --ros-args --params-file SCENARIO.yaml``."""
    return node_main(ObserverNode, "observer_node", "observer", SUMMARY, OBSERVER_ROS, args)


if __name__ == "__main__":
    sys.exit(main())
