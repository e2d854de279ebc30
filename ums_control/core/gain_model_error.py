"""What a plant-only model error in the FJM's m or K costs (docs/design.md §5, FJM only).

* :func:`model_error` — the switching gain that keeps |S| ≤ φ against the error, the
  link's linearised share of the motor reference it moves (with S in the boundary layer),
  and the loop's stability with the error;
* :func:`model_error_region` — the fastest sliding dynamics any linear-σ gain set may have
  while it holds the m and K errors within a first-command budget, with S held at 0 or in
  a boundary layer;
* :func:`link_share`, :func:`error_loop_polynomial` — the transfer and the loop polynomial
  both use (docs/notes/model-error.md).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from .controllers import FJMControllerGains, fjm_control
from .fjm import FJMParams, reference
from .gain_layer import boundary_layer
from .gain_sliding import (
    REFERENCE_PERIOD,
    max_real_parts,
    max_real_root,
    sliding_dynamics,
    sliding_polynomial,
)
from .integral import refuse_integral
from .metrics import SETTLING_BAND
from .scenario import FJMScenario

REFERENCE_FREQUENCIES = (0.5, 1.0)
"""Angular frequencies of x3d = 0.5 sin t + sin 0.5t [rad/s]."""

MODEL_ERROR = 0.2
"""Relative model error :func:`model_error` assumes by default (the tuner's ±20 %)."""

LAYER_RATES = tuple(float(v) for v in np.geomspace(0.1, 1e4, 11))
"""Boundary-layer rates κ = α(k1 + k2)/φ [1/s] check-gains' layer scan searches (two a decade)."""

LAYER_POINTS = 64
"""Grid size per axis (a, b, β/α) of check-gains' layer scan."""

REGION_COLUMNS = ("a", "b", "beta_over_alpha", "layer_rate", "link_error", "first_command", "k")
"""Columns of :func:`model_error_region`'s ``points`` (units as its ``fastest``)."""
_COL = {name: i for i, name in enumerate(REGION_COLUMNS)}

_PHI_BELOW_S0 = 1e-9
"""Boundary layer of :func:`model_error_region`'s first command: below any |S(0)| [rad/s]."""

__all__ = [
    "LAYER_POINTS",
    "LAYER_RATES",
    "MODEL_ERROR",
    "MODEL_PARAMETERS",
    "REFERENCE_FREQUENCIES",
    "REGION_COLUMNS",
    "error_loop_polynomial",
    "link_share",
    "model_error",
    "model_error_region",
]


def _loop_max_real_parts(
    a: float, b: float, ratio: float, k_over_i: float, w: Any, layer_rate: float, q1: Any, q2: Any
) -> npt.NDArray[np.float64]:
    """Largest real part of the roots of :func:`error_loop_polynomial` for each w (and q2).

    κ = inf (S held at 0) leaves the sliding polynomial's roots.
    """
    if math.isinf(layer_rate):
        return max_real_parts(a, b, k_over_i, ratio, np.asarray(w) - k_over_i)
    return max_real_root(error_loop_polynomial(a, b, ratio, k_over_i, w, layer_rate, q1, q2))


def _horner(coeffs: Sequence[Any], s: complex) -> Any:
    """The polynomial with ``coeffs`` (highest first, each scalar or array) at ``s``."""
    out: Any = 0.0
    for c in coeffs:
        out = out * s + c
    return out


def link_share(
    a: Any,
    b: Any,
    ratio: Any,
    k_over_i: float,
    w: Any,
    omega: float,
    layer_rate: Any = math.inf,
    coupling: Any = 0.0,
    drift_spring: Any = 0.0,
    drift_link: Any = 0.0,
) -> Any:
    """The link's share of a motor-reference error δ at frequency ω (linearised, true states).

    With e1 = x1 − x1d and s1 = ė1 + a e1, S = α s1 + β s2 gives ė1 = S/α − r s2 − a e1
    (r = β/α), and the link, linearised about x3d, I ë3 = K(e1 − e3) − m g L cos x3d·e3 + F,
    where the model error's force is F = −K δ (K, m: the true plant's). Inside the boundary
    layer the reaching law is Ṡ = −κ S + E, κ = ``layer_rate`` (α(k1 + k2)/φ for PBHSMC,
    k1/φ + k2 for HSMC), and the error's term E, linearised about the reference, is

        E/α = c F/I − q1 (e1 − e3) − q2 e3,

    c = ``coupling`` (r for an m error, r − I/J for a K error), q1 = ``drift_spring``
    (ΔK(1/J − r/I)) and q2 = ``drift_link`` (r Δm g L cos x3d/I). Solving the three,

        e3 = (F/I)·[(s + a)(s + κ) + (K/I)c + q1] / D(s),
        D(s) = (s + κ) p(s) + q1 (s² + w) + (K/I)(q2 − q1),

    p(s) = s³ + a s² + (w + κ_r) s + (a w + κ_r b), the sliding polynomial of
    :func:`sliding_dynamics` (w = K/I + G, κ_r = (K/I)(β/α)); D is the loop's
    characteristic polynomial (:func:`error_loop_polynomial`). Returns |e3/δ| at s = jω;
    κ = inf (S held at 0) gives (K/I)|jω + a|/|p(jω)|. Arguments broadcast.
    """
    s = 1j * omega
    poly = _horner(sliding_polynomial(a, b, k_over_i, ratio, w - k_over_i), s)
    rate = np.asarray(layer_rate, dtype=float)
    finite = np.isfinite(rate)
    inv = np.where(finite, 1.0 / (s + np.where(finite, rate, 1.0)), 0.0)  # 1/(s + κ)
    num = (s + a) + (k_over_i * coupling + drift_spring) * inv
    den = poly + (drift_spring * (s**2 + w) + k_over_i * (drift_link - drift_spring)) * inv
    return np.abs(k_over_i * num / den)


def error_loop_polynomial(
    a: Any,
    b: Any,
    ratio: Any,
    k_over_i: float,
    w: Any,
    layer_rate: float,
    drift_spring: Any = 0.0,
    drift_link: Any = 0.0,
) -> list[Any]:
    """Coefficients (highest first) of D(s) = (s + κ) p(s) + q1 (s² + w) + (K/I)(q2 − q1).

    The frozen-time characteristic polynomial of the loop inside the boundary layer with a
    model error (:func:`link_share`; K and G of the true plant). q1 = q2 = 0 leaves the
    sliding polynomial times (s + κ). Arguments broadcast.
    """
    _, pa, p1, p0 = sliding_polynomial(a, b, k_over_i, ratio, w - k_over_i)
    kap, q1, q2 = layer_rate, drift_spring, drift_link
    return [
        1.0,
        pa + kap,
        p1 + kap * pa + q1,
        p0 + kap * p1,
        kap * p0 + q1 * w + k_over_i * (q2 - q1),
    ]


ModelParameter = Literal["m", "K"]
MODEL_PARAMETERS: tuple[ModelParameter, ...] = ("m", "K")
"""The plant parameters :func:`model_error` perturbs: the link mass m and the stiffness K."""


def _spring_deflection(p: FJMParams, x3d: Any, x3d_ddot: Any) -> Any:
    """(I ẍ3d + m g L sin x3d)/K: the nominal plant's x1 − x3 along the reference [rad]."""
    return (p.I * x3d_ddot + p.m * p.g * p.L * np.sin(x3d)) / p.K


def _switching_need(
    p: FJMParams,
    parameter: ModelParameter,
    rel: float,
    alpha: Any,
    beta: Any,
    x3d: Any,
    spring: Any,
) -> Any:
    """max|E| over the reference: the extra Ṡ term of an m or K error of ±rel [1/s²·…].

    E = ΔK·(x3 − x1)·(α/J − β/I) − β·Δm·g·L·sin x3 / I, with x3 → x3d and x1 − x3 → the
    nominal spring deflection; ``alpha`` and ``beta`` broadcast.
    """
    if parameter == "m":
        return beta * rel * p.m * p.g * p.L * float(np.max(np.abs(np.sin(x3d)))) / p.I
    return rel * p.K * float(np.max(np.abs(spring))) * np.abs(alpha / p.J - beta / p.I)


def _error_sides(
    p: FJMParams, parameter: ModelParameter, rel: float, x3d: Any, x3d_ddot: Any, x1d: Any
) -> list[tuple[float, float, Any, Any]]:
    """The true plant on either side of the error: (factor, K_t/I, w(t), |δ(t)|).

    w = K_t/I + (m_t g L/I) cos x3d enters the sliding polynomial; δ is the motor angle
    the true plant needs, x3d + (I ẍ3d + m_t g L sin x3d)/K_t, minus the controller's x1d.
    """
    sides = []
    for factor in (1.0 - rel, 1.0 + rel):
        k_t, m_t = (p.K * factor, p.m) if parameter == "K" else (p.K, p.m * factor)
        needed = x3d + (p.I * x3d_ddot + m_t * p.g * p.L * np.sin(x3d)) / k_t
        w = k_t / p.I + (m_t * p.g * p.L / p.I) * np.cos(x3d)
        sides.append((factor, k_t / p.I, w, np.abs(needed - x1d)))
    return sides


def _layer_coupling(p: FJMParams, parameter: ModelParameter, ratio: Any) -> Any:
    """c of :func:`link_share`: E/α = c·F/I + …, r for an m error and r − I/J for a K error."""
    return ratio if parameter == "m" else ratio - p.I / p.J


def _error_drifts(
    p: FJMParams, parameter: ModelParameter, factor: float, ratio: Any, x3d: Any
) -> tuple[Any, Any]:
    """(q1, q2) of :func:`link_share` for the plant's ``parameter`` × ``factor``.

    q1 = ΔK(1/J − r/I) (E's gain on the spring deflection e1 − e3), q2 = r Δm g L cos x3d/I
    (its gain on e3); arguments broadcast.
    """
    if parameter == "K":
        return (factor - 1.0) * p.K * (1.0 / p.J - ratio / p.I), np.zeros(np.shape(x3d))
    return np.zeros(np.shape(ratio)), ratio * (factor - 1.0) * p.m * p.g * p.L * np.cos(x3d) / p.I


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


def model_error_region(
    scenario: FJMScenario,
    peak: float,
    rel: float = MODEL_ERROR,
    parameters: Sequence[ModelParameter] = MODEL_PARAMETERS,
    *,
    points: int = 160,
    t_points: int = 65,
    layer_rates: Sequence[float] = (math.inf,),
    return_points: bool = False,
) -> dict[str, Any]:
    """The fastest sliding dynamics any PBHSMC gain set may have under plant model errors.

    Linear σ (slopes a = c1, b = c2), β/α = r and k = k1 + k2 are searched on a
    logarithmic grid of ``points``³ (a, b, r) times ``layer_rates`` (κ = α k/φ, the
    boundary layer's rate of :func:`boundary_layer`; inf: S held at 0, φ below |S0|), k
    set to the least that keeps S in the boundary layer against every error in
    ``parameters`` (the largest ``switching_needed`` of :func:`model_error`; m: r·D, K:
    ΔK·max|x1d − x3d|·|1/J − r/I|) and φ = α k/κ. A point is kept when, as in
    :func:`model_error` and :func:`sliding_dynamics` (linearised, true states): a > b
    (Routh); for every error in ``parameters`` and both of its signs, the link error
    |H(jω)|·|δ(t)| (:func:`link_share`, with the layer's term) is within the 2 % band at
    the reference's frequencies (G, K and δ of the true plant, at ``t_points`` times over a
    period and where |δ| peaks); and the first command on the scenario's initial estimate,
    u_0 = −J[(f̂1 − ẋ2d) + r(f̂2 − ẋ4d) + a e2 + r b e4 + k sat(S0/φ)], is at most ``peak``
    (a wide layer, φ > |S0|, pays k|S0|/φ = κ|S0|/α instead of k). Sampling t can only miss
    a peak, so the kept set contains every grid point that meets these conditions. For
    the kept points the slowest decay rate over G is computed: that of the sliding
    dynamics (at most a/3: the three roots sum to −a), or κ if it is slower; fastest first.

    Parameters
    ----------
    scenario : FJMScenario
        Nominal model and initial estimate; the motor reference is the feed-forward one
        (the scenario's gains, its reference kind included, are not used).
    peak : float
        Budget for |u_0| [N·m], > 0.
    rel : float
        Relative error, in (0, 1).
    parameters : sequence of {"m", "K"}
        The errors to hold, each at ±rel (one at a time, as the tuner's conditions);
        must include ``m`` (its switching need bounds β/α).
    points, t_points : int
        Grid sizes.
    layer_rates : sequence of float
        The κ values searched [1/s], > 0; inf for S held at 0.
    return_points : bool
        Also return every kept point, ``points``: an array of shape (kept, 7), columns
        :data:`REGION_COLUMNS` (not JSON-ready; for :mod:`ums_control.studies.region`).

    Returns
    -------
    dict
        ``peak``, ``rel``, ``parameters``, ``points``, ``layer_rates``, ``kept`` (number
        of grid points kept), ``max_a``, ``min_layer_rate`` (the least κ kept),
        ``fastest`` ({``a``, ``b``, ``beta_over_alpha``, ``k``, ``layer_rate`` (κ),
        ``phi``, ``first_command`` [N·m], ``link_error`` [rad], ``decay_rate`` [1/s]} or
        None), ``band`` [rad].
    """
    refuse_integral(scenario.controller, "the model-error region (docs/design.md §5)")
    if not peak > 0.0:
        raise ValueError(f"peak {peak!r}: expected > 0 N·m")
    if not 0.0 < rel < 1.0:
        raise ValueError(f"model error {rel!r}: expected a fraction in (0, 1)")
    chosen = tuple(dict.fromkeys(parameters))
    if "m" not in chosen or not set(chosen) <= set(MODEL_PARAMETERS):
        raise ValueError(f"parameters {parameters!r}: expected 'm' and optionally 'K'")
    rates = np.asarray(sorted(float(v) for v in layer_rates), dtype=float)
    if rates.size == 0 or not np.all(rates > 0.0):
        raise ValueError(f"layer rates {layer_rates!r}: expected at least one, each > 0 1/s")
    p: FJMParams = scenario.params
    k_over_i = p.K / p.I
    fine = np.linspace(0.0, REFERENCE_PERIOD, 4001)
    ref = reference(fine, p)  # the feed-forward reference
    x3d, qdd = np.asarray(ref.x3d, dtype=float), np.asarray(ref.x4d_dot, dtype=float)
    band = SETTLING_BAND * float(np.max(np.abs(x3d)))
    spring = _spring_deflection(p, x3d, qdd)
    coarse = np.linspace(0, fine.size - 1, t_points).round().astype(int)
    # (error, factor, K_t/I, w(t), δ(t), x3d(t)) of each condition, at the coarse times
    # and where |δ| peaks
    conditions = []
    for name in chosen:
        for factor, kt_i, w, delta in _error_sides(p, name, rel, x3d, qdd, np.asarray(ref.x1d)):
            idx = np.union1d(coarse, [int(np.argmax(delta))])
            conditions.append((name, factor, kt_i, w[idx], delta[idx], x3d[idx]))
    # the grid; β/α is bounded by the m error's need r·D alone, which u_0 pays for
    drift = float(_switching_need(p, "m", rel, 1.0, 1.0, x3d, spring))
    scale = 1.0 / p.input_gain
    x_hat0 = tuple(float(v) for v in scenario.initial_estimate)
    e2 = x_hat0[1] - float(reference(0.0, p).x2d)
    a_max = peak / (scale * abs(e2)) if e2 != 0.0 else 100.0
    a_grid = np.geomspace(1e-2, a_max, points)
    b_grid = np.geomspace(1e-3, a_max, points)[:, None, None]
    r_grid = np.geomspace(1e-2, peak / (scale * drift), points)[None, :, None]
    kappa = rates[None, None, :]
    k = np.max([_switching_need(p, q, rel, 1.0, r_grid, x3d, spring) for q in chosen], axis=0)
    phi = np.where(np.isinf(kappa), _PHI_BELOW_S0, k / np.where(np.isinf(kappa), 1.0, kappa))
    kept: list[npt.NDArray[np.float64]] = []
    for a in a_grid:
        # Eq. 43 at t = 0 on the initial estimate
        gains = FJMControllerGains(
            kind="pbhsmc",
            sigma="linear",
            c=(a, b_grid),
            lam=(1.0, 1.0),
            alpha=1.0,
            beta=r_grid,
            k1=k,
            k2=0.0,
            phi=phi,
        )
        u0 = np.asarray(fjm_control(x_hat0, 0.0, gains, p).u)  # type: ignore[arg-type]
        ok = (np.abs(u0) <= peak) & (b_grid < a)
        if not ok.any():
            continue
        bi, ri, ki = np.nonzero(ok)
        bb, rr, kk, ka = b_grid[bi, 0, 0], r_grid[0, ri, 0], k[0, ri, 0], rates[ki]
        err = np.zeros(bb.shape)
        for name, factor, kt_i, w, shift, x3 in conditions:
            coupling = _layer_coupling(p, name, rr)[:, None]
            q1, q2 = _error_drifts(p, name, factor, rr[:, None], x3[None, :])
            for om in REFERENCE_FREQUENCIES:
                h = link_share(
                    a,
                    bb[:, None],
                    rr[:, None],
                    kt_i,
                    w[None, :],
                    om,
                    ka[:, None],
                    coupling,
                    q1,
                    q2,
                )
                err = np.maximum(err, np.max(h * shift[None, :], axis=1))
        inside = err <= band
        if inside.any():
            cols = {
                "a": np.full(int(inside.sum()), a),
                "b": bb[inside],
                "beta_over_alpha": rr[inside],
                "layer_rate": ka[inside],
                "link_error": err[inside],
                "first_command": np.abs(u0[ok])[inside],
                "k": kk[inside],
            }
            kept.append(np.column_stack([cols[c] for c in REGION_COLUMNS]))
    result: dict[str, Any] = {
        "peak": float(peak),
        "rel": float(rel),
        "parameters": list(chosen),
        "points": int(points),
        "layer_rates": [float(v) for v in rates],
        "band": band,
        "kept": 0,
        "max_a": None,
        "min_layer_rate": None,
        "fastest": None,
    }
    if not kept:
        if return_points:
            result["points"] = np.zeros((0, len(REGION_COLUMNS)))
        return result
    rows = np.concatenate(kept)
    rows = rows[np.argsort(-rows[:, _COL["a"]])]
    if return_points:
        result["points"] = rows
    g_nominal = (p.m * p.g * p.L / p.I) * np.cos(x3d)  # the sliding dynamics' own G
    g_range = np.linspace(float(g_nominal.min()), float(g_nominal.max()), 9)
    best_rate, best_row = -math.inf, rows[0]
    for start in range(0, rows.shape[0], 4096):
        chunk = rows[start : start + 4096]
        ca, cb, cr = (chunk[:, _COL[c]] for c in ("a", "b", "beta_over_alpha"))
        if ca[0] / 3.0 <= best_rate:
            break  # the roots sum to -a: no later (smaller a) row can be faster
        rate = chunk[:, _COL["layer_rate"]].copy()  # S's own decay in the layer
        for G in g_range:
            rate = np.minimum(rate, -max_real_parts(ca, cb, k_over_i, cr, G))
        i = int(np.argmax(rate))
        if rate[i] > best_rate:
            best_rate, best_row = float(rate[i]), chunk[i]
    best = {c: float(v) for c, v in zip(REGION_COLUMNS, best_row)}
    kap_best = best["layer_rate"]
    result.update(
        kept=int(rows.shape[0]),
        max_a=float(rows[0, _COL["a"]]),
        min_layer_rate=float(rows[:, _COL["layer_rate"]].min()),
        fastest={
            **best,
            "phi": _PHI_BELOW_S0 if math.isinf(kap_best) else best["k"] / kap_best,
            "decay_rate": best_rate,
        },
    )
    return result
