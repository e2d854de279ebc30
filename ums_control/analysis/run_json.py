"""The one JSON shape of a run's metrics (design.md §4), and strict JSON text.

:func:`metrics_json` is the single place that shapes the JSON of one run: ``metrics.json``
of a report and ``ums-control simulate --json`` use it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..core.sim_result import SimResult
from ..systems import SYSTEMS, system_for
from .run_files import incomplete

META_KEYS = ("scenario", "dt", "duration", "disturbance", "seed")
"""Run settings copied from a run's meta into its JSON (``None`` when absent)."""

METRIC_KEYS = {s.name: s.metric_keys for s in SYSTEMS.values()}
"""System → the metrics of its JSON (each description's ``metric_keys``)."""


def jsonable(obj: Any) -> Any:
    """``obj`` with numpy types as Python types and NaN/±inf as ``None`` (JSON null)."""
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.generic):
        return jsonable(obj.item())
    return obj


def metrics_json(result: SimResult) -> dict[str, Any]:
    """The JSON object of one run: the docs/design.md §4 metrics of its model plus its settings.

    Keys: FJM ``e3_rms, e3_max, iae, settling_time, overshoot_pct, peak_effort,
    effort_tv, effort_tv_ss, observer_rms`` (list of 4), ``reaching_time``; USV
    ``position_error_final, z1e_rms, z2e_rms, z3e_rms, heading_settling_time,
    along_track_settling_time, tau_u_initial, tau_r_initial, peak_tau_u, peak_tau_r,
    tau_u_tv, tau_r_tv``; then ``scenario, dt, duration, disturbance, seed`` from
    the run's meta; for an incomplete run (a bag, see :func:`incomplete`) also
    ``incomplete``, the list of reasons. NaN and "not settled"/"never" are ``None``;
    values are plain Python numbers (lists for a batch), ready for :func:`json.dumps`.
    """
    system = system_for(result.model)
    # A run shorter than the steady window (docs/design.md §4) has NaN → null window metrics.
    m = system.metrics(result.signals, result.meta)
    out: dict[str, Any] = {k: m[k] for k in system.metric_keys}
    for k in META_KEYS:
        out[k] = result.meta.get(k)
    if incomplete(result):
        out["incomplete"] = incomplete(result)
    shaped: dict[str, Any] = jsonable(out)
    return shaped


def dumps(obj: Any) -> str:
    """Strict JSON text (no NaN) of ``obj`` as written to ``metrics.json``."""
    return json.dumps(jsonable(obj), indent=2, ensure_ascii=False, allow_nan=False) + "\n"
