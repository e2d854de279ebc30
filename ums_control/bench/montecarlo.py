"""The Monte Carlo figures of ``ums-control benchmark`` (``--montecarlo`` runs only these).

The 1,000-seed 100 s USV Monte Carlo twice, the pre-Dask process pool
(:func:`legacy_monte_carlo`) and the Dask study engine, side by side
(:func:`montecarlo_figures`), with the peak RSS of the whole process tree
(:class:`TreeRSS`); and one large FJM batch task timed where it runs
(:func:`large_task_benchmark`).
"""

from __future__ import annotations

import os
import time
from typing import Any

from .parts import PartStatus, run_part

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
