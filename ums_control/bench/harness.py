"""``ums-control benchmark``: speed and memory figures (printed, never asserted in tests).

Offline part: writing a 30 s FJM bag (:mod:`.bag_writing`); pure numpy: a 30 s FJM run
at 1 kHz (best of several) and the 1,000-seed 100 s USV Monte Carlo, the pre-Dask
process pool and the study engine side by side (``--montecarlo`` runs only that). The
ROS part (lock-step pipeline against a bare rclpy ring, real time at 1 kHz, composed
mode) lives in :mod:`.ros` and runs when rclpy is importable. ``--load`` runs only the
load benchmarks of :mod:`.load` (2 kHz, two namespaced systems, a 10-minute soak).
The Monte Carlo figures come from :mod:`.montecarlo`, the generated sections of the
docs from :mod:`.tables`.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..analysis.sections import update_section
from .bag_writing import bag_writing
from .class1 import class1_benchmark
from .montecarlo import montecarlo_benchmark
from .parts import PartStatus, run_part, status_lines
from .reference import simulate_vs_reference
from .tables import (
    BEGIN,
    END,
    LOAD_BEGIN,
    LOAD_END,
    MC_BEGIN,
    MC_END,
    load_table,
    montecarlo_table,
    readme_table,
    render_readme,
)

__all__ = [
    "machine",
    "offline",
    "render_readme",
    "run",
    "run_load",
    "run_montecarlo",
]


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


def offline(
    quick: bool = False, progress: bool = True, status: dict[str, PartStatus] | None = None
) -> dict[str, Any]:
    """Offline figures: bag writing, the 30 s FJM run (in process, and as the whole
    ``simulate`` process beside a plain-numpy loop), the Monte Carlo comparison.

    Every part of :data:`.parts.OFFLINE_PARTS` runs through :func:`.parts.run_part`
    (``status`` gets what each produced); ``quick``: seconds per part (1 s runs, 20
    seeds), for the smoke test.
    """
    from ..config import load_scenario
    from ..core.simulate import simulate

    status = {} if status is None else status
    out: dict[str, Any] = {}
    run_part(
        "bag_writing",
        out,
        status,
        lambda: bag_writing(duration=0.5 if quick else 30.0, repeats=1 if quick else 5),
    )
    duration = 1.0 if quick else 30.0

    def fjm_runs() -> None:
        for name in ("fjm_smo_hsmc", "fjm_pbsmo_pbhsmc"):
            scn = load_scenario(name).scenario

            def one_run(scn: Any = scn) -> None:
                simulate(scn, duration=duration)

            t = _best_of(one_run, 1 if quick else 5)
            samples = int(round(duration * 1000)) + 1
            out[f"fjm_{duration:g}s_1kHz_{name}_s"] = round(t, 3)
            out[f"fjm_{duration:g}s_1kHz_{name}_us_per_sample"] = round(t / samples * 1e6, 1)

    run_part("fjm_run", out, status, fjm_runs)
    run_part(
        "simulate_process",
        out,
        status,
        lambda: simulate_vs_reference(duration=0.5 if quick else 30.0, repeats=1 if quick else 3),
    )
    run_part("class1", out, status, lambda: class1_benchmark(quick=quick))
    out.update(montecarlo_benchmark(quick=quick, progress=progress, status=status))
    return out


def run_load(
    quick: bool = False,
    json_path: str | None = None,
    readme: str | None = None,
    soak_s: float = 600.0,
    figure: str | None = None,
    priority: int | None = None,
    parts: tuple[str, ...] | None = None,
) -> int:
    """The load benchmarks of :mod:`.load`; print, JSON, ``docs/load.md``."""
    import datetime as dt

    from .load import PARTS, PRIORITY, load_benchmarks

    results: dict[str, Any] = {"machine": machine(), "date": dt.date.today().isoformat()}
    if json_path and Path(json_path).is_file():  # re-running some parts: keep the others
        earlier = json.loads(Path(json_path).read_text(encoding="utf-8"))
        results["load"] = dict(earlier.get("load", {}))
    print(f"machine: {json.dumps(results['machine'])}", flush=True)
    new = load_benchmarks(
        soak_s=soak_s,
        quick=quick,
        figure=Path(figure) if figure else None,
        priority=PRIORITY if priority is None else priority,
        parts=tuple(parts) if parts else PARTS,
    )
    results.setdefault("load", {}).update(new)
    for k, v in new.items():
        print(f"  load     {k:48s} {v}", flush=True)
    if json_path:
        Path(json_path).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    if readme:
        update_section(readme, load_table(results, readme), LOAD_BEGIN, LOAD_END)
        print(f"updated {readme}")
    return 0


def run(
    quick: bool = False, json_path: str | None = None, ros: bool = True, readme: str | None = None
) -> int:
    """Run every benchmark, print the figures, optionally write them as JSON."""
    import datetime as dt

    results: dict[str, Any] = {"machine": machine(), "date": dt.date.today().isoformat()}
    print(f"machine: {json.dumps(results['machine'])}", flush=True)
    status: dict[str, PartStatus] = {}
    results["offline"] = offline(quick, progress=sys.stderr.isatty(), status=status)
    for k, v in results["offline"].items():
        print(f"  offline  {k:48s} {v}", flush=True)
    if ros:
        try:
            from .lockstep import breakdown_tables
            from .ros_suite import ros_benchmarks
        except ImportError as exc:
            print(f"  (ROS benchmarks skipped: {exc})")
        else:
            results["ros"] = ros_benchmarks(quick=quick, status=status)
            for k, v in results["ros"].items():
                print(f"  ros      {k:48s} {v}", flush=True)
            tables = breakdown_tables(results["ros"])
            if tables:
                print("\nper lock-step sample (docs/benchmarks.md, where a sample's time goes):")
                print(tables, flush=True)
    results["parts"] = {name: st.as_dict() for name, st in status.items()}
    if json_path:
        Path(json_path).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    if readme:
        update_section(readme, readme_table(results), BEGIN, END)
        update_section(readme, montecarlo_table(results), MC_BEGIN, MC_END)
        print(f"updated {readme}")
    print("\n".join(["parts:", *status_lines(status)]), flush=True)
    failed = [name for name, st in status.items() if not st.ok]
    if failed:
        print(f"benchmark: {len(failed)} part(s) failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


def run_montecarlo(
    quick: bool = False, json_path: str | None = None, readme: str | None = None
) -> int:
    """Only the Monte Carlo comparison; with an existing ``--json`` FILE, its other figures
    are kept (only the Monte Carlo keys are replaced)."""
    import datetime as dt

    results: dict[str, Any] = {"machine": machine(), "date": dt.date.today().isoformat()}
    if json_path and Path(json_path).is_file():
        earlier = json.loads(Path(json_path).read_text(encoding="utf-8"))
        results = {**earlier, **results}
    print(f"machine: {json.dumps(results['machine'])}", flush=True)
    status: dict[str, PartStatus] = {}
    new = montecarlo_benchmark(quick=quick, progress=sys.stderr.isatty(), status=status)
    results.setdefault("offline", {}).update(new)
    for k, v in new.items():
        print(f"  offline  {k:48s} {v}", flush=True)
    if json_path:
        Path(json_path).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    if readme:
        update_section(readme, montecarlo_table(results), MC_BEGIN, MC_END)
        print(f"updated {readme}")
    print("\n".join(["parts:", *status_lines(status)]), flush=True)
    return 0 if all(st.ok for st in status.values()) else 1
