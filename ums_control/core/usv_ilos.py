"""Integral line-of-sight (ILOS) guidance of the vessel's heading (extension, not in the paper).

docs/design.md §2.1. Børhaug, Pavlov & Pettersen, "Integral LOS control for path following
of underactuated marine surface vessels in the presence of constant ocean currents", CDC
2008, in the form of the MSS toolbox function ``ILOSpsi`` (T. I. Fossen, Marine Systems
Simulator; the paper's laws have no guidance, so these carry no equation number of it):

    ψ_c = π_p − atan((y_e + κ y_int) / Δ),    ẏ_int = Δ y_e / (Δ² + (y_e + κ y_int)²)

with π_p the path's direction, y_e the cross-track error (positive to the left of the
path), Δ > 0 the lookahead distance [m] and κ ≥ 0 the integral gain (κ = 0: plain LOS).
The integral state makes the vessel crab against a constant sway disturbance (a current)
so that y_e → 0, where plain LOS keeps a steady offset.

Ours, for a large transient such as a path's turn (near the path, |y_e| ≤ Δ, the law is the
one above): the lookahead grows to |y_e| beyond Δ (an approach angle of at most 45°), and
y_int is held while |y_e| > Δ (conditional integration, against windup).

The PBHSMC (Eqs. 54-61) needs ψ_d, ψ̇_d and ψ̈_d: ψ_c passes through the critically damped
second-order filter ψ̈_d = ω²(ψ_c − ψ_d) − 2ω ψ̇_d (bandwidth ω [rad/s]), started at the
vessel's heading and yaw rate. What ILOS replaces is the paper's constant ψ_d = atan2(ẏ_d,
ẋ_d): the desired point (x_d, y_d) still moves along the line at the path's speed, and the
controller's references are Eq. 51 applied to (x_d, y_d, ψ_d(t)) (:func:`moving_reference`).

The states (y_int, ψ_d, ψ̇_d) advance by semi-implicit Euler over the time elapsed since
the previous sample, so the offline simulator and the controller node, calling
:meth:`ILOSLine.control` at the same sample times, compute the same numbers bit for bit.

Imports: numpy only (pure core).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._ops import Real, cos, sin
from .usv import (
    LinePath,
    USVControllerGains,
    USVControlOutput,
    USVParams,
    USVReference,
    usv_control,
)

__all__ = [
    "EXTENSION_LABEL",
    "GUIDANCE_KINDS",
    "ILOSGuidance",
    "ILOSLine",
    "ILOSSettings",
    "ilos_command",
    "ilos_integral_rate",
    "line_guidance",
    "moving_reference",
]

EXTENSION_LABEL = "ILOS guidance, extension (not in the paper)"
"""How reports, figures and files name a vessel run with ``guidance: ilos`` (issue 24, item 4)."""

GUIDANCE_KINDS: tuple[str, ...] = ("none", "ilos")
"""``none``: the paper's constant ψ_d; ``ilos``: this module (extension, not in the paper)."""


@dataclass(frozen=True)
class ILOSSettings:
    """Gains of the ILOS guidance (docs/design.md §2.1; extension, not in the paper).

    Attributes
    ----------
    lookahead : float
        Δ, the lookahead distance [m] (> 0); Kp = 1/Δ.
    kappa : float
        κ, the integral gain [-] (≥ 0; 0 is plain LOS).
    bandwidth : float
        ω, bandwidth of the heading filter that gives ψ̇_d, ψ̈_d [rad/s] (> 0).
    """

    lookahead: float = 10.0
    kappa: float = 0.5
    bandwidth: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lookahead) and self.lookahead > 0.0):
            raise ValueError(f"ilos_lookahead = {self.lookahead} m must be finite and > 0")
        if not (math.isfinite(self.kappa) and self.kappa >= 0.0):
            raise ValueError(f"ilos_kappa = {self.kappa} must be finite and >= 0")
        if not (math.isfinite(self.bandwidth) and self.bandwidth > 0.0):
            raise ValueError(f"ilos_bandwidth = {self.bandwidth} rad/s must be finite and > 0")


def _atan(a: Real) -> Real:
    return math.atan(a) if type(a) is float else np.arctan(a)


def ilos_command(y_e: Real, y_int: Real, g: ILOSSettings) -> Real:
    """ψ_c − π_p = −atan((y_e + κ y_int)/Δ_e) [rad] (``ILOSpsi`` for |y_e| ≤ Δ).

    Ours: Δ_e = max(Δ, |y_e|), so the approach angle stays within 45° far from the path
    (after a turn the vessel starts metres off the new segment; with Δ = 2 m the plain law
    commands 68° there and the loop, its efforts clamped, cycles ±9 m, measured).
    """
    if type(y_e) is float:
        lookahead: Real = max(g.lookahead, abs(y_e))
    else:
        lookahead = np.maximum(g.lookahead, np.abs(y_e))
    return -_atan((y_e + g.kappa * y_int) / lookahead)


def ilos_integral_rate(y_e: Real, y_int: Real, g: ILOSSettings) -> Real:
    """ẏ_int = Δ y_e / (Δ² + (y_e + κ y_int)²) [m/s] (``ILOSpsi``)."""
    e = y_e + g.kappa * y_int
    return g.lookahead * y_e / (g.lookahead * g.lookahead + e * e)


def moving_reference(
    xd: Real,
    yd: Real,
    xd_dot: float,
    yd_dot: float,
    psi_d: Real,
    psi_d_dot: Real,
    psi_d_ddot: Real,
) -> USVReference:
    """Eq. 51 applied to (x_d, y_d, ψ_d(t)) and differentiated twice (ẍ_d = ÿ_d = 0).

    With a = ẋ_d cos ψ_d + ẏ_d sin ψ_d and b = −ẋ_d sin ψ_d + ẏ_d cos ψ_d:
    ż1d = a + ψ̇_d z2d, ż2d = b − ψ̇_d z1d, z̈1d = 2ψ̇_d b + ψ̈_d z2d − ψ̇_d² z1d,
    z̈2d = −2ψ̇_d a − ψ̈_d z1d − ψ̇_d² z2d. With ψ̇_d = ψ̈_d = 0 this is
    :meth:`LinePath.z_reference` (ψ_d = atan2(ẏ_d, ẋ_d)).
    """
    c, sn = cos(psi_d), sin(psi_d)
    z1d = xd * c + yd * sn
    z2d = -xd * sn + yd * c
    a = xd_dot * c + yd_dot * sn
    b = -xd_dot * sn + yd_dot * c
    w, w2 = psi_d_dot, psi_d_dot * psi_d_dot
    z = (
        z1d,
        a + w * z2d,
        2.0 * w * b + psi_d_ddot * z2d - w2 * z1d,
        z2d,
        b - w * z1d,
        -2.0 * w * a - psi_d_ddot * z1d - w2 * z2d,
    )
    return USVReference(z, psi_d, psi_d_dot, psi_d_ddot)


class ILOSGuidance:
    """The ILOS states (y_int, ψ_d, ψ̇_d), relative to the path's direction π_p.

    Floats for one run, arrays of shape (B,) for a batch. :meth:`step` is called once per
    sample with increasing times.
    """

    def __init__(self, settings: ILOSSettings) -> None:
        self.settings = settings
        self.started = False
        self.y_int: Any = 0.0
        self.psi: Any = 0.0
        self.psi_dot: Any = 0.0
        self._acc: Any = 0.0
        self._rate: Any = 0.0
        self._t = 0.0

    def start(self, psi_rel: Real, r: Real) -> None:
        """Begin at the vessel's heading ψ − π_p [rad] and yaw rate r [rad/s], y_int = 0."""
        self.started = True
        self.y_int = 0.0 * psi_rel
        self.psi = psi_rel
        self.psi_dot = r
        self._acc = 0.0 * psi_rel
        self._rate = 0.0 * psi_rel
        self._t = math.nan

    def stop(self) -> None:
        """Forget the states (the next sample starts again)."""
        self.started = False

    def rotate(self, delta: float) -> None:
        """The path's direction turned by ``delta`` [rad] (the next segment): ψ_d is kept
        in the odom frame (ψ_d − π_p decreases by ``delta``) and y_int restarts at 0."""
        self.psi = self.psi - delta
        self.y_int = 0.0 * self.y_int

    def step(self, y_e: Real, t: float) -> tuple[Real, Real, Real]:
        """(ψ_d − π_p, ψ̇_d, ψ̈_d) at sample time ``t`` [s] for the cross-track error ``y_e`` [m].

        The states first advance from the previous sample over h = t − t_prev with that
        sample's rates (semi-implicit Euler: ψ̇_d += h ψ̈_d, then ψ_d += h ψ̇_d; y_int +=
        h ẏ_int, ẏ_int = 0 while |y_e| > Δ).
        """
        g = self.settings
        if not self.started:
            raise ValueError("ILOS guidance stepped before start()")
        if not math.isnan(self._t):
            h = t - self._t
            if not h >= 0.0:
                raise ValueError(f"ILOS guidance at t = {t} s, after {self._t} s")
            self.y_int = self.y_int + h * self._rate
            self.psi_dot = self.psi_dot + h * self._acc
            self.psi = self.psi + h * self.psi_dot
        self._t = t
        cmd = ilos_command(y_e, self.y_int, g)
        w = g.bandwidth
        self._acc = w * w * (cmd - self.psi) - 2.0 * w * self.psi_dot
        self._rate = ilos_integral_rate(y_e, self.y_int, g)
        # conditional integration (ours): y_int holds while |y_e| > Δ, as after a turn
        if type(y_e) is float:
            self._rate = self._rate if abs(y_e) <= g.lookahead else 0.0
        else:
            self._rate = np.where(np.abs(y_e) <= g.lookahead, self._rate, 0.0)
        return self.psi, self.psi_dot, self._acc


class ILOSLine:
    """The PBHSMC following a straight line with its heading from ILOS guidance.

    Parameters
    ----------
    path : LinePath
        The line x_d = ẋ_d·t, y_d = ẏ_d·t through the origin (π_p = atan2(ẏ_d, ẋ_d)).
    settings : ILOSSettings
    """

    def __init__(self, path: LinePath, settings: ILOSSettings) -> None:
        self.path = path
        self.guidance = ILOSGuidance(settings)

    def control(
        self,
        s: tuple[Real, Real, Real, Real, Real, Real],
        t: Real,
        gains: USVControllerGains,
        p: USVParams,
        heading: tuple[Real, Real] | None = None,
        clock: float | None = None,
    ) -> USVControlOutput:
        """(τu, τr) at path time ``t`` [s] (the desired point (ẋ_d t, ẏ_d t)); ``clock``
        [s] is the sample time the guidance integrates over (``t`` when None)."""
        path = self.path
        th = path.psi_d
        x, y, psi, _, _, r = s
        y_e = -x * math.sin(th) + y * math.cos(th)
        if not self.guidance.started:
            self.guidance.start(psi - th, r)
        rel, rate, acc = self.guidance.step(y_e, float(t) if clock is None else clock)
        # Eq. 51 about the desired point (x_d, y_d) at this sample (docs/design.md §2.1)
        xd, yd = path.vx * t, path.vy * t
        local = (x - xd, y - yd, psi, s[3], s[4], r)
        ref = moving_reference(0.0 * xd, 0.0 * yd, path.vx, path.vy, th + rel, rate, acc)
        return usv_control(local, t, gains, p, path, heading, reference=ref)


def line_guidance(scenario: Any) -> ILOSLine | None:
    """The ILOS controller of a vessel scenario following the paper's line
    (``reference_source: paper`` with ``guidance: ilos``); None otherwise."""
    settings = getattr(scenario, "path_reference", None)
    if settings is None or settings.guidance is None or settings.commanded:
        return None
    return ILOSLine(scenario.path, settings.guidance)
