"""How closely MuJoCo's FJM follows ours: ``ums-control compare-engines`` (README table).

:func:`engine_agreement` runs the open-loop comparison of
:func:`ums_control.core.mujoco_fjm.open_loop_difference` and the scenario's closed loop
on both plant engines (:func:`ums_control.core.simulate.simulate` with ``engine``
``builtin`` and ``mujoco``); :func:`render_engine_agreement` writes the tables.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ..core.disturbances import make_disturbance
from ..core.metrics import metrics_for
from ..core.mujoco_fjm import OTHER_PARAMS, OTHER_X0, import_mujoco, open_loop_difference
from ..core.scenario import FJMScenario
from ..core.simulate import FJM_STATE_NAMES, simulate

__all__ = ["engine_agreement", "render_engine_agreement"]


def engine_agreement(
    scenario: FJMScenario, *, open_loop_s: float = 5.0, closed_loop_s: float | None = None
) -> dict[str, Any]:
    """How closely MuJoCo's FJM follows ours: open loop and the scenario's closed loop.

    Open loop (:func:`open_loop_difference`, u = 2 + 5 sin 1.3t, ``open_loop_s``):
    the scenario's parameters from rest and :data:`OTHER_PARAMS` from
    :data:`OTHER_X0`, each without disturbance and with the nominal one (SPEC §1).
    Closed loop: the scenario (its gains, ``closed_loop_s`` or its duration) on each
    engine, without and with the nominal disturbance: e3 RMS (SPEC §4) and the
    largest state difference.

    Returns
    -------
    dict
        ``open_loop``: rows (parameters, disturbance, max_abs_dx); ``closed_loop``:
        rows (disturbance, e3_rms_builtin, e3_rms_mujoco, max_abs_dx); plus ``dt``,
        ``open_loop_s``, ``closed_loop_s``, ``scenario``, ``mujoco`` (its version).
    """
    dt = scenario.run.dt
    rows = []
    for label, p, x0 in (
        ("scenario", scenario.params, (0.0, 0.0, 0.0, 0.0)),
        ("other", OTHER_PARAMS, OTHER_X0),
    ):
        for kind in ("none", "nominal"):
            dx = open_loop_difference(
                p, make_disturbance(kind, "fjm"), duration=open_loop_s, dt=dt, x0=x0
            )
            rows.append({"parameters": label, "disturbance": kind, "max_abs_dx": dx})
    closed = []
    t_end = scenario.run.duration if closed_loop_s is None else closed_loop_s
    for kind in ("none", "nominal"):
        runs = [
            simulate(dataclasses.replace(scenario, engine=e), duration=t_end, disturbance=kind)
            for e in ("builtin", "mujoco")
        ]
        e3 = [float(metrics_for("fjm", r.signals, r.meta)["e3_rms"]) for r in runs]
        dx = max(float(np.max(np.abs(runs[0][n] - runs[1][n]))) for n in FJM_STATE_NAMES)
        closed.append(
            {
                "disturbance": kind,
                "e3_rms_builtin": e3[0],
                "e3_rms_mujoco": e3[1],
                "max_abs_dx": dx,
            }
        )
    return {
        "scenario": scenario.name,
        "dt": dt,
        "open_loop_s": open_loop_s,
        "closed_loop_s": t_end,
        "mujoco": str(import_mujoco().__version__),
        "open_loop": rows,
        "closed_loop": closed,
    }


def render_engine_agreement(report: dict[str, Any]) -> str:
    """Markdown tables of :func:`engine_agreement`."""
    p = OTHER_PARAMS
    other = (
        f"L = {p.L:g}, I = {p.I:g}, m = {p.m:g}, K = {p.K:g}, B_m = {p.B_m:g}, "
        f"J = {p.J:g}, g = {p.g:g}; x(0) = {OTHER_X0}"
    )
    lines = [
        f"MuJoCo {report['mujoco']}, dt = {report['dt']:g} s. Open loop, "
        f"u = 2 + 5 sin 1.3t for {report['open_loop_s']:g} s, largest |x(MuJoCo) − x(ours)| "
        "over every state and sample:",
        "",
        "| parameters | disturbance | max abs difference |",
        "|---|---|---|",
    ]
    names = {"scenario": f"`{report['scenario']}` (Table 1), x(0) = 0", "other": other}
    for r in report["open_loop"]:
        lines.append(f"| {names[r['parameters']]} | {r['disturbance']} | {r['max_abs_dx']:.2g} |")
    lines += [
        "",
        f"Closed loop, `{report['scenario']}`'s gains, {report['closed_loop_s']:g} s:",
        "",
        "| disturbance | e3 RMS, builtin | e3 RMS, MuJoCo | max abs state difference |",
        "|---|---|---|---|",
    ]
    for r in report["closed_loop"]:
        lines.append(
            f"| {r['disturbance']} | {r['e3_rms_builtin']:.10g} | {r['e3_rms_mujoco']:.10g} "
            f"| {r['max_abs_dx']:.2g} |"
        )
    return "\n".join(lines)
