"""A link reference built from trajectory points, C⁴ in time (issue 26; docs/design.md §1.1).

The FJM's feed-forward needs x3d and its derivatives up to the 4th (x2d = ẋ1d uses x3d''',
ẋ2d = ẍ1d uses x3d''''), so the interpolant must have four continuous derivatives.

Choice: one polynomial of degree 9 per segment (quintic-Hermite's idea carried to the 4th
derivative). Each segment matches position, velocity, acceleration, jerk and snap at both
ends (10 conditions, 10 coefficients); at a trajectory point the jerk and the snap are 0, the
velocity and acceleration those of the point (``trajectory_msgs/JointTrajectoryPoint``).
Why not a global C⁴ spline: a spline cannot honour the velocities and accelerations a
planner sends, a change of one point moves the whole curve (and rings between the points),
and starting a replacement from an arbitrary state needs the same local construction anyway.
The local polynomial gives all of it: every derivative up to the 4th is continuous at every
point, at a replacement (the new first segment starts from the old reference's full state)
and at the end (the last point must be at rest). The price: jerk and snap are pinned to 0 at
the points, so a point is passed a little more "carefully" than a spline would.

Semantics (ros2_controllers' joint_trajectory_controller):

* before the first point and after the last, the reference holds a position, with zero
  derivatives (:meth:`Trajectory.hold` for the measured position at activation);
* a trajectory received at t_r replaces the rest of the current one, starting from the
  current reference state (x3d, ẋ3d, ẍ3d, x3d''', x3d'''') at t_r (:meth:`Trajectory.replace`);
  ``time_from_start`` counts from t_r;
* a point without a velocity gets the harmonic mean of the two neighbouring slopes (0 where
  they differ in sign: no overshoot of a local extremum, as in Fritsch-Butland's monotone
  cubic), a point without an acceleration gets 0.

Refused (``ValueError``, fail closed): an empty trajectory, times not finite or not strictly
increasing, a first point at time 0 elsewhere than the current reference (a jump), a last
point with a velocity or acceleration other than 0 (the hold after it would jump).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt

from ._ops import Real

DEGREE = 9
"""Degree of each segment's polynomial."""

START_TOLERANCE = 1e-6
"""|position − current reference| [rad] under which a first point at time 0 is accepted."""

_ORDERS = 5  # value and derivatives 1..4


def _hermite_matrix() -> npt.NDArray[np.float64]:
    """Rows: d^k/dτ^k of τ^n at τ = 0 (k = 0..4) and at τ = 1 (k = 0..4); n = 0..9."""
    m = np.zeros((2 * _ORDERS, DEGREE + 1))
    for k in range(_ORDERS):
        m[k, k] = math.factorial(k)
        for n in range(k, DEGREE + 1):
            m[_ORDERS + k, n] = math.factorial(n) / math.factorial(n - k)
    return m


_HERMITE = _hermite_matrix()
_FACTORIALS = np.array([math.factorial(k) for k in range(_ORDERS)], dtype=float)
# D[d, n] = n!/(n−d)!: coefficient of τ^(n−d) in d^d/dτ^d of τ^n.
_DERIV = np.array(
    [
        [math.factorial(n) / math.factorial(n - d) if n >= d else 0.0 for n in range(DEGREE + 1)]
        for d in range(_ORDERS)
    ]
)


@dataclass(frozen=True)
class TrajectoryPoint:
    """One point, as ``trajectory_msgs/JointTrajectoryPoint`` carries it for one joint.

    Attributes
    ----------
    time_from_start : float
        Time of the point after the trajectory is received [s].
    position : float
        x3d [rad].
    velocity : float or None
        ẋ3d [rad/s]; None: the harmonic mean of the neighbouring slopes (0 at the last point).
    acceleration : float or None
        ẍ3d [rad/s²]; None: 0.
    """

    time_from_start: float
    position: float
    velocity: float | None = None
    acceleration: float | None = None


def _frozen(a: npt.ArrayLike) -> npt.NDArray[np.float64]:
    out = np.array(a, dtype=float)
    out.flags.writeable = False
    return out


def segment_coefficients(
    start: Sequence[float], end: Sequence[float], duration: float
) -> npt.NDArray[np.float64]:
    """Coefficients c_0..c_9 of p(τ) = Σ c_n τ^n, τ = (t − t_a)/T ∈ [0, 1].

    Parameters
    ----------
    start, end : sequence of 5 floats
        (x, ẋ, ẍ, x''', x'''') at t_a and at t_a + T [rad, rad/s, ... rad/s⁴].
    duration : float
        T [s], > 0.

    Returns
    -------
    ndarray, shape (10,)
        p^(k)(0) = start[k]·T^k and p^(k)(1) = end[k]·T^k for k = 0..4.
    """
    scale = duration ** np.arange(_ORDERS)
    c = np.empty(DEGREE + 1)
    # The conditions at τ = 0 give c_0..c_4 directly; the 5×5 block at τ = 1 the rest.
    c[:_ORDERS] = np.asarray(start, float) * scale / _FACTORIALS
    rhs = np.asarray(end, float) * scale - _HERMITE[_ORDERS:, :_ORDERS] @ c[:_ORDERS]
    c[_ORDERS:] = np.linalg.solve(_HERMITE[_ORDERS:, _ORDERS:], rhs)
    return c


def _default_velocities(
    times: npt.NDArray[np.float64], pos: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """Harmonic mean of the slopes on both sides of each interior knot, 0 at a sign change."""
    d = np.diff(pos) / np.diff(times)
    v = np.zeros_like(pos)
    left, right = d[:-1], d[1:]
    same = left * right > 0.0
    v[1:-1] = np.where(same, 2.0 * left * right / np.where(same, left + right, 1.0), 0.0)
    return v


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Piecewise degree-9 polynomial reference x3d(t), C⁴, held constant outside its knots.

    Build with :meth:`hold` and :meth:`replace`; evaluate with :meth:`derivatives`. A
    replacement keeps the segments before it, so the whole history can be evaluated again
    (for a report); a :meth:`replace` costs O(number of segments so far).

    Attributes
    ----------
    knots : ndarray, shape (m + 1,)
        Segment boundaries, absolute times [s], strictly increasing.
    coefficients : ndarray, shape (m, 10)
        Per segment, the coefficients of p(τ), τ = (t − knots[i])/(knots[i+1] − knots[i]).
    """

    knots: npt.NDArray[np.float64] = field(repr=False)
    coefficients: npt.NDArray[np.float64] = field(repr=False)

    @classmethod
    def hold(cls, position: float, t0: float = 0.0) -> Trajectory:
        """Hold ``position`` [rad] from ``t0`` [s] on (the JTC's state at activation)."""
        if not (math.isfinite(position) and math.isfinite(t0)):
            raise ValueError(f"hold position {position} rad at t0 = {t0} s is not finite")
        c = np.zeros((1, DEGREE + 1))
        c[0, 0] = position
        # One segment of zero length: evaluated as the constant ``position`` everywhere.
        return cls(_frozen([t0, t0]), _frozen(c))

    @property
    def start_time(self) -> float:
        """First knot [s]."""
        return float(self.knots[0])

    @property
    def end_time(self) -> float:
        """Last knot [s]; after it the last position is held."""
        return float(self.knots[-1])

    def derivatives(self, t: Real) -> tuple[Real, Real, Real, Real, Real]:
        """(x3d, ẋ3d, ẍ3d, x3d''', x3d'''') at ``t`` [s]: floats, or arrays of t's shape (n,)."""
        if np.ndim(t) == 0:
            return self.state(float(t))
        out = self._evaluate(np.asarray(t, dtype=float).reshape(-1))
        return (out[0], out[1], out[2], out[3], out[4])

    @cached_property
    def _scalar_tables(self) -> tuple[list[float], list[list[list[float]]]]:
        """Knots and, per segment and derivative, c_n·n!/(n−d)! as Python floats."""
        rows = [
            [(self.coefficients[i, d:] * _DERIV[d, d:]).tolist() for d in range(_ORDERS)]
            for i in range(self.coefficients.shape[0])
        ]
        return self.knots.tolist(), rows

    def _evaluate(self, t: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        k, c = self.knots, self.coefficients
        m = c.shape[0]
        durations = np.diff(k)
        idx = np.clip(np.searchsorted(k, t, side="right") - 1, 0, m - 1)
        span = durations[idx]
        live = span > 0.0
        tau = np.where(live, (t - k[idx]) / np.where(live, span, 1.0), 0.0)
        before = t < k[0]
        after = t >= k[-1]
        tau = np.where(after, 1.0, np.where(before, 0.0, tau))
        out = np.empty((_ORDERS, t.shape[0]))
        inv = 1.0 / np.where(live, span, 1.0)
        scale = np.ones_like(inv)
        for d in range(_ORDERS):  # the same operations, in the same order, as :meth:`state`
            dc = c[idx, d:] * _DERIV[d, d:]  # (n, 10 − d)
            acc = dc[:, -1].copy()
            for j in range(dc.shape[1] - 2, -1, -1):
                acc = acc * tau + dc[:, j]
            out[d] = acc * scale
            scale = scale * inv
        out[1:, before | after] = 0.0
        out[1:, ~live] = 0.0
        return out

    def state(self, t: float) -> tuple[float, float, float, float, float]:
        """(x3d, ẋ3d, ẍ3d, x3d''', x3d'''') at a scalar ``t`` [s], as floats.

        Pure Python (a few µs, for a controller sampling once per step); equal bit for bit
        to the array evaluation.
        """
        t = float(t)
        knots, rows = self._scalar_tables
        i = min(max(bisect.bisect_right(knots, t) - 1, 0), len(rows) - 1)
        span = knots[i + 1] - knots[i]
        live = span > 0.0
        tau = (t - knots[i]) / span if live else 0.0
        outside = t < knots[0] or t >= knots[-1]
        if t >= knots[-1]:
            tau = 1.0
        elif t < knots[0]:
            tau = 0.0
        inv = 1.0 / span if live else 1.0
        out = [0.0] * _ORDERS
        scale = 1.0
        for d in range(_ORDERS if live and not outside else 1):
            row = rows[i][d]
            acc = row[-1]
            for j in range(len(row) - 2, -1, -1):
                acc = acc * tau + row[j]
            out[d] = acc * scale
            scale = scale * inv
        return (out[0], out[1], out[2], out[3], out[4])

    def replace(self, t_received: float, points: Sequence[TrajectoryPoint]) -> Trajectory:
        """The trajectory ``points`` received at ``t_received`` [s] replaces the rest of this one.

        The new part starts from this reference's state (x3d and four derivatives) at
        t_received, so every derivative up to the 4th is continuous there; before
        t_received the result equals this trajectory.

        Raises
        ------
        ValueError
            Empty ``points``; a time not finite or not strictly increasing; a first point at
            time 0 away from the current reference; a last point not at rest; a value not
            finite.
        """
        t_r = float(t_received)
        if not math.isfinite(t_r):
            raise ValueError(f"trajectory received at t = {t_received} s: time not finite")
        if len(points) == 0:
            raise ValueError(
                "empty trajectory refused: to stop, send one point at the position to hold"
            )
        start = self.state(t_r)
        pts = list(points)
        for i, pt in enumerate(pts):
            vals = [pt.time_from_start, pt.position, pt.velocity, pt.acceleration]
            if not all(v is None or math.isfinite(v) for v in vals):
                raise ValueError(f"trajectory point {i}: a value is not finite ({pt})")
        if pts[0].time_from_start == 0.0:
            if abs(pts[0].position - start[0]) > START_TOLERANCE:
                raise ValueError(
                    f"trajectory point 0 at time_from_start 0 is at {pts[0].position:g} rad, "
                    f"the reference at {start[0]:g} rad: that is a jump (give it a later time)"
                )
            pts = pts[1:]
            if not pts:
                raise ValueError("trajectory has only a point at time_from_start 0")
        times = np.array([0.0] + [p.time_from_start for p in pts]) + t_r
        rel = np.array([p.time_from_start for p in pts])
        if np.any(rel <= 0.0) or np.any(np.diff(rel) <= 0.0):
            raise ValueError(
                f"trajectory times_from_start {rel.tolist()} s must be > 0 and strictly increasing"
            )
        last = pts[-1]
        if (last.velocity or 0.0) != 0.0 or (last.acceleration or 0.0) != 0.0:
            raise ValueError(
                "the last trajectory point must be at rest (velocity and acceleration 0): "
                "the position is held after it"
            )
        pos = np.array([start[0]] + [p.position for p in pts])
        vel = _default_velocities(times, pos)
        vel[0] = start[1]
        for i, pt in enumerate(pts, start=1):
            if pt.velocity is not None:
                vel[i] = pt.velocity
        vel[-1] = 0.0
        acc = [start[2]] + [p.acceleration or 0.0 for p in pts]
        states = [list(start)] + [[pos[i], vel[i], acc[i], 0.0, 0.0] for i in range(1, len(pos))]
        new = [
            segment_coefficients(states[i], states[i + 1], float(times[i + 1] - times[i]))
            for i in range(len(pts))
        ]
        old_k, old_c = self._before(t_r)
        knots = np.concatenate([old_k, times])
        coeffs = np.concatenate([old_c, np.array(new)], axis=0)
        return Trajectory(_frozen(knots), _frozen(coeffs))

    def _before(self, t_r: float) -> tuple[npt.NDArray[Any], npt.NDArray[Any]]:
        """Knots before t_r and segments on [knots[0], t_r], the last one cut at t_r."""
        k, c = self.knots, self.coefficients
        if t_r <= k[0]:
            return np.zeros(0), np.zeros((0, DEGREE + 1))
        keep_k: list[float] = []
        keep_c: list[npt.NDArray[Any]] = []
        for i in range(c.shape[0]):
            a, b = float(k[i]), float(k[i + 1])
            if b <= a or a >= t_r:
                continue
            keep_k.append(a)
            if b <= t_r:
                keep_c.append(c[i])
            else:  # cut: τ' = (t − a)/(t_r − a) = τ·T/(t_r − a)
                r = (t_r - a) / (b - a)
                keep_c.append(c[i] * r ** np.arange(DEGREE + 1))
        end = float(k[-1])
        if end < t_r:  # hold from the last knot to t_r: a constant segment
            hold = np.zeros(DEGREE + 1)
            hold[0] = self.state(end)[0]
            keep_k.append(end)
            keep_c.append(hold)
        if not keep_c:
            return np.zeros(0), np.zeros((0, DEGREE + 1))
        return np.array(keep_k), np.array(keep_c)
