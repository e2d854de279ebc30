"""The FJM loop with a plant-only model error in m or K, linearised (docs/design.md §5).

* :func:`link_share` — the link's share of a motor-reference error at a frequency, with
  S in the boundary layer (docs/notes/model-error.md);
* :func:`error_loop_polynomial` — that loop's characteristic polynomial;
* the true plant on either side of an m or K error and the extra Ṡ term it makes, used by
  :func:`~ums_control.core.gain_model_error.model_error` and
  :func:`~ums_control.core.gain_model_region.model_error_region`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from .fjm import FJMParams
from .gain_sliding import max_real_parts, max_real_root, sliding_polynomial

REFERENCE_FREQUENCIES = (0.5, 1.0)
"""Angular frequencies of x3d = 0.5 sin t + sin 0.5t [rad/s]."""
__all__ = [
    "MODEL_PARAMETERS",
    "REFERENCE_FREQUENCIES",
    "ModelParameter",
    "error_loop_polynomial",
    "link_share",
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
