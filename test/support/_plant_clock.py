"""The plant's own sample clock as a test sees it, for faults placed on it.

A fault timed by a wall-clock sleep tests something else on a fast and on a loaded
machine (a 2 s stall is 1,800 samples behind on one, 300 on the other). These
helpers read the plant's sample clock instead: ``/clock`` (published by the plant at
every lock-step sample, stamp t_k = k·dt) and ``plant/done`` (the stamp of its last
sample, transient local), subscribed in a private rclpy context spun on a thread of
the test process. The ``/clock`` reader is best effort, so it never holds the plant
back (a best-effort reader sends no acknowledgements).
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable

import rclpy
from builtin_interfaces.msg import Time as TimeMsg
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg

from ums_control import interface as itf


def _ns(stamp: TimeMsg) -> int:
    return int(stamp.sec) * itf.NS_PER_S + int(stamp.nanosec)


class PlantClock:
    """The latest ``/clock`` stamp and the ``plant/done`` stamp of a run on ``domain_id``.

    Parameters
    ----------
    domain_id : int
        The run's ROS domain.
    namespace : str
        The run's namespace (``plant/done`` is relative, ``/clock`` is not).

    Attributes
    ----------
    latest_ns : int
        The newest ``/clock`` stamp received [ns] (−1 before the first).
    done_ns : int or None
        The stamp of the plant's last sample, once announced [ns].
    """

    def __init__(self, domain_id: int, namespace: str = "") -> None:
        self.latest_ns = -1
        self.done_ns: int | None = None
        self._ctx = rclpy.Context()
        rclpy.init(context=self._ctx, domain_id=domain_id)
        self._node = rclpy.create_node(
            f"ums_plant_clock_{os.getpid()}", namespace=namespace or "/", context=self._ctx
        )
        fast = QoSProfile(
            reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST, depth=10
        )
        latched = QoSProfile(
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
            history=HistoryPolicy.KEEP_LAST,
            depth=1,
        )
        self._node.create_subscription(ClockMsg, itf.TOPIC_CLOCK, self._on_clock, fast)
        self._node.create_subscription(TimeMsg, itf.TOPIC_RUN_DONE, self._on_done, latched)
        self._executor = SingleThreadedExecutor(context=self._ctx)
        self._executor.add_node(self._node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name="plant-clock", daemon=True)
        self._thread.start()

    def _on_clock(self, msg: ClockMsg) -> None:
        self.latest_ns = max(self.latest_ns, _ns(msg.clock))

    def _on_done(self, msg: TimeMsg) -> None:
        self.done_ns = _ns(msg)

    def _spin(self) -> None:
        while not self._stop.is_set() and self._ctx.ok():
            self._executor.spin_once(timeout_sec=0.05)

    def wait_for(self, pred: Callable[[], bool], timeout: float, what: str) -> None:
        """Wait until ``pred()`` (wall clock only as a guard: AssertionError after ``timeout``)."""
        end = time.monotonic() + timeout
        while not pred():
            if time.monotonic() > end:
                raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
            time.sleep(0.005)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self._executor.shutdown(timeout_sec=1.0)
        self._node.destroy_node()
        self._ctx.try_shutdown()
