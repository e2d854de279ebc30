"""Potential functions σ(e; c, λ) and their slopes ζ = dσ/de (Eqs. 30-31, 44-47).

Three kinds (docs/design.md §1.3):

* ``linear``: σ = c·e, ζ = c (Eqs. 30-31, the conventional HSMC surfaces);
* ``saturation``: σ = clip(c·e, -λ, λ), ζ = c where |c·e| < λ else 0 — the case
  form of Eqs. 44-45 (the text's "λ sat(ce, λ)" contradicts it; docs/design.md §1.3);
* ``tanh``: σ = c·tanh(λ·e), ζ = c·λ·(1 - tanh²(λ·e)) (Eqs. 46-47).
"""

from __future__ import annotations

from typing import Any, Literal, get_args

from ._ops import Real, clip, tanh, where

SigmaKind = Literal["linear", "saturation", "tanh"]
SIGMA_KINDS: tuple[str, ...] = get_args(SigmaKind)


def sigma(e: Real, c: Real, lam: Real, kind: SigmaKind) -> Real:
    """Potential slope σ(e; c, λ), the first-layer surface term (Eqs. 39-40).

    Parameters
    ----------
    e : float or ndarray
        Position error [rad] (FJM) or transformed-coordinate error (USV).
    c, lam : float or ndarray
        Gains c > 0 and λ > 0 (λ unused for ``linear``).
    kind : {"linear", "saturation", "tanh"}
        Which potential.
    """
    if kind == "linear":
        return c * e
    if kind == "saturation":
        return clip(c * e, -lam, lam)
    if kind == "tanh":
        return c * tanh(lam * e)
    raise ValueError(f"unknown sigma kind {kind!r}; expected one of {SIGMA_KINDS}")


def sigma_slope(e: Real, c: Real, lam: Real, kind: SigmaKind) -> Real:
    """Slope ζ(e) = dσ/de (the ζ1, ζ2 of Eq. 43 and ∂σ/∂z of Eqs. 55, 59)."""
    if kind == "linear":
        return c + 0.0 * e
    if kind == "saturation":
        ce = c * e
        inside: Any = abs(ce) < lam  # type: ignore[operator]
        return where(inside, c + 0.0 * e, 0.0 * e)
    if kind == "tanh":
        th = tanh(lam * e)
        return c * lam * (1.0 - th * th)
    raise ValueError(f"unknown sigma kind {kind!r}; expected one of {SIGMA_KINDS}")


def sigma_with_slope(e: Real, c: Real, lam: Real, kind: SigmaKind) -> tuple[Real, Real]:
    """(σ(e), ζ(e)) at once, one tanh for both (equals :func:`sigma`, :func:`sigma_slope`)."""
    if kind == "tanh":
        th = tanh(lam * e)
        return c * th, c * lam * (1.0 - th * th)
    return sigma(e, c, lam, kind), sigma_slope(e, c, lam, kind)
