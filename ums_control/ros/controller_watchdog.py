"""The controller node's watchdog: zero effort when its input goes stale (docs/design.md §7).

Moved verbatim from ``ros/controller_node.py`` (one concept per module);
:class:`~.controller_node.ControllerNode` derives from :class:`ControllerWatchdog`.

Watchdog (steady clock, armed by the first valid input after activation): when the
last valid input is older than ``watchdog_timeout`` in wall time — and, when the node runs on sim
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

import time
from typing import Any

from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import WrenchStamped
from std_msgs.msg import Float64MultiArray

from ..interface import (
    MessageRejected,
    StampTracker,
    fill_effort_command,
    fill_wrench_ns,
    stamp_to_ns,
)
from .managed import UmsLifecycleNode

__all__ = ["ControllerWatchdog"]


class ControllerWatchdog(UmsLifecycleNode):
    """The watchdog part of :class:`~.controller_node.ControllerNode` (module doc).

    The node sets the attributes below in ``on_configured``.
    """

    stamps: StampTracker
    tripped: bool
    _cmd: Any
    _cmd_pub: Any
    _watchdog_timeout: float
    _run_done_ns: int | None
    _last_stamp_ns: int

    def _watchdog_period(self) -> float:
        return min(max(0.5 * self._watchdog_timeout, 0.001), 0.5)

    def _on_run_done(self, msg: TimeMsg) -> None:
        """The plant's run ended with the sample stamped ``msg`` (t_N)."""
        try:
            self.run_done_at(stamp_to_ns(msg))
        except MessageRejected:
            return

    def run_done_at(self, stamp_ns: int) -> None:
        """The plant's run ended with the sample stamped ``stamp_ns`` (t_N): from
        ``plant/done``, or called by a plant in the same process (:mod:`.compose`), which
        stops the process before the message could be dispatched."""
        if self._run_done_ns == stamp_ns:
            return
        self._run_done_ns = stamp_ns
        self.get_logger().info(f"the plant's run ended at t = {stamp_ns * 1e-9:g} s")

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
        self.health.count("watchdog_zero_commands")
        self._cmd_pub.publish(self._zero_command())

    def _zero_command(self) -> Any:
        """A zero-effort command (the USV's stamped with the last sample)."""
        if isinstance(self._cmd, WrenchStamped):
            zero: Any = WrenchStamped()
            fill_wrench_ns(zero, self.stamps.last_ns or 0, 0.0, 0.0)
        else:
            zero = Float64MultiArray()
            fill_effort_command(zero, 0.0)
        return zero

    def is_commanding(self, now: float | None = None) -> bool:
        """Its last command answers an input less than ``watchdog_timeout`` old (wall time).

        Not when that input was the run's last sample (``plant/done``): the run is over.
        """
        last = self.health.last_input
        if self._run_done_ns is not None and self._last_stamp_ns == self._run_done_ns:
            return False
        now = time.monotonic() if now is None else now
        return last is not None and now - last <= self._watchdog_timeout
