"""The paper's observer and controller laws for any system of class (1) (Eq. 1).

The laws of :mod:`ums_control.core.observers` and :mod:`ums_control.core.controllers`
are written for the FJM's :class:`~ums_control.core.fjm.FJMParams`; the same laws here
take any model that provides f1, g, f2 and the reference (:class:`Class1System`): a
:class:`~ums_control.core.class1.Class1Model` from expressions, or the FJM itself
through :class:`FJMSystem`. The FJM's own functions stay as they are (the lock-step
ROS run and the golden figures depend on their floating-point operations); these are
written in the same order of operations, so on :class:`FJMSystem` they give the FJM's
numbers bit for bit (``test/core/test_class1.py``).

Gains are the FJM's dataclasses, which hold nothing FJM-specific but
:attr:`~ums_control.core.controllers.FJMControllerGains.reference` (ignored here: the
system defines its reference).
"""

from __future__ import annotations

from typing import Protocol

from ._ops import Real, sat, sgn, sin
from .class1_base import DriftFunction
from .controllers import FJMControllerGains, FJMControlOutput, _limit
from .fjm import FJMParams, ReferenceKind, f1, f2, reference
from .observers import Estimate, ObserverGains
from .potentials import sigma_with_slope

__all__ = [
    "Class1System",
    "FJMSystem",
    "ReferenceLike",
    "class1_control",
    "class1_observer_rhs",
    "class1_observer_step",
]


class ReferenceLike(Protocol):
    """Desired states at one time (:class:`~ums_control.core.class1_base.Class1Reference`)."""

    @property
    def x1d(self) -> Real: ...
    @property
    def x2d(self) -> Real: ...
    @property
    def x2d_dot(self) -> Real: ...
    @property
    def x3d(self) -> Real: ...
    @property
    def x4d(self) -> Real: ...
    @property
    def x4d_dot(self) -> Real: ...


class Class1System(Protocol):
    """What the laws need of a model of Eq. 1 (at its nominal constants)."""

    @property
    def drift(self) -> DriftFunction:
        """``drift(x1, x2, x3, x4) -> (f1(x), g(x), f2(x))`` on components (floats or
        arrays of shape (B,)): a method, or a function bound to the model's constants."""
        ...

    def reference(self, t: Real) -> ReferenceLike:
        """The desired states at time ``t`` [s]."""
        ...


class FJMSystem:
    """The FJM's hand-written f1, g, f2 and reference as a :class:`Class1System`.

    Parameters
    ----------
    params : FJMParams
    kind : {"feedforward", "naive"}
        Motor reference (docs/design.md §1.1).
    """

    def __init__(self, params: FJMParams, kind: ReferenceKind = "feedforward") -> None:
        self.params = params
        self.kind: ReferenceKind = kind

    def drift(self, x1: Real, x2: Real, x3: Real, x4: Real) -> tuple[Real, Real, Real]:
        """(f1, 1/J, f2) of Eq. 48."""
        p = self.params
        return f1(x1, x2, x3, p), p.input_gain, f2(x1, x3, p)

    def reference(self, t: Real) -> ReferenceLike:
        """:func:`ums_control.core.fjm.reference`."""
        return reference(t, self.params, self.kind)


def class1_observer_rhs(
    xh: Estimate, y1: Real, y3: Real, u: Real, t: float, gains: ObserverGains, model: Class1System
) -> Estimate:
    """Observer right-hand side x̂̇ = F(x̂, y, u, t) for a system of class (1).

    ``smo``: Eq. 4, x̂̇_i = (model) + η_i x̃ + μ_i sgn x̃.
    ``pbsmo``: Eq. 22 with v1, v2 of Eqs. 23-24,
    v1 = −(w̄1 + γ1) sgn x̃1 + r1(t), v2 = −(w̄2 + γ2) sgn x̃3 + r2(t),
    x̂̇_i = (model) + η_i x̃ − μ_i v. The model terms are f1(x̂) + g(x̂)·u and f2(x̂).

    Parameters
    ----------
    xh : tuple of 4
        Current estimate x̂.
    y1, y3 : float or ndarray
        Measured x1, x3 (Eq. 3).
    u : float or ndarray
        Effort applied over the sample.
    t : float
        Sample time [s] (for r1, r2).
    gains : ObserverGains
    model : Class1System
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
    f1h, gh, f2h = model.drift(x1, x2, x3, x4)
    return (
        x2 + eta1 * e1 - mu1 * v1,
        f1h + gh * u + eta2 * e1 - mu2 * v1,
        x4 + eta3 * e3 - mu3 * v2,
        f2h + eta4 * e3 - mu4 * v2,
    )


def class1_observer_step(
    xh: Estimate,
    y1: Real,
    y3: Real,
    u: Real,
    t: float,
    dt: float,
    gains: ObserverGains,
    model: Class1System,
) -> Estimate:
    """One explicit-Euler step x̂_{k+1} = x̂_k + dt·F(x̂_k, y_k, u_k, t_k) (docs/design.md §3)."""
    d = class1_observer_rhs(xh, y1, y3, u, t, gains, model)
    return (xh[0] + dt * d[0], xh[1] + dt * d[1], xh[2] + dt * d[2], xh[3] + dt * d[3])


def class1_control(
    xh: tuple[Real, Real, Real, Real],
    t: Real,
    gains: FJMControllerGains,
    model: Class1System,
    desired: ReferenceLike | None = None,
    d_hat: tuple[Real, Real] | None = None,
) -> FJMControlOutput:
    """Control effort from the estimate ``xh`` at time ``t`` [s] for a system of class (1).

    PBHSMC (Eq. 43, sgn → sat), any σ of Eqs. 30-31, 44-47:
    u = −(1/g)[(f̂1 − ẋ2d) + (β/α)(f̂2 − ẋ4d) + ζ1 e2 + (β/α) ζ2 e4 + (k1 + k2) sat(S/φ)],
    giving Ṡ = −α(k1 + k2) sat(S/φ) on the undisturbed plant with true states.

    HSMC (Eqs. 29-36, Eq. 35 derived from Ṡ = −k1 sat(S/φ) − k2 S with linear σ):
    u = −[α(f̂1 − ẋ2d + c1 e2) + β(f̂2 − ẋ4d + c2 e4) + k1 sat(S/φ) + k2 S] / (α g).

    g = g(x̂); e_i = x̂_i − x_id; S = α s1 + β s2, s1 = e2 + σ1(e1), s2 = e4 + σ2(e3).
    ``desired``: the desired states of a commanded reference at ``t``
    (:class:`~ums_control.core.class1_commanded.Class1Feedforward`); None (the default): the
    model's own, ``model.reference(t)``.

    ``d_hat`` = (d̂1, d̂2): the extended observer's lumped disturbances (extension, not in
    the paper; docs/design.md §9.2): f̂1 + d̂1 and f̂2 + d̂2 replace f̂1, f̂2 in both laws
    (with ``desired`` from :class:`~ums_control.core.class1_dob.Class1DobFeedforward`).
    None (the default) runs exactly the paper's operations.
    """
    r = model.reference(t) if desired is None else desired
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
    S = gains.alpha * s1 + gains.beta * s2
    f1h, g, f2h = model.drift(x1, x2, x3, x4)
    if d_hat is not None:
        f1h = f1h + d_hat[0]
        f2h = f2h + d_hat[1]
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
    elif gains.kind == "hsmc":
        u_raw = -(
            gains.alpha * (f1h - r.x2d_dot + c1 * e2)
            + gains.beta * (f2h - r.x4d_dot + c2 * e4)
            + gains.k1 * sw
            + gains.k2 * S
        ) / (gains.alpha * g)
    else:
        raise ValueError(f"unknown controller kind {gains.kind!r}")
    u = _limit(u_raw, gains.effort_limit)
    return FJMControlOutput(u, u_raw, S, s1, s2, (e1, e2, e3, e4), (r.x1d, r.x2d, r.x3d, r.x4d))
