"""What a plant-only model error in the FJM's m or K costs (docs/design.md §5, FJM only).

* :func:`model_error` — the switching gain that keeps |S| ≤ φ against the error, the
  link's linearised share of the motor reference it moves (with S in the boundary layer),
  and the loop's stability with the error;
* :func:`~ums_control.core.gain_model_region.model_error_region` — the fastest sliding
  dynamics any linear-σ gain set may have while it holds the m and K errors within a
  first-command budget, with S held at 0 or in a boundary layer;
* :func:`~ums_control.core.gain_model_loop.link_share`,
  :func:`~ums_control.core.gain_model_loop.error_loop_polynomial` — the transfer and the
  loop polynomial both use (docs/notes/model-error.md).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .controllers import FJMControllerGains
from .fjm import FJMParams, reference
from .gain_layer import boundary_layer
from .gain_model_loop import (
    MODEL_PARAMETERS,
    REFERENCE_FREQUENCIES,
    ModelParameter,
    _error_drifts,
    _error_sides,
    _layer_coupling,
    _loop_max_real_parts,
    _spring_deflection,
    _switching_need,
    link_share,
)
from .gain_sliding import REFERENCE_PERIOD, sliding_dynamics
from .integral import refuse_integral
from .metrics import SETTLING_BAND
from .scenario import FJMScenario

MODEL_ERROR = 0.2
"""Relative model error :func:`model_error` assumes by default (the tuner's ±20 %)."""
__all__ = ["MODEL_ERROR", "model_error"]


def model_error(
    scenario: FJMScenario,
    parameter: ModelParameter = "m",
    rel: float = MODEL_ERROR,
    *,
    samples: int = 4001,
) -> dict[str, Any]:
    """What a plant-only error in m or K (× (1 ± rel)) costs the FJM controller.

    Observer and controller keep the nominal model. With true states the control
    law (Eq. 43 for PBHSMC, Eqs. 29-36 for HSMC) leaves an extra term in Ṡ
    (docs/studies.md; tested in test_core_reaching_law),

        E(t) = ΔK·(x3 − x1)·(α/J − β/I) − β·Δm·g·L·sin x3 / I,

    so S stays in the boundary layer |S| ≤ φ along the reference only if
    PBHSMC (Ṡ = −α(k1 + k2) sat(S/φ) + E): α(k1 + k2) ≥ max|E|, or
    HSMC (Ṡ = −k1 sat(S/φ) − k2 S + E): k1 + k2·φ ≥ max|E|, with E evaluated on
    the reference (x1 − x3 → the nominal spring deflection (I ẍ3d + m g L sin x3d)/K).
    The error also moves the motor angle the link needs away from the controller's x1d
    (feed-forward or naive reference): δ(t) = x3d + (I ẍ3d + m_t g L sin x3d)/K_t − x1d.
    Linearised as in :func:`sliding_dynamics` (G frozen along the reference, the true
    plant's K_t and m_t), with S inside the layer (Ṡ = −κ S + E, κ the layer's rate of
    :func:`boundary_layer`, E linearised about the reference), the link keeps
    |H(jω)| = (K_t/I)·|(jω + a)(jω + κ) + (K_t/I)·c + q1| / |D(jω)| of it at frequency ω
    (:func:`link_share`: c = β/α for m, β/α − I/J for K; q1, q2 E's gains on the errors;
    κ → ∞ is S held at 0). The link-error estimate is the max over t, the reference's
    two frequencies and both signs of the error of |H|·|δ(t)|, against the 2 % settling
    band. The loop's own stability with the error is the largest real part of D's roots
    (:func:`error_loop_polynomial`) along the reference, both signs. All are engineering
    estimates (linearised, true states, no observer), not bounds: in 15 s simulations with
    the layer holding and the loop stable (κ from 9 to 540 1/s) the simulated error was
    0.80-1.19 times the estimate on test_analysis's six cases (window [0.75, 1.3];
    docs/offline.md); without the layer's terms (S = 0) it was 1.07-2.73 times. tanh
    potentials lower the slope at large errors (c·tanh(λe)/e < cλ), which a lightly damped
    loop may not survive: fjm_tuned with φ = 4 decays at 0.34 1/s with K x1.2 here and
    loses the link in simulation.

    Parameters
    ----------
    scenario : FJMScenario
        Nominal model and gains.
    parameter : {"m", "K"}
        Which plant parameter is off.
    rel : float
        Relative error, in (0, 1) (0.2: ±20 %).
    samples : int
        Points over one period of the reference.

    Returns
    -------
    dict
        ``parameter``, ``rel``, ``controller``, ``switching`` (k1 + k2, or k1 + k2·φ
        for HSMC), ``switching_needed``, ``switching_formula``, ``holds_layer``,
        ``term`` (E's text), ``worst_factor`` (1 − rel or 1 + rel: the side with the
        larger link error), ``reference_shift`` (max |δ| on that side [rad]),
        ``share`` (|H| per frequency where that |δ| peaks), ``frequencies`` [rad/s],
        ``layer_rate`` (κ [1/s]), ``coupling`` (c), ``coupling_text``,
        ``loop_decay_rate`` [1/s] (negative: the loop grows), ``loop_factor`` (the side
        where it is slowest), ``loop_stable``, ``link_error`` [rad], ``band`` [rad],
        ``within_band``.
    """
    refuse_integral(scenario.controller, "the model-error estimate (docs/design.md §5)")
    if parameter not in MODEL_PARAMETERS:
        raise ValueError(f"model parameter {parameter!r}: expected one of {MODEL_PARAMETERS}")
    if not 0.0 < rel < 1.0:
        raise ValueError(f"model error {rel!r}: expected a fraction in (0, 1)")
    p: FJMParams = scenario.params
    g: FJMControllerGains = scenario.controller
    sd = sliding_dynamics(scenario, samples=samples)
    a, b, ratio = sd["a"], sd["b"], sd["beta_over_alpha"]
    t = np.linspace(0.0, REFERENCE_PERIOD, samples)
    ref = reference(t, p, g.reference)  # x1d: feed-forward (x3d + spring) or naive (x3d)
    x3d, qdd = np.asarray(ref.x3d, dtype=float), np.asarray(ref.x4d_dot, dtype=float)
    x1d = np.asarray(ref.x1d, dtype=float)
    spring = _spring_deflection(p, x3d, qdd)
    alpha, beta = float(g.alpha), float(g.beta)
    term = "-beta*dm*g*L*sin(x3)/I" if parameter == "m" else "dK*(x3 - x1)*(alpha/J - beta/I)"
    extra = float(_switching_need(p, parameter, rel, alpha, beta, x3d, spring))
    if g.kind == "hsmc":
        have, needed, formula = float(g.k1 + g.k2 * g.phi), extra, f"k1 + k2*phi >= max|{term}|"
    else:
        have, needed = float(g.k1 + g.k2), extra / alpha
        formula = f"k1 + k2 >= max|{term}|/alpha"
    layer = float(boundary_layer(g)["rate"])
    coupling = _layer_coupling(p, parameter, ratio)
    worst: dict[str, Any] = {}
    loop_rate, loop_factor = math.inf, 1.0
    for factor, kt_i, w, delta in _error_sides(p, parameter, rel, x3d, qdd, x1d):
        q1, q2 = _error_drifts(p, parameter, factor, ratio, x3d)
        shares = [
            link_share(a, b, ratio, kt_i, w, om, layer, coupling, q1, q2)
            for om in REFERENCE_FREQUENCIES
        ]
        rate = float(np.min(-_loop_max_real_parts(a, b, ratio, kt_i, w, layer, q1, q2)))
        if rate < loop_rate:
            loop_rate, loop_factor = rate, factor
        err = float(np.max(np.max(shares, axis=0) * delta))
        if not worst or err > worst["link_error"]:
            i = int(np.argmax(delta))
            worst = {
                "worst_factor": factor,
                "reference_shift": float(delta[i]),
                "share": [float(sh[i]) for sh in shares],
                "link_error": err,
            }
    band = SETTLING_BAND * float(np.max(np.abs(x3d)))
    return {
        "parameter": parameter,
        "rel": float(rel),
        "controller": str(g.kind),
        "switching": have,
        "switching_needed": float(needed),
        "switching_formula": formula,
        "holds_layer": bool(have >= needed),
        "term": term,
        "frequencies": [float(om) for om in REFERENCE_FREQUENCIES],
        "layer_rate": layer,
        "loop_decay_rate": loop_rate,
        "loop_factor": loop_factor,
        "loop_stable": bool(loop_rate > 0.0),
        "coupling": float(coupling),
        "coupling_text": "beta/alpha" if parameter == "m" else "beta/alpha - I/J",
        **worst,
        "band": band,
        "within_band": bool(worst["link_error"] <= band),
    }
