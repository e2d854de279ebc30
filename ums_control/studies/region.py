"""The model-error region in the loop: every gain set it keeps, simulated on every condition.

:func:`ums_control.core.gain_model_region.model_error_region` keeps the linear-σ PBHSMC gain sets
whose *linearised* link error stays within the 2 % band under the m and K errors with a
first command within a budget, and ranks them by their slowest decay. Whether any of them
meets the tuner's targets from rest is a question for the loop itself: this module builds
each kept point as a controller (on the scenario's observer) and runs it on every condition
of :func:`ums_control.core.tuning.fjm_conditions` through the study engine (Dask or in
process), then grades the runs with the tuner's own target ratios
(:func:`ums_control.core.tuning_targets.fjm_ratios`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ..config import ScenarioFile
from ..core.controllers import FJMControllerGains
from ..core.gain_model_error import MODEL_ERROR
from ..core.gain_model_region import REGION_COLUMNS, model_error_region
from ..core.montecarlo import BatchTask, RunSpec, run_task
from ..core.scenario import FJMScenario
from ..core.tuning import condition_params, fjm_conditions
from ..core.tuning_targets import FJMTargets, fjm_ratios
from .engine import Backend
from .study import default_chunk

REGION_LAYER_RATE = 500.0
"""κ = α(k1 + k2)/φ of the simulated controllers [1/s]: ρ = κ·dt = 0.5 at 1 kHz (a
sampled layer that holds; the region's κ = inf would chatter)."""

REGION_DURATION = 8.0
"""Simulated time [s]: settling is measured up to T − 5 s (docs/design.md §4), 3 s here, which
decides the 1.5 s target."""

REGION_CHUNK = 4000
"""Largest default task [runs]: a batch's cost is mostly per step, so large batches pay, up
to a point. In a Dask worker with Dask's own environment an 8 s FJM batch of 4,000 runs took
9.9 s here and one of 5,000 took 37.3 s: glibc's frozen mmap threshold maps every array
above 128 KiB (4,000 × 4 × 8 B is just under it). The local cluster's workers no longer
have that (:data:`ums_control.studies.engine.WORKER_ENVIRON`), but workers of a cluster
of the user's (``--scheduler``) may still have it."""

LOST_LINK = 1.0
"""max |e3| over the metric window above which a run counts as having lost the link [rad]."""

__all__ = [
    "LOST_LINK",
    "REGION_DURATION",
    "REGION_LAYER_RATE",
    "region_controller",
    "region_in_loop",
    "render_region_in_loop",
]


def region_controller(
    base: FJMControllerGains, point: Sequence[float], layer_rate: float = REGION_LAYER_RATE
) -> FJMControllerGains:
    """A kept point (a row of :data:`REGION_COLUMNS`) as a PBHSMC controller.

    Linear σ with c = (a, b), λ = (1, 1), α = 1, β = β/α, k1 + k2 = k (k2 = 1 as the
    tuner's), φ = k/κ; the rest (reference, limits, watchdog) from ``base``.
    """
    row = dict(zip(REGION_COLUMNS, (float(v) for v in point)))
    k = row["k"]
    return dataclasses.replace(
        base,
        kind="pbhsmc",
        sigma="linear",
        c=(row["a"], row["b"]),
        lam=(1.0, 1.0),
        alpha=1.0,
        beta=row["beta_over_alpha"],
        k1=k - 1.0,
        k2=1.0,
        phi=k / layer_rate,
    )


def region_in_loop(
    sf: ScenarioFile,
    peak: float,
    *,
    rel: float = MODEL_ERROR,
    points: int = 160,
    duration: float = REGION_DURATION,
    layer_rate: float = REGION_LAYER_RATE,
    backend: Backend | None = None,
    chunk: int | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Simulate every gain set :func:`model_error_region` keeps on every tuner condition.

    Parameters
    ----------
    sf : ScenarioFile
        An FJM scenario: model, observer, initial conditions, dt.
    peak : float
        First-command budget of the region [N·m] (also the peak-|u| target).
    rel : float
        The region's relative m and K error and the conditions' (±rel on K, m, J).
    points : int
        The region's grid size per axis.
    duration : float
        T [s] of each run.
    layer_rate : float
        κ of the simulated controllers [1/s] (:func:`region_controller`).
    backend : Backend, optional
        Where the runs go (default in process).
    chunk : int, optional
        Runs per task (default: :func:`~ums_control.studies.study.default_chunk` with at
        most REGION_CHUNK; one condition per task).
    progress : bool
        Progress bar over the tasks.

    Returns
    -------
    dict
        ``kept`` (points simulated), ``conditions`` (per condition name: ``settled``,
        runs within the settling target; ``lost``, runs with max |e3| > LOST_LINK;
        ``meets``, runs meeting every target), ``meets_every_condition`` (points meeting
        every target in every condition), ``best`` (the point with the least worst-case
        target ratio: its gains, ``ratio``, ``binding`` condition and target) or None,
        ``duration``, ``layer_rate``, ``settling_target`` [s], ``peak``, ``rel``,
        ``points``, ``elapsed_s``, ``backend``, ``interrupted``.
    """
    scn = sf.scenario
    if not isinstance(scn, FJMScenario):
        raise ValueError("the model-error region is an FJM analysis; this is a vessel scenario")
    region = model_error_region(scn, peak, rel, points=points, return_points=True)
    rows: npt.NDArray[np.float64] = region["points"]
    n = int(rows.shape[0])
    targets = dataclasses.replace(FJMTargets(), peak_effort=float(peak))
    conditions = fjm_conditions(rel)
    own = backend or Backend(workers=0)
    result: dict[str, Any] = {
        "peak": float(peak),
        "rel": float(rel),
        "points": int(points),
        "kept": n,
        "duration": float(duration),
        "layer_rate": float(layer_rate),
        "settling_target": float(targets.settling),
        "conditions": {c.name: {"settled": 0, "lost": 0, "meets": 0} for c in conditions},
        "meets_every_condition": 0,
        "best": None,
        "elapsed_s": 0.0,
        "backend": own.describe(),
        "interrupted": False,
    }
    if n == 0:
        return result
    controllers = [region_controller(scn.controller, row, layer_rate) for row in rows]
    size = chunk or default_chunk(n, own.n_workers, largest=REGION_CHUNK)
    tasks: list[BatchTask] = []
    spans: list[tuple[int, int, int]] = []  # (condition, first point, end)
    for ci, cond in enumerate(conditions):
        plant = condition_params(scn.params, cond) if cond.plant else None
        specs = [RunSpec(plant=plant, controller=c) for c in controllers]
        for lo in range(0, n, size):
            hi = min(lo + size, n)
            tasks.append(
                BatchTask(len(tasks), scn, tuple(specs[lo:hi]), duration, cond.disturbance)
            )
            spans.append((ci, lo, hi))
    t0 = time.perf_counter()
    with own if backend is None else contextlib.nullcontext(own):
        res = own.map(run_task, tasks, progress=progress, desc=f"region {sf.name}")
    result["elapsed_s"] = round(time.perf_counter() - t0, 1)
    result["interrupted"] = bool(res.interrupted)
    worst = np.zeros(n)
    binding = np.full(n, "", dtype=object)
    done = np.ones(n, dtype=bool)
    keys = ("ratio", "settling", "e3_max")
    per = {c.name: {k: np.full(n, np.nan) for k in keys} for c in conditions}
    for (ci, lo, hi), r in zip(spans, res.results):
        if r is None:
            done[lo:hi] = False
            continue
        name, metrics = conditions[ci].name, r[1].metrics
        ratios = fjm_ratios(metrics, duration, scn.run.dt, targets)
        stacked = np.vstack(list(ratios.values()))
        top = stacked.max(axis=0)
        per[name]["ratio"][lo:hi] = top
        per[name]["settling"][lo:hi] = ratios["settling"]
        per[name]["e3_max"][lo:hi] = metrics["e3_max"]
        labels = np.array([f"{name}: {k}" for k in ratios], dtype=object)
        better = top > worst[lo:hi]
        worst[lo:hi] = np.where(better, top, worst[lo:hi])
        binding[lo:hi] = np.where(better, labels[stacked.argmax(axis=0)], binding[lo:hi])
    for name, cols in per.items():
        result["conditions"][name] = {
            "settled": int(np.sum(done & (cols["settling"] <= 1.0))),
            "lost": int(np.sum(done & ~(cols["e3_max"] <= LOST_LINK))),
            "meets": int(np.sum(done & (cols["ratio"] <= 1.0))),
        }
    result["meets_every_condition"] = int(np.sum(done & (worst <= 1.0)))
    if done.any():
        i = int(np.flatnonzero(done)[np.argmin(worst[done])])
        result["best"] = {
            **{c: float(v) for c, v in zip(REGION_COLUMNS, rows[i])},
            # the layer the loop ran with (the region's column is its S = 0 model, inf)
            "layer_rate": float(layer_rate),
            "ratio": float(worst[i]),
            "binding": str(binding[i]),
        }
    return result


def render_region_in_loop(out: dict[str, Any]) -> str:
    """A few lines for the terminal."""
    lines = [
        f"model-error region in the loop: {out['kept']} kept gain sets ({out['points']}^3 grid, "
        f"{out['peak']:g} N·m), each run {out['duration']:g} s on every condition with "
        f"kappa = {out['layer_rate']:g} 1/s ({out['backend']}, {out['elapsed_s']:g} s)"
    ]
    for name, c in out["conditions"].items():
        lines.append(
            f"  {name:22s} settled <= {out['settling_target']:g} s: {c['settled']:6d}   "
            f"lost the link: {c['lost']:6d}"
            f"   met every target: {c['meets']:6d}"
        )
    lines.append(f"  met every target in every condition: {out['meets_every_condition']}")
    best = out["best"]
    if best is not None:
        lines.append(
            f"  least worst-case ratio {best['ratio']:.3g} ({best['binding']}) at a = "
            f"{best['a']:.3g}, b = {best['b']:.3g}, beta/alpha = {best['beta_over_alpha']:.3g}, "
            f"k1 + k2 = {best['k']:.3g}"
        )
    if out["interrupted"]:
        lines.append("  interrupted: the counts cover the runs that finished")
    return "\n".join(lines) + "\n"
