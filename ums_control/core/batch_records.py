"""A batch's runs as single-run results: :class:`~ums_control.core.simulate.SimResult` per run.

When :func:`ums_control.core.montecarlo.run_batch` records (``record=True``), the rows it
kept per sample are split here into one result per run, with the signal names and the
``meta`` of :func:`ums_control.core.simulate.simulate` (:func:`_meta`).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from ._ops import Real
from .run_spec import RunSpec
from .scenario import FJMScenario, RunSettings, Scenario, USVScenario
from .sim_result import (
    FJM_ESTIMATE_NAMES,
    FJM_REFERENCE_NAMES,
    FJM_STATE_NAMES,
    USV_STATE_NAMES,
    SimResult,
    _json_default,
)

if TYPE_CHECKING:
    from .class1_sim import Class1Scenario

Array = npt.NDArray[np.float64]


def _column(values: Any, batch: int) -> Array:
    return np.broadcast_to(np.asarray(values, dtype=float), (batch,))


def _meta(
    scn: Scenario | Class1Scenario,
    run: RunSettings,
    spec: RunSpec,
    controller: Any,
    observer: Any = None,
) -> dict[str, Any]:
    meta: dict[str, Any] = {
        "scenario": scn.name,
        "dt": run.dt,
        "duration": run.duration,
        "disturbance": run.disturbance,
        "disturbance_scale": (
            run.disturbance_scale if spec.disturbance_scale is None else spec.disturbance_scale
        ),
        "seed": int(spec.seed),
        "scheme": "docs/design.md §3: controller on x̂_k, Euler observer, RK4 plant, ZOH",
        "controller": dataclasses.asdict(controller),
    }
    if hasattr(scn, "params"):  # a class-(1) scenario has its true_values instead
        meta["plant_params"] = dataclasses.asdict(spec.plant or scn.params)  # type: ignore[arg-type]
    if observer is not None:
        meta["observer"] = dataclasses.asdict(observer)
    out: dict[str, Any] = json.loads(json.dumps(meta, default=_json_default))
    return out


def _fjm_records(
    scn: FJMScenario,
    run: RunSettings,
    runs: list[RunSpec],
    rows: list[tuple[Array, tuple[Any, ...], Any, tuple[Real, ...]]],
    b: int,
) -> list[SimResult]:
    n = len(rows)
    t = np.arange(n) * run.dt
    cols: dict[str, Array] = {}
    for i, name in enumerate(FJM_STATE_NAMES):
        cols[name] = np.array([r[0][i] for r in rows])
    for i, name in enumerate(FJM_ESTIMATE_NAMES):
        cols[name] = np.array([_column(r[1][i], b) for r in rows])
    for i, name in enumerate(FJM_REFERENCE_NAMES):
        cols[name] = np.array([_column(r[2].ref[i], b) for r in rows])
    for i, name in enumerate(("d_m", "d_l")):
        cols[name] = np.array([_column(r[3][i], b) for r in rows])
    for name in ("u", "u_raw", "S", "s1", "s2"):
        cols[name] = np.array([_column(getattr(r[2], name), b) for r in rows])
    out = []
    for j, spec in enumerate(runs):
        sig = {"t": t, **{k: v[:, j].copy() for k, v in cols.items()}}
        meta = _meta(
            scn, run, spec, spec.controller or scn.controller, spec.observer or scn.observer
        )
        out.append(SimResult("fjm", sig, meta))
    return out


def _usv_records(
    scn: USVScenario,
    run: RunSettings,
    runs: list[RunSpec],
    rows: list[tuple[Array, Any, tuple[Real, ...]]],
    b: int,
) -> list[SimResult]:
    n = len(rows)
    t = np.arange(n) * run.dt
    cols: dict[str, Array] = {}
    for i, name in enumerate(USV_STATE_NAMES):
        cols[name] = np.array([r[0][i] for r in rows])
    fields: dict[str, Callable[[Any], Any]] = {
        "tau_u": lambda o: o.tau_u,
        "tau_r": lambda o: o.tau_r,
        "S1": lambda o: o.S1,
        "S2": lambda o: o.S2,
        "z1e": lambda o: o.ze[0],
        "z2e": lambda o: o.ze[1],
        "z3e": lambda o: o.ze[2],
        "z1": lambda o: o.z[0],
        "z2": lambda o: o.z[1],
        "z3": lambda o: o.z[2],
    }
    for name, get in fields.items():
        cols[name] = np.array([_column(get(r[1]), b) for r in rows])
    for i, name in enumerate(("d_u", "d_v", "d_r")):
        cols[name] = np.array([_column(r[2][i], b) for r in rows])
    out = []
    for j, spec in enumerate(runs):
        sig = {"t": t, **{k: v[:, j].copy() for k, v in cols.items()}}
        sig["x_d"] = scn.path.vx * t
        sig["y_d"] = scn.path.vy * t
        meta = _meta(scn, run, spec, spec.controller or scn.controller)
        meta["psi_d"] = scn.path.psi_d
        out.append(SimResult("usv", sig, meta))
    return out
