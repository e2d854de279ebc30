"""Gain analysis beyond the paper (docs/design.md §5): every check of a scenario at once.

:func:`check_gains` combines, per system, the checks of the modules beside it and
returns a plain, JSON-ready ``dict`` (floats, ints, bools, strings, lists, ``None``);
:func:`ums_control.analysis.gains_text.render_check_gains` explains it in words.

* :mod:`.gain_spr` — Lemma 3 (SPR) of the observer gains;
* :mod:`.gain_sliding` — the linearised sliding dynamics on S = 0 (the FJM's closed form
  and any class-(1) system's, from the Jacobian of f2 along the reference);
* :mod:`.gain_layer` — the sampled reaching law in the boundary layer;
* :mod:`.gain_model_error` — what a plant-only error in the FJM's m or K costs (FJM only),
  on the linearised loop of :mod:`.gain_model_loop`; :mod:`.gain_model_region` — the gain
  sets that hold such errors;
* :func:`usv_analysis` (here) — the singular horizon z1 = β/α of Eq. 55 and when the
  reference reaches it.

The names of those modules are re-exported here.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from .gain_layer import DEFAULT_DT, boundary_layer, sampled_boundary_layer, usv_boundary_layer
from .gain_model_error import MODEL_ERROR, model_error
from .gain_model_loop import (
    MODEL_PARAMETERS,
    REFERENCE_FREQUENCIES,
    error_loop_polynomial,
    link_share,
)
from .gain_model_region import LAYER_POINTS, LAYER_RATES, REGION_COLUMNS, model_error_region
from .gain_sliding import (
    REFERENCE_PERIOD,
    SLOW_DECAY_RATE,
    class1_sliding_dynamics,
    jacobian_polynomial,
    sliding_dynamics,
    sliding_polynomial,
)
from .gain_spr import re_h, spr_analysis
from .scenario import FJMScenario, Scenario, USVScenario

if TYPE_CHECKING:
    from .class1_sim import Class1Scenario

FJM_ONLY = "not available for class1 (FJM only: its m and K)"
"""Why a class-(1) report has no model-error estimates (:func:`check_gains`)."""

__all__ = [
    "DEFAULT_DT",
    "FJM_ONLY",
    "LAYER_POINTS",
    "LAYER_RATES",
    "MODEL_ERROR",
    "MODEL_PARAMETERS",
    "REFERENCE_FREQUENCIES",
    "REFERENCE_PERIOD",
    "REGION_COLUMNS",
    "SLOW_DECAY_RATE",
    "boundary_layer",
    "check_gains",
    "class1_sliding_dynamics",
    "error_loop_polynomial",
    "jacobian_polynomial",
    "link_share",
    "model_error",
    "model_error_region",
    "re_h",
    "sampled_boundary_layer",
    "sliding_dynamics",
    "sliding_polynomial",
    "spr_analysis",
    "usv_analysis",
    "usv_boundary_layer",
]


def usv_analysis(scenario: USVScenario) -> dict[str, Any]:
    """Singular horizon of the USV's τr (Eq. 55): 1/(α z1 − β) blows up at z1 = β/α [m].

    The reference z1d = ż1d·t (ż1d = √2 m/s for x_d = y_d = t) reaches it at
    t = (β/α)/|ż1d| (z1d(0) = 0).

    Returns
    -------
    dict
        ``z1_singular`` [m], ``z1d_rate`` [m/s], ``time_to_singular`` [s] (None if the
        reference never gets there), ``duration`` [s], ``within_duration``,
        ``z1_initial`` [m] (the vessel's own z1(0)), ``initial_side`` ("below" when
        α z1(0) − β < 0).
    """
    g = scenario.controller
    alpha, beta = float(g.alpha), float(g.beta)
    z1s = beta / alpha
    rate = float(scenario.path.z_reference(0.0)[1])
    t_sing: float | None = None
    if rate != 0.0 and z1s / rate > 0.0:
        t_sing = z1s / abs(rate)
    x0, y0, psi0 = (float(v) for v in scenario.initial_state[:3])
    z1_0 = x0 * math.cos(psi0) + y0 * math.sin(psi0)
    return {
        "z1_singular": z1s,
        "formula": "z1 = beta/alpha",
        "z1d_rate": rate,
        "time_to_singular": t_sing,
        "duration": float(scenario.run.duration),
        "within_duration": bool(t_sing is not None and t_sing <= scenario.run.duration),
        "z1_initial": z1_0,
        "initial_side": "below" if alpha * z1_0 - beta < 0.0 else "above",
    }


def check_gains(
    scenario: Scenario | Class1Scenario,
    rate: float | None = None,
    model_rel: float = MODEL_ERROR,
    region_peak: float | None = None,
) -> dict[str, Any]:
    """All the docs/design.md §5 checks of a scenario.

    FJM: ``{"model", "scenario", "spr", "sliding_dynamics", "boundary_layer",
    "model_error", "ok"}``; ``model_error`` ({"m": ..., "K": ...} of :func:`model_error`)
    is information and does not count in ``ok``, nor do ``model_error_region`` and
    ``model_error_layer``.
    Class (1): ``{"model", "scenario", "system", "spr", "sliding_dynamics" (of
    :func:`class1_sliding_dynamics`), "boundary_layer", "model_error" (the text
    :data:`FJM_ONLY`), "ok"}``, and ``disturbance_observer``
    (:func:`~ums_control.core.class1_dob.eso_stability`, in ``ok``) when that extension is on.
    USV: ``{"model", "scenario", "singular_horizon", "boundary_layer", "ok"}``.
    ``ok`` is true when every hard check passes; the SPR violation counts for the
    PBSMO (whose proof needs Lemma 3; the paper's observer gains fail it) and is shown
    for information only for the conventional SMO.

    Parameters
    ----------
    scenario : FJMScenario, USVScenario or Class1Scenario
    rate : float, optional
        Sample rate the controller will receive [Hz] (a robot's ``joint_states`` or a
        vessel's odometry, docs/design.md §7.1); default the scenario's own rate.
    model_rel : float
        FJM: the relative error in m and in K of the ``model_error`` estimates (0.2: ±20 %).
    region_peak : float, optional
        FJM: also search :func:`model_error_region` (m and K) under this first-command
        budget [N·m]: with S held at 0 (key ``model_error_region``) and with a boundary
        layer of rate κ in LAYER_RATES on a LAYER_POINTS³ grid (``model_error_layer``);
        information, not in ``ok``.

    Raises
    ------
    ValueError
        ``region_peak`` for a scenario that is not the FJM's; a class-(1) Jacobian of f2
        that is undefined along the reference.
    """
    dt = float(scenario.run.dt) if rate is None else 1.0 / float(rate)
    if region_peak is not None and not isinstance(scenario, FJMScenario):
        what = "this is a vessel scenario" if isinstance(scenario, USVScenario) else FJM_ONLY
        raise ValueError(f"the model-error region is an FJM analysis; {what}")
    if not isinstance(scenario, (FJMScenario, USVScenario)):
        return _check_class1(scenario, dt)
    if isinstance(scenario, FJMScenario):
        spr = spr_analysis(scenario.observer, dt=dt)
        sd = sliding_dynamics(scenario)
        bl = boundary_layer(scenario.controller, dt)
        return {
            "model": "fjm",
            "scenario": scenario.name,
            "dt": dt,
            "spr": spr,
            "sliding_dynamics": sd,
            "boundary_layer": bl,
            "model_error": {q: model_error(scenario, q, model_rel) for q in MODEL_PARAMETERS},
            **(
                {
                    "model_error_region": model_error_region(scenario, region_peak, model_rel),
                    "model_error_layer": model_error_region(
                        scenario,
                        region_peak,
                        model_rel,
                        points=LAYER_POINTS,
                        layer_rates=LAYER_RATES,
                    ),
                }
                if region_peak is not None
                else {}
            ),
            "ok": bool(
                (spr["satisfied"] or scenario.observer.kind != "pbsmo")
                and sd["stable"]
                and bl["stable"]
            ),
        }
    usv = usv_analysis(scenario)
    ubl = usv_boundary_layer(scenario.controller, dt)
    return {
        "model": "usv",
        "scenario": scenario.name,
        "dt": dt,
        "singular_horizon": usv,
        "boundary_layer": ubl,
        "ok": bool(ubl["stable"] and not usv["within_duration"]),
    }


def _check_class1(scenario: Class1Scenario, dt: float) -> dict[str, Any]:
    """:func:`check_gains` of a class-(1) scenario at sample period ``dt`` [s]."""
    spr = spr_analysis(scenario.observer, dt=dt)
    sd = class1_sliding_dynamics(scenario)
    bl = boundary_layer(scenario.controller, dt)
    out: dict[str, Any] = {
        "model": scenario.system,
        "scenario": scenario.name,
        "system": scenario.model.name,
        "dt": dt,
        "spr": spr,
        "sliding_dynamics": sd,
        "boundary_layer": bl,
        "model_error": FJM_ONLY,
        "ok": bool(
            (spr["satisfied"] or scenario.observer.kind != "pbsmo")
            and sd["stable"]
            and bl["stable"]
        ),
    }
    if scenario.observer.disturbance:  # extension (docs/design.md §9.2); else as before
        from .class1_dob import eso_stability

        out["disturbance_observer"] = eso_stability(scenario.observer, dt)
        out["ok"] = out["ok"] and out["disturbance_observer"]["stable"]
    return out
