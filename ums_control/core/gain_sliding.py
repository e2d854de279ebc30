"""Linearised sliding dynamics on S = 0 about the reference (docs/design.md §5).

* :func:`sliding_dynamics` — the FJM's closed form, (s + a)(s² + K/I + G) + (K/I)(β/α)(s + b)
  = 0, G = (m g L/I) cos x3d, over the range of G the reference visits;
* :func:`class1_sliding_dynamics` — any system of class (1): the same polynomial from the
  Jacobian of f2 along the reference, (s + a)(s² + w) + κ·(β/α)·(s + b) = 0 with
  κ = ∂f2/∂x1 and w = −∂f2/∂x3 (the FJM's is κ = K/I, w = K/I + G);
* :func:`sliding_polynomial`, :func:`max_real_root` — the polynomial and its slowest root,
  vectorised (also used by the model-error analysis and the tuner).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from .controllers import FJMControllerGains
from .fjm import FJMParams, link_reference
from .integral import refuse_integral
from .potentials import sigma_slope
from .scenario import FJMScenario

if TYPE_CHECKING:
    from .class1_sim import Class1Scenario

REFERENCE_PERIOD = 4.0 * math.pi
"""Period of x3d = 0.5 sin t + sin 0.5t [s]."""

SLOW_DECAY_RATE = 0.2
"""Sliding dynamics slower than this [1/s] (time constant > 5 s) get a WARNING."""

__all__ = [
    "REFERENCE_PERIOD",
    "SLOW_DECAY_RATE",
    "class1_sliding_dynamics",
    "max_real_parts",
    "max_real_root",
    "sliding_dynamics",
    "sliding_polynomial",
]


def jacobian_polynomial(
    a: Any, b: Any, kappa: Any, ratio: Any, w: Any, p: Any = 0.0, q: Any = 0.0
) -> list[Any]:
    """Coefficients (highest first) of (s² − q s + w)(s + a) + (β/α)(κ + p s)(s + b).

    = s³ + (a − q + r p) s² + (w − a q + r κ + r p b) s + (a w + r κ b), r = β/α: the
    sliding dynamics on S = 0 of a class-(1) system linearised about the reference, with
    κ = ∂f2/∂x1, p = ∂f2/∂x2, w = −∂f2/∂x3, q = ∂f2/∂x4 there
    (:func:`class1_sliding_dynamics`). p = q = 0 (f2 depends on neither velocity) is
    docs/design.md §5's (s + a)(s² + w) + κ r (s + b); arguments broadcast.
    """
    rk = ratio * kappa
    rp = ratio * p
    return [1.0, a - q + rp, w - a * q + rk + rp * b, a * w + rk * b]


def sliding_polynomial(a: Any, b: Any, k_over_i: float, ratio: Any, G: Any) -> list[Any]:
    """Coefficients (highest power first) of (s + a)(s² + K/I + G) + (K/I)(β/α)(s + b).

    = s³ + a s² + (w + κ) s + (a w + κ b) with w = K/I + G, κ = (K/I)(β/α); arguments
    broadcast.
    """
    w = k_over_i + G
    kap = k_over_i * ratio
    return [1.0, a, w + kap, a * w + kap * b]


def max_real_root(coeffs: Sequence[Any]) -> npt.NDArray[np.float64]:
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


def max_real_parts(a: Any, b: Any, k_over_i: float, ratio: Any, G: Any) -> npt.NDArray[np.float64]:
    """Largest real part of the roots of the sliding polynomial (vectorised, broadcasting).

    ``a``, ``b``, ``ratio`` and ``G`` broadcast against each other.
    """
    return max_real_root(sliding_polynomial(a, b, k_over_i, ratio, G))


def routh_vector(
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
    refuse_integral(scenario.controller, "the sliding-dynamics check (docs/design.md §5)")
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
    max_re_all = max_real_parts(a, b, k_over_i, ratio, G_sorted)
    i_max = int(np.argmax(max_re_all))
    max_re = float(max_re_all[i_max])
    g_at_max = float(G_sorted[i_max])
    routh_all = bool(np.all(routh_vector(a, b, k_over_i, ratio, G_sorted)))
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


def _sign_text(v: npt.NDArray[np.float64]) -> str:
    """``positive``, ``negative``, or ``changes sign`` (zero somewhere included)."""
    if bool(np.all(v > 0.0)):
        return "positive"
    if bool(np.all(v < 0.0)):
        return "negative"
    return "changes sign"


def _root_pairs(coeffs: Sequence[Any]) -> list[list[float]]:
    """Roots of one polynomial as [re, im] pairs, sorted by real then imaginary part."""
    r = np.roots([float(c) for c in coeffs])
    r = r[np.lexsort((r.imag, r.real))]
    return [[float(z.real), float(z.imag)] for z in r]


def class1_sliding_dynamics(scenario: Class1Scenario, *, samples: int = 4001) -> dict[str, Any]:
    """Linearised sliding dynamics on S = 0 of a class-(1) system (docs/design.md §5).

    On S = α s1 + β s2 = 0 with true states, s1 = ė1 + σ1(e1), s2 = ė3 + σ2(e3), and
    f2 linearised about the reference (e = x − x_d),
    ë3 = κ e1 + p ė1 − w e3 + q ė3 with κ = ∂f2/∂x1, p = ∂f2/∂x2, w = −∂f2/∂x3,
    q = ∂f2/∂x4 (SymPy's Jacobian of the file's f2, :meth:`Class1Model.jacobian`), and
    ė1 + a e1 = −r(ė3 + b e3), r = β/α, a = σ1′(0), b = σ2′(0). With p = q = 0:

        (s + a)(s² + w) + κ·r·(s + b) = 0,

    s³ + a s² + (w + κ r) s + (a w + κ r b), Hurwitz (Routh) iff a > 0,
    κ·r·(a − b) > 0 and a·w + κ·r·b > 0. So with a > b, β/α must have κ's sign: β > 0
    where the coupling κ is positive (FJM: κ = K/I, w = K/I + (m g L/I) cos x3d, the
    closed form of :func:`sliding_dynamics`), β < 0 where it is negative (the ball and
    beam, κ = −B G cos x1). κ and w are frozen at each time sampled over one period of
    the reference when SymPy finds one within the run (:meth:`Class1Model.
    reference_period`; ``samples`` points, as the FJM's), else at the run's own samples
    t = k·dt over [0, T]. The verdict is this polynomial's (docs/design.md §5); where
    f2 depends on x2 or x4 along the reference the full Jacobian's polynomial
    (:func:`jacobian_polynomial`) is reported beside it, for information.

    Returns
    -------
    dict
        ``sigma``, ``a``, ``b``, ``beta_over_alpha``, ``characteristic_polynomial``,
        ``window`` ("one period" | "the run"), ``t_range`` [s], ``samples``,
        ``kappa_range``, ``kappa_sign`` ("positive" | "negative" | "changes sign"),
        ``w_range`` (in the model's units, 1/s² for angles), ``roots`` {"w_min",
        "w_max", "slowest"}: [[re, im], ...], ``stable`` (all roots Re < 0 along the
        reference), ``max_real_part`` [1/s], ``slowest_decay_rate``,
        ``t_at_max_real_part`` [s], ``routh_coupling`` (κ r (a − b) > 0 throughout),
        ``routh_constant`` (a w + κ r b > 0 throughout), ``routh_stable`` (both and
        a > 0), ``routh_condition`` (text), ``beta_sign_needed`` ("positive" |
        "negative" | None when κ changes sign or a = b), ``beta_sign_ok``,
        ``velocity_terms`` {"df2_dx2", "df2_dx4"}: max |·| along the reference,
        ``full_jacobian_max_real_part`` [1/s] (None when both are 0).

    Raises
    ------
    ValueError
        The Jacobian of f2 is not finite somewhere along the reference (the time named).
    """
    model = scenario.model
    g: FJMControllerGains = scenario.controller
    kind = g.effective_sigma
    c1, c2 = (float(v) for v in g.c)
    l1, l2 = (float(v) for v in g.lam)
    a = float(sigma_slope(0.0, c1, l1, kind))
    b = float(sigma_slope(0.0, c2, l2, kind))
    alpha, beta = float(g.alpha), float(g.beta)
    ratio = beta / alpha
    run = scenario.run
    period = model.reference_period
    t: npt.NDArray[np.float64]
    if period is not None and 0.0 < period <= run.duration:
        t, window = np.linspace(0.0, period, samples), "one period"
    else:
        t, window = np.arange(run.steps + 1, dtype=float) * run.dt, "the run"
    with np.errstate(all="ignore"):
        _, d2 = model.jacobian(t)
    kappa, p, w, q = (np.asarray(d2[i], dtype=float) for i in (0, 1, 2, 3))
    w = -w
    finite = np.isfinite(kappa) & np.isfinite(p) & np.isfinite(w) & np.isfinite(q)
    if not finite.all():
        k = int(np.argmin(finite))
        raise ValueError(
            f"the Jacobian of f2 is undefined along the reference at t = {t[k]:.6g} s"
        )
    coeffs = jacobian_polynomial(a, b, kappa, ratio, w)
    max_re_all = max_real_root(coeffs)
    i_max = int(np.argmax(max_re_all))
    max_re = float(max_re_all[i_max])
    kr = kappa * ratio
    coupling_ok = bool(np.all(kr * (a - b) > 0.0))
    constant_ok = bool(np.all(a * w + kr * b > 0.0))
    sign = _sign_text(kappa)
    needed: str | None = None
    if sign != "changes sign" and a != b:
        signs = (1.0 if sign == "positive" else -1.0) * math.copysign(1.0, a - b)
        needed = "positive" if signs * math.copysign(1.0, alpha) > 0.0 else "negative"
    moving = {"df2_dx2": float(np.max(np.abs(p))), "df2_dx4": float(np.max(np.abs(q)))}
    full: float | None = None
    if any(moving.values()):
        full = float(np.max(max_real_root(jacobian_polynomial(a, b, kappa, ratio, w, p, q))))

    def at(i: int) -> list[list[float]]:
        return _root_pairs([np.broadcast_to(c, t.shape)[i] for c in coeffs])

    return {
        "sigma": str(kind),
        "a": a,
        "b": b,
        "beta_over_alpha": ratio,
        "characteristic_polynomial": "(s + a)(s^2 + w) + kappa*(beta/alpha)*(s + b)",
        "window": window,
        "t_range": [float(t[0]), float(t[-1])],
        "samples": int(t.size),
        "kappa_range": [float(kappa.min()), float(kappa.max())],
        "kappa_sign": sign,
        "w_range": [float(w.min()), float(w.max())],
        "roots": {
            "w_min": at(int(np.argmin(w))),
            "w_max": at(int(np.argmax(w))),
            "slowest": at(i_max),
        },
        "stable": bool(max_re < 0.0),
        "max_real_part": max_re,
        "slowest_decay_rate": -max_re,
        "t_at_max_real_part": float(t[i_max]),
        "routh_condition": (
            "kappa*(beta/alpha)*(a - b) > 0 and a*w + kappa*(beta/alpha)*b > 0 along the reference"
        ),
        "routh_coupling": coupling_ok,
        "routh_constant": constant_ok,
        "routh_stable": bool(a > 0.0 and coupling_ok and constant_ok),
        "beta_sign_needed": needed,
        "beta_sign_ok": bool(needed is not None and (beta > 0.0) == (needed == "positive")),
        "velocity_terms": moving,
        "full_jacobian_max_real_part": full,
    }
