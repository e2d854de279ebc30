"""Gain analysis beyond the paper (docs/design.md §5): SPR, sliding dynamics, boundary layer, USV.

Every function returns a plain, JSON-ready ``dict`` (floats, ints, bools, strings,
lists, ``None``); :func:`render_check_gains` turns the combined report of
:func:`check_gains` into a person-readable explanation.

* :func:`spr_analysis` — Lemma 3 (0 < μ2 < μ1 η1, 0 < μ4 < μ3 η3) and the minimum of
  Re H_i(jω) for H1 = (μ1 s + μ2)/(s² + η1 s + η2), H2 = (μ3 s + μ4)/(s² + η3 s + η4),
  computed exactly (stationary points of a rational function of ω²).
* :func:`sliding_dynamics` — the FJM's linearised (frozen-time) dynamics on S = 0
  about the feed-forward reference, (s + a)(s² + K/I + G) + (K/I)(β/α)(s + b) = 0,
  G = (m g L/I) cos x3d, a = σ1′(0), b = σ2′(0), over the range of G the reference visits.
* :func:`boundary_layer` — the sampled reaching law inside |S| < φ.
* :func:`model_error` — what a plant-only error in the link mass m or the stiffness K
  costs: the switching gain that keeps |S| ≤ φ against it, and the link's linearised
  share of the motor reference it moves (with S in the boundary layer), and the loop's
  stability with the error; :func:`model_error_region`, the fastest sliding dynamics any
  linear-σ gain set may have while it holds the m and K errors within a first-command
  budget, with S held at 0 or in a boundary layer.
* :func:`usv_analysis` — the singular horizon z1 = β/α of Eq. 55 and when the
  reference reaches it.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from .controllers import FJMControllerGains, fjm_control
from .fjm import FJMParams, link_reference, reference
from .metrics import SETTLING_BAND
from .observers import ObserverGains
from .potentials import sigma_slope
from .scenario import FJMScenario, Scenario, USVScenario
from .simulate import CLASS1_OFFLINE_ONLY
from .usv import USVControllerGains

DEFAULT_DT = 1e-3
"""Sample period used when none is given [s] (docs/design.md §3)."""

REFERENCE_PERIOD = 4.0 * math.pi
"""Period of x3d = 0.5 sin t + sin 0.5t [s]."""

SLOW_DECAY_RATE = 0.2
"""Sliding dynamics slower than this [1/s] (time constant > 5 s) get a WARNING."""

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

RENDER_WIDTH = 99
"""Lines of :func:`render_check_gains` are wrapped to this width."""

__all__ = [
    "boundary_layer",
    "sampled_boundary_layer",
    "check_gains",
    "error_loop_polynomial",
    "link_share",
    "model_error",
    "model_error_region",
    "re_h",
    "render_check_gains",
    "sliding_dynamics",
    "sliding_polynomial",
    "spr_analysis",
    "usv_analysis",
    "usv_boundary_layer",
]


# --------------------------------------------------------------------------- SPR (Lemma 3)


def re_h(mu_a: float, mu_b: float, eta_a: float, eta_b: float, omega: Any) -> Any:
    """Re H(jω) of H(s) = (μa s + μb)/(s² + ηa s + ηb).

    Re H(jω) = (μb ηb + (μa ηa − μb) ω²) / ((ηb − ω²)² + (ηa ω)²).
    """
    w2 = np.asarray(omega, dtype=float) ** 2
    num = mu_b * eta_b + (mu_a * eta_a - mu_b) * w2
    den = (eta_b - w2) ** 2 + (eta_a * eta_a) * w2
    return num / den


def _min_re_h(
    mu_a: float, mu_b: float, eta_a: float, eta_b: float, omega_max: float
) -> tuple[float, float]:
    """Exact minimum of Re H(jω) over ω ∈ [0, omega_max] and the ω where it occurs.

    With x = ω², Re H = (p + q x)/D(x), p = μb ηb, q = μa ηa − μb,
    D = x² + (ηa² − 2ηb) x + ηb². Its stationary points solve
    q x² + 2 p x − (q ηb² − p (ηa² − 2 ηb)) = 0, so the minimum is at x = 0, at
    x = omega_max² or at a root of that quadratic.
    """
    p = mu_b * eta_b
    q = mu_a * eta_a - mu_b
    r = q * eta_b * eta_b - p * (eta_a * eta_a - 2.0 * eta_b)
    xmax = omega_max * omega_max
    cands = [0.0, xmax]
    if q != 0.0:
        disc = p * p + q * r
        if disc >= 0.0:
            sq = math.sqrt(disc)
            cands += [(-p + sq) / q, (-p - sq) / q]
    elif p != 0.0:
        cands.append(r / (2.0 * p))
    xs = [x for x in cands if 0.0 <= x <= xmax and math.isfinite(x)]
    vals = [float(re_h(mu_a, mu_b, eta_a, eta_b, math.sqrt(x))) for x in xs]
    i = int(np.argmin(vals))
    return vals[i], math.sqrt(xs[i])


def spr_analysis(gains: ObserverGains, *, dt: float = DEFAULT_DT) -> dict[str, Any]:
    """Lemma 3 (SPR) check of the observer gains and min over ω of Re H_i(jω).

    Parameters
    ----------
    gains : ObserverGains
    dt : float
        Sample period [s]; the minimum of Re H is taken over ω ∈ [0, π/dt] (up to the
        Nyquist frequency: faster components do not exist in the sampled observer).
        For an SPR H the infimum over *all* ω is 0, approached as ω → ∞ where
        Re H ≈ (μ1 η1 − μ2)/ω², so the finite band is what makes the minimum a useful
        positive number; its sign is that of the exact condition for any gain set
        whose zero crossing ω0 = sqrt(μ2 η2/(μ2 − μ1 η1)) lies below π/dt.

    Returns
    -------
    dict
        ``satisfied`` (Lemma 3 holds for both channels), ``margins``
        [μ1 η1 − μ2, μ3 η3 − μ4] (> 0 required; also lim ω² Re H_i(jω)), ``channels``
        (per-channel satisfied), ``min_re_h`` and ``omega_at_min`` [rad/s],
        ``hurwitz`` (denominators s² + η1 s + η2, s² + η3 s + η4 Hurwitz: η > 0),
        ``omega_max``, ``conditions`` (text), ``applies_to`` (Lemma 3 is the PBSMO's
        condition; for the SMO it is shown for comparison).
    """
    m1, m2, m3, m4 = (float(v) for v in gains.mu)
    e1, e2, e3, e4 = (float(v) for v in gains.eta)
    omega_max = math.pi / dt
    chans = [(m1, m2, e1, e2), (m3, m4, e3, e4)]
    margins = [ma * ea - mb for ma, mb, ea, _ in chans]
    per = [mb > 0.0 and mb < ma * ea for ma, mb, ea, _ in chans]
    mins = [_min_re_h(ma, mb, ea, eb, omega_max) for ma, mb, ea, eb in chans]
    hurwitz = [ea > 0.0 and eb > 0.0 for _, _, ea, eb in chans]
    zero_cross: list[float | None] = []
    for ma, mb, ea, eb in chans:
        q = ma * ea - mb
        zero_cross.append(math.sqrt(mb * eb / -q) if q < 0.0 and mb * eb > 0.0 else None)
    return {
        "satisfied": bool(all(per)),
        "channels": [bool(v) for v in per],
        "margins": margins,
        "conditions": [
            f"0 < mu2 < mu1*eta1: 0 < {m2:g} < {m1 * e1:.6g}",
            f"0 < mu4 < mu3*eta3: 0 < {m4:g} < {m3 * e3:.6g}",
        ],
        "min_re_h": [v for v, _ in mins],
        "omega_at_min": [w for _, w in mins],
        "re_h_zero_crossing": zero_cross,
        "omega_max": omega_max,
        "hurwitz": [bool(v) for v in hurwitz],
        "observer": str(gains.kind),
        "applies_to": (
            "Lemma 3 is the PBSMO's condition"
            if gains.kind == "pbsmo"
            else "Lemma 3 is the PBSMO's condition; shown for the SMO for comparison"
        ),
    }


# --------------------------------------------------------------------------- sliding dynamics


def sliding_polynomial(a: Any, b: Any, k_over_i: float, ratio: Any, G: Any) -> list[Any]:
    """Coefficients (highest power first) of (s + a)(s² + K/I + G) + (K/I)(β/α)(s + b).

    = s³ + a s² + (w + κ) s + (a w + κ b) with w = K/I + G, κ = (K/I)(β/α); arguments
    broadcast.
    """
    w = k_over_i + G
    kap = k_over_i * ratio
    return [1.0, a, w + kap, a * w + kap * b]


def _max_real_root(coeffs: Sequence[Any]) -> npt.NDArray[np.float64]:
    """Largest real part of the roots of monic polynomials (vectorised, broadcasting).

    ``coeffs`` are the coefficients, highest power first, the leading one 1, each a
    scalar or an array (they broadcast); the eigenvalues of the companion matrices.
    """
    c = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in coeffs[1:]))
    n = len(c)
    comp = np.zeros(c[0].shape + (n, n))
    for j, v in enumerate(c):
        comp[..., 0, j] = -v
    for j in range(1, n):
        comp[..., j, j - 1] = 1.0
    out: npt.NDArray[np.float64] = np.linalg.eigvals(comp).real.max(axis=-1)
    return out


def _max_real_parts(
    a: Any, b: Any, k_over_i: float, ratio: Any, G: Any
) -> npt.NDArray[np.float64]:
    """Largest real part of the roots of the sliding polynomial (vectorised, broadcasting).

    ``a``, ``b``, ``ratio`` and ``G`` broadcast against each other.
    """
    return _max_real_root(sliding_polynomial(a, b, k_over_i, ratio, G))


def _loop_max_real_parts(
    a: float, b: float, ratio: float, k_over_i: float, w: Any, layer_rate: float, q1: Any, q2: Any
) -> npt.NDArray[np.float64]:
    """Largest real part of the roots of :func:`error_loop_polynomial` for each w (and q2).

    κ = inf (S held at 0) leaves the sliding polynomial's roots.
    """
    if math.isinf(layer_rate):
        return _max_real_parts(a, b, k_over_i, ratio, np.asarray(w) - k_over_i)
    return _max_real_root(error_loop_polynomial(a, b, ratio, k_over_i, w, layer_rate, q1, q2))


def _horner(coeffs: Sequence[Any], s: complex) -> Any:
    """The polynomial with ``coeffs`` (highest first, each scalar or array) at ``s``."""
    out: Any = 0.0
    for c in coeffs:
        out = out * s + c
    return out


def _routh_vector(
    a: float, b: float, k_over_i: float, ratio: float, G: npt.NDArray[np.float64]
) -> npt.NDArray[np.bool_]:
    """Routh–Hurwitz of the sliding polynomial for each G."""
    w = k_over_i + G
    kap = k_over_i * ratio
    p1 = w + kap
    p0 = a * w + kap * b
    out: npt.NDArray[np.bool_] = (a > 0.0) & (p0 > 0.0) & (a * p1 > p0)
    return out


def sliding_dynamics(scenario: FJMScenario, *, samples: int = 4001) -> dict[str, Any]:
    """Linearised FJM dynamics on S = 0 about the feed-forward reference (docs/design.md §5).

    On S = α s1 + β s2 = 0 with true states, s1 = ė1 + σ1(e1), s2 = ė3 + σ2(e3), and
    the link linearised about x3d, ë3 = (K/I)(e1 − e3) − G e3, G = (m g L/I) cos x3d:

        (s + a)(s² + K/I + G) + (K/I)(β/α)(s + b) = 0,  a = σ1′(0), b = σ2′(0).

    G is frozen at each x3d sampled over one period (0..4π) of the reference; the
    roots are reported over that range. Frozen-time stability is the usual
    engineering check; it does not by itself prove stability of the time-varying
    system (G varies slowly compared with the decay rates of interest).

    Routh: s³ + a s² + (w + κ) s + (a w + κ b), w = K/I + G, κ = (K/I)(β/α), is
    Hurwitz iff a > 0, a w + κ b > 0 and a(w + κ) > a w + κ b ⇔ κ(a − b) > 0.
    So "stable iff a > b" is exact when a > 0, β/α > 0 and a w + κ b > 0 (true
    whenever b ≥ 0 and w = K/I + G > 0, i.e. for any positive gains as long as
    K/I + (m g L/I) cos x3d > 0); otherwise the extra condition is reported.

    Returns
    -------
    dict
        ``a``, ``b`` (σ′(0) for the scenario's effective σ), ``beta_over_alpha``,
        ``k_over_i``, ``G_range`` [min, max] [1/s²], ``x3d_range`` [rad],
        ``roots`` {"G_min": [[re, im], ...], "G_max": [...]}, ``stable`` (all roots
        Re < 0 over the range), ``max_real_part`` [1/s], ``slowest_decay_rate``
        (= −max_real_part), ``G_at_max_real_part``, ``routh_condition`` "a > b",
        ``routh_a_gt_b``, ``routh_exact`` (the extra conditions hold, so a > b ⇔
        stable), ``routh_extra_conditions`` (text), ``routh_stable`` (full
        Routh–Hurwitz over the range, equal to ``stable`` up to round-off),
        ``sigma``, ``characteristic_polynomial``.
    """
    p: FJMParams = scenario.params
    g: FJMControllerGains = scenario.controller
    kind = g.effective_sigma
    c1, c2 = (float(v) for v in g.c)
    l1, l2 = (float(v) for v in g.lam)
    a = float(sigma_slope(0.0, c1, l1, kind))
    b = float(sigma_slope(0.0, c2, l2, kind))
    alpha, beta = float(g.alpha), float(g.beta)
    ratio = beta / alpha
    k_over_i = p.K / p.I
    mgl_i = p.m * p.g * p.L / p.I
    t = np.linspace(0.0, REFERENCE_PERIOD, samples)
    x3d = np.asarray(link_reference(t)[0], dtype=float)
    G_all = mgl_i * np.cos(x3d)
    G_sorted = np.sort(G_all)
    max_re_all = _max_real_parts(a, b, k_over_i, ratio, G_sorted)
    i_max = int(np.argmax(max_re_all))
    max_re = float(max_re_all[i_max])
    g_at_max = float(G_sorted[i_max])
    routh_all = bool(np.all(_routh_vector(a, b, k_over_i, ratio, G_sorted)))
    g_min, g_max = float(G_sorted[0]), float(G_sorted[-1])

    def pairs(G: float) -> list[list[float]]:
        r = np.roots(sliding_polynomial(a, b, k_over_i, ratio, G))
        r = r[np.lexsort((r.imag, r.real))]
        return [[float(z.real), float(z.imag)] for z in r]

    kap = k_over_i * ratio
    w_min = k_over_i + g_min
    extra_ok = a > 0.0 and kap > 0.0 and a * w_min + kap * b > 0.0
    return {
        "sigma": str(kind),
        "a": a,
        "b": b,
        "beta_over_alpha": ratio,
        "k_over_i": k_over_i,
        "characteristic_polynomial": "(s + a)(s^2 + K/I + G) + (K/I)(beta/alpha)(s + b)",
        "G_range": [g_min, g_max],
        "x3d_range": [float(x3d.min()), float(x3d.max())],
        "roots": {"G_min": pairs(g_min), "G_max": pairs(g_max)},
        "stable": bool(max_re < 0.0),
        "max_real_part": max_re,
        "slowest_decay_rate": -max_re,
        "G_at_max_real_part": g_at_max,
        "routh_condition": f"a > b: {a:.6g} > {b:.6g}",
        "routh_a_gt_b": bool(a > b),
        "routh_exact": bool(extra_ok),
        "routh_extra_conditions": (
            "a > b is exact here: a > 0, beta/alpha > 0 and a(K/I + G) + (K/I)(beta/alpha) b > 0"
            " over the range"
            if extra_ok
            else "a > b is NOT sufficient here: needs a > 0, beta/alpha > 0 and "
            "a(K/I + G) + (K/I)(beta/alpha) b > 0, which fails over the range"
        ),
        "routh_stable": bool(routh_all),
    }


# --------------------------------------------------------------------------- model error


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

_ERROR_TITLES = {"m": "link-mass", "K": "spring-stiffness"}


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
            rate = np.minimum(rate, -_max_real_parts(ca, cb, k_over_i, cr, G))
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


# --------------------------------------------------------------------------- boundary layer


def boundary_layer(gains: FJMControllerGains, dt: float = DEFAULT_DT) -> dict[str, Any]:
    """Stability of the sampled reaching law inside the boundary layer |S| < φ.

    Inside the layer sat(S/φ) = S/φ, so with the effort held over a sample:

    * PBHSMC: Ṡ = −α(k1 + k2) S/φ ⇒ S_{k+1} ≈ (1 − ρ) S_k, ρ = α(k1 + k2)·dt/φ;
    * HSMC:   Ṡ = −(k1/φ + k2) S   ⇒ ρ = (k1/φ + k2)·dt.

    Stable iff 0 < ρ < 2; for 1 ≤ ρ < 2 S alternates sign every sample (chattering).
    The estimate's one-sample delay (docs/design.md §3) makes ρ < 2 necessary, not sufficient.

    Returns
    -------
    dict
        ``ratio``, ``stable`` (ratio < 2), ``monotone`` (ratio < 1), ``formula``,
        ``controller``, ``dt``, ``phi``, ``rate`` (ρ/dt [1/s]).
    """
    k1, k2, phi, alpha = float(gains.k1), float(gains.k2), float(gains.phi), float(gains.alpha)
    if gains.kind == "pbhsmc":
        rate = alpha * (k1 + k2) / phi
        formula = "alpha*(k1 + k2)*dt/phi"
    else:
        rate = k1 / phi + k2
        formula = "(k1/phi + k2)*dt"
    ratio = rate * dt
    return {
        "controller": str(gains.kind),
        "formula": formula,
        "ratio": ratio,
        "rate": rate,
        "stable": bool(0.0 < ratio < 2.0),
        "monotone": bool(0.0 < ratio < 1.0),
        "dt": dt,
        "phi": phi,
    }


def usv_boundary_layer(gains: USVControllerGains, dt: float = DEFAULT_DT) -> dict[str, Any]:
    """Sampled reaching laws of the USV: Ṡ1 = −k2 S1 − k1 sat(S1/φ), Ṡ2 likewise (k4, k3).

    Inside the layer Ṡ1 = −(k1/φ + k2) S1, so ρ1 = (k1/φ + k2)·dt and
    ρ2 = (k3/φ + k4)·dt; stable iff ρ < 2 (the HSMC derivation).
    """
    phi = float(gains.phi)
    r1 = (float(gains.k1) / phi + float(gains.k2)) * dt
    r2 = (float(gains.k3) / phi + float(gains.k4)) * dt
    return {
        "formula": {"S1 (tau_r)": "(k1/phi + k2)*dt", "S2 (tau_u)": "(k3/phi + k4)*dt"},
        "ratios": {"S1": r1, "S2": r2},
        "ratio": max(r1, r2),
        "stable": bool(0.0 < r1 < 2.0 and 0.0 < r2 < 2.0),
        "monotone": bool(0.0 < r1 < 1.0 and 0.0 < r2 < 1.0),
        "dt": dt,
        "phi": phi,
    }


def sampled_boundary_layer(
    gains: FJMControllerGains | USVControllerGains, dt: float
) -> dict[str, Any]:
    """:func:`boundary_layer` (FJM) or :func:`usv_boundary_layer` (USV) at period ``dt``.

    Used by the controller node with the sample period it actually receives
    (docs/design.md §7.1): a localisation node's 50 Hz odometry gives ``dt`` = 20 ms.
    """
    if isinstance(gains, USVControllerGains):
        return usv_boundary_layer(gains, dt)
    return boundary_layer(gains, dt)


# --------------------------------------------------------------------------- USV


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


# --------------------------------------------------------------------------- combined


def check_gains(
    scenario: Scenario,
    rate: float | None = None,
    model_rel: float = MODEL_ERROR,
    region_peak: float | None = None,
) -> dict[str, Any]:
    """All the docs/design.md §5 checks of a scenario.

    FJM: ``{"model", "scenario", "spr", "sliding_dynamics", "boundary_layer",
    "model_error", "ok"}``; ``model_error`` ({"m": ..., "K": ...} of :func:`model_error`)
    is information and does not count in ``ok``, nor do ``model_error_region`` and
    ``model_error_layer``.
    USV: ``{"model", "scenario", "singular_horizon", "boundary_layer", "ok"}``.
    ``ok`` is true when every hard check passes; the SPR violation counts for the
    PBSMO (whose proof needs Lemma 3; the paper's observer gains fail it) and is shown
    for information only for the conventional SMO.

    Parameters
    ----------
    scenario : FJMScenario or USVScenario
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
    """
    dt = float(scenario.run.dt) if rate is None else 1.0 / float(rate)
    if not isinstance(scenario, (FJMScenario, USVScenario)):
        raise ValueError(CLASS1_OFFLINE_ONLY)
    if region_peak is not None and not isinstance(scenario, FJMScenario):
        raise ValueError("the model-error region is an FJM analysis; this is a vessel scenario")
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


def _wrap(lines: list[str]) -> str:
    """Join lines, wrapping those wider than RENDER_WIDTH under their own indent."""
    out: list[str] = []
    for line in lines:
        if len(line) <= RENDER_WIDTH:
            out.append(line)
            continue
        indent = " " * (len(line) - len(line.lstrip()))
        out += textwrap.wrap(
            line.strip(),
            RENDER_WIDTH,
            initial_indent=indent,
            subsequent_indent=indent + "   ",
            break_on_hyphens=False,
        )
    return "\n".join(out) + "\n"


def _verdict(ok: bool, warn: bool = False) -> str:
    if not ok:
        return "FAIL"
    return "WARNING" if warn else "PASS"


def _roots_text(roots: list[list[float]]) -> str:
    out = []
    for re, im in roots:
        if abs(im) < 1e-12:
            out.append(f"{re:.4g}")
        else:
            out.append(f"{re:.4g}{'+' if im >= 0 else '-'}{abs(im):.4g}j")
    return ", ".join(out)


def _model_error_lines(me: dict[str, Any]) -> list[str]:
    """One :func:`model_error` part of :func:`render_check_gains`."""
    ok = bool(me["holds_layer"] and me["within_band"] and me["loop_stable"])
    name = me["parameter"]
    shares = " and ".join(
        f"{sh:.3g} at w = {om:g} rad/s" for sh, om in zip(me["share"], me["frequencies"])
    )
    text = (
        f"Information only, not counted in overall. The error adds {me['term']} to dS/dt; "
        f"S stays in |S| <= phi only if {me['switching_formula']}: {me['switching']:.4g} "
        f"against {me['switching_needed']:.4g} needed "
        f"({'holds' if me['holds_layer'] else 'does NOT hold'}). With {name} "
        f"x{me['worst_factor']:g} the motor angle the link needs moves by up to "
        f"{me['reference_shift']:.3g} rad, and with S in the layer (rate kappa = "
        f"{me['layer_rate']:.4g} 1/s, c = {me['coupling_text']} = {me['coupling']:.4g}) "
        "the link keeps "
        f"|H(jw)| = (K/I)|(jw + a)(jw + kappa) + (K/I)c + q1|/|D(jw)| of it ({shares}; "
        "docs/offline.md): about "
        f"{me['link_error']:.3g} rad "
        f"of link error against the 2 % band of {me['band']:.3g} rad "
        f"({'within' if me['within_band'] else 'OUTSIDE'}). The loop with the error, "
        "D(s) = (s + kappa)p(s) + q1(s^2 + w) + (K/I)(q2 - q1), "
        + (
            f"decays at {me['loop_decay_rate']:.3g} 1/s at the slowest ({name} "
            f"x{me['loop_factor']:g})."
            if me["loop_stable"]
            else f"GROWS at {-me['loop_decay_rate']:.3g} 1/s with {name} x{me['loop_factor']:g}."
        )
    )
    lines = [
        f"[{_verdict(True, not ok)}] {_ERROR_TITLES[name]} error of +-{100.0 * me['rel']:g} % "
        f"({name}; plant only; linearised, true states)",
        *textwrap.wrap(text, RENDER_WIDTH, initial_indent="  ", subsequent_indent="  "),
    ]
    if not me["holds_layer"]:
        raise_what = "k1 + k2*phi" if me["controller"] == "hsmc" else "k1 + k2"
        lines.append(
            "  -> outside the layer the reaching law cannot hold S and the link may be lost: "
            f"raise {raise_what}."
        )
    if not me["loop_stable"]:
        lines.append(
            "  -> the error's term in dS/dt feeds the spring deflection back into S and the loop "
            "grows: the link is lost (raise a = sigma1'(0), or lower phi for a faster layer)."
        )
    if not me["within_band"]:
        lines.append(
            "  -> the nominal feed-forward leaves this error on the link; a smaller share needs "
            "(beta/alpha)*b large against a*(K + m g L cos x3d)/K (and a > b), which the "
            "first command pays for (docs/studies.md)."
        )
    return lines


def _region_lines(rg: dict[str, Any]) -> list[str]:
    """The :func:`model_error_region` part of :func:`render_check_gains`."""
    head = (
        f"[INFO] fastest sliding dynamics with {' and '.join(rg['parameters'])} off by "
        f"+-{100.0 * rg['rel']:g} % under a {rg['peak']:g} N·m first command (linearised, "
        "true states)"
    )
    text = (
        f"On a {rg['points']}^3 grid of linear-sigma gains (a, b, beta/alpha), with k1 + k2 the "
        "least that holds the layer against each error, "
    )
    best = rg["fastest"]
    if best is None:
        text += (
            "no gain set keeps the link error within the 2 % band with a > b and |u_0| within "
            "the budget."
        )
    else:
        text += (
            f"{rg['kept']} keep the link error within the 2 % band ({rg['band']:.3g} rad) with "
            f"a > b and |u_0| <= {rg['peak']:g} N·m. All of them have a <= {rg['max_a']:.3g}. "
            f"The fastest (a = {best['a']:.3g}, b = {best['b']:.3g}, beta/alpha = "
            f"{best['beta_over_alpha']:.3g}, k1 + k2 = {best['k']:.3g}, u_0 = "
            f"{best['first_command']:.3g} N·m) decays at {best['decay_rate']:.3g} 1/s (time "
            f"constant {1.0 / best['decay_rate']:.3g} s)."
        )
    wrapped = textwrap.wrap(text, RENDER_WIDTH, initial_indent="  ", subsequent_indent="  ")
    return [head, *wrapped]


def _layer_lines(ly: dict[str, Any], held: dict[str, Any] | None) -> list[str]:
    """The boundary-layer scan of :func:`model_error_region` in :func:`render_check_gains`."""
    rates = ly["layer_rates"]
    head = (
        f"[INFO] the same with S in a boundary layer of rate kappa = alpha(k1 + k2)/phi from "
        f"{rates[0]:g} to {rates[-1]:g} 1/s (linearised, true states)"
    )
    text = (
        f"On a {ly['points']}^3 grid times {len(rates)} layer rates (phi = alpha(k1 + k2)/kappa; "
        "a layer wider than |S0| pays kappa |S0|/alpha in u_0 instead of k1 + k2), "
    )
    best = ly["fastest"]
    if best is None:
        text += "no gain set keeps the link error within the 2 % band within the budget."
    else:
        text += (
            f"{ly['kept']} keep the link error within the band, all with kappa >= "
            f"{ly['min_layer_rate']:.4g} 1/s. The fastest (a = {best['a']:.3g}, b = "
            f"{best['b']:.3g}, beta/alpha = {best['beta_over_alpha']:.3g}, kappa = "
            f"{best['layer_rate']:.4g} 1/s) decays at {best['decay_rate']:.3g} 1/s"
        )
        if held is not None and held["fastest"] is not None:
            faster = best["decay_rate"] > held["fastest"]["decay_rate"]
            text += (
                f", {'faster' if faster else 'no faster'} than with S held at 0 "
                f"({held['fastest']['decay_rate']:.3g} 1/s)."
            )
        else:
            text += "."
    wrapped = textwrap.wrap(text, RENDER_WIDTH, initial_indent="  ", subsequent_indent="  ")
    return [head, *wrapped]


def render_check_gains(report: dict[str, Any]) -> str:
    """A person-readable, multi-line explanation of a :func:`check_gains` report."""
    lines: list[str] = []
    if "singular_horizon" in report:  # the USV's analysis
        sh = report["singular_horizon"]
        bl = report["boundary_layer"]
        within = bool(sh["within_duration"])
        t_s = sh["time_to_singular"]
        lines.append(f"USV gain analysis (design.md §5), scenario {report.get('scenario', '?')}")
        lines.append("")
        lines.append(f"[{_verdict(not within)}] singular horizon of tau_r (Eq. 55)")
        lines.append(
            f"  1/(alpha*z1 - beta) is singular at z1 = beta/alpha = {sh['z1_singular']:.6g} m."
        )
        t_txt = "never" if t_s is None else f"at t = {t_s:.6g} s"
        lines.append(
            f"  The reference z1d = {sh['z1d_rate']:.4g}*t reaches it {t_txt}; run duration "
            f"{sh['duration']:g} s: {'INSIDE the run' if within else 'outside the run'}."
        )
        lines.append(
            "  Near it tau_r grows without bound; keep beta/alpha far beyond the distance "
            "travelled (raise beta or lower alpha) or stop before it."
        )
        lines.append("")
        rs = bl["ratios"]
        lines.append(f"[{_verdict(bl['stable'], not bl['monotone'])}] discrete boundary layer")
        lines.append(
            "  Inside |S| < phi the sampled reaching law contracts S by (1 - rho) per sample;"
        )
        lines.append(f"  stable iff rho < 2 (dt = {bl['dt']:g} s, phi = {bl['phi']:g}).")
        lines.append(
            f"  S1 (tau_r): rho = (k1/phi + k2)*dt = {rs['S1']:.4g};  "
            f"S2 (tau_u): rho = (k3/phi + k4)*dt = {rs['S2']:.4g}."
        )
        if not bl["stable"]:
            lines.append("  -> lower k2/k4, widen phi or sample faster.")
        lines.append("")
        lines.append(f"overall: {'PASS' if report['ok'] else 'FAIL'}")
        return _wrap(lines)

    spr = report["spr"]
    sd = report["sliding_dynamics"]
    bl = report["boundary_layer"]
    lines.append(f"FJM gain analysis (docs/design.md §5), scenario {report.get('scenario', '?')}")
    lines.append("")
    lines.append(f"[{_verdict(spr['satisfied'])}] observer SPR condition (Lemma 3)")
    lines.append(
        "  H1 = (mu1 s + mu2)/(s^2 + eta1 s + eta2), H2 = (mu3 s + mu4)/(s^2 + eta3 s + eta4)"
    )
    lines.append("  must be strictly positive real: 0 < mu2 < mu1*eta1 and 0 < mu4 < mu3*eta3.")
    lines.append(f"  ({spr['applies_to']}.)")
    for i, (cond, marg) in enumerate(zip(spr["conditions"], spr["margins"])):
        ok = spr["channels"][i]
        lines.append(f"  H{i + 1}: {cond}  margin {marg:+.4g}  {'ok' if ok else 'VIOLATED'}")
    for i in range(2):
        lines.append(
            f"  H{i + 1}: min Re H(jw) over 0 <= w <= {spr['omega_max']:.4g} rad/s = "
            f"{spr['min_re_h'][i]:+.4g} at w = {spr['omega_at_min'][i]:.4g} rad/s"
            + (
                f" (Re H < 0 above w = {spr['re_h_zero_crossing'][i]:.4g} rad/s)"
                if spr["re_h_zero_crossing"][i] is not None
                else ""
            )
        )
    if not all(spr["hurwitz"]):
        lines.append("  denominators not Hurwitz: every eta must be > 0.")
    if not spr["satisfied"]:
        lines.append(
            "  -> the Lyapunov/passivity proof of the observer does not apply; lower mu2 (mu4)"
            " below mu1*eta1 (mu3*eta3) or raise mu1, eta1 (mu3, eta3)"
            " (config/fjm_pbsmo_pbhsmc_spr.yaml halves the bound)."
        )
    lines.append("")
    slow = bool(sd["stable"] and sd["slowest_decay_rate"] < SLOW_DECAY_RATE)
    lines.append(f"[{_verdict(sd['stable'], slow)}] linearised sliding dynamics on S = 0")
    lines.append(f"  {sd['characteristic_polynomial']} = 0,")
    lines.append(
        f"  a = sigma1'(0) = {sd['a']:.4g}, b = sigma2'(0) = {sd['b']:.4g} ({sd['sigma']}), "
        f"beta/alpha = {sd['beta_over_alpha']:.4g}, K/I = {sd['k_over_i']:.4g},"
    )
    lines.append(
        f"  G = (m g L/I) cos x3d in [{sd['G_range'][0]:.4g}, {sd['G_range'][1]:.4g}] 1/s^2 "
        f"along the reference (x3d in [{sd['x3d_range'][0]:.3g}, {sd['x3d_range'][1]:.3g}] rad)."
    )
    lines.append(f"  roots at G min: {_roots_text(sd['roots']['G_min'])}")
    lines.append(f"  roots at G max: {_roots_text(sd['roots']['G_max'])}")
    lines.append(
        f"  max real part {sd['max_real_part']:+.4g} 1/s: slowest decay rate "
        f"{sd['slowest_decay_rate']:.4g} 1/s (time constant "
        + (
            f"{1.0 / sd['slowest_decay_rate']:.3g} s)."
            if sd["slowest_decay_rate"] > 0
            else "none: a mode grows)."
        )
    )
    lines.append(
        f"  Routh: {sd['routh_condition']} ({'holds' if sd['routh_a_gt_b'] else 'fails'});"
    )
    lines.append(f"  {sd['routh_extra_conditions']}.")
    if not sd["stable"]:
        lines.append("  -> make a = sigma1'(0) larger than b = sigma2'(0) (raise c1*lambda1).")
    elif slow:
        lines.append(
            "  -> slow: errors on S = 0 decay as exp(-rate*t) (time constant > 5 s);"
            " raise a and beta/alpha for faster settling."
        )
    lines.append("")
    lines.append(f"[{_verdict(bl['stable'], not bl['monotone'])}] discrete boundary layer")
    lines.append(
        "  Inside |S| < phi the sampled reaching law contracts S by (1 - rho) per sample;"
    )
    lines.append(
        f"  {bl['controller']}: rho = {bl['formula']} = {bl['ratio']:.4g} "
        f"(dt = {bl['dt']:g} s, phi = {bl['phi']:g}); stable iff rho < 2, "
        "no sign alternation iff rho < 1."
    )
    if not bl["stable"]:
        lines.append("  -> lower k1 + k2 (or alpha), widen phi or sample faster.")
    elif not bl["monotone"]:
        lines.append("  -> S alternates sign each sample (chattering); aim for rho < 1.")
    lines.append("")
    for est in report.get("model_error", {}).values():
        lines += _model_error_lines(est)
        lines.append("")
    if "model_error_region" in report:
        lines += _region_lines(report["model_error_region"])
        lines.append("")
    if "model_error_layer" in report:
        lines += _layer_lines(report["model_error_layer"], report.get("model_error_region"))
        lines.append("")
    lines.append(f"overall: {'PASS' if report['ok'] else 'FAIL'}")
    return _wrap(lines)
