"""ROS 2 measurements of ``ums-control benchmark`` (printed by the caller, never asserted).

Each in its own ``ROS_DOMAIN_ID`` (150–199, localhost discovery), every child process
killed afterwards; :mod:`.ros_suite` runs them all, in the sizes of :class:`Sizes`:

1. **The bare ring** (:func:`.ring._ring`): three bare rclpy processes with the same message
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
   time, both ``time.perf_counter_ns`` in the probe; :class:`.probe.LatencyPairing`: commands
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
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .children import _env, _kill
from .probe import _PROBE

SCENARIO = "fjm_pbsmo_pbhsmc"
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
    fuse: bool = False,
    placement: dict[str, Any] | None = None,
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
        fuse=fuse,
        **(placement or {}),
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
    fuse: bool = False,
    placement: dict[str, Any] | None = None,
    compose: bool = False,
) -> RealtimeRun:
    """One real-time run of ``scenario`` through :func:`run_system`, measured.

    A probe process (one more subscriber of ``joint_states`` and
    ``effort_controller/commands`` in ``namespace``) measures the
    measurement-to-command latency; ``on_poll`` samples CPU and RSS of every node;
    the bag gives the recorded samples and every node's ``/diagnostics``. With
    ``priority`` > 0 the plant, observer, controller and the probe run SCHED_FIFO at
    that priority (``realtime_priority``); with a ``loop_nice`` in ``placement`` the probe
    gets that niceness too. ``fuse``, ``compose``: observer and controller
    fused (``run --fuse``), the loop in one process (``run --compose``); ``placement``:
    :func:`run_system`'s ``cpus``, ``recorder_cpus``, ``recorder_nice``. Failures become
    ``error`` / ``probe_error`` entries of ``figures``.
    """
    run = RealtimeRun()
    out = run.figures
    stop = work / f"{tag}_probe.stop"
    res_file = work / f"{tag}_probe.json"
    nice = int((placement or {}).get("loop_nice", 0))  # the probe as the loop (FIFO too)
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
        preexec_fn=(lambda: os.setpriority(os.PRIO_PROCESS, 0, nice)) if nice else None,  # noqa: PLW1509
    )
    rate_hz = _scenario_rate(scenario)
    try:
        deadline = time.monotonic() + 30.0
        while not Path(str(res_file) + ".ready").exists() and time.monotonic() < deadline:
            if probe.poll() is not None:
                break
            time.sleep(0.05)
        poll = _Poll(True)
        res = _run(
            "realtime", duration, dom, work, poll, scenario, namespace, tag, priority, True,
            compose=compose, fuse=fuse, placement=placement,
        )  # fmt: skip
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


NICE_LOOP = -10
"""Niceness of the loop processes (and the probe) in the real-time option runs (``run
--nice``). The recorder keeps 0: at ``--recorder-nice 10`` it fell behind and lost samples
in 2 of 2 hand-run 20 s runs at a load of 9-10 (docs/benchmarks.md)."""
REALTIME_OPTIONS: dict[str, dict[str, Any]] = {
    "nice": {"placement": {"loop_nice": NICE_LOOP}},
    "fuse_nice": {"fuse": True, "placement": {"loop_nice": NICE_LOOP}},
}
"""The default-scheduler options measured at 1 kHz besides the plain run (keys
``realtime_<name>_*``): the loop at a higher CFS weight than the rest of the machine, alone
and with observer and controller fused."""


def _realtime(
    out: dict[str, Any],
    sizes: Sizes,
    dom: int,
    work: Path,
    priority: int = 0,
    option: str = "",
) -> None:
    kw = REALTIME_OPTIONS[option] if option else {}
    run = measure_realtime(
        SCENARIO, sizes.realtime, dom, work, tag=f"rt{priority}{option}", priority=priority, **kw
    )
    prefix = "realtime_fifo_" if priority else f"realtime_{option}_" if option else "realtime_"
    for key, value in run.figures.items():
        if key == "duration_s":
            key = "1kHz_duration_s"
        out[f"{prefix}{key}"] = value


def realtime_options(out: dict[str, Any], sizes: Sizes, doms: list[int], work: Path) -> None:
    """Every run of :data:`REALTIME_OPTIONS`, one after the other, each in its domain."""
    for option, dom in zip(REALTIME_OPTIONS, doms):
        _realtime(out, sizes, dom, work, 0, option)


def _startup(out: dict[str, Any], sizes: Sizes, dom: int, work: Path) -> None:
    from .startup import startup_benchmark

    sdir = work / "startup"
    try:
        out.update(startup_benchmark(dom, runs=sizes.startup_runs, work=sdir))
    except Exception as exc:  # noqa: BLE001
        out["startup_error"] = str(exc)[:300]
