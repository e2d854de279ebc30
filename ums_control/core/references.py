"""Reference sources of the unactuated coordinate, and the FJM's feed-forward from any of them.

A *reference* gives the desired link angle x3d [rad] and its first four time derivatives at
a time t [s]. Three sources satisfy the :class:`Reference` protocol:

* :class:`PaperSinusoid`: the paper's x3d = 0.5 sin t + sin 0.5t (Sec. 5.1);
* :class:`~ums_control.core.trajectory.Trajectory`: trajectory points interpolated C⁴;
* :class:`~ums_control.core.reference_model.SetpointReference`: setpoints through a critically
  damped 5th-order prefilter.

The FJM's flat-output feed-forward (docs/design.md §1.1) needs all four derivatives:

* x1d = x3d + (I·ẍ3d + m g L·sin x3d)/K,
* x2d = ẋ1d = ẋ3d + (I·x3d''' + m g L·cos x3d·ẋ3d)/K,
* ẋ2d = ẍ1d = ẍ3d + (I·x3d'''' + m g L·(cos x3d·ẍ3d − sin x3d·ẋ3d²))/K,

and the torque the nominal model needs to follow it exactly (Eq. 48 without disturbance,
ẋ2 = f1(x) + g·u with g = 1/J) is u_ff = (ẋ2d − f1(xd))/g = J·ẋ2d − J·f1(x1d, x2d, x3d).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, TypeAlias, runtime_checkable

import numpy as np
import numpy.typing as npt

from ._ops import Real, cos, sin
from .fjm import FJMParams, FJMReference, f1, link_reference

Derivatives: TypeAlias = "tuple[Real, Real, Real, Real, Real]"
"""(x3d, ẋ3d, ẍ3d, x3d''', x3d'''') [rad, rad/s, rad/s², rad/s³, rad/s⁴]."""


@runtime_checkable
class Reference(Protocol):
    """A reference of the unactuated coordinate: its value and four derivatives at t."""

    def derivatives(self, t: Real) -> Derivatives:
        """(x3d, ẋ3d, ẍ3d, x3d''', x3d'''') at ``t`` [s]: a float, or an array of shape (n,)."""
        ...


@dataclass(frozen=True)
class PaperSinusoid:
    """The paper's link reference x3d = 0.5 sin t + sin 0.5t (Sec. 5.1), derivatives analytic."""

    def derivatives(self, t: Real) -> Derivatives:
        """(x3d, ẋ3d, ẍ3d, x3d''', x3d'''') at ``t`` [s] (:func:`.fjm.link_reference`)."""
        return link_reference(t)


def fjm_feedforward(ref: Reference, t: Real, p: FJMParams) -> FJMReference:
    """Desired FJM state from any reference: the flat-output feed-forward (docs/design.md §1.1).

    Parameters
    ----------
    ref : Reference
        Source of x3d and its derivatives.
    t : float or ndarray, shape (n,)
        Time [s].
    p : FJMParams
        Nominal model (the feed-forward uses the nominal K, I, m, g, L).

    Returns
    -------
    FJMReference
        (x1d, x2d, ẋ2d, x3d, x4d, ẋ4d) [rad, rad/s, rad/s²]; for the paper's sinusoid it is
        :func:`.fjm.reference` (``kind="feedforward"``) bit for bit (same operations, same order).
    """
    q, qd, qdd, q3, q4 = ref.derivatives(t)
    mgl = p.m * p.g * p.L
    sq, cq = sin(q), cos(q)
    x1d = q + (p.I * qdd + mgl * sq) / p.K
    x2d = qd + (p.I * q3 + mgl * cq * qd) / p.K
    x2d_dot = qdd + (p.I * q4 + mgl * (cq * qdd - sq * qd * qd)) / p.K
    return FJMReference(x1d, x2d, x2d_dot, q, qd, qdd)


def feedforward_effort(ref: Reference, t: Real, p: FJMParams) -> Real:
    """Motor torque u_ff [N·m] with which the nominal FJM follows ``ref`` exactly.

    u_ff = (ẋ2d − f1(x1d, x2d, x3d))/g = J·ẋ2d − J·f1(xd), g = 1/J (Eqs. 1, 48-49; no
    disturbance, started on the desired state).
    """
    r = fjm_feedforward(ref, t, p)
    return (r.x2d_dot - f1(r.x1d, r.x2d, r.x3d, p)) / p.input_gain


@dataclass(frozen=True)
class EffortPeak:
    """Peak |u_ff| of a reference over a horizon (sampled).

    Attributes
    ----------
    effort : float
        max |u_ff| over the samples [N·m].
    time : float
        Time of that sample [s].
    dt : float
        Sample spacing [s]; the peak between samples is not looked at.
    """

    effort: float
    time: float
    dt: float


def _sample_times(t_start: float, t_end: float, dt: float) -> npt.NDArray[np.float64]:
    """t_start, t_start + dt, ... up to t_end [s]; refuses a horizon or dt not finite."""
    if not (np.isfinite(t_start) and np.isfinite(t_end) and t_end >= t_start):
        raise ValueError(f"horizon [{t_start}, {t_end}] s is not a finite interval")
    if not (np.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt = {dt} s must be finite and > 0")
    n = int(np.floor((t_end - t_start) / dt + 1e-9)) + 1
    return t_start + dt * np.arange(n, dtype=float)


def peak_feedforward_effort(
    ref: Reference, p: FJMParams, t_start: float, t_end: float, dt: float = 1e-3
) -> EffortPeak:
    """Largest feed-forward torque |u_ff| of ``ref`` on [t_start, t_end], sampled every dt.

    Raises
    ------
    ValueError
        If the horizon or dt is not finite and positive, or u_ff is not finite somewhere.
    """
    t = _sample_times(t_start, t_end, dt)
    u = np.abs(np.asarray(feedforward_effort(ref, t, p), dtype=float))
    if not np.all(np.isfinite(u)):
        bad = float(t[~np.isfinite(u)][0])
        raise ValueError(f"feed-forward effort is not finite at t = {bad:g} s")
    i = int(np.argmax(u))
    return EffortPeak(effort=float(u[i]), time=float(t[i]), dt=float(dt))


def reference_peaks(
    ref: Reference, t_start: float, t_end: float, dt: float = 1e-3
) -> tuple[float, float, float, float, float]:
    """max |x3d|, |ẋ3d|, |ẍ3d|, |x3d'''|, |x3d''''| of ``ref`` on [t_start, t_end], every dt.

    For checking a trajectory against the user's velocity and acceleration limits before it is
    accepted (a trajectory is followed as sent; only the setpoint prefilter enforces limits).
    """
    d = ref.derivatives(_sample_times(t_start, t_end, dt))
    m = [float(np.max(np.abs(np.asarray(x, dtype=float)))) for x in d]
    return (m[0], m[1], m[2], m[3], m[4])
