"""The latency probe of the real-time benchmarks (:func:`.ros.measure_realtime`).

A separate process (:data:`_PROBE`), one more subscriber of ``joint_states`` and
``effort_controller/commands``: for each measurement the receive time of the first
command after it minus its own (:class:`LatencyPairing`), both
``time.perf_counter_ns`` in the probe.
"""

from __future__ import annotations


class LatencyPairing:
    """The probe's pairing of measurements with the commands that answer them.

    For each ``joint_states`` the receive time of the first
    ``effort_controller/commands`` after it, minus its own receive time [ns]: both
    are the times the probe's callbacks run. Not answers, and so not latencies, are
    counted apart:

    * ``cmd_unpaired``: a command with no measurement since the last paired one (a
      duplicate, a watchdog repeat);
    * ``cmd_zero``: a command of exactly zero (the controller's watchdog, its
      deactivation or its stop, or a non-finite effort it zeroed; a computed torque
      is never exactly 0);
    * ``meas_stalled``: a measurement still waiting for its command when the probe
      itself did not run for :attr:`stall_ns` (:meth:`tick` sees the gap): the
      command's receive time would include the probe's own stall. In the load
      table's two-systems run at SCHED_FIFO, equal-priority loop nodes that never
      yield kept a probe off the CPU until the launcher stopped the run at its
      wall-time limit; the first command after it was paired with the last
      measurement before it, a "latency" of 110 s.

    Parameters
    ----------
    t_start_ns : int
        The probe's start [ns]; :attr:`when_ns` counts from it.
    stall_ns : int, optional
        Longest gap between two :meth:`tick` calls of a running probe [ns] (the probe
        spins with a 0.05 s timeout; default 0.5 s).
    """

    def __init__(self, t_start_ns: int, stall_ns: int = 500_000_000) -> None:
        self.t_start_ns = t_start_ns
        self.stall_ns = stall_ns
        self.last_ns: int | None = None
        self.tick_ns: int | None = None
        self.latency_ns: list[int] = []
        self.when_ns: list[int] = []
        """Receive time of each paired command [ns since the probe started]."""
        self.counts = {"meas": 0, "cmd": 0, "cmd_unpaired": 0, "cmd_zero": 0, "meas_stalled": 0}

    def tick(self, t_ns: int) -> None:
        """The probe's loop runs at ``t_ns`` (called before every spin)."""
        if self.tick_ns is not None and t_ns - self.tick_ns > self.stall_ns:
            if self.last_ns is not None:  # waited through the probe's own stall
                self.counts["meas_stalled"] += 1
                self.last_ns = None
        self.tick_ns = t_ns

    def measurement(self, t_ns: int) -> None:
        """A ``joint_states`` received at ``t_ns``."""
        self.last_ns = t_ns
        self.counts["meas"] += 1

    def command(self, t_ns: int, value: float | None) -> None:
        """An effort command (its first value, None if empty) received at ``t_ns``."""
        self.counts["cmd"] += 1
        if value is not None and value == 0.0:
            self.counts["cmd_zero"] += 1
            return
        if self.last_ns is None:  # no measurement since the last paired command
            self.counts["cmd_unpaired"] += 1
            return
        self.latency_ns.append(t_ns - self.last_ns)
        self.when_ns.append(t_ns - self.t_start_ns)
        self.last_ns = None


_PROBE = r"""
import json, os, sys, time
import numpy as np
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy, DurabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

stop_file, out_file, life, ns = sys.argv[1], sys.argv[2], float(sys.argv[3]), sys.argv[4]
prio = int(sys.argv[5])
rclpy.init()
node = rclpy.create_node("bench_probe", namespace=ns or None)
qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                 depth=100, durability=DurabilityPolicy.VOLATILE)
from rclpy.experimental import EventsExecutor
ex = EventsExecutor()
from ums_control.bench.probe import LatencyPairing
clock = time.perf_counter_ns
pairing = LatencyPairing(clock())

def on_meas(m):
    pairing.measurement(clock())

def on_cmd(m):
    pairing.command(clock(), m.data[0] if len(m.data) else None)

node.create_subscription(JointState, "joint_states", on_meas, qos)
node.create_subscription(Float64MultiArray, "effort_controller/commands", on_cmd, qos)
ex.add_node(node)
if prio > 0:  # the instrument runs at the priority of what it measures
    from ums_control.ros.runner import set_fifo_priority
    set_fifo_priority(prio)
start = time.monotonic()
with open(out_file + ".ready", "w") as f:
    f.write("1")
while time.monotonic() - start < life and not os.path.exists(stop_file):
    pairing.tick(clock())
    ex.spin_once(timeout_sec=0.05)
np.savez(out_file + ".npz", latency_ns=np.asarray(pairing.latency_ns, dtype=np.int64),
         t_ns=np.asarray(pairing.when_ns, dtype=np.int64))
a = np.asarray(pairing.latency_ns, dtype=float) / 1e3
res = dict(pairing.counts)
if a.size:
    res.update(p50_us=float(np.percentile(a, 50)), p99_us=float(np.percentile(a, 99)),
               max_us=float(a.max()), n=int(a.size))
with open(out_file, "w") as f:
    json.dump(res, f)
"""
