"""Load figures of ``ums-control benchmark --load`` (printed and plotted, never asserted).

Three real-time runs of the ``fjm_pbsmo_pbhsmc`` system through
:func:`ums_control.system.launcher.run_system` (plant, observer, controller and recorder
as separate processes, EventsExecutor, localhost discovery, private domain), each
measured by :func:`ums_control.bench.ros.measure_realtime`, with plant, observer,
controller and the latency probe at SCHED_FIFO priority :data:`PRIORITY` (the
recorder on the default scheduler), as a real-time deployment would run them:

1. **2 kHz**: the scenario with ``rate: 2000`` (dt = 0.5 ms), 60 s.
2. **Two systems at once**: two complete systems in the namespaces ``robot1`` and
   ``robot2`` on one domain, 1 kHz, 60 s, started together (each with its own
   recorder, bag and latency probe).
3. **Soak**: 1 kHz for ``soak_s`` seconds (default 600). Drift is reported as the
   slope of a least-squares line over the run after its first minute: RSS per node
   [MiB/min] from ``/proc/<pid>/status`` every second, and the measurement-to-command
   latency's per-window median and 99th percentile [µs/min] (30 s windows). The
   figure (:func:`soak_figure`) shows RSS, the latency windows, and the plant's
   deadline misses and late commands per window (from its ``/diagnostics`` counters
   in the bag).

4. **Recorder stall** (``stall``): a 10 s lock-step run whose recorder is stopped
   (SIGSTOP) for :data:`STALL_S` seconds at t = 1 s, once with the recorder on UDP
   loopback (:data:`ums_control.system.nodes.RECORDER_ENV`, the launcher's default) and
   once with every process on Fast DDS's default transports (shared memory
   first); messages missing from the bag per topic.

"Lost" counts the plant samples that are not in the bag: a realtime run ends at
sample N = duration/dt, so the plant publishes N + 1 measurements, and the
recorder's ``joint_states`` count is compared with that.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .children import _domains
from .ros import SCENARIO, RealtimeRun, measure_realtime

WINDOW_S = 30.0
"""Window of the soak's latency and counter series [s]."""
SETTLE_S = 60.0
"""The first minute of the soak is excluded from the drift fits [s]."""
PARTS = ("2k", "two", "soak", "stall")
STALL_S = (0.8, 2.0)
"""Recorder stalls of the ``stall`` part [s]."""
PRIORITY = 50
"""SCHED_FIFO priority of plant, observer, controller and probe in the load runs (as a
real-time deployment runs its control loop; ``realtime_priority``)."""


def _scenario_at_rate(rate: float, work: Path) -> Path:
    """A copy of :data:`SCENARIO` with ``/**: rate`` changed."""
    from ..config import load_scenario

    raw = load_scenario(SCENARIO).raw
    doc = yaml.safe_load(yaml.safe_dump(raw))
    doc["/**"]["ros__parameters"]["rate"] = float(rate)
    path = work / f"{SCENARIO}_{int(rate)}Hz.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return path


def _lost(fig: dict[str, Any]) -> int | None:
    """Samples 0..N the plant published (all of them: the run ends at N) not in the bag."""
    if "bag_samples" not in fig or "bag_samples_expected" not in fig:
        return None
    return max(0, int(fig["bag_samples_expected"]) - int(fig["bag_samples"]))


def _summary(prefix: str, fig: dict[str, Any], out: dict[str, Any]) -> None:
    lost = _lost(fig)
    if lost is not None:
        fig["samples_lost"] = lost
    for key, value in fig.items():
        out[f"{prefix}{key}"] = value


def _slope_per_min(t: np.ndarray, y: np.ndarray) -> float:
    if t.size < 3 or float(np.ptp(t)) <= 0.0:
        return float("nan")
    return float(np.polyfit(t / 60.0, y, 1)[0])


def _windows(
    t: np.ndarray, lat: np.ndarray, window: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Window centres [s] and per-window p50 / p99 of the latency [µs]."""
    if t.size == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    edges = np.arange(0.0, float(t.max()) + window, window)
    idx = np.digitize(t, edges) - 1
    centres, p50, p99 = [], [], []
    for i in range(len(edges) - 1):
        sel = lat[idx == i]
        if sel.size >= 100:
            centres.append(edges[i] + window / 2)
            p50.append(np.percentile(sel, 50))
            p99.append(np.percentile(sel, 99))
    return np.asarray(centres), np.asarray(p50), np.asarray(p99)


def _counter_windows(
    series: list[tuple[float, dict[str, str]]], key: str, window: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per-window increments of a cumulative ``/diagnostics`` counter, per window [s]."""
    pts = [(t, float(v[key])) for t, v in series if key in v and v.get("state") == "running"]
    if len(pts) < 2:
        return np.zeros(0), np.zeros(0)
    t = np.asarray([p[0] for p in pts])
    c = np.asarray([p[1] for p in pts])
    t = t - t[0]
    edges = np.arange(0.0, float(t[-1]) + window, window)
    at = np.interp(edges, t, c)
    return edges[1:] - window / 2, np.diff(at)


def stall_run(stall_s: float, transports: str | None, dom: int, work: Path, tag: str) -> int:
    """Messages missing from the bag of a 10 s lock-step run whose recorder is stopped
    for ``stall_s`` s at t = 1 s (``transports``: ``FASTDDS_BUILTIN_TRANSPORTS`` of every
    process, None = the launcher's defaults)."""
    import os
    import signal

    from ..bag import topic_counts
    from ..system.launcher import run_system

    stalled: dict[str, bool] = {}

    def on_poll(state: dict[str, Any]) -> None:
        pid = state["pids"].get("recorder")
        if pid and not stalled and state["sim_time"] > 1.0:
            os.kill(pid, signal.SIGSTOP)
            time.sleep(stall_s)
            os.kill(pid, signal.SIGCONT)
            stalled["done"] = True

    env = dict(os.environ)
    if transports is not None:
        env["FASTDDS_BUILTIN_TRANSPORTS"] = transports
    bag = work / f"stall_{tag}"
    duration = 10.0
    res = run_system(
        SCENARIO,
        mode="lockstep",
        duration=duration,
        bag=bag,
        domain_id=dom,
        progress=False,
        verbose=False,
        on_poll=on_poll,
        env=env,
    )
    expected = round(duration * _scenario_rate_hz()) + 1  # samples 0..N on every loop topic
    counts = topic_counts(res.bag)
    return sum(max(0, expected - n) for t, n in counts.items() if t != "/diagnostics")


def _scenario_rate_hz() -> float:
    from .ros import _scenario_rate

    return _scenario_rate(SCENARIO)


def drift(run: RealtimeRun, settle: float = SETTLE_S) -> dict[str, float]:
    """RSS and latency drift of a long run (module docstring)."""
    out: dict[str, float] = {}
    for name, pts in sorted(run.rss.items()):
        if not pts:
            continue
        t = np.asarray([p[0] for p in pts])
        mib = np.asarray([p[1] for p in pts])
        sel = t >= settle
        if sel.sum() >= 3:
            out[f"rss_MiB_{name}_after_1min"] = round(float(mib[sel][0]), 1)
            out[f"rss_MiB_{name}_at_end"] = round(float(mib[-1]), 1)
            out[f"rss_slope_MiB_per_min_{name}"] = round(_slope_per_min(t[sel], mib[sel]), 3)
    tc, p50, p99 = _windows(*run.latency, WINDOW_S)
    sel = tc >= settle
    if sel.sum() >= 3:
        out["latency_window_p50_first_us"] = round(float(p50[sel][0]), 1)
        out["latency_window_p50_last_us"] = round(float(p50[-1]), 1)
        out["latency_window_p99_first_us"] = round(float(p99[sel][0]), 1)
        out["latency_window_p99_last_us"] = round(float(p99[-1]), 1)
        out["latency_p50_slope_us_per_min"] = round(_slope_per_min(tc[sel], p50[sel]), 2)
        out["latency_p99_slope_us_per_min"] = round(_slope_per_min(tc[sel], p99[sel]), 2)
    return out


def soak_figure(run: RealtimeRun, path: Path, title: str) -> Path:
    """RSS, latency windows and plant counters of the soak, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8.0, 8.0), sharex=True)
    ax = axes[0]
    for name, pts in sorted(run.rss.items()):
        if pts:
            ax.plot([p[0] / 60 for p in pts], [p[1] for p in pts], label=name)
    ax.set_ylabel("RSS [MiB]")
    ax.legend(loc="center right", fontsize=8)
    ax.set_title(title, fontsize=10)
    ax = axes[1]
    tc, p50, p99 = _windows(*run.latency, WINDOW_S)
    ax.plot(tc / 60, p50, "o-", ms=3, label="p50")
    ax.plot(tc / 60, p99, "s-", ms=3, label="p99")
    ax.set_ylabel("meas. → command\nlatency [µs]")
    ax.legend(fontsize=8)
    ax = axes[2]
    plant = run.diagnostics.get("plant", [])
    for key in ("deadline_misses", "late_commands"):
        tw, inc = _counter_windows(plant, key, WINDOW_S)
        if tw.size:
            ax.plot(
                tw / 60,
                inc / (WINDOW_S * float(run.figures.get("rate_hz", 1000.0))) * 100,
                label=key.replace("_", " "),
            )
    ax.set_ylabel(f"% of samples\nper {WINDOW_S:g} s window")
    ax.set_xlabel("wall time [min]")
    ax.legend(fontsize=8)
    for a in axes:
        a.grid(True, alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def load_benchmarks(
    soak_s: float = 600.0,
    quick: bool = False,
    figure: Path | None = None,
    say: Callable[[str], None] | None = None,
    priority: int = PRIORITY,
    parts: tuple[str, ...] = PARTS,
) -> dict[str, Any]:
    """Run the load benchmarks (module docstring); failures become ``*error`` entries.

    ``priority``: SCHED_FIFO priority of the loop nodes and the probe (0: default
    scheduler, keys ``rt2kHz_default_...``, ``two_default_robot1_...``,
    ``soak_default_...``); the recorder always runs on the default scheduler.
    ``parts``: any of ``2k``, ``two``, ``soak``.
    """
    unknown = set(parts) - set(PARTS)
    if unknown:
        raise ValueError(f"unknown load benchmark parts {sorted(unknown)} (of {PARTS})")
    tag = "" if priority else "default_"
    say = say or (lambda text: print(text, file=sys.stderr, flush=True))
    duration = 10.0 if quick else 60.0
    if quick:
        soak_s = min(soak_s, 30.0)
    out: dict[str, Any] = {"load_scenario": SCENARIO}
    work = Path(tempfile.mkdtemp(prefix="ums_load_bench_"))
    try:
        doms = _domains(3)

        sched = f"SCHED_FIFO {priority}" if priority else "default scheduler"
        if "2k" in parts:
            say(f"load: 2 kHz real time for {duration:g} s, {sched}")
            t0 = time.monotonic()
            path = _scenario_at_rate(2000.0, work)
            run = measure_realtime(path, duration, doms[0], work, tag="2k", priority=priority)
            _summary(f"rt2kHz_{tag}", run.figures, out)
            say(f"  done in {time.monotonic() - t0:.0f} s")

        if "two" in parts:
            say(f"load: two systems (robot1, robot2) at 1 kHz for {duration:g} s, {sched}")
            runs: dict[str, RealtimeRun] = {}

            def one(ns: str) -> None:
                runs[ns] = measure_realtime(
                    SCENARIO, duration, doms[1], work, namespace=ns, tag=ns, priority=priority
                )

            threads = [threading.Thread(target=one, args=(ns,)) for ns in ("robot1", "robot2")]
            for th in threads:
                th.start()
            for th in threads:
                th.join()
            for ns, r in sorted(runs.items()):
                _summary(f"two_{tag}{ns}_", r.figures, out)

        if "soak" in parts and soak_s > 0:
            say(f"load: soak at 1 kHz for {soak_s:g} s, {sched}")
            run = measure_realtime(SCENARIO, soak_s, doms[2], work, tag="soak", priority=priority)
            _summary(f"soak_{tag}", run.figures, out)
            for key, value in drift(run).items():
                out[f"soak_{tag}{key}"] = value
            if figure is not None:
                try:
                    title = f"{SCENARIO}, 1 kHz real time for {soak_s / 60:g} min, {sched}"
                    soak_figure(run, figure, title)
                    out[f"soak_{tag}figure"] = str(figure)
                except Exception as exc:  # noqa: BLE001
                    out[f"soak_{tag}figure_error"] = str(exc)[:200]
        if "stall" in parts:
            for stall_s in STALL_S:
                for label, transports in (("udp", None), ("shm", "DEFAULT")):
                    say(f"load: recorder stalled {stall_s:g} s, recorder transport {label}")
                    try:
                        out[f"stall_{stall_s:g}s_{label}_messages_lost"] = stall_run(
                            stall_s, transports, doms[0], work, f"{stall_s:g}_{label}"
                        )
                    except Exception as exc:  # noqa: BLE001
                        out[f"stall_{stall_s:g}s_{label}_error"] = str(exc)[:200]
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return {k: (float(v) if isinstance(v, np.floating) else v) for k, v in out.items()}
