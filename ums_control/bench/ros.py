"""ROS 2 measurements of ``ums-control benchmark`` (printed by the caller, never asserted).

Each in its own ``ROS_DOMAIN_ID`` (150–199, localhost discovery), every child process
killed afterwards; :mod:`.ros_suite` runs them all, in the sizes of :class:`Sizes`:

1. **The bare ring** (:func:`_ring`): three bare rclpy processes with the same message
   types and sizes as the loop (JointState → JointState → Float64MultiArray → back, one
   message in flight, no control mathematics), round trips per second over a fixed
   wall window, with the EventsExecutor and with the SingleThreadedExecutor: the floor
   of the lock-step pipeline (:mod:`.lockstep`).
2. **Real time at 1 kHz** (:func:`measure_realtime`, ``mode="realtime"``), once on the
   default scheduler and once with plant, observer, controller and probe at SCHED_FIFO
   :data:`FIFO_PRIORITY` (``realtime_fifo_*``): achieved rate (status-file count
   growth over wall time, the plant's own ``samples`` over its ``/diagnostics``
   stamps, and bag samples over the simulated duration), the measurement-to-command
   latency seen by a separate probe process (for each ``joint_states``, the receive
   time of the first ``effort_controller/commands`` after it minus its own receive
   time, both ``time.perf_counter_ns`` in the probe; :class:`LatencyPairing`: commands
   with no new measurement before them, zero commands — the controller's watchdog, its
   stop — and a measurement that waited through a stall of the probe itself are
   counted apart, not as latencies), the plant's, observer's and controller's last
   ``/diagnostics`` counters from the bag, CPU per node (psutil, over the running
   part) and peak RSS (``VmHWM``) per node. The probe is one more subscriber of the
   two topics, so it adds a little load to the system it measures.
3. **Start-up to sample 0** (:mod:`.startup`): from the launcher's start to the
   plant's sample 0, median of 5 short lock-step runs (1 with ``--quick``), with the
   nodes-configured and recorder-ready times on the way.
"""

from __future__ import annotations

import contextlib
import json
import random
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

SCENARIO = "fjm_pbsmo_pbhsmc"
DOMAIN_RANGE = (150, 199)
FIFO_PRIORITY = 50
"""SCHED_FIFO priority of the second real-time run (loop nodes and probe)."""


@dataclass(frozen=True)
class Sizes:
    """How long each ROS part runs.

    Attributes
    ----------
    ring_window : float
        Wall window of each bare-ring measurement [s].
    lockstep : float
        Simulated time of each lock-step run through the launcher [s].
    realtime : float
        Simulated (= wall) time of each real-time run [s].
    startup_runs : int
        Start-up runs (their median is the figure).
    composed : float
        Simulated time of the bare composed run [s].
    rate_runs : bool
        Measure the lock-step rates in runs of their own, without the loop profile
        (else only the profiled runs' rates).
    """

    ring_window: float
    lockstep: float
    realtime: float
    startup_runs: int
    composed: float
    rate_runs: bool = True


FULL = Sizes(ring_window=5.0, lockstep=10.0, realtime=60.0, startup_runs=5, composed=10.0)
"""The sizes of the figures in docs/benchmarks.md."""
QUICK = Sizes(0.5, lockstep=0.5, realtime=1.0, startup_runs=1, composed=0.5, rate_runs=False)
"""``--quick``: every part in seconds (the CI smoke test); figures not comparable."""

# --------------------------------------------------------------------------- scripts

_RING = r"""
import json, sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy, DurabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

role, kind, window, life = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
rclpy.init()
node = rclpy.create_node("ring_" + role)
qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                 depth=10, durability=DurabilityPolicy.VOLATILE)
if kind == "events":
    from rclpy.experimental import EventsExecutor
    ex = EventsExecutor()
else:
    from rclpy.executors import SingleThreadedExecutor
    ex = SingleThreadedExecutor()
names = ["motor", "link"]
state = {"seq": 0, "n": 0, "t0": None, "sent": 0.0, "done": False}

if role == "a":
    pub = node.create_publisher(JointState, "ring/joint_states", qos)
    msg = JointState()
    msg.name = names

    def send():
        s = state["seq"]
        msg.header.stamp.sec = s // 1000
        msg.header.stamp.nanosec = (s % 1000) * 1000000
        msg.position = [0.1 * s, 0.2]
        msg.effort = [0.3, 0.0]
        state["sent"] = time.monotonic()
        pub.publish(msg)

    def on_cmd(m):
        if int(m.data[0]) != state["seq"] or state["done"]:
            return
        now = time.monotonic()
        if state["t0"] is None:
            state["t0"] = now
        else:
            state["n"] += 1
        if now - state["t0"] >= window:
            state["done"] = True
            state["t1"] = now
            return
        state["seq"] += 1
        send()

    sub = node.create_subscription(Float64MultiArray, "ring/commands", on_cmd, qos)
elif role == "b":
    pub = node.create_publisher(JointState, "ring/estimate", qos)
    out = JointState()
    out.name = names

    def on_js(m):
        out.header.stamp = m.header.stamp
        out.position = [m.position[0], m.position[1]]
        out.velocity = [0.0, 0.0]
        pub.publish(out)

    sub = node.create_subscription(JointState, "ring/joint_states", on_js, qos)
else:
    pub = node.create_publisher(Float64MultiArray, "ring/commands", qos)
    out = Float64MultiArray()

    def on_est(m):
        out.data = [float(m.header.stamp.sec * 1000 + m.header.stamp.nanosec // 1000000)]
        pub.publish(out)

    sub = node.create_subscription(JointState, "ring/estimate", on_est, qos)

ex.add_node(node)
start = time.monotonic()
ready = None
while time.monotonic() - start < life:
    ex.spin_once(timeout_sec=0.05)
    if role != "a":
        continue
    if state["done"]:
        break
    now = time.monotonic()
    if ready is None:
        if pub.get_subscription_count() >= 1 and sub.get_publisher_count() >= 1:
            ready = now
        continue
    if state["t0"] is None and now - ready > 1.0 and now - state["sent"] > 1.0:
        state["seq"] += 1  # first message (or a lost one during discovery): a new seq
        send()
if role == "a":
    t1 = state.get("t1")
    secs = (t1 - state["t0"]) if (t1 is not None and state["t0"] is not None) else 0.0
    print(json.dumps({"round_trips": state["n"], "seconds": secs}), flush=True)
"""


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
from ums_control.bench.ros import LatencyPairing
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

# --------------------------------------------------------------------------- helpers


def _domains(n: int) -> list[int]:
    """``n`` distinct ROS_DOMAIN_IDs in :data:`DOMAIN_RANGE` that look unused."""
    from ..system.launcher import domain_in_use

    ids = list(range(DOMAIN_RANGE[0], DOMAIN_RANGE[1] + 1))
    random.shuffle(ids)
    free = [d for d in ids if not domain_in_use(d)]
    out = (free + [d for d in ids if d not in free])[:n]
    return out


def _env(domain_id: int) -> dict[str, str]:
    from ..system.launcher import child_env

    return child_env(domain_id)


def _kill(procs: list[subprocess.Popen[Any]]) -> None:
    for p in procs:
        if p.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                p.kill()
    for p in procs:
        with contextlib.suppress(subprocess.TimeoutExpired):
            p.wait(timeout=5.0)


def _last_json(text: str) -> dict[str, Any]:
    for line in reversed(text.strip().splitlines()):
        line = line.strip()
        if line.startswith("{"):
            return dict(json.loads(line))
    raise RuntimeError(f"no result from the child process: {text[-300:]!r}")


def _ring(kind: str, window: float, domain_id: int) -> float:
    """Round trips per second of the bare three-process ring."""
    env = _env(domain_id)
    life = window + 40.0
    procs: list[subprocess.Popen[Any]] = []
    try:
        for role in ("c", "b"):
            procs.append(
                subprocess.Popen(
                    [sys.executable, "-c", _RING, role, kind, str(window), str(life)],
                    env=env,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
            )
        a = subprocess.Popen(
            [sys.executable, "-c", _RING, "a", kind, str(window), str(life)],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        procs.append(a)
        out, err = a.communicate(timeout=life + 10.0)
        res = _last_json(out + "\n" + err)
        if res["seconds"] <= 0.0:
            raise RuntimeError("the ring never closed (no round trip)")
        return float(res["round_trips"]) / float(res["seconds"])
    finally:
        _kill(procs)


class _Poll:
    """``on_poll`` of :func:`run_system`: count growth over wall time, CPU and RSS."""

    def __init__(self, watch_procs: bool) -> None:
        self.first: tuple[float, int] | None = None
        self.last: tuple[float, int] | None = None
        self.watch = watch_procs
        self.cpu: dict[str, list[tuple[float, float]]] = {}
        self.hwm: dict[str, int] = {}
        self.rss: dict[str, list[tuple[float, float]]] = {}
        self._ps: dict[int, Any] = {}
        self._t0: float | None = None
        self._next_rss = 0.0

    def __call__(self, st: dict[str, Any]) -> None:
        now = time.monotonic()
        counts = st.get("counts", {})
        n = _joint_states(counts)
        if n > 0:
            if self.first is None:
                self.first = (now, n)
            if self.last is None or n != self.last[1]:
                self.last = (now, n)
        if self.watch and n > 0:
            self._sample(dict(st.get("pids", {})), now)

    def _sample(self, pids: dict[str, int], now: float) -> None:
        import psutil

        if self._t0 is None:
            self._t0 = now
        take_rss = now >= self._next_rss
        if take_rss:
            self._next_rss = now + 1.0

        for name, pid in pids.items():
            try:
                p = self._ps.get(pid)
                if p is None:
                    p = self._ps[pid] = psutil.Process(pid)
                t = p.cpu_times()
                self.cpu.setdefault(name, [])
                series = self.cpu[name]
                if len(series) < 2:
                    series.append((now, t.user + t.system))
                else:
                    series[1] = (now, t.user + t.system)
                for line in Path(f"/proc/{pid}/status").read_text().splitlines():
                    if line.startswith("VmHWM:"):
                        kb = int(line.split()[1])
                        self.hwm[name] = max(self.hwm.get(name, 0), kb)
                    elif take_rss and line.startswith("VmRSS:"):
                        mib = int(line.split()[1]) / 1024.0
                        self.rss.setdefault(name, []).append((now - self._t0, mib))
            except (psutil.Error, OSError, ValueError):
                continue

    def rate(self) -> float | None:
        if self.first is None or self.last is None or self.last[0] <= self.first[0]:
            return None
        return (self.last[1] - self.first[1]) / (self.last[0] - self.first[0])


def _run(
    mode: str,
    duration: float,
    domain_id: int,
    work: Path,
    poll: _Poll,
    scenario: str | Path = SCENARIO,
    namespace: str = "",
    tag: str = "",
    priority: int = 0,
    allow_failure: bool = False,
    compose: bool = False,
    env: dict[str, str] | None = None,
) -> Any:
    from ..system.launcher import run_system

    res = run_system(
        scenario,
        mode=mode,
        duration=duration,
        bag=work / f"bag_{mode}{'_' + tag if tag else ''}",
        domain_id=domain_id,
        namespace=namespace,
        progress=False,
        verbose=False,
        wall_timeout=duration * 20.0 + 90.0 if mode == "lockstep" else duration + 60.0,
        on_poll=poll,
        realtime_priority=priority or None,
        compose=compose,
        env=env,
    )
    if res.exit_code != 0 and not (allow_failure and res.bag is not None and res.bag.exists()):
        raise RuntimeError(f"run_system({mode}) failed: {res.message}")
    return res


def _scenario_rate(scenario: str | Path) -> float:
    from ..config import load_scenario

    return 1.0 / float(load_scenario(scenario).scenario.run.dt)


def _bag_samples(res: Any) -> int:
    c = res.counts
    return _joint_states(c)


def _joint_states(counts: dict[str, Any]) -> int:
    """The ``joint_states`` count of a recorder's per-topic counts (any namespace)."""
    for topic, n in counts.items():
        if topic == "joint_states" or topic.endswith("/joint_states"):
            return int(n)
    return 0


def _diagnostics_series(
    bag: Path, namespace: str = ""
) -> dict[str, list[tuple[float, dict[str, str]]]]:
    """Every ``/diagnostics`` status in the bag: per node, ``(header stamp s, key/values)``.

    The stamps are wall time in realtime (the nodes' clocks). ``/diagnostics`` is
    absolute, so with ``namespace`` only the statuses of nodes in it are kept.
    """
    prefix = f"/{namespace.strip('/')}/" if namespace.strip("/") else "/"
    from ..bag import read_messages

    out: dict[str, list[tuple[float, dict[str, str]]]] = {}
    for m in read_messages(bag, topics=["/diagnostics"]):
        d = m.decode()
        stamp = float(d.header.stamp.sec) + 1e-9 * float(d.header.stamp.nanosec)
        for st in d.status:
            full = str(st.name)
            if not full.startswith(prefix) or full[len(prefix) :].count("/"):
                continue
            name = full.rsplit("/", 1)[-1]
            out.setdefault(name, []).append(
                (stamp, {str(kv.key): str(kv.value) for kv in st.values})
            )
    return out


def _plant_rate(series: list[tuple[float, dict[str, str]]]) -> float | None:
    """Growth of the plant's ``samples`` over its diagnostics stamps while ``running``."""
    running = [
        (t, int(v["samples"])) for t, v in series if v.get("state") == "running" and "samples" in v
    ]
    if len(running) >= 2 and running[-1][0] > running[0][0]:
        return (running[-1][1] - running[0][1]) / (running[-1][0] - running[0][0])
    return None


# --------------------------------------------------------------------------- sections


@dataclass
class RealtimeRun:
    """What :func:`measure_realtime` measured.

    Attributes
    ----------
    figures : dict
        Flat figures (``plant_rate_hz``, ``bag_samples``, ``latency_p99_us``, ...).
    rss : dict
        Per node, ``(wall seconds since the first sample, RSS MiB)`` every ~1 s.
    latency : tuple of arrays
        The probe's command receive times [s since the first command] and the
        measurement-to-command latencies [µs].
    diagnostics : dict
        Per node, ``(stamp s, counters)`` of every ``/diagnostics`` status in the bag.
    """

    figures: dict[str, Any] = field(default_factory=dict)
    rss: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    latency: tuple[np.ndarray, np.ndarray] = (np.zeros(0), np.zeros(0))
    diagnostics: dict[str, list[tuple[float, dict[str, str]]]] = field(default_factory=dict)


def measure_realtime(
    scenario: str | Path,
    duration: float,
    dom: int,
    work: Path,
    namespace: str = "",
    tag: str = "rt",
    priority: int = 0,
) -> RealtimeRun:
    """One real-time run of ``scenario`` through :func:`run_system`, measured.

    A probe process (one more subscriber of ``joint_states`` and
    ``effort_controller/commands`` in ``namespace``) measures the
    measurement-to-command latency; ``on_poll`` samples CPU and RSS of every node;
    the bag gives the recorded samples and every node's ``/diagnostics``. With
    ``priority`` > 0 the plant, observer, controller and the probe run SCHED_FIFO at
    that priority (``realtime_priority``). Failures become ``error`` /
    ``probe_error`` entries of ``figures``.
    """
    run = RealtimeRun()
    out = run.figures
    stop = work / f"{tag}_probe.stop"
    res_file = work / f"{tag}_probe.json"
    probe = subprocess.Popen(
        [
            sys.executable,
            "-c",
            _PROBE,
            str(stop),
            str(res_file),
            str(duration + 120.0),
            namespace,
            str(int(priority)),
        ],
        env=_env(dom),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    rate_hz = _scenario_rate(scenario)
    try:
        deadline = time.monotonic() + 30.0
        while not Path(str(res_file) + ".ready").exists() and time.monotonic() < deadline:
            if probe.poll() is not None:
                break
            time.sleep(0.05)
        poll = _Poll(True)
        res = _run("realtime", duration, dom, work, poll, scenario, namespace, tag, priority, True)
        out["realtime_priority"] = int(priority)
        if res.exit_code != 0:  # e.g. the recorder fell behind: still measure the bag
            out["run_failure"] = str(res.message)[:300]
        n = _bag_samples(res)
        out["duration_s"] = duration
        out["rate_hz"] = rate_hz
        out["bag_samples"] = n
        out["bag_samples_expected"] = int(round(duration * rate_hz)) + 1
        out["bag_samples_over_duration_per_s"] = round(n / duration, 1)
        rate = poll.rate()
        if rate is not None:
            out["samples_per_s_recorder_count_over_wall"] = round(rate, 1)
        for name, series in sorted(poll.cpu.items()):
            if len(series) == 2 and series[1][0] > series[0][0]:
                pct = (series[1][1] - series[0][1]) / (series[1][0] - series[0][0]) * 100.0
                out[f"cpu_percent_{name}"] = round(pct, 1)
        for name, kb in sorted(poll.hwm.items()):
            out[f"peak_rss_MiB_{name}"] = round(kb / 1024.0, 1)
        run.rss = poll.rss
        try:
            run.diagnostics = _diagnostics_series(res.bag, namespace)
            diag = {k: v[-1][1] for k, v in run.diagnostics.items() if v}
            plant_rate = _plant_rate(run.diagnostics.get("plant", []))
            if plant_rate is not None:
                out["plant_samples_per_s_diag_samples_over_stamps"] = round(plant_rate, 1)
            for node in ("plant", "observer", "controller"):
                vals = diag.get(node, {})
                for key in (
                    "samples",
                    "deadline_misses",
                    "late_commands",
                    "command_timeouts",
                    "rejected",
                    "watchdog_trips",
                ):
                    if key in vals:
                        out[f"diag_{node}_{key}"] = int(float(vals[key]))
        except Exception as exc:  # noqa: BLE001
            out["diagnostics_error"] = str(exc)[:200]
    except Exception as exc:  # noqa: BLE001
        out["error"] = str(exc)[:300]
    finally:
        stop.write_text("1")
        with contextlib.suppress(subprocess.TimeoutExpired):
            probe.wait(timeout=20.0)
        _kill([probe])
    try:
        lat = json.loads(res_file.read_text())
        for key in ("p50_us", "p99_us", "max_us"):
            if key in lat:
                out[f"meas_to_cmd_latency_{key}"] = round(float(lat[key]), 1)
        out["probe_commands_seen"] = int(lat.get("cmd", 0))
        out["probe_commands_unpaired"] = int(lat.get("cmd_unpaired", 0))
        out["probe_commands_zero"] = int(lat.get("cmd_zero", 0))
        out["probe_measurements_stalled"] = int(lat.get("meas_stalled", 0))
        out["probe_measurements_seen"] = int(lat.get("meas", 0))
        with np.load(str(res_file) + ".npz") as z:
            t_ns = z["t_ns"]
            t0 = t_ns[0] if t_ns.size else 0  # from the first command, ~the first sample
            run.latency = ((t_ns - t0) / 1e9, z["latency_ns"] / 1e3)
    except (OSError, ValueError, KeyError) as exc:
        out["probe_error"] = str(exc)[:200]
    return run


def _realtime(out: dict[str, Any], sizes: Sizes, dom: int, work: Path, priority: int = 0) -> None:
    run = measure_realtime(
        SCENARIO, sizes.realtime, dom, work, tag=f"rt{priority}", priority=priority
    )
    prefix = "realtime_fifo_" if priority else "realtime_"
    for key, value in run.figures.items():
        if key == "duration_s":
            key = "1kHz_duration_s"
        out[f"{prefix}{key}"] = value


def _startup(out: dict[str, Any], sizes: Sizes, dom: int, work: Path) -> None:
    from .startup import startup_benchmark

    sdir = work / "startup"
    try:
        out.update(startup_benchmark(dom, runs=sizes.startup_runs, work=sdir))
    except Exception as exc:  # noqa: BLE001
        out["startup_error"] = str(exc)[:300]
