"""The sampled reaching law inside the boundary layer |S| < φ (docs/design.md §5).

* :func:`boundary_layer` — the FJM's (and a class-(1) system's) PBHSMC / HSMC law;
* :func:`usv_boundary_layer` — the USV's two surfaces;
* :func:`sampled_boundary_layer` — either, at the period the controller receives.
"""

from __future__ import annotations

from typing import Any

from .controllers import FJMControllerGains
from .usv import USVControllerGains

DEFAULT_DT = 1e-3
"""Sample period used when none is given [s] (docs/design.md §3)."""

__all__ = ["DEFAULT_DT", "boundary_layer", "sampled_boundary_layer", "usv_boundary_layer"]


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
