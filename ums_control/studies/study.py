"""Monte Carlo and parameter sweeps: runs → chunks → tasks → one table of metrics.

A study is a list of runs (:class:`~ums_control.core.montecarlo.RunSpec`: a seed and the
drawn parameters), cut into chunks that each worker runs as one batch
(:func:`~ums_control.core.montecarlo.run_task`), and put back together in run order:

* :func:`montecarlo`: one run per seed; every ``--vary`` key drawn per run;
* :func:`sweep`: one point per row of a design (grid, random, Latin hypercube), each
  run with every one of ``seeds``.

Only the metrics come back from the workers (a few hundred bytes per run);
``keep_runs`` re-runs the K worst runs with their time series recorded (same numbers:
a run does not depend on its batch) and returns them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from ..config import ScenarioFile
from ..core.montecarlo import BatchOutcome, BatchTask, RunSpec, run_task
from ..core.sim_result import SimResult
from ..core.simulate import CLASS1_OFFLINE_ONLY
from ..systems import system_for
from .engine import Backend
from .metric_names import metric_axes
from .vary import Variation, design, run_spec

MAX_CHUNK = 500
"""Most runs per task: a batch step costs ~0.3 ms of numpy overhead plus ~0.1 µs per run
(USV), so tasks of a few hundred runs amortise it; more only adds memory."""

MIN_CHUNK = 16


def main_metric(model: str) -> str:
    """The metric that ranks runs of ``model`` (worst first) unless told otherwise."""
    return system_for(model).main_metric


def _require_studies(sf: ScenarioFile) -> None:
    """Refuse, in one line, a system the batch engine does not run yet (``model: class1``)."""
    if not system_for(sf.model).runs_in_studies:
        raise ValueError(f"{sf.path}: {CLASS1_OFFLINE_ONLY}")


def metric_keys(model: str) -> tuple[str, ...]:
    """The scalar metrics a study reports for ``model``."""
    return system_for(model).stream_keys


SETTLING_KEYS = frozenset({"settling_time", "heading_settling_time", "along_track_settling_time"})
SIGNED_KEYS = frozenset({"tau_u_initial", "tau_r_initial"})
"""Metrics whose worst is the largest magnitude (the others: the largest value)."""


@dataclass
class StudyResult:
    """A finished (or interrupted) study.

    Attributes
    ----------
    kind : {"montecarlo", "sweep"}
    model : {"fjm", "usv"}
    scenario : str
    variations : list of Variation
    columns : dict of str to ndarray
        ``run``, ``seed`` (and ``point`` for a sweep), one column per varied key, one per
        metric; rows of unfinished runs are NaN.
    finished : ndarray of bool
        Per run.
    interrupted : bool
    meta : dict
        Settings (duration, disturbance, design, backend, chunk, elapsed time, …).
    kept : list of (int, SimResult)
        Recorded runs (``keep_runs``), worst first.
    """

    kind: str
    model: str
    scenario: str
    variations: list[Variation]
    columns: dict[str, npt.NDArray[Any]]
    finished: npt.NDArray[np.bool_]
    interrupted: bool
    meta: dict[str, Any] = field(default_factory=dict)
    kept: list[tuple[int, SimResult]] = field(default_factory=list)

    @property
    def metric_keys(self) -> tuple[str, ...]:
        """The metrics of the table."""
        return metric_keys(self.model)

    def summary(self) -> dict[str, dict[str, float | int | None]]:
        """Per metric over the finished runs: mean, p5, p50, p95, worst, counts."""
        return {k: summarize(self.columns[k][self.finished], k) for k in self.metric_keys}


def _f(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def worst_value(values: npt.NDArray[np.float64], key: str) -> float | None:
    """The worst finite value of a metric (largest; largest magnitude for signed ones)."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return None
    if key in SIGNED_KEYS:
        return float(finite[np.argmax(np.abs(finite))])
    return float(finite.max())


def summarize(values: npt.NDArray[np.float64], key: str) -> dict[str, float | int | None]:
    """mean, p5, p50, p95, worst over the finite values; ``count``, ``not_finite``.

    For settling times a NaN means "not settled" (``not_settled``); for the other metrics
    a run that diverged.
    """
    v = np.asarray(values, dtype=float)
    finite = v[np.isfinite(v)]
    out: dict[str, float | int | None] = {
        "count": int(v.size),
        "not_finite": int(v.size - finite.size),
    }
    if finite.size:
        p5, p50, p95 = np.percentile(finite, [5.0, 50.0, 95.0])
        out.update(mean=_f(float(finite.mean())), p5=_f(p5), p50=_f(p50), p95=_f(p95))
    else:
        out.update(mean=None, p5=None, p50=None, p95=None)
    out["worst"] = worst_value(v, key)
    if key in SETTLING_KEYS:
        out["not_settled"] = int(np.isnan(v).sum())
    return out


def rank_worst(values: npt.NDArray[np.float64], key: str) -> npt.NDArray[np.int64]:
    """Run indices ordered worst first (NaN — not settled, diverged — before any number)."""
    v = np.abs(values) if key in SIGNED_KEYS else np.asarray(values, dtype=float)
    score = np.where(np.isfinite(v), v, np.inf)
    out: npt.NDArray[np.int64] = np.argsort(-score, kind="stable")
    return out


def default_chunk(n_runs: int, n_workers: int, largest: int = MAX_CHUNK) -> int:
    """Runs per task: the runs spread over the workers, within [MIN_CHUNK, ``largest``]."""
    return max(1, min(largest, max(MIN_CHUNK, math.ceil(n_runs / max(1, n_workers)))))


def _run(
    sf: ScenarioFile,
    kind: str,
    variations: list[Variation],
    specs: list[RunSpec],
    extra: dict[str, npt.NDArray[Any]],
    values: npt.NDArray[np.float64],
    *,
    duration: float | None,
    disturbance: str | None,
    backend: Backend,
    chunk: int | None,
    progress: bool,
    keep_runs: int,
    worst_by: str | None,
    meta: dict[str, Any],
) -> StudyResult:
    n = len(specs)
    if n < 1:
        raise ValueError("a study needs at least one run")
    size = chunk or default_chunk(n, backend.n_workers)
    tasks = [
        BatchTask(i, sf.scenario, tuple(specs[s : s + size]), duration, disturbance)
        for i, s in enumerate(range(0, n, size))
    ]
    t0 = time.perf_counter()
    res = backend.map(run_task, tasks, progress=progress, desc=f"{kind} {sf.name}")
    elapsed = time.perf_counter() - t0
    keys = metric_keys(sf.model)
    cols: dict[str, npt.NDArray[Any]] = {"run": np.arange(n), **extra}
    for j, v in enumerate(variations):
        cols[v.key] = values[:, j]
    finished = np.zeros(n, dtype=bool)
    for k in keys:
        cols[k] = np.full(n, np.nan)
    for task, r in zip(tasks, res.results):
        if r is None:
            continue
        lo = task.index * size
        hi = lo + len(task.runs)
        outcome: BatchOutcome = r[1]
        finished[lo:hi] = True
        for k in keys:
            cols[k][lo:hi] = outcome.metrics[k]
    eff_duration = float(sf.scenario.run.duration if duration is None else duration)
    samples = finished.sum() * (int(round(eff_duration / sf.scenario.run.dt)) + 1)
    result = StudyResult(
        kind=kind,
        model=sf.model,
        scenario=sf.name,
        variations=list(variations),
        columns=cols,
        finished=finished,
        interrupted=res.interrupted,
        meta={
            **meta,
            "scenario_file": str(sf.path),
            "metric_axes": {
                k: list(v) for k, v in metric_axes(sf.model, sf.scenario).items() if k in keys
            },  # fmt: skip
            "duration": eff_duration,
            "dt": float(sf.scenario.run.dt),
            "disturbance": disturbance or sf.scenario.run.disturbance,
            "runs": n,
            "runs_finished": int(finished.sum()),
            "chunk": size,
            "tasks": len(tasks),
            "backend": backend.describe(),
            "elapsed_s": round(elapsed, 3),
            "seed_samples_per_s": round(float(samples) / elapsed, 1) if elapsed > 0 else None,
            "vary": {v.key: v.spec for v in variations},
        },
    )
    if keep_runs > 0 and not res.interrupted:
        result.kept = _keep(sf, specs, result, keep_runs, worst_by, duration, disturbance)
    return result


def _keep(
    sf: ScenarioFile,
    specs: list[RunSpec],
    result: StudyResult,
    k: int,
    worst_by: str | None,
    duration: float | None,
    disturbance: str | None,
) -> list[tuple[int, SimResult]]:
    key = worst_by or main_metric(sf.model)
    if key not in result.columns:
        raise ValueError(
            f"--worst-by {key}: not a metric of {sf.model} ({', '.join(result.metric_keys)})"
        )
    order = [int(i) for i in rank_worst(result.columns[key], key) if result.finished[i]][:k]
    task = BatchTask(0, sf.scenario, tuple(specs[i] for i in order), duration, disturbance, True)
    _, outcome = run_task(task)
    for j, i in enumerate(order):  # same run, same numbers (a run does not depend on its batch)
        for m in result.metric_keys:
            a, b = outcome.metrics[m][j], result.columns[m][i]
            if not (a == b or (np.isnan(a) and np.isnan(b))):
                raise RuntimeError(f"re-run of run {i} differs in {m}: {a!r} != {b!r}")
    return list(zip(order, outcome.runs))


def montecarlo(
    sf: ScenarioFile,
    seeds: Sequence[int],
    *,
    variations: Sequence[Variation] = (),
    design_seed: int = 0,
    duration: float | None = None,
    disturbance: str | None = None,
    backend: Backend,
    chunk: int | None = None,
    progress: bool = False,
    keep_runs: int = 0,
    worst_by: str | None = None,
) -> StudyResult:
    """One run per seed; each varied key drawn per run (module doc).

    Parameters
    ----------
    sf : ScenarioFile
        The nominal scenario.
    seeds : sequence of int
        Disturbance seeds, one run each.
    variations : sequence of Variation
        ``--vary`` keys; drawn uniformly per run from ``default_rng(design_seed)``.
    duration, disturbance : optional
        Override the scenario's.
    backend : Backend
        Where the tasks run (opened).
    chunk : int, optional
        Runs per task (default :func:`default_chunk`); results do not depend on it.
    keep_runs : int
        Record and return the time series of this many worst runs.
    worst_by : str, optional
        Metric that ranks them (default :func:`main_metric`).
    """
    _require_studies(sf)
    seeds = [int(s) for s in seeds]
    var = list(variations)
    values = (
        design(var, "random", n=len(seeds), seed=design_seed) if var else np.zeros((len(seeds), 0))
    )
    specs = [run_spec(sf, var, row, s) for s, row in zip(seeds, values)]
    extra = {"seed": np.asarray(seeds, dtype=np.int64)}
    return _run(
        sf, "montecarlo", var, specs, extra, values,
        duration=duration, disturbance=disturbance, backend=backend, chunk=chunk,
        progress=progress, keep_runs=keep_runs, worst_by=worst_by,
        meta={"design": "random" if var else "seeds", "design_seed": design_seed},
    )  # fmt: skip


def sweep(
    sf: ScenarioFile,
    variations: Sequence[Variation],
    *,
    kind: str = "grid",
    points: int = 5,
    samples: int = 0,
    seeds: Sequence[int] = (0,),
    design_seed: int = 0,
    duration: float | None = None,
    disturbance: str | None = None,
    backend: Backend,
    chunk: int | None = None,
    progress: bool = False,
    keep_runs: int = 0,
    worst_by: str | None = None,
) -> StudyResult:
    """One point per design row, each run with every seed of ``seeds`` (module doc).

    ``kind`` grid uses ``points`` levels per key (unless the SPEC gives them); random and
    lhs draw ``samples`` points.
    """
    _require_studies(sf)
    var = list(variations)
    if not var:
        raise ValueError("a sweep needs at least one --vary")
    pts = design(var, kind, n=samples, points=points, seed=design_seed)
    seeds = [int(s) for s in seeds]
    rows = np.repeat(pts, len(seeds), axis=0)
    point = np.repeat(np.arange(len(pts)), len(seeds))
    seed_col = np.tile(np.asarray(seeds, dtype=np.int64), len(pts))
    specs = [run_spec(sf, var, row, int(s)) for row, s in zip(rows, seed_col)]
    extra = {"point": point, "seed": seed_col}
    return _run(
        sf, "sweep", var, specs, extra, rows,
        duration=duration, disturbance=disturbance, backend=backend, chunk=chunk,
        progress=progress, keep_runs=keep_runs, worst_by=worst_by,
        meta={"design": kind, "design_seed": design_seed, "points": len(pts),
              "seeds_per_point": len(seeds)},
    )  # fmt: skip
