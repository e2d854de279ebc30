"""The vessel follows a commanded path of waypoints, segment by segment (issue 26).

What the USV controller follows when its ``reference_source`` is ``path`` (docs/design.md
§1.4): a ``nav_msgs/Path`` of waypoints w_0 … w_n in the ``odom`` frame, or the ``paths`` of a
``simulate --reference`` file. One object, :class:`PathFollower`, serves the offline simulator
and the controller node alike, so a lock-step run that receives a path on the topic equals
``ums-control simulate --reference`` of the same path bit for bit.

* Segment i runs from w_i to w_{i+1}. It is followed as the paper's straight line (Sec. 5.2:
  x_d = ẋ_d·t, y_d = ẏ_d·t, ψ_d = atan2(ẏ_d, ẋ_d); :class:`~.usv.LinePath`) with the PBHSMC
  of Eqs. 54-61 (:func:`~.usv.usv_control`) in the segment's frame: origin w_i, x axis along
  the segment (angle θ_i), so the line is ẋ_d = V (the path speed), ẏ_d = 0, ψ_d = 0. The
  state (x, y, ψ, u, v, r) becomes (R(−θ_i)(p − w_i), ψ − θ_i, u, v, r); the body-frame
  velocities and the wrench (τu, τr) are the same in both frames. The desired point starts at
  the vessel's projection s_0 on the segment when the segment begins (no along-track jump) and
  moves at V: x_d = s_0 + V·(t − t_i).
* The vessel switches to the next segment when it is within the circle of acceptance (radius
  R) of w_{i+1}, or once it has passed w_{i+1} along the segment (its projection beyond the
  segment's length: a vessel off the line by more than R would otherwise follow the line on
  past the waypoint for ever).
* Before any path, and after the last waypoint: zero surge with the heading held
  (:func:`hold_control`): u → 0 and ψ → ψ_h (ψ at the first sample, or when the last
  waypoint was reached). The sway is not actuated: the vessel drifts to rest, and this
  controller cannot hold it at a point.

A path received for time t applies at the first sample t_k ≥ t (None: the next sample) and
replaces the current one from its first segment. A path of no waypoints is a stop (hold now).

Imports: numpy only (pure core).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from ._ops import sat
from .potentials import sigma_with_slope
from .usv import LinePath, USVControllerGains, USVControlOutput, USVParams, _limit, usv_control
from .usv_ilos import ILOSLine, ILOSSettings

__all__ = [
    "PATH_SOURCES",
    "PathCommand",
    "PathFollower",
    "PathSettings",
    "Segment",
    "check_waypoints",
    "hold_control",
]

PATH_SOURCES: tuple[str, ...] = ("paper", "path")
_DUE = 1e-9
"""A path is due at t_k when its time ≤ t_k + 1e-9·dt (times rounded to ns tolerated)."""
_MIN_SEGMENT = 1e-6
"""Shortest segment [m]: two waypoints closer than this are refused (no direction)."""

State = tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class PathSettings:
    """What the vessel's controller follows (docs/design.md §1.4).

    Attributes
    ----------
    source : {"paper", "path"}
        ``paper``: the scenario's line (x_d, y_d) = (vx t, vy t), bit for bit as before;
        ``path``: the waypoints of ``controller/path`` (:class:`PathFollower`).
    speed : float
        V, the speed of the desired point along each segment [m/s].
    acceptance_radius : float
        R, radius of the circle of acceptance around each waypoint [m].
    guidance : ILOSSettings or None
        Extension (not in the paper): the heading ψ_d from integral LOS guidance
        (:mod:`.usv_ilos`, docs/design.md §2.1) on the paper's line and on every segment;
        None: the paper's constant ψ_d.
    """

    source: Literal["paper", "path"] = "paper"
    speed: float = 1.0
    acceptance_radius: float = 3.0
    guidance: ILOSSettings | None = None

    @property
    def commanded(self) -> bool:
        """The path comes from commands, not from the scenario."""
        return self.source != "paper"


@dataclass(frozen=True)
class PathCommand:
    """Waypoints (x, y) [m] in the odom frame, for time ``time`` [s] (None: the next sample)."""

    time: float | None
    waypoints: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class Segment:
    """The straight segment from ``start`` to ``end`` [m] and its frame."""

    start: tuple[float, float]
    end: tuple[float, float]

    @property
    def angle(self) -> float:
        """θ, direction of the segment in the odom frame [rad]."""
        return math.atan2(self.end[1] - self.start[1], self.end[0] - self.start[0])

    @property
    def length(self) -> float:
        """|end − start| [m]."""
        return math.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1])

    def to_frame(self, s: State, theta: float, origin: float) -> State:
        """The state in the segment's frame: (R(−θ)(p − o), ψ − θ, u, v, r), o the point
        ``origin`` [m] along the segment's line.

        ``theta`` is the segment's angle plus a multiple of 2π (the one nearest ψ when
        the segment began, so ψ − θ stays continuous with an unwrapped ψ).
        """
        x, y, psi, u, v, r = s
        c, sn = math.cos(theta), math.sin(theta)
        ox, oy = self.point(origin)
        dx, dy = x - ox, y - oy
        return (c * dx + sn * dy, -sn * dx + c * dy, psi - theta, u, v, r)

    def along(self, x: float, y: float) -> float:
        """Projection of (x, y) on the segment's line, from ``start`` [m]."""
        th = self.angle
        return math.cos(th) * (x - self.start[0]) + math.sin(th) * (y - self.start[1])

    def point(self, along: float) -> tuple[float, float]:
        """The point ``along`` [m] from ``start`` on the segment's line."""
        th = self.angle
        return (self.start[0] + along * math.cos(th), self.start[1] + along * math.sin(th))


def check_waypoints(waypoints: Sequence[Sequence[float]]) -> tuple[tuple[float, float], ...]:
    """The waypoints as (x, y) pairs: none (a stop), or at least two, finite, apart.

    Raises
    ------
    ValueError
        One waypoint, a value not finite, two consecutive waypoints closer than 1e-6 m.
    """
    pts = tuple((float(w[0]), float(w[1])) for w in waypoints)
    if len(pts) == 1:
        raise ValueError("a path needs two waypoints or more (none: stop and hold the heading)")
    for i, (x, y) in enumerate(pts):
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"waypoint {i} ({x}, {y}) is not finite")
        if i and math.hypot(x - pts[i - 1][0], y - pts[i - 1][1]) < _MIN_SEGMENT:
            raise ValueError(f"waypoints {i - 1} and {i} coincide (a segment has no direction)")
    return pts


def hold_control(
    s: State, psi_hold: float, gains: USVControllerGains, p: USVParams
) -> USVControlOutput:
    """Zero surge with the heading held at ``psi_hold`` [rad] (ours, not the paper's).

    Two sliding surfaces with the PBHSMC's reaching law and gains (Eq. 56, Eq. 60):
    S2 = u, τu = −m11[(m22/m11) v r − (d11/m11) u + k4 S2 + k3 sat(S2/φ)], and
    S1 = r + σ2(ψ − ψ_h) (c2, λ2 of Eq. 54), τr = −m33[F_r + ζ2 r + k2 S1 + k1 sat(S1/φ)],
    so that Ṡ = −k S − k' sat(S/φ) on the undisturbed plant (Eq. 50). The sway v is not
    actuated: it decays by its own damping d22, and the position is not held.
    """
    x, y, psi, u, v, r = s
    lam2, c2 = gains.lam[1], gains.c[1]
    sig2, zeta2 = sigma_with_slope(psi - psi_hold, c2, lam2, gains.sigma)
    S1 = r + sig2
    S2 = u
    Fr = ((p.m11 - p.m22) / p.m33) * u * v - (p.d33 / p.m33) * r
    tau_r_raw = -p.m33 * (Fr + zeta2 * r + gains.k2 * S1 + gains.k1 * sat(S1 / gains.phi))
    tau_u_raw = -p.m11 * (
        (p.m22 / p.m11) * v * r
        - (p.d11 / p.m11) * u
        + gains.k4 * S2
        + gains.k3 * sat(S2 / gains.phi)
    )
    lu, lr = gains.effort_limit
    c, sn = math.cos(psi), math.sin(psi)
    return USVControlOutput(
        _limit(tau_u_raw, lu),
        _limit(tau_r_raw, lr),
        S1,
        S2,
        (0.0, 0.0, psi - psi_hold),
        (u, v, r),
        (x * c + y * sn, -x * sn + y * c, psi),
        (tau_u_raw, tau_r_raw),
    )


class PathFollower:
    """The vessel's controller on a commanded path, evaluated at increasing sample times.

    Parameters
    ----------
    settings : PathSettings
        ``path`` (``paper`` is refused: nothing to command).
    dt : float
        Sample period [s].

    Attributes
    ----------
    segment : int or None
        Index i of the segment followed (w_i → w_{i+1}); None while holding.
    desired : tuple of 2
        The desired point (x_d, y_d) in the odom frame at the last sample [m] (while
        holding: where the hold began).
    refusals : list of str
        Paths refused when they came due (the current one kept).
    """

    def __init__(self, settings: PathSettings, dt: float) -> None:
        if not settings.commanded:
            raise ValueError("reference_source 'paper' takes no path")
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt = {dt} s must be finite and > 0")
        if not (settings.speed > 0.0 and settings.acceptance_radius > 0.0):
            raise ValueError("path speed and acceptance radius must be > 0")
        self.settings = settings
        self.dt = float(dt)
        self.line = LinePath(settings.speed, 0.0)
        self._ilos = None if settings.guidance is None else ILOSLine(self.line, settings.guidance)
        self.refusals: list[str] = []
        self._pending: list[tuple[float | None, int, PathCommand]] = []
        self._order = 0
        self._segments: tuple[Segment, ...] = ()
        self.segment: int | None = None
        self._theta = 0.0
        self._t_start = 0.0
        self._s0 = 0.0
        self._psi_hold: float | None = None
        self._last_t = -math.inf
        self.desired: tuple[float, float] = (math.nan, math.nan)

    def schedule(self, command: PathCommand) -> None:
        """Queue ``command``; it applies at the first sample at or after its time.

        Raises
        ------
        ValueError
            Its time is not finite.
        """
        if command.time is not None and not math.isfinite(command.time):
            raise ValueError(f"path time {command.time} s is not finite")
        self._pending.append((command.time, self._order, command))
        self._order += 1
        self._pending.sort(key=lambda c: (-math.inf if c[0] is None else c[0], c[1]))

    def control(
        self, s: State, t: float, gains: USVControllerGains, p: USVParams
    ) -> USVControlOutput:
        """(τu, τr) at sample time ``t`` [s] from the state ``s`` (ψ unwrapped), due paths
        applied, segments switched."""
        t = float(t)
        if not math.isfinite(t) or t < self._last_t:
            raise ValueError(f"path followed at t = {t} s, after {self._last_t} s")
        self._last_t = t
        if self._psi_hold is None and self.segment is None:
            self._hold(s)
        tol = _DUE * self.dt
        while self._pending and (self._pending[0][0] is None or self._pending[0][0] <= t + tol):
            self._apply(self._pending.pop(0)[2], s, t)
        self._advance(s, t)
        if self.segment is None:
            assert self._psi_hold is not None
            return hold_control(s, self._psi_hold, gains, p)
        seg = self._segments[self.segment]
        tau = (t - self._t_start) + self._s0 / self.settings.speed
        self.desired = seg.point(self.settings.speed * tau)
        local = seg.to_frame(s, self._theta, 0.0)
        if self._ilos is not None:
            return self._ilos.control(local, tau, gains, p, clock=t)
        return usv_control(local, tau, gains, p, self.line)

    def _apply(self, cmd: PathCommand, s: State, t: float) -> None:
        try:
            pts = check_waypoints(cmd.waypoints)
        except ValueError as exc:
            self.refusals.append(f"path for t = {t:g} s refused: {exc}")
            return
        self._segments = tuple(Segment(a, b) for a, b in zip(pts, pts[1:]))
        if self._segments:
            self._begin(0, s, t)
        else:
            self._hold(s)

    def _begin(self, i: int, s: State, t: float) -> None:
        seg = self._segments[i]
        self.segment = i
        self._psi_hold = None
        th = seg.angle
        previous = self._theta
        self._theta = th + 2.0 * math.pi * round((s[2] - th) / (2.0 * math.pi))
        if self._ilos is not None and self._ilos.guidance.started:
            # ψ_d continuous in the odom frame across the turn (docs/design.md §2.1)
            self._ilos.guidance.rotate(self._theta - previous)
        self._t_start = t
        self._s0 = seg.along(s[0], s[1])

    def _hold(self, s: State) -> None:
        self.segment = None
        if self._ilos is not None:
            self._ilos.guidance.stop()
        self._psi_hold = float(s[2])
        self.desired = (float(s[0]), float(s[1]))

    def _advance(self, s: State, t: float) -> None:
        """Next segment(s) while the vessel is within R of the segment's end or past it."""
        x, y = s[0], s[1]
        while self.segment is not None:
            seg = self._segments[self.segment]
            near = math.hypot(x - seg.end[0], y - seg.end[1]) <= self.settings.acceptance_radius
            if not (near or seg.along(x, y) >= seg.length):
                return
            if self.segment + 1 < len(self._segments):
                self._begin(self.segment + 1, s, t)
            else:
                self._hold(s)
