"""Underactuated surface vessel (USV), Sec. 5.2 of the paper.

State ``s = (x, y, ψ, u, v, r)`` [m, m, rad, m/s, m/s, rad/s]; inputs τu (surge
force [N]) and τr (yaw moment [N·m]); sway is unactuated. Plant: Eq. 50 with the
disturbance accelerations d_u, d_v, d_r added to u̇, v̇, ṙ.

Controller: the PBHSMC of Eqs. 54-61 on the global coordinates of Eq. 51,
z1 = x cos ψ + y sin ψ, z2 = −x sin ψ + y cos ψ, z3 = ψ, corrected as docs/design.md §2 says
(ψ_d = atan2(ẏ_d, ẋ_d); the factor m33 on F_r in Eq. 55). It uses the full state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from ._ops import Real, cos, sat, sin
from .potentials import SigmaKind, sigma_with_slope


@dataclass(frozen=True)
class USVParams:
    """Inertia (with added mass) and damping of the vessel (Sec. 5.2, Reyhanoglu 1997).

    m11, m22, m33 [kg, kg, kg·m²]; d11, d22, d33 [kg/s, kg/s, kg·m²/s].
    """

    m11: float = 200.0
    m22: float = 250.0
    m33: float = 80.0
    d11: float = 70.0
    d22: float = 100.0
    d33: float = 50.0


def rhs(
    s: tuple[Real, Real, Real, Real, Real, Real],
    tau_u: Real,
    tau_r: Real,
    d: tuple[Real, ...],
    p: USVParams,
) -> tuple[Real, Real, Real, Real, Real, Real]:
    """Componentwise Eq. 50 with disturbance accelerations ``d = (d_u, d_v, d_r)``."""
    return rhs_accel(s, input_accelerations(tau_u, tau_r, d, p), p)


def input_accelerations(
    tau_u: Real, tau_r: Real, d: tuple[Real, ...], p: USVParams
) -> tuple[Real, Real, Real]:
    """What the wrench and the disturbance add to (u̇, v̇, ṙ) in Eq. 50 [m/s², m/s², rad/s²].

    (τu/m11 + d_u, d_v, τr/m33 + d_r): constant over a sample when τ and d are held,
    so a batched RK4 step computes it once instead of once per stage.
    """
    return (tau_u / p.m11 + d[0], d[1], tau_r / p.m33 + d[2])


def rhs_accel(
    s: tuple[Real, Real, Real, Real, Real, Real],
    accel: tuple[Real, Real, Real],
    p: USVParams,
    heading: tuple[Real, Real] | None = None,
) -> tuple[Real, Real, Real, Real, Real, Real]:
    """Eq. 50 given :func:`input_accelerations` ``accel``; :func:`rhs` is this.

    ``heading`` is (cos ψ, sin ψ) when the caller already has them (the first RK4
    stage is at the state the controller just used).
    """
    _, _, psi, u, v, r = s
    c, sn = (cos(psi), sin(psi)) if heading is None else heading
    return (
        u * c - v * sn,
        u * sn + v * c,
        r,
        (p.m22 / p.m11) * v * r - (p.d11 / p.m11) * u + accel[0],
        -(p.m11 / p.m22) * u * r - (p.d22 / p.m22) * v + accel[1],
        ((p.m11 - p.m22) / p.m33) * u * v - (p.d33 / p.m33) * r + accel[2],
    )


def dynamics(
    t: float,
    x: npt.ArrayLike,
    u: npt.ArrayLike,
    params: USVParams,
    disturbance: npt.ArrayLike = (0.0, 0.0, 0.0),
) -> npt.NDArray[np.float64]:
    """ṡ = f(t, s, τ, params), python-control style.

    Parameters
    ----------
    x : array_like, shape (..., 6)
        (x, y, ψ, u, v, r).
    u : array_like, shape (..., 2)
        (τu, τr).
    disturbance : array_like, shape (..., 3)
        (d_u, d_v, d_r) accelerations.

    Returns
    -------
    ndarray, shape (..., 6)
    """
    xa = np.asarray(x, dtype=float)
    ua = np.asarray(u, dtype=float)
    da = np.asarray(disturbance, dtype=float)
    comps = tuple(xa[..., i] for i in range(6))
    out = rhs(comps, ua[..., 0], ua[..., 1], tuple(da[..., i] for i in range(3)), params)  # type: ignore[arg-type]
    return np.stack(np.broadcast_arrays(*out), axis=-1)


@dataclass(frozen=True)
class LinePath:
    """Straight-line desired path x_d = ẋ_d·t, y_d = ẏ_d·t (Sec. 5.2: x_d = y_d = t).

    ψ_d = atan2(ẏ_d, ẋ_d) (docs/design.md §2: the paper never defines it; ψ_d = 0 makes the
    line infeasible for an underactuated vessel).
    """

    vx: float = 1.0
    vy: float = 1.0

    @property
    def psi_d(self) -> float:
        """Desired heading [rad]."""
        return math.atan2(self.vy, self.vx)

    def z_reference(self, t: Real) -> tuple[Real, Real, Real, Real, Real, Real]:
        """(z1d, ż1d, z̈1d, z2d, ż2d, z̈2d): Eq. 51 applied to (x_d, y_d, ψ_d)."""
        c, s = math.cos(self.psi_d), math.sin(self.psi_d)
        z1_rate = self.vx * c + self.vy * s
        z2_rate = -self.vx * s + self.vy * c
        return (z1_rate * t, z1_rate + 0.0 * t, 0.0 * t, z2_rate * t, z2_rate + 0.0 * t, 0.0 * t)


@dataclass(frozen=True)
class USVControllerGains:
    """Gains of the USV PBHSMC (Sec. 5.2; docs/design.md §2).

    Attributes
    ----------
    sigma : {"tanh", "saturation", "linear"}
        Potential kind used by σ1, σ2, σ3.
    c, lam : tuple of 3
        (c1, c2, c3), (λ1, λ2, λ3) of σ1(z2e), σ2(z3e), σ3(z1e).
    alpha, beta : float
        Weights of S1 (Eq. 54).
    k1, k2 : float
        Switching and reaching gains of τr (Eq. 56).
    k3, k4 : float
        Switching and reaching gains of τu (Eq. 60).
    phi : float
        Boundary layer of sat(S/φ) (ours: the paper uses sgn).
    effort_limit : tuple of 2
        Clamp |τu| ≤ lim[0] [N], |τr| ≤ lim[1] [N·m]; 0 disables.
    """

    sigma: SigmaKind = "tanh"
    c: tuple[Real, Real, Real] = (1.0, 1.25, 13.0)
    lam: tuple[Real, Real, Real] = (2.0, 1.05, 1.4)
    alpha: Real = 0.001
    beta: Real = 90.0
    k1: Real = 0.001
    k2: Real = 100.0
    k3: Real = 0.001
    k4: Real = 100.0
    phi: Real = 0.1
    effort_limit: tuple[Real, Real] = (0.0, 0.0)

    @property
    def singular_z1(self) -> Real:
        """z1 = β/α where 1/(α z1 − β) of Eq. 55 is singular [m]."""
        return self.beta / self.alpha


class USVReference(NamedTuple):
    """A moving reference of the PBHSMC: Eq. 51 applied to (x_d, y_d, ψ_d(t)).

    ``z`` = (z1d, ż1d, z̈1d, z2d, ż2d, z̈2d) [m, m/s, m/s²], ``psi_d`` [rad] and its rates
    ``psi_d_dot`` [rad/s], ``psi_d_ddot`` [rad/s²]. The paper's line has ψ̇_d = ψ̈_d = 0
    (:meth:`LinePath.z_reference`); a guidance law that steers ψ_d (docs/design.md §2.1,
    extension, not in the paper) gives them (:mod:`.usv_ilos`).
    """

    z: tuple[Real, Real, Real, Real, Real, Real]
    psi_d: Real
    psi_d_dot: Real
    psi_d_ddot: Real


class USVControlOutput(NamedTuple):
    """Everything the USV controller computed at one sample.

    ``tau_u`` [N], ``tau_r`` [N·m] after the limit, ``S1``, ``S2`` (Eqs. 54, 58),
    ``ze = (z1e, z2e, z3e)``, ``ze_dot``, ``z = (z1, z2, z3)``.
    """

    tau_u: Real
    tau_r: Real
    S1: Real
    S2: Real
    ze: tuple[Real, Real, Real]
    ze_dot: tuple[Real, Real, Real]
    z: tuple[Real, Real, Real]
    tau_raw: tuple[Real, Real]


def usv_control(
    s: tuple[Real, Real, Real, Real, Real, Real],
    t: Real,
    gains: USVControllerGains,
    p: USVParams,
    path: LinePath = LinePath(),
    heading: tuple[Real, Real] | None = None,
    reference: USVReference | None = None,
) -> USVControlOutput:
    """(τu, τr) from the state ``s`` at time ``t`` [s] (Eqs. 54-61, docs/design.md §2).

    τr = m33/(α z1 − β)·[A + k2 S1 + k1 sat(S1/φ)] − m33 F_r  (Eqs. 55-57)
    τu = −m11[(m22/m11) v r − (d11/m11) u + z2 (F_r + τr/m33) + (v − z1 r) r − z̈1d
    + ζ3 ż1e] − m11[k4 S2 + k3 sat(S2/φ)]  (Eqs. 59-61)

    so that Ṡ1 = −k2 S1 − k1 sat(S1/φ) and Ṡ2 = −k4 S2 − k3 sat(S2/φ) on the
    undisturbed plant. ``heading`` is (cos ψ, sin ψ) when the caller already has them.
    ``reference`` replaces ``path`` (and ``t``) by a moving heading reference: then
    ż3e = r − ψ̇_d and A carries −β ψ̈_d (docs/design.md §2.1; None: the paper's line,
    bit for bit as before).
    """
    x, y, psi, u, v, r = s
    c, sn = (cos(psi), sin(psi)) if heading is None else heading
    z1 = x * c + y * sn
    z2 = -x * sn + y * c
    z3 = psi
    if reference is None:
        z1d, z1d_dot, z1d_ddot, z2d, z2d_dot, z2d_ddot = path.z_reference(t)
        psi_d: Real = path.psi_d
    else:
        z1d, z1d_dot, z1d_ddot, z2d, z2d_dot, z2d_ddot = reference.z
        psi_d = reference.psi_d
    z1e, z2e, z3e = z1 - z1d, z2 - z2d, z3 - psi_d
    z1_rate = u + z2 * r  # ż1 (Eq. 51 differentiated), also in Eq. 55's A
    z2_rate = v - z1 * r  # ż2, also in Eq. 59
    z1e_dot = z1_rate - z1d_dot
    z2e_dot = z2_rate - z2d_dot
    z3e_dot = r if reference is None else r - reference.psi_d_dot  # ψ̇_d = 0 on the line
    kind = gains.sigma
    (c1, c2, c3), (l1, l2, l3) = gains.c, gains.lam
    a, b = gains.alpha, gains.beta
    sig1, zeta1 = sigma_with_slope(z2e, c1, l1, kind)
    sig2, zeta2 = sigma_with_slope(z3e, c2, l2, kind)
    sig3, zeta3 = sigma_with_slope(z1e, c3, l3, kind)
    S1 = a * (z2e_dot + sig1) + b * (z3e_dot + sig2)
    S2 = z1e_dot + sig3
    Fr = ((p.m11 - p.m22) / p.m33) * u * v - (p.d33 / p.m33) * r
    A = (
        a
        * (
            (-(p.m11 / p.m22) * u * r - (p.d22 / p.m22) * v)
            - z1_rate * r
            - z2d_ddot
            + zeta1 * z2e_dot
        )
        + b * zeta2 * z3e_dot
    )  # − β ψ̈_d, and ψ̈_d = 0 on a straight line
    if reference is not None:
        A = A - b * reference.psi_d_ddot
    tau_r_raw = p.m33 / (a * z1 - b) * (A + gains.k2 * S1 + gains.k1 * sat(S1 / gains.phi)) - (
        p.m33 * Fr
    )
    lu, lr = gains.effort_limit
    tau_r = _limit(tau_r_raw, lr)
    # τu compensates the yaw acceleration actually applied (the limited τr).
    tau_u_raw = -p.m11 * (
        (p.m22 / p.m11) * v * r
        - (p.d11 / p.m11) * u
        + z2 * (Fr + tau_r / p.m33)
        + z2_rate * r
        - z1d_ddot
        + zeta3 * z1e_dot
    ) - p.m11 * (gains.k4 * S2 + gains.k3 * sat(S2 / gains.phi))
    tau_u = _limit(tau_u_raw, lu)
    return USVControlOutput(
        tau_u,
        tau_r,
        S1,
        S2,
        (z1e, z2e, z3e),
        (z1e_dot, z2e_dot, z3e_dot),
        (z1, z2, z3),
        (tau_u_raw, tau_r_raw),
    )


def _limit(v: Real, lim: Real) -> Real:
    if isinstance(lim, float | int):
        if lim > 0.0:
            return max(-lim, min(lim, v)) if isinstance(v, float) else np.clip(v, -lim, lim)
        return v
    return np.where(lim > 0.0, np.clip(v, -np.abs(lim), np.abs(lim)), v)
