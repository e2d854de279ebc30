"""Lemma 3's SPR condition of the observer gains (docs/design.md §5).

:func:`spr_analysis` checks 0 < μ2 < μ1 η1 and 0 < μ4 < μ3 η3 and computes the minimum of
Re H_i(jω) for H1 = (μ1 s + μ2)/(s² + η1 s + η2), H2 = (μ3 s + μ4)/(s² + η3 s + η4),
exactly (stationary points of a rational function of ω²). The observer's laws are the
same for every system of class (1), so is this check.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .gain_layer import DEFAULT_DT
from .observers import ObserverGains

__all__ = ["re_h", "spr_analysis"]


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
