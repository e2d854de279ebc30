"""``ums-control benchmark``: speed and memory figures (printed, never asserted in tests).

Offline part: writing a 30 s FJM bag (:mod:`.bag_writing`); pure numpy: a 30 s FJM run
at 1 kHz (best of several) and the 1,000-seed 100 s USV Monte Carlo, the pre-Dask
process pool and the study engine side by side (``--montecarlo`` runs only that). The
ROS part (lock-step pipeline against a bare rclpy ring, real time at 1 kHz, composed
mode) lives in :mod:`.ros` and runs when rclpy is importable. ``--load`` runs only the
load benchmarks of :mod:`.load` (2 kHz, two namespaced systems, a 10-minute soak).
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

from ..analysis.sections import DOCS, update_section
from .bag_writing import bag_writing
from .class1 import BATCH_DURATION, BATCH_RUNS, class1_benchmark
from .parts import PartStatus, run_part, status_lines
from .reference import simulate_vs_reference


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


# --------------------------------------------------------------------------- Monte Carlo

MC_WORKERS = 2
"""Worker processes of both Monte Carlo runs (this machine has 2 cores)."""

LEGACY_CHUNK = 250
"""Seeds per ``simulate_batch`` call of the legacy pool (its memory ∝ chunk)."""

LEGACY_SIGNALS = ("x", "y", "psi", "z1e", "z2e", "z3e", "tau_u", "tau_r")


class TreeRSS:
    """Peak of the summed RSS of this process and all its descendants, sampled (psutil).

    A thread adds up the resident set of the process tree every ``interval`` seconds;
    ``peak_mb`` is the largest sum seen (None without psutil).
    """

    def __init__(self, interval: float = 0.1) -> None:
        import threading

        self.interval = interval
        self.peak_mb: float | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        try:
            import psutil
        except ImportError:
            return
        me = psutil.Process()
        peak = 0
        while not self._stop.is_set():
            total = 0
            for p in [me, *me.children(recursive=True)]:
                try:
                    total += p.memory_info().rss
                except psutil.Error:
                    pass
            peak = max(peak, total)
            self.peak_mb = peak / 2**20
            self._stop.wait(self.interval)

    def __enter__(self) -> TreeRSS:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()


def _legacy_chunk(args: tuple[Any, list[int], float]) -> dict[str, Any]:
    """One chunk of the pre-Dask Monte Carlo: a recorded batch, then its metrics."""
    import numpy as np

    from ..core.simulate import simulate_batch
    from ..systems import metrics_for

    scenario, seeds, duration = args
    res = simulate_batch(
        scenario, seeds=seeds, duration=duration, disturbance="uniform", record=LEGACY_SIGNALS
    )
    m = metrics_for(res.model, res.signals, res.meta)
    return {k: np.asarray(v, dtype=float) for k, v in m.items()}


def legacy_monte_carlo(scenario: Any, seeds: list[int], duration: float) -> dict[str, Any]:
    """The Monte Carlo as it was before the study engine (for the side-by-side figure).

    Chunks of :data:`LEGACY_CHUNK` seeds on a ``ProcessPoolExecutor`` of
    :data:`MC_WORKERS` processes, each chunk ``simulate_batch`` with the eight signals
    the metrics need recorded over the whole run, then ``metrics_for``.
    """
    from concurrent.futures import ProcessPoolExecutor

    import numpy as np

    parts = [seeds[i : i + LEGACY_CHUNK] for i in range(0, len(seeds), LEGACY_CHUNK)]
    with ProcessPoolExecutor(max_workers=MC_WORKERS) as pool:
        results = list(pool.map(_legacy_chunk, [(scenario, p, duration) for p in parts]))
    return {k: np.concatenate([r[k] for r in results]) for k in results[0]}


def montecarlo_benchmark(
    quick: bool = False, progress: bool = True, status: dict[str, PartStatus] | None = None
) -> dict[str, Any]:
    """The parts ``montecarlo`` (:func:`montecarlo_figures`) and ``large_task``
    (:func:`large_task_benchmark`), through :func:`.parts.run_part`."""
    status = {} if status is None else status
    out: dict[str, Any] = {}
    run_part("montecarlo", out, status, lambda: montecarlo_figures(quick, progress))
    if dask_missing() is None:
        run_part("large_task", out, status, lambda: large_task_benchmark(quick=quick))
    return out


def montecarlo_figures(quick: bool = False, progress: bool = True) -> dict[str, Any]:
    """The 1,000-seed 100 s USV Monte Carlo, legacy pool vs the Dask study engine.

    Both in this run, one after the other, on :data:`MC_WORKERS` processes; the wall time
    of each (the Dask one from starting the LocalCluster to the last result), the peak of
    the summed RSS of all processes (:class:`TreeRSS`), seed-samples per second per worker
    core, the 1-minute load average before each, and the largest difference between the
    two runs' final position errors (they compute the same closed loops).
    """
    import numpy as np

    from ..config import load_scenario
    from ..studies import Backend, montecarlo

    seeds = 20 if quick else 1000
    duration = 2.0 if quick else 100.0
    sf = load_scenario("usv_pbhsmc")
    samples = seeds * (int(round(duration / sf.scenario.run.dt)) + 1)
    tag = f"usv_mc_{seeds}seeds_{duration:g}s"
    out: dict[str, Any] = {"montecarlo_niceness": os.nice(0)}

    out[f"{tag}_legacy_loadavg_1min"] = round(os.getloadavg()[0], 2)
    t0 = time.perf_counter()
    with TreeRSS() as rss:
        legacy = legacy_monte_carlo(sf.scenario, list(range(seeds)), duration)
    t_legacy = time.perf_counter() - t0
    out[f"{tag}_legacy_pool{MC_WORKERS}_s"] = round(t_legacy, 1)
    out[f"{tag}_legacy_peak_rss_all_MB"] = _round(rss.peak_mb)
    out[f"{tag}_legacy_seed_samples_per_s_per_core"] = round(samples / t_legacy / MC_WORKERS)

    missing = dask_missing()
    if missing is not None:  # a plain pip install: the study engine's extra is absent
        out[f"{tag}_dask_skipped"] = missing
        return out
    out[f"{tag}_dask_loadavg_1min"] = round(os.getloadavg()[0], 2)
    t0 = time.perf_counter()
    with TreeRSS() as rss, Backend(workers=MC_WORKERS) as backend:
        study = montecarlo(sf, range(seeds), duration=duration, backend=backend, progress=progress)
    t_dask = time.perf_counter() - t0
    out[f"{tag}_dask{MC_WORKERS}_s"] = round(t_dask, 1)
    out[f"{tag}_dask_tasks"] = int(study.meta["tasks"])
    out[f"{tag}_dask_compute_s"] = round(float(study.meta["elapsed_s"]), 1)
    out[f"{tag}_dask_peak_rss_all_MB"] = _round(rss.peak_mb)
    out[f"{tag}_dask_seed_samples_per_s_per_core"] = round(samples / t_dask / MC_WORKERS)
    diff = np.abs(study.columns["position_error_final"] - legacy["position_error_final"])
    out[f"{tag}_max_abs_diff_position_error_m"] = float(np.max(diff))
    pe = study.summary()["position_error_final"]
    out["usv_mc_position_error_final_p50_m"] = _round(pe["p50"], 4)
    out["usv_mc_position_error_final_worst_m"] = _round(pe["worst"], 4)
    return out


LARGE_TASK_RUNS = 6500
"""FJM runs in the large-task benchmark: a batch state of 6,500 × 4 × 8 B = 208 KB, above
the 128 KiB where glibc maps an allocation of its own once Dask's ``MALLOC_TRIM_THRESHOLD_``
has frozen its mmap threshold (:data:`ums_control.studies.engine.WORKER_ENVIRON`)."""
LARGE_TASK_DURATION = 8.0
"""Simulated time of each of its runs [s] (``--quick``: 200 runs × 0.2 s)."""


def _task_tag(duration: float, runs: int = LARGE_TASK_RUNS) -> str:
    """Key prefix of the large-task figures."""
    return f"fjm_task_{runs}runs_{duration:g}s"


def _timed_task(task: Any) -> float:
    """Seconds :func:`~ums_control.core.montecarlo.run_task` takes, where it is called."""
    from ..core.montecarlo import run_task

    t0 = time.perf_counter()
    run_task(task)
    return time.perf_counter() - t0


def large_task_benchmark(quick: bool = False) -> dict[str, Any]:
    """One task of :data:`LARGE_TASK_RUNS` FJM runs (:data:`LARGE_TASK_DURATION`), timed where it
    runs: in this process, in a 1-worker LocalCluster with Dask's own worker environment
    (the study engine before :data:`~ums_control.studies.engine.WORKER_ENVIRON`), and in one
    as the study engine starts it. A large ``--chunk`` (``ums-control region --chunk``) runs
    such tasks."""
    import dask
    import distributed  # noqa: F401  (its config defaults, before dask.config.set)

    from ..config import load_scenario
    from ..core.montecarlo import BatchTask, RunSpec
    from ..studies import Backend
    from ..studies.engine import PRE_SPAWN_KEY

    duration = 0.2 if quick else LARGE_TASK_DURATION
    n_runs = 200 if quick else LARGE_TASK_RUNS
    sf = load_scenario("fjm_pbsmo_pbhsmc")
    runs = tuple(RunSpec() for _ in range(n_runs))
    task = BatchTask(0, sf.scenario, runs, duration, "none")
    tag = _task_tag(duration, n_runs)
    out: dict[str, Any] = {f"{tag}_in_process_s": round(_timed_task(task), 1)}
    dask_own = {f"{PRE_SPAWN_KEY}.MALLOC_MMAP_THRESHOLD_": None}  # None: not set
    for label, cfg in (("dask_environ", dask_own), ("worker", {})):
        with dask.config.set(cfg), Backend(workers=1) as backend:
            seconds = backend.map(_timed_task, [task]).results[0]
        out[f"{tag}_{label}_s"] = _round(seconds)
    return out


def dask_missing() -> str | None:
    """Why the Dask half of the Monte Carlo benchmark cannot run, or None if it can."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return "skipped: dask.distributed is not installed (pip install 'ums_control[studies]')"
    return None


def _round(v: Any, digits: int = 1) -> Any:
    return None if v is None else round(float(v), digits)


BENCHMARKS = DOCS / "benchmarks.md"
LOAD = DOCS / "load.md"

BEGIN = (
    "<!-- BEGIN benchmark (generated by `ums-control benchmark --readme docs/benchmarks.md`) -->"
)
END = "<!-- END benchmark -->"

# (section, key, what, unit, target) of the benchmark table; missing keys are left out.
README_ROWS: tuple[tuple[str, str, str, str, str], ...] = (
    ("offline", "fjm_30s_1kHz_fjm_pbsmo_pbhsmc_s", "30 s FJM run at 1 kHz, one core, best of 5",
     "s", "well under 1 s"),
    ("offline", "fjm_30s_1kHz_fjm_pbsmo_pbhsmc_us_per_sample", "  per sample", "µs", ""),
    ("offline", "simulate_process_fjm_30s_fjm_pbsmo_pbhsmc_s",
     "`ums-control simulate` of that run, the whole process (start-up, imports)", "s", ""),
    ("offline", "reference_numpy_loop_fjm_30s_fjm_pbsmo_pbhsmc_s",
     "  the same closed loop as a plain-numpy loop (bench/reference.py)", "s", ""),
    ("offline", "reference_over_simulate_process_fjm_30s_fjm_pbsmo_pbhsmc",
     "  plain-numpy loop / simulate process, one benchmark run", "×", "≥ 5"),
    ("offline", "class1_bench_fjm_single_30s_s",
     "30 s FJM run, nominal disturbance, `model: fjm` (fjm_pbsmo_pbhsmc.yaml), best of 3", "s",
     ""),
    ("offline", "class1_bench_class1_single_30s_s",
     "  the same run from its expressions, `model: class1` (fjm_class1.yaml)", "s", ""),
    ("offline", "class1_bench_fjm_single_us_per_sample", "  per sample, `model: fjm`", "µs", ""),
    ("offline", "class1_bench_class1_single_us_per_sample", "  per sample, `model: class1`", "µs",
     ""),
    ("offline", f"class1_bench_fjm_batch_{BATCH_RUNS}x{BATCH_DURATION:g}s_s",
     f"one batch of {BATCH_RUNS:,} FJM runs × {BATCH_DURATION:g} s, plant.K=±20 % per run, "
     "`model: fjm`", "s", ""),
    ("offline", f"class1_bench_class1_batch_{BATCH_RUNS}x{BATCH_DURATION:g}s_s",
     "  the same batch, `model: class1` (the expressions on arrays)", "s", ""),
    ("offline", "class1_bench_fjm_batch_us_per_run_sample", "  per run-sample, `model: fjm`",
     "µs", ""),
    ("offline", "class1_bench_class1_batch_us_per_run_sample",
     "  per run-sample, `model: class1`", "µs", "≤ model: fjm"),
    ("offline", "class1_bench_batch_iae_max_rel_diff",
     "  largest relative difference of a run's IAE, class1 vs fjm", "", "≤ 1e-9"),
    ("offline", "bag_write_30s_fjm_best_s",
     "writing a 30 s FJM bag (180,947 messages) with BagWriter, best of 5", "s", ""),
    ("offline", "bag_write_30s_fjm_us_per_message", "  per message", "µs", ""),
    ("ros", "ring_floor_events_round_trips_per_s",
     "bare 3-process rclpy ring, EventsExecutor (transport floor)", "round trips/s", ""),
    ("ros", "ring_floor_single_round_trips_per_s", "  same, SingleThreadedExecutor",
     "round trips/s", ""),
    ("ros", "startup_sample0_median_s",
     "start-up: `ums-control run` to the plant's sample 0, median of 5", "s", "< 2"),
    ("ros", "startup_nodes_configured_median_s", "  every node configured (imports, set-up)",
     "s", ""),
    ("ros", "startup_recorder_ready_median_s", "  recorder matched every publisher", "s", ""),
    ("ros", "lockstep_pipeline_samples_per_s_recorder_count_over_wall",
     "lock-step pipeline, 3 node processes + recorder", "samples/s", ""),
    ("ros", "lockstep_pipeline_over_ring_floor_events", "  pipeline / floor", "", "≥ 0.8"),
    ("ros", "realtime_plant_samples_per_s_diag_samples_over_stamps",
     "real time at 1 kHz for 60 s: achieved plant rate", "Hz", "1000"),
    ("ros", "realtime_diag_plant_deadline_misses", "  plant deadline misses", "",
     "< 0.1 % of 60,001"),
    ("ros", "realtime_meas_to_cmd_latency_p50_us", "  measurement-to-command latency p50", "µs",
     ""),
    ("ros", "realtime_meas_to_cmd_latency_p99_us", "  latency p99", "µs", "< 1000"),
    ("ros", "realtime_meas_to_cmd_latency_max_us", "  latency max", "µs", ""),
    ("ros", "realtime_bag_samples", "  samples in the bag (of 60,001)", "", "60001"),
    ("ros", "realtime_diag_plant_late_commands", "  ticks without a fresh command", "", ""),
    ("ros", "realtime_cpu_percent_plant", "  CPU plant", "%", ""),
    ("ros", "realtime_cpu_percent_observer", "  CPU observer", "%", ""),
    ("ros", "realtime_cpu_percent_controller", "  CPU controller", "%", ""),
    ("ros", "realtime_cpu_percent_recorder", "  CPU recorder", "%", ""),
    ("ros", "realtime_peak_rss_MiB_plant", "  peak RSS plant", "MiB", ""),
    ("ros", "realtime_peak_rss_MiB_recorder", "  peak RSS recorder", "MiB", ""),
    ("ros", "realtime_fifo_plant_samples_per_s_diag_samples_over_stamps",
     "same with SCHED_FIFO 50 (`--realtime-priority 50`): achieved plant rate", "Hz", "1000"),
    ("ros", "realtime_fifo_diag_plant_deadline_misses", "  plant deadline misses", "",
     "< 0.1 % of 60,001"),
    ("ros", "realtime_fifo_diag_plant_late_commands", "  ticks without a fresh command", "", ""),
    ("ros", "realtime_fifo_meas_to_cmd_latency_p50_us", "  latency p50", "µs", ""),
    ("ros", "realtime_fifo_meas_to_cmd_latency_p99_us", "  latency p99", "µs", "< 1000"),
    ("ros", "realtime_fifo_meas_to_cmd_latency_max_us", "  latency max", "µs", ""),
    ("ros", "realtime_fifo_bag_samples", "  samples in the bag (of 60,001)", "", "60001"),
    ("ros", "composed_samples_per_s_plant_start_to_done",
     "composed mode (3 nodes, one process, lock-step)", "samples/s", ""),
    ("ros", "composed_sim_s_per_wall_s", "  speed relative to real time", "×", "≥ 5"),
    ("ros", "compose_run_samples_per_s_recorder_count_over_wall",
     "`ums-control run --compose` (loop in one process + recorder, lock-step)", "samples/s", ""),
    ("ros", "compose_run_over_pipeline", "  / the 3 node processes + recorder, same benchmark",
     "×", ""),
    ("ros", "compose_run_sim_s_per_wall_s", "  speed relative to real time", "×", "≥ 5"),
    ("ros", "pipeline_wall_us",
     "per lock-step sample, 3 node processes (profiled run): wall", "µs", ""),
    ("ros", "pipeline_transport_wall_us", "  of it in no callback (the three hops)", "µs", ""),
    ("ros", "pipeline_cpu_total_us", "  CPU of all four processes", "µs", ""),
    ("ros", "composed_wall_us", "same, `run --compose`: wall", "µs", ""),
    ("ros", "composed_transport_wall_us", "  of it in no callback (the three hops)", "µs", ""),
    ("ros", "composed_cpu_total_us", "  CPU of both processes", "µs", ""),
    ("ros", "ros_loadavg_1min_at_start", "1-minute load average at the start of the ROS part",
     "", ""),
)  # fmt: skip


MC_BEGIN = (
    "<!-- BEGIN benchmark montecarlo (generated by `ums-control benchmark --montecarlo --readme"
    " docs/benchmarks.md`) -->"
)
MC_END = "<!-- END benchmark montecarlo -->"

_MC = "usv_mc_1000seeds_100s"
_TASK = _task_tag(LARGE_TASK_DURATION)
MC_ROWS: tuple[tuple[str, str, str, str, str], ...] = (
    ("offline", f"{_MC}_legacy_pool2_s",
     "1,000-seed 100 s USV Monte Carlo, before: process pool, recorded batches of 250", "s", ""),
    ("offline", f"{_MC}_legacy_peak_rss_all_MB", "  peak RSS, all processes", "MB", ""),
    ("offline", f"{_MC}_legacy_seed_samples_per_s_per_core", "  seed-samples per second per core",
     "1/s", ""),
    ("offline", f"{_MC}_legacy_loadavg_1min", "  1-minute load average before it", "", ""),
    ("offline", f"{_MC}_dask2_s",
     "same, now: `ums-control montecarlo` on a 2-worker Dask LocalCluster, streamed metrics, "
     "the vessel step compiled by numba (cluster start-up included)", "s", "< 40 s"),
    ("offline", f"{_MC}_dask_compute_s", "  of which the tasks", "s", ""),
    ("offline", f"{_MC}_dask_peak_rss_all_MB", "  peak RSS, all processes (client, scheduler, "
     "nannies, workers)", "MB", "< 1000"),
    ("offline", f"{_MC}_dask_seed_samples_per_s_per_core", "  seed-samples per second per core",
     "1/s", ""),
    ("offline", f"{_MC}_dask_loadavg_1min", "  1-minute load average before it", "", ""),
    ("offline", f"{_MC}_max_abs_diff_position_error_m",
     "  largest difference of a final position error, before vs now", "m", "0"),
    ("offline", f"{_TASK}_in_process_s",
     f"one task of {LARGE_TASK_RUNS:,} FJM runs × {LARGE_TASK_DURATION:g} s (a large `--chunk`), "
     "in this process", "s", ""),
    ("offline", f"{_TASK}_dask_environ_s",
     "  in a Dask worker with Dask's own environment (MALLOC_TRIM_THRESHOLD_ only)", "s", ""),
    ("offline", f"{_TASK}_worker_s",
     "  in a Dask worker as the study engine starts it (`engine.WORKER_ENVIRON`)", "s", ""),
)  # fmt: skip


def montecarlo_table(results: dict[str, Any]) -> str:
    """The Monte Carlo section of ``docs/benchmarks.md`` from the figures of :func:`run`."""
    m = results["machine"]
    nice = results.get("offline", {}).get("montecarlo_niceness")
    under = f" at niceness {nice}" if nice is not None else ""
    lines = [
        MC_BEGIN,
        "",
        f"Machine: {m['cores']} cores of an {m['cpu']}, Python {m['python']}, numpy "
        f"{m['numpy']}; measured {results.get('date', '')}{under}, both runs in the same "
        "benchmark, one after the other (the 1-minute load averages say how busy the "
        "machine was).",
        "",
        *_rows(results, MC_ROWS),
        "",
        MC_END,
    ]
    return "\n".join(lines)


LOAD_BEGIN = (
    "<!-- BEGIN load benchmark (generated by `ums-control benchmark --load --readme docs/load.md`)"
    " -->"
)
LOAD_END = "<!-- END load benchmark -->"


_TITLES: set[str] = set()
"""Keys of the first row of each real-time block: shown (as —) when the block has
figures but the plant's rate itself was not measured, so the block keeps its label."""


def _rt_rows(prefix: str, title: str, rate: str) -> list[tuple[str, str, str, str, str]]:
    _TITLES.add(f"{prefix}plant_samples_per_s_diag_samples_over_stamps")
    return [
        ("load", f"{prefix}plant_samples_per_s_diag_samples_over_stamps", title, "Hz", rate),
        ("load", f"{prefix}bag_samples_expected", "  samples due, N + 1", "", ""),

        ("load", f"{prefix}bag_samples", "  samples in the bag", "", ""),
        ("load", f"{prefix}samples_lost", "  of them not in the bag", "", "0"),
        ("load", f"{prefix}diag_plant_deadline_misses", "  plant deadline misses (tick > 1.5 dt)",
         "", "< 0.1 %"),
        ("load", f"{prefix}diag_plant_late_commands", "  ticks without a fresh command", "", ""),
        ("load", f"{prefix}meas_to_cmd_latency_p50_us", "  measurement-to-command latency p50",
         "µs", ""),
        ("load", f"{prefix}meas_to_cmd_latency_p99_us", "  latency p99", "µs", "< 1000"),
        ("load", f"{prefix}meas_to_cmd_latency_max_us", "  latency max", "µs", ""),
    ]  # fmt: skip


LOAD_ROWS: tuple[tuple[str, str, str, str, str], ...] = (
    *_rt_rows("rt2kHz_", "2 kHz for 60 s, FIFO: achieved plant rate", "2000"),
    ("load", "rt2kHz_cpu_percent_plant", "  CPU plant", "%", ""),
    ("load", "rt2kHz_run_failure", "  run result", "", ""),
    *_rt_rows("rt2kHz_default_", "2 kHz for 60 s, default scheduler: plant rate", "2000"),
    ("load", "rt2kHz_default_cpu_percent_plant", "  CPU plant", "%", ""),
    ("load", "rt2kHz_default_run_failure", "  run result", "", ""),
    *_rt_rows("two_robot1_", "two systems at 1 kHz for 60 s, FIFO, robot1: plant rate", "1000"),
    ("load", "two_robot1_run_failure", "  run result", "", ""),
    *_rt_rows("two_robot2_", "  robot2: plant rate", "1000"),
    ("load", "two_robot2_run_failure", "  run result", "", ""),
    *_rt_rows("two_default_robot1_", "two systems, default scheduler, robot1: plant rate",
              "1000"),
    ("load", "two_default_robot1_run_failure", "  run result", "", ""),
    *_rt_rows("two_default_robot2_", "  robot2: plant rate", "1000"),
    ("load", "two_default_robot2_run_failure", "  run result", "", ""),
    *_rt_rows("soak_", "soak at 1 kHz, FIFO: achieved plant rate", "1000"),
    ("load", "soak_duration_s", "  soak duration", "s", "600"),
    *[
        row
        for node in ("plant", "observer", "controller", "recorder")
        for row in (
            ("load", f"soak_rss_MiB_{node}_after_1min", f"  RSS {node} after 1 min", "MiB", ""),
            ("load", f"soak_rss_MiB_{node}_at_end", "    at the end", "MiB", ""),
            ("load", f"soak_rss_slope_MiB_per_min_{node}", "    slope after 1 min", "MiB/min",
             "≈ 0"),
        )
    ],
    ("load", "soak_latency_window_p99_first_us", "  latency p99, first 30 s window after 1 min",
     "µs", ""),
    ("load", "soak_latency_window_p99_last_us", "  latency p99, last 30 s window", "µs", ""),
    ("load", "soak_latency_p99_slope_us_per_min", "  latency p99 slope after 1 min", "µs/min",
     "≈ 0"),
    ("load", "soak_latency_p50_slope_us_per_min", "  latency p50 slope after 1 min", "µs/min",
     "≈ 0"),
    *[
        ("load", f"stall_{t}s_{tr}_messages_lost",
         f"recorder stopped {t} s in a 10 s lock-step run, recorder over {name}: messages lost",
         "", "0")
        for t in ("0.8", "2")
        for tr, name in (("udp", "UDP (default)"), ("shm", "shared memory"))
    ],
)  # fmt: skip


def _block_measured(results: dict[str, Any], rows: Any, start: int) -> bool:
    """Whether a row after ``rows[start]``, up to the next block title, has a figure."""
    for section, key, *_ in rows[start + 1 :]:
        if key in _TITLES:
            return False
        if results.get(section, {}).get(key) is not None:
            return True
    return False


def _rows(results: dict[str, Any], rows: Any) -> list[str]:
    lines = ["| figure | measured | unit | target |", "|---|---|---|---|"]
    for i, (section, key, what, unit, target) in enumerate(rows):
        value = results.get(section, {}).get(key)
        if value is None and key in _TITLES and _block_measured(results, rows, i):
            value = "—"  # the block's label stays: its rows are not the previous block's
        if value is None:
            continue
        if isinstance(value, str):
            shown = value
        elif isinstance(value, float) and abs(value) < 10:
            shown = f"{value:,.3g}"
        else:
            shown = f"{value:,}"
        lines.append(f"| {what} | {shown} | {unit} | {target} |")
    return lines


def load_table(results: dict[str, Any], doc: str | Path | None = None) -> str:
    """The section of ``docs/load.md`` from the figures of :func:`run_load`.

    ``doc`` is the file the section goes into: the soak figure's link is made relative
    to its folder (the JSON keeps the path it was written to).
    """
    m = results["machine"]
    lines = [
        LOAD_BEGIN,
        "",
        f"Machine: {m['cores']} cores of an {m['cpu']}, Python {m['python']}, "
        f'{m["platform"]}; measured {results.get("date", "")}. "FIFO": plant, observer, '
        'controller and probe at SCHED_FIFO 50 (`--realtime-priority 50`); "default": all on '
        "the default scheduler. The recorder always runs on the default scheduler.",
        "",
        *_rows(results, LOAD_ROWS),
    ]
    fig = results.get("load", {}).get("soak_figure")
    if fig:
        link = Path(os.path.relpath(fig, Path(doc).parent)).as_posix() if doc else fig
        lines += ["", f"![soak at 1 kHz]({link})"]
    lines += ["", LOAD_END]
    return "\n".join(lines)


def readme_table(results: dict[str, Any]) -> str:
    """The benchmark section of ``docs/benchmarks.md`` from the figures of :func:`run`."""
    m = results["machine"]
    lines = [
        BEGIN,
        "",
        f"Machine: {m['cores']} cores of an {m['cpu']}, Python {m['python']}, numpy "
        f"{m['numpy']}, {m['platform']}.",
        "",
        *_rows(results, README_ROWS),
    ]
    lines += ["", END]
    return "\n".join(lines)


def render_readme(json_file: str, doc: str | None = None) -> int:
    """Rewrite the generated sections from an earlier ``--json`` file.

    The load figures go into ``doc`` or ``docs/load.md``, the others into ``doc`` or
    ``docs/benchmarks.md``.
    """
    results = json.loads(Path(json_file).read_text(encoding="utf-8"))
    written = []
    if "load" in results:
        target = Path(doc) if doc else LOAD
        update_section(target, load_table(results, target), LOAD_BEGIN, LOAD_END)
        written.append(target)
    target = Path(doc) if doc else BENCHMARKS
    main_keys = {key for _, key, *_ in README_ROWS}
    if "ros" in results or main_keys & set(results.get("offline", {})):
        update_section(target, readme_table(results), BEGIN, END)
        written.append(target)
    if any(k.endswith("_dask2_s") for k in results.get("offline", {})):
        update_section(target, montecarlo_table(results), MC_BEGIN, MC_END)
        written.append(target)
    for path in dict.fromkeys(written):
        print(f"updated {path} from {json_file}")
    return 0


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
