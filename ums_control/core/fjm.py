"""Single-link flexible-joint manipulator (FJM), Sec. 5.1 of the paper.

State ``x = (x1, x2, x3, x4) = (q_m, q̇_m, q_l, q̇_l)`` [rad, rad/s]; input ``u`` the
motor torque [N·m]; measured output ``y = (x1, x3)`` (Eq. 3).

Model (Eq. 48, with the state-space typos of Eq. 49 corrected as docs/design.md §1 says):

* ``f1(x) = (K/J)(x3 - x1) - (B_m/J) x2``, ``g = 1/J``
* ``f2(x) = (K/I)(x1 - x3) - (m g L / I) sin x3`` (Eq. 49 prints J for I and copies f1)
* ``ẋ = (x2, f1 + g u + d1, x4, f2 + d2)`` with ``d1 = d_m/J``, ``d2 = d_l/I``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Literal, NamedTuple

import numpy as np
import numpy.typing as npt

from ._ops import Real, cos, sin

ReferenceKind = Literal["feedforward", "naive"]


@dataclass(frozen=True)
class FJMParams:
    """Physical parameters of the FJM (Table 1).

    Attributes
    ----------
    L : float
        Distance joint-to-centroid [m] (the link is 2L long).
    I : float
        Link inertia [kg·m²].
    m : float
        Link mass [kg].
    K : float
        Joint stiffness [N·m/rad].
    B_m : float
        Motor damping [N·m·s/rad].
    J : float
        Motor inertia [kg·m²].
    g : float
        Gravitational acceleration [m/s²].
    """

    L: float = 1.0
    I: float = 2.0
    m: float = 2.0
    K: float = 10.0
    B_m: float = 0.5
    J: float = 0.5
    g: float = 9.81

    @cached_property
    def input_gain(self) -> float:
        """g(x) = 1/J [1/(kg·m²)] of Eq. 1."""
        return 1.0 / self.J

    @cached_property
    def coefficients(self) -> tuple[float, float, float, float]:
        """(K/J, B_m/J, K/I, m g L/I), the coefficients of f1 and f2 (cached)."""
        return (
            self.K / self.J,
            self.B_m / self.J,
            self.K / self.I,
            self.m * self.g * self.L / self.I,
        )


def f1(x1: Real, x2: Real, x3: Real, p: FJMParams) -> Real:
    """Motor drift f1(x) = (K/J)(x3 - x1) - (B_m/J)·x2 [rad/s²] (Eq. 49)."""
    kj, bj, _, _ = p.coefficients
    return kj * (x3 - x1) - bj * x2


def f2(x1: Real, x3: Real, p: FJMParams) -> Real:
    """Link drift f2(x) = (K/I)(x1 - x3) - (m g L/I)·sin x3 [rad/s²] (Eq. 48; design.md §1)."""
    _, _, ki, mgli = p.coefficients
    return ki * (x1 - x3) - mgli * sin(x3)


def rhs(
    x1: Real, x2: Real, x3: Real, x4: Real, u: Real, d1: Real, d2: Real, p: FJMParams
) -> tuple[Real, Real, Real, Real]:
    """Componentwise right-hand side of Eq. 1 for the FJM (accelerations d1, d2 [rad/s²])."""
    return (
        x2,
        f1(x1, x2, x3, p) + p.input_gain * u + d1,
        x4,
        f2(x1, x3, p) + d2,
    )


def dynamics(
    t: float,
    x: npt.ArrayLike,
    u: npt.ArrayLike,
    params: FJMParams,
    disturbance: npt.ArrayLike = (0.0, 0.0),
) -> npt.NDArray[np.float64]:
    """ẋ = f(t, x, u, params), python-control style.

    Parameters
    ----------
    t : float
        Time [s] (the model is time invariant; kept for the common signature).
    x : array_like, shape (..., 4)
        State (q_m, q̇_m, q_l, q̇_l).
    u : array_like, shape (...)
        Motor torque [N·m].
    params : FJMParams
    disturbance : array_like, shape (..., 2)
        Torques (d_m, d_l) [N·m]; converted to accelerations d_m/J, d_l/I.

    Returns
    -------
    ndarray, shape (..., 4)
    """
    xa = np.asarray(x, dtype=float)
    ua = np.asarray(u, dtype=float)
    da = np.asarray(disturbance, dtype=float)
    out = rhs(
        xa[..., 0],
        xa[..., 1],
        xa[..., 2],
        xa[..., 3],
        ua,
        da[..., 0] / params.J,
        da[..., 1] / params.I,
        params,
    )
    return np.stack(np.broadcast_arrays(*out), axis=-1)


class FJMReference(NamedTuple):
    """Desired trajectory at one time (docs/design.md §1.1).

    ``x1d, x2d, x2d_dot`` for the motor, ``x3d, x4d, x4d_dot`` for the link
    [rad, rad/s, rad/s²].
    """

    x1d: Real
    x2d: Real
    x2d_dot: Real
    x3d: Real
    x4d: Real
    x4d_dot: Real


def link_reference(t: Real) -> tuple[Real, Real, Real, Real, Real]:
    """x3d = 0.5 sin t + sin 0.5t (Sec. 5.1) and its derivatives up to the 4th."""
    s1, c1 = sin(t), cos(t)
    sh, ch = sin(0.5 * t), cos(0.5 * t)
    return (
        0.5 * s1 + sh,
        0.5 * c1 + 0.5 * ch,
        -0.5 * s1 - 0.25 * sh,
        -0.5 * c1 - 0.125 * ch,
        0.5 * s1 + 0.0625 * sh,
    )


def reference(t: Real, p: FJMParams, kind: ReferenceKind = "feedforward") -> FJMReference:
    """Desired states at time ``t`` [s].

    ``feedforward`` (default): the flat-output trajectory that makes (x1d, x3d) an
    exact solution of Eq. 48 without disturbance (docs/design.md §1.1):
    x1d = x3d + (I·ẍ3d + m g L sin x3d)/K, x2d = ẋ1d, ẋ2d = ẍ1d (analytic).
    ``naive``: x1d = x3d (the paper never gives x1d; inconsistent with the spring).
    """
    q, qd, qdd, q3, q4 = link_reference(t)
    if kind == "naive":
        return FJMReference(q, qd, qdd, q, qd, qdd)
    if kind != "feedforward":
        raise ValueError(f"unknown reference {kind!r}; expected 'feedforward' or 'naive'")
    mgl = p.m * p.g * p.L
    sq, cq = sin(q), cos(q)
    x1d = q + (p.I * qdd + mgl * sq) / p.K
    x2d = qd + (p.I * q3 + mgl * cq * qd) / p.K
    x2d_dot = qdd + (p.I * q4 + mgl * (cq * qdd - sq * qd * qd)) / p.K
    return FJMReference(x1d, x2d, x2d_dot, q, qd, qdd)
