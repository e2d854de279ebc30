"""Monte Carlo over disturbance seeds: many batched runs, metrics per seed.

Runs ``simulate_batch`` in chunks of seeds (so memory stays bounded: only the
signals the metrics need are recorded) and, optionally, in worker processes.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from .metrics import metrics_for
from .scenario import Scenario
from .simulate import simulate_batch

USV_METRIC_SIGNALS = ("x", "y", "psi", "z1e", "z2e", "z3e", "tau_u", "tau_r")


@dataclass(frozen=True)
class MonteCarloResult:
    """Per-seed metrics of a Monte Carlo run.

    Attributes
    ----------
    seeds : ndarray of int, shape (B,)
    metrics : dict of str to ndarray
        Each scalar metric as an array of shape (B,) (NaN = not settled).
    """

    seeds: npt.NDArray[np.int64]
    metrics: dict[str, npt.NDArray[np.float64]]

    def summary(self) -> dict[str, dict[str, float]]:
        """Mean, standard deviation, min and max of every metric over the seeds."""
        out = {}
        for k, v in self.metrics.items():
            finite = v[np.isfinite(v)]
            out[k] = {
                "mean": float(finite.mean()) if finite.size else float("nan"),
                "std": float(finite.std()) if finite.size else float("nan"),
                "min": float(finite.min()) if finite.size else float("nan"),
                "max": float(finite.max()) if finite.size else float("nan"),
                "not_finite": int(v.size - finite.size),
            }
        return out


def _chunk(args: tuple[Scenario, list[int], float | None, str]) -> dict[str, Any]:
    scenario, seeds, duration, disturbance = args
    record = USV_METRIC_SIGNALS if scenario.model == "usv" else None
    res = simulate_batch(
        scenario, seeds=seeds, duration=duration, disturbance=disturbance, record=record
    )
    m = metrics_for(res.model, res.signals, res.meta)
    return {k: np.asarray(v, dtype=float) for k, v in m.items() if k != "observer_rms"}


def monte_carlo(
    scenario: Scenario,
    seeds: Sequence[int],
    *,
    duration: float | None = None,
    disturbance: str = "uniform",
    chunk: int = 250,
    workers: int = 1,
    progress: bool = False,
) -> MonteCarloResult:
    """Run ``scenario`` once per seed and return the SPEC §4 metrics per seed.

    Parameters
    ----------
    chunk : int
        Seeds per batched simulation (memory ∝ chunk × samples × 8 signals × 8 B).
    workers : int
        Worker processes (0 = one per CPU).
    """
    seeds = [int(s) for s in seeds]
    parts = [seeds[i : i + chunk] for i in range(0, len(seeds), chunk)]
    jobs = [(scenario, p, duration, disturbance) for p in parts]
    nproc = workers if workers > 0 else (os.cpu_count() or 1)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(seeds), desc="monte carlo", unit="run")
    results: list[dict[str, Any]] = []
    if nproc == 1:
        for job in jobs:
            results.append(_chunk(job))
            if bar is not None:
                bar.update(len(job[1]))
    else:
        with ProcessPoolExecutor(max_workers=nproc) as pool:
            for job, r in zip(jobs, pool.map(_chunk, jobs)):
                results.append(r)
                if bar is not None:
                    bar.update(len(job[1]))
    if bar is not None:
        bar.close()
    keys = results[0].keys()
    metrics = {
        k: np.concatenate([np.atleast_1d(np.asarray(r[k], dtype=float)) for r in results])
        for k in keys
    }
    return MonteCarloResult(np.asarray(seeds, dtype=np.int64), metrics)
