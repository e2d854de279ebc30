"""docs/design.md §4 metrics accumulated sample by sample, without keeping the time series.

A study (Monte Carlo, sweep, tuning) runs thousands of closed loops; storing every
signal of every run costs gigabytes (the 1,000-seed 100 s USV Monte Carlo held 5.9 GB).
:class:`FJMMetricStream` and :class:`USVMetricStream` fold each sample into running
sums, extremes and indices as the batch advances and give, at the end, exactly the
quantities of :func:`ums_control.core.metrics.fjm_metrics` / ``usv_metrics`` — same
definitions, same windows, same bands (tested against the stored series to 1e-12; the
only difference is the order of the floating-point additions of a sum).

Every array has shape (B,) (a batch of runs); results are arrays of shape (B,) with
NaN for "not settled" / "never reached" / "empty window".

How each definition streams (t_k = k·dt, k = 0..N):

* RMS over the window [t_w, T]: Σ e_k² and the row count over k with t_k ≥ t_w;
* max, peak: running maxima; IAE = (Σ |e3_k|)·dt;
* TV = Σ |u_k − u_{k−1}|, and over the window the terms whose two rows are both in it;
* settling time (the first t after which |err| ≤ band until T): the last index k* with
  |err_k| > band; t_s = (k* + 1)·dt, 0 if never outside, "not settled" if > T − 5 s.
  The FJM band 0.02·max|x3d| needs the whole reference, which is known before the run
  (x3d depends on t only): :func:`link_extremes` evaluates it over the grid with the same
  scalar calls the controller makes;
* overshoot: running max/min of q_l against the reference's extremes (for regulation,
  x3d ≡ 0 of a class-(1) file: against x3(0), :func:`~ums_control.core.metrics.
  regulation_overshoot_pct`, and the settling band is 2 % of |x3(0)|);
* reaching time: the first t with |S| ≤ φ.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from .fjm import link_reference
from .metrics import (
    FJM_WINDOW_START,
    SETTLING_BAND,
    SETTLING_MARGIN,
    USV_METRIC_KEYS,
    USV_WINDOW_START,
    regulation_overshoot_pct,
)

Array = npt.NDArray[np.float64]

FJM_STREAM_KEYS: tuple[str, ...] = (
    "e3_rms",
    "e3_max",
    "iae",
    "settling_time",
    "overshoot_pct",
    "peak_effort",
    "effort_tv",
    "effort_tv_ss",
    "reaching_time",
    "observer_rms_q_m",
    "observer_rms_dq_m",
    "observer_rms_q_l",
    "observer_rms_dq_l",
)
"""Scalar FJM metrics of a study: docs/design.md §4's, ``observer_rms`` split per state."""

USV_STREAM_KEYS: tuple[str, ...] = tuple(USV_METRIC_KEYS)
"""Scalar USV metrics of a study: exactly docs/design.md §4's."""


def link_extremes(steps: int, dt: float) -> tuple[float, float, float]:
    """(max x3d, min x3d, max|x3d|) over t_k = k·dt, k = 0..steps [rad].

    The same scalar :func:`~ums_control.core.fjm.link_reference` calls the controller
    makes at each sample, so the values equal the recorded ``q_l_ref`` bit for bit.
    """
    hi, lo, amp = -np.inf, np.inf, 0.0
    for k in range(steps + 1):
        q = float(link_reference(k * dt)[0])
        hi = q if q > hi else hi
        lo = q if q < lo else lo
        a = abs(q)
        amp = a if a > amp else amp
    return float(hi), float(lo), float(amp)


def _settling(last_out: npt.NDArray[np.int64], steps: int, dt: float) -> Array:
    """Settling times from the last index outside the band (−1: never outside).

    As :func:`ums_control.core.metrics.settling_time`: t of the first sample after the
    last excursion; NaN when that is past the end or later than T − 5 s.
    """
    first_in = last_out + 1
    ts = np.where(first_in > steps, np.inf, first_in.astype(float) * dt)
    out: Array = np.where(ts > steps * dt - SETTLING_MARGIN, np.nan, ts)
    return out


def _rms(sq_sum: Array, count: int) -> Array:
    if count == 0:
        return np.full(sq_sum.shape, np.nan)
    out: Array = np.sqrt(sq_sum / count)
    return out


class FJMMetricStream:
    """FJM metrics of docs/design.md §4 streamed over a batch of B runs.

    Parameters
    ----------
    steps : int
        N: samples k = 0..N are fed.
    dt : float
        Sample period [s].
    batch : int
        B.
    phi : float or ndarray of shape (B,)
        Boundary layer of the reaching criterion |S| ≤ φ.
    window_start : float
        Start of the steady window [s] (5 s).
    x3d_extremes : (float, float, float), optional
        (max x3d, min x3d, max|x3d|) of the run's reference (a class-(1) file's);
        default the FJM's, :func:`link_extremes`. All zero: regulation (module doc).
    band : float, optional
        A fixed settling band half-width (a class-(1) file's ``settling_band``); default
        2 % of max|x3d| (or of |x3(0)| for a regulation).
    """

    def __init__(
        self,
        steps: int,
        dt: float,
        batch: int,
        phi: Any,
        window_start: float = FJM_WINDOW_START,
        x3d_extremes: tuple[float, float, float] | None = None,
        band: float | None = None,
    ) -> None:
        self.steps, self.dt = int(steps), float(dt)
        self.phi = phi
        if x3d_extremes is None:
            x3d_extremes = link_extremes(self.steps, self.dt)
        self.x3d_max, self.x3d_min, self.amp = (float(v) for v in x3d_extremes)
        self.regulation = self.amp == 0.0
        self.band: Any = SETTLING_BAND * self.amp if band is None else band
        self.fixed_band = band is not None
        self.x3_0: Array = np.zeros(batch)
        self.window_start = window_start - 1e-12
        zeros = np.zeros(batch)
        self.iae = zeros.copy()
        self.sq = zeros.copy()
        self.e3_max = zeros.copy()
        self.obs_sq = np.zeros((4, batch))
        self.n_win = 0
        self.last_out = np.full(batch, -1, dtype=np.int64)
        self.ql_max = np.full(batch, -np.inf)
        self.ql_min = np.full(batch, np.inf)
        self.peak = zeros.copy()
        self.tv = zeros.copy()
        self.tv_ss = zeros.copy()
        self.reach = np.full(batch, np.nan)
        self.reached = np.zeros(batch, dtype=bool)
        self.all_reached = False
        self.u_prev: Array | None = None
        self.prev_in_win = False

    def update(self, k: int, x: Array, xh: tuple[Any, ...], u: Any, S: Any, x3d: float) -> None:
        """Fold sample k: true state ``x`` (4, B), estimate ``xh``, effort, S, x3d_k."""
        t = k * self.dt
        ql = x[2]
        if k == 0 and self.regulation:  # x3d ≡ 0: the band is 2 % of |x3(0)|
            self.x3_0 = np.array(ql, dtype=float)
            if not self.fixed_band:
                self.band = SETTLING_BAND * np.abs(self.x3_0)
        e3 = ql - x3d
        ae = np.abs(e3)
        self.iae += ae
        np.putmask(self.last_out, ae > self.band, k)
        np.maximum(self.ql_max, ql, out=self.ql_max)
        np.minimum(self.ql_min, ql, out=self.ql_min)
        au = np.abs(u)
        np.maximum(self.peak, au, out=self.peak)
        in_win = t >= self.window_start
        if in_win:
            self.n_win += 1
            self.sq += e3 * e3
            np.maximum(self.e3_max, ae, out=self.e3_max)
            d = x - np.array(xh)
            self.obs_sq += d * d
        if self.u_prev is not None:
            du = np.abs(u - self.u_prev)
            self.tv += du
            if in_win and self.prev_in_win:
                self.tv_ss += du
        self.u_prev = u
        self.prev_in_win = in_win
        if not self.all_reached:
            new = (np.abs(S) <= self.phi) & ~self.reached
            if new.any():
                self.reach[new] = t
                self.reached |= new
                self.all_reached = bool(self.reached.all())

    def result(self) -> dict[str, Array]:
        """The metrics, arrays of shape (B,) (keys :data:`FJM_STREAM_KEYS`)."""
        zero = np.zeros_like(self.ql_max)
        if self.regulation:
            overshoot = regulation_overshoot_pct(self.ql_max, self.ql_min, self.x3_0)
        else:
            over = np.maximum.reduce(
                [zero, self.ql_max - self.x3d_max, self.x3d_min - self.ql_min]
            )
            overshoot = 100.0 * over / self.amp
        nan = np.full(zero.shape, np.nan)
        obs = [_rms(self.obs_sq[i], self.n_win) for i in range(4)]
        return {
            "e3_rms": _rms(self.sq, self.n_win),
            "e3_max": self.e3_max.copy() if self.n_win else nan,
            "iae": self.iae * self.dt,
            "settling_time": _settling(self.last_out, self.steps, self.dt),
            "overshoot_pct": overshoot,
            "peak_effort": self.peak.copy(),
            "effort_tv": self.tv.copy(),
            "effort_tv_ss": self.tv_ss.copy(),
            "reaching_time": self.reach.copy(),
            "observer_rms_q_m": obs[0],
            "observer_rms_dq_m": obs[1],
            "observer_rms_q_l": obs[2],
            "observer_rms_dq_l": obs[3],
        }


class USVMetricStream:
    """USV metrics of docs/design.md §4 streamed over a batch of B runs.

    Parameters
    ----------
    steps, dt, batch
        As :class:`FJMMetricStream`.
    psi_d : float
        Desired heading [rad] (heading band 2 % of |ψ_d − ψ(0)|).
    path_velocity : (float, float)
        (ẋ_d, ẏ_d) of the line x_d = ẋ_d·t, y_d = ẏ_d·t [m/s] (final position error).
    window_start : float
        Start of the steady window [s] (20 s).
    """

    def __init__(
        self,
        steps: int,
        dt: float,
        batch: int,
        psi_d: float,
        path_velocity: tuple[float, float],
        window_start: float = USV_WINDOW_START,
    ) -> None:
        self.steps, self.dt = int(steps), float(dt)
        self.psi_d = float(psi_d)
        self.vx, self.vy = (float(v) for v in path_velocity)
        self.window_start = window_start - 1e-12
        self.sq = np.zeros((3, batch))
        self.n_win = 0
        self.peak = np.zeros((2, batch))
        self.tv = np.zeros((2, batch))
        self.last_out = np.full((2, batch), -1, dtype=np.int64)
        self.bands = np.zeros((2, batch))
        self.tau0 = np.zeros((2, batch))
        self.final = np.full(batch, np.nan)
        self.tau_prev: Array | None = None

    def update(self, k: int, s: Array, tau_u: Any, tau_r: Any, ze: tuple[Any, Any, Any]) -> None:
        """Fold sample k: state ``s`` (6, B), wrench (τu, τr), errors (z1e, z2e, z3e)."""
        tau = np.array((tau_u, tau_r))
        np.maximum(self.peak, np.abs(tau), out=self.peak)
        if self.tau_prev is None:
            self.tau0 = tau
            self.bands = SETTLING_BAND * np.array((np.abs(self.psi_d - s[2]), np.abs(ze[0])))
        else:
            self.tv += np.abs(tau - self.tau_prev)
        self.tau_prev = tau
        err = np.array((s[2] - self.psi_d, ze[0]))
        np.putmask(self.last_out, np.abs(err) > self.bands, k)
        if k * self.dt >= self.window_start:
            self.n_win += 1
            z = np.array(ze)
            self.sq += z * z
        if k == self.steps:
            t = self.steps * self.dt
            self.final = np.hypot(s[0] - self.vx * t, s[1] - self.vy * t)

    def result(self) -> dict[str, Array]:
        """The metrics, arrays of shape (B,) (keys :data:`USV_STREAM_KEYS`)."""
        rms = _rms(self.sq, self.n_win)
        ts = _settling(self.last_out, self.steps, self.dt)
        return {
            "position_error_final": self.final.copy(),
            "z1e_rms": rms[0],
            "z2e_rms": rms[1],
            "z3e_rms": rms[2],
            "heading_settling_time": ts[0],
            "along_track_settling_time": ts[1],
            "tau_u_initial": self.tau0[0].copy(),
            "tau_r_initial": self.tau0[1].copy(),
            "peak_tau_u": self.peak[0].copy(),
            "peak_tau_r": self.peak[1].copy(),
            "tau_u_tv": self.tv[0].copy(),
            "tau_r_tv": self.tv[1].copy(),
        }
