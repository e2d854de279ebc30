"""FJM controllers: conventional HSMC (Eqs. 29-36) and PBHSMC (Theory 3, Eq. 43).

Both act on the estimate: e_i = x̂_i − x_id, f̂ = f(x̂) (docs/design.md §1.3). The discontinuous
sgn(S) is replaced by sat(S/φ) with boundary-layer width φ, as Sec. 5.1 says.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

from ._ops import Real, clip, sat
from .fjm import FJMParams, FJMReference, ReferenceKind, f1, f2, reference
from .potentials import SigmaKind, sigma_with_slope

ControllerKind = Literal["hsmc", "pbhsmc"]
CONTROLLER_KINDS: tuple[str, ...] = ("hsmc", "pbhsmc")


@dataclass(frozen=True)
class FJMControllerGains:
    """Gains of the FJM controllers (Sec. 5.1; docs/design.md §1.3).

    Attributes
    ----------
    kind : {"hsmc", "pbhsmc"}
    sigma : {"linear", "saturation", "tanh"}
        Potential of the PBHSMC surfaces; HSMC always uses ``linear`` (Eqs. 30-31).
    c : tuple of 2
        c1, c2 of σ1(e1), σ2(e3).
    lam : tuple of 2
        λ1, λ2 (YAML key ``lambda``).
    alpha, beta : float
        Second-layer weights, S = α s1 + β s2 (Eqs. 32, 41).
    k1 : float
        Switching gain [rad/s²].
    k2 : float
        Reaching gain (HSMC: [1/s] on S; PBHSMC: adds to k1) — not given by the paper.
    phi : float
        Boundary-layer width φ of sat(S/φ) [rad/s] — not given by the paper.
    effort_limit : float
        Clamp |u| ≤ limit [N·m]; 0 disables (optional, docs/design.md §1.3).
    reference : {"feedforward", "naive"}
        Motor reference x1d (docs/design.md §1.1).
    integral_gain : float
        k_i [1/s²] of the integral surface s2 = e4 + σ2(e3) + k_i·z, ż = e3 — an
        extension (not in the paper), docs/design.md §1.5; 0 (the default) is the paper's law.
    integral_limit : float
        Clamp |k_i·z| ≤ limit [rad/s] (extension, docs/design.md §1.5); 0: no clamp.
    disturbance_compensation : bool
        Use the extended observer's lumped-disturbance estimates (d̂_m, d̂_l): cancel them
        in the equivalent control and move x1d with d̂_l — an extension (not in the paper),
        docs/design.md §1.6; False (the default) is the paper's law.
    disturbance_rate_filter : float
        Bandwidth ω_f [rad/s] of the low-pass on the rate of d̂_l that moves x2d
        (extension, docs/design.md §1.6); 0: no rate (d̂ taken as slowly varying).
    """

    kind: ControllerKind = "pbhsmc"
    sigma: SigmaKind = "tanh"
    c: tuple[Real, Real] = (4.5, 5.0)
    lam: tuple[Real, Real] = (0.47, 0.15)
    alpha: Real = 7.2
    beta: Real = 3.8
    k1: Real = 1.15
    k2: Real = 1.0
    phi: Real = 0.1
    effort_limit: Real = 0.0
    reference: ReferenceKind = "feedforward"
    integral_gain: Real = 0.0
    integral_limit: Real = 0.0
    disturbance_compensation: bool = False
    disturbance_rate_filter: Real = 30.0

    @property
    def integral(self) -> bool:
        """The integral extension is on (k_i ≠ 0 for some run of a batch)."""
        k = self.integral_gain
        if isinstance(k, float | int):
            return k != 0.0
        return bool(np.any(np.asarray(k) != 0.0))

    @property
    def effective_sigma(self) -> SigmaKind:
        """The potential actually used: ``linear`` for HSMC."""
        return "linear" if self.kind == "hsmc" else self.sigma


class FJMControlOutput(NamedTuple):
    """Everything the controller computed at one sample.

    Attributes
    ----------
    u : float or ndarray
        Commanded torque after the optional limit [N·m].
    u_raw : float or ndarray
        Torque before the limit [N·m].
    S, s1, s2 : float or ndarray
        Second- and first-layer sliding variables (Eqs. 39-41).
    e : tuple of 4
        Errors e_i = x̂_i − x_id.
    ref : tuple of 4
        (x1d, x2d, x3d, x4d).
    """

    u: Real
    u_raw: Real
    S: Real
    s1: Real
    s2: Real
    e: tuple[Real, Real, Real, Real]
    ref: tuple[Real, Real, Real, Real]


def fjm_control(
    xh: tuple[Real, Real, Real, Real],
    t: Real,
    gains: FJMControllerGains,
    p: FJMParams,
    desired: FJMReference | None = None,
    z: Real = 0.0,
    d_hat: tuple[Real, Real] | None = None,
    d_hat_rate: Real = 0.0,
) -> FJMControlOutput:
    """Control torque from the estimate ``xh`` at time ``t`` [s].

    ``desired``: the desired state at ``t`` of a commanded reference
    (:func:`~ums_control.core.commanded.fjm_desired`); None (the default) takes the paper's,
    :func:`~ums_control.core.fjm.reference` with ``gains.reference``.

    PBHSMC (Eq. 43, sgn → sat):
    u = −(1/g)[(f̂1 − ẋ2d) + (β/α)(f̂2 − ẋ4d) + ζ1 e2 + (β/α) ζ2 e4 + (k1 + k2) sat(S/φ)],
    giving Ṡ = −α(k1 + k2) sat(S/φ) on the undisturbed plant with true states.

    HSMC (Eqs. 29-36; Eq. 35 is undefined for g2 ≡ 0, so it is derived from
    Ṡ = −k1 sat(S/φ) − k2 S with linear σ, docs/design.md §1.3):
    u = −[α(f̂1 − ẋ2d + c1 e2) + β(f̂2 − ẋ4d + c2 e4) + k1 sat(S/φ) + k2 S] / (α g).

    Integral surface (extension, not in the paper; docs/design.md §1.5), when
    ``gains.integral_gain`` k_i ≠ 0: s2 = e4 + σ2(e3) + k_i·z with ``z`` = ∫e3 dt [rad·s]
    (kept by :class:`~ums_control.core.integral.FJMController`), and both laws gain
    (β/α)·k_i·e3 inside the bracket (HSMC: β·k_i·e3 before the division by α g), the
    term ż = e3 adds to Ṡ, so Ṡ keeps the reaching law above. k_i = 0 runs exactly the
    paper's operations.

    Disturbance compensation (extension, not in the paper; docs/design.md §1.6), when
    ``gains.disturbance_compensation`` and ``d_hat`` = (d̂_m, d̂_l) [N·m], the extended
    observer's lumped disturbances as torques: x1d moves by −d̂_l/K (the flat output of
    f2(x1d, x3d) + d̂2 = ẍ3d with d̂2 = d̂_l/I, d̂ taken as slowly varying: x2d, ẋ2d keep
    §1.1's values), and f̂1 + d̂_m/J, f̂2 + d̂_l/I replace f̂1, f̂2 in both laws.
    """
    r = reference(t, p, gains.reference) if desired is None else desired
    dob = gains.disturbance_compensation and d_hat is not None
    if dob:
        assert d_hat is not None
        r = r._replace(x1d=r.x1d - d_hat[1] / p.K, x2d=r.x2d - d_hat_rate / p.K)
    x1, x2, x3, x4 = xh
    e1 = x1 - r.x1d
    e2 = x2 - r.x2d
    e3 = x3 - r.x3d
    e4 = x4 - r.x4d
    kind = gains.effective_sigma
    c1, c2 = gains.c
    l1, l2 = gains.lam
    sig1, z1 = sigma_with_slope(e1, c1, l1, kind)
    sig2, z2 = sigma_with_slope(e3, c2, l2, kind)
    s1 = e2 + sig1
    s2 = e4 + sig2
    integral = gains.integral
    if integral:
        s2 = s2 + gains.integral_gain * z
    S = gains.alpha * s1 + gains.beta * s2
    f1h = f1(x1, x2, x3, p)
    f2h = f2(x1, x3, p)
    if dob:
        assert d_hat is not None
        f1h = f1h + d_hat[0] / p.J
        f2h = f2h + d_hat[1] / p.I
    g = p.input_gain
    sw = sat(S / gains.phi)
    if gains.kind == "pbhsmc":
        ba = gains.beta / gains.alpha
        u_raw = (
            -(
                (f1h - r.x2d_dot)
                + ba * (f2h - r.x4d_dot)
                + z1 * e2
                + ba * z2 * e4
                + (gains.k1 + gains.k2) * sw
            )
            / g
        )
        if integral:
            u_raw = u_raw - ba * gains.integral_gain * e3 / g
    elif gains.kind == "hsmc":
        u_raw = -(
            gains.alpha * (f1h - r.x2d_dot + c1 * e2)
            + gains.beta * (f2h - r.x4d_dot + c2 * e4)
            + gains.k1 * sw
            + gains.k2 * S
        ) / (gains.alpha * g)
        if integral:
            u_raw = u_raw - gains.beta * gains.integral_gain * e3 / (gains.alpha * g)
    else:
        raise ValueError(f"unknown controller kind {gains.kind!r}")
    u = _limit(u_raw, gains.effort_limit)
    return FJMControlOutput(u, u_raw, S, s1, s2, (e1, e2, e3, e4), (r.x1d, r.x2d, r.x3d, r.x4d))


def _limit(u: Real, lim: Real) -> Real:
    """Clamp |u| ≤ lim where lim > 0 (per run in a batch); lim = 0 leaves u as is."""
    if isinstance(lim, float | int):
        return clip(u, -lim, lim) if lim > 0.0 else u
    return np.where(lim > 0.0, np.clip(u, -np.abs(lim), np.abs(lim)), u)
