"""``ums-control benchmark``: speed and memory figures (printed, never asserted in tests).

Offline part (pure numpy): a 30 s FJM run at 1 kHz (best of several) and a
1,000-seed 100 s USV Monte Carlo. The ROS part (lock-step pipeline against a bare
rclpy ring, real time at 1 kHz, composed mode) lives in :mod:`ums_control.ros.bench`
and runs when rclpy is importable.
"""

from __future__ import annotations

import json
import os
import platform
import resource
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any


def machine() -> dict[str, Any]:
    """What the figures were measured on."""
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numpy as np

    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "platform": platform.platform(),
    }


def _best_of(fn: Callable[[], Any], repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def offline(quick: bool = False, progress: bool = True) -> dict[str, Any]:
    """Offline simulator figures."""
    from .config import load_scenario
    from .core.montecarlo import monte_carlo
    from .core.simulate import simulate

    out: dict[str, Any] = {}
    for name in ("fjm_smo_hsmc", "fjm_pbsmo_pbhsmc"):
        scn = load_scenario(name).scenario

        def one_run(scn: Any = scn) -> None:
            simulate(scn, duration=30.0)

        t = _best_of(one_run, 2 if quick else 5)
        out[f"fjm_30s_1kHz_{name}_s"] = round(t, 3)
        out[f"fjm_30s_1kHz_{name}_us_per_sample"] = round(t / 30001 * 1e6, 1)
    seeds = 100 if quick else 1000
    duration = 20.0 if quick else 100.0
    usv = load_scenario("usv_pbhsmc").scenario
    # chunk 250: ~4 GB per worker process for 100 s at 1 kHz (chunk 500 with 2 workers was
    # killed by the OOM killer on a 24 GB machine shared with a test run).
    workers = 2
    t0 = time.perf_counter()
    mc = monte_carlo(
        usv, range(seeds), duration=duration, workers=workers, chunk=250, progress=progress
    )
    dt = time.perf_counter() - t0
    out[f"usv_mc_{seeds}seeds_{duration:g}s_workers{workers}_s"] = round(dt, 1)
    pe = mc.summary()["position_error_final"]
    out["usv_mc_position_error_final_mean_m"] = round(pe["mean"], 4)
    out["usv_mc_position_error_final_max_m"] = round(pe["max"], 4)
    out["peak_rss_mb_self"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)
    out["peak_rss_mb_children"] = round(
        resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024, 1
    )
    return out


def run(quick: bool = False, json_path: str | None = None, ros: bool = True) -> int:
    """Run every benchmark, print the figures, optionally write them as JSON."""
    results: dict[str, Any] = {"machine": machine()}
    print(f"machine: {json.dumps(results['machine'])}", flush=True)
    results["offline"] = offline(quick, progress=sys.stderr.isatty())
    for k, v in results["offline"].items():
        print(f"  offline  {k:48s} {v}", flush=True)
    if ros:
        try:
            from .ros.bench import ros_benchmarks
        except ImportError as exc:
            print(f"  (ROS benchmarks skipped: {exc})")
        else:
            results["ros"] = ros_benchmarks(quick=quick)
            for k, v in results["ros"].items():
                print(f"  ros      {k:48s} {v}", flush=True)
    if json_path:
        Path(json_path).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    return 0
