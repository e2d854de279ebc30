"""Velocity observers for the FJM: conventional SMO (Eq. 4) and PBSMO (Eqs. 22-24).

Both take the measured output y = (x1, x3) (Eq. 3) and the applied effort u, and
estimate the full state x̂ = (x̂1, x̂2, x̂3, x̂4). Notation: x̃ = x − x̂ (true minus
estimate; only x̃1 = y1 − x̂1 and x̃3 = y2 − x̂3 are available). The sgn function
stays discontinuous in both observers (Sec. 5.1). Discretisation: explicit Euler
(docs/design.md §3, step 3).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ._ops import Real, sgn, sin
from .fjm import FJMParams, f1, f2

ObserverKind = Literal["smo", "pbsmo"]
OBSERVER_KINDS: tuple[str, ...] = ("smo", "pbsmo")
Estimate = tuple[Real, Real, Real, Real]


@dataclass(frozen=True)
class ObserverGains:
    """Observer gains (Sec. 5.1; docs/design.md §1.2).

    Attributes
    ----------
    kind : {"smo", "pbsmo"}
    eta : tuple of 4
        Luenberger gains η1..η4 [1/s, 1/s², 1/s, 1/s²].
    mu : tuple of 4
        Sliding-term gains μ1..μ4.
    w_bar : tuple of 2
        Bounds w̄1, w̄2 of Eqs. 14-15 (PBSMO only).
    gamma : tuple of 2
        γ1, γ2 > 0 of Eqs. 23-24 (PBSMO only; not given by the paper).
    r_amplitude : tuple of 2
        Amplitudes of the fictitious inputs r1 = a1 sin t, r2 = a2 sin t (PBSMO only).
    disturbance_gain : tuple of 2
        ℓ1, ℓ2 [1/s³] of the disturbance estimates d̂̇1 = ℓ1·x̃1, d̂̇2 = ℓ2·x̃3 — an
        extension (not in the paper), docs/design.md §1.6
        (:mod:`~ums_control.core.disturbance_observer`); (0, 0), the default, is the paper's
        observer.
    """

    kind: ObserverKind = "pbsmo"
    eta: tuple[Real, Real, Real, Real] = (0.55, 0.21, 0.44, 0.65)
    mu: tuple[Real, Real, Real, Real] = (0.2, 0.88, 0.12, 0.28)
    w_bar: tuple[Real, Real] = (0.3, 0.5)
    gamma: tuple[Real, Real] = (0.1, 0.1)
    r_amplitude: tuple[Real, Real] = (0.1, 0.05)
    disturbance_gain: tuple[Real, Real] = (0.0, 0.0)

    @property
    def disturbance(self) -> bool:
        """The disturbance-observer extension is on (some ℓ ≠ 0, docs/design.md §1.6)."""
        return any(bool(np.any(np.asarray(v) != 0.0)) for v in self.disturbance_gain)


def observer_rhs(
    xh: Estimate, y1: Real, y3: Real, u: Real, t: float, gains: ObserverGains, p: FJMParams
) -> Estimate:
    """Observer right-hand side x̂̇ = F(x̂, y, u, t).

    ``smo``: Eq. 4, x̂̇_i = (model) + η_i x̃ + μ_i sgn x̃.
    ``pbsmo``: Eq. 22 with v1, v2 of Eqs. 23-24,
    v1 = −(w̄1 + γ1) sgn x̃1 + r1(t), v2 = −(w̄2 + γ2) sgn x̃3 + r2(t),
    x̂̇_i = (model) + η_i x̃ − μ_i v.

    Parameters
    ----------
    xh : tuple of 4
        Current estimate x̂.
    y1, y3 : float or ndarray
        Measured motor and link angles [rad].
    u : float or ndarray
        Effort applied over the sample [N·m].
    t : float
        Sample time [s] (for r1, r2).
    """
    x1, x2, x3, x4 = xh
    e1 = y1 - x1
    e3 = y3 - x3
    eta1, eta2, eta3, eta4 = gains.eta
    mu1, mu2, mu3, mu4 = gains.mu
    if gains.kind == "smo":
        v1 = -sgn(e1)
        v2 = -sgn(e3)
    elif gains.kind == "pbsmo":
        st = sin(t)
        v1 = -(gains.w_bar[0] + gains.gamma[0]) * sgn(e1) + gains.r_amplitude[0] * st
        v2 = -(gains.w_bar[1] + gains.gamma[1]) * sgn(e3) + gains.r_amplitude[1] * st
    else:
        raise ValueError(f"unknown observer kind {gains.kind!r}")
    return (
        x2 + eta1 * e1 - mu1 * v1,
        f1(x1, x2, x3, p) + p.input_gain * u + eta2 * e1 - mu2 * v1,
        x4 + eta3 * e3 - mu3 * v2,
        f2(x1, x3, p) + eta4 * e3 - mu4 * v2,
    )


def observer_step(
    xh: Estimate,
    y1: Real,
    y3: Real,
    u: Real,
    t: float,
    dt: float,
    gains: ObserverGains,
    p: FJMParams,
) -> Estimate:
    """One explicit-Euler step x̂_{k+1} = x̂_k + dt·F(x̂_k, y_k, u_k, t_k) (docs/design.md §3)."""
    d = observer_rhs(xh, y1, y3, u, t, gains, p)
    return (xh[0] + dt * d[0], xh[1] + dt * d[1], xh[2] + dt * d[2], xh[3] + dt * d[3])
