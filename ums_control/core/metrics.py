"""Performance metrics, one definition used by every report (docs/design.md §4).

All functions take signals with time along axis 0: shape (N+1,) for one run or
(N+1, B) for a batch, and return floats (one run) or arrays of shape (B,).
Settling times are ``None`` (NaN in a batch) when not settled.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]

FJM_WINDOW_START = 5.0
USV_WINDOW_START = 20.0
SETTLING_MARGIN = 5.0
"""A settling time later than T − 5 s counts as "not settled" (docs/design.md §4)."""
SETTLING_BAND = 0.02
"""The settling band as a fraction (docs/design.md §4): FJM 2 % of max|x3d|; USV 2 % of the initial
heading error and of the initial along-track error."""

FJM_METRIC_KEYS = (
    "e3_rms",
    "e3_max",
    "iae",
    "settling_time",
    "overshoot_pct",
    "peak_effort",
    "effort_tv",
    "effort_tv_ss",
    "observer_rms",
    "reaching_time",
)
USV_METRIC_KEYS = (
    "position_error_final",
    "z1e_rms",
    "z2e_rms",
    "z3e_rms",
    "heading_settling_time",
    "along_track_settling_time",
    "tau_u_initial",
    "tau_r_initial",
    "peak_tau_u",
    "peak_tau_r",
    "tau_u_tv",
    "tau_r_tv",
)


def rms(a: Array, mask: npt.NDArray[np.bool_] | None = None) -> Any:
    """Root mean square along axis 0 (over the rows where ``mask`` is true; NaN if none)."""
    sel = a if mask is None else a[mask]
    if sel.shape[0] == 0:
        return np.full(sel.shape[1:], np.nan)
    return np.sqrt(np.mean(sel * sel, axis=0))


def _max_or_nan(a: Array) -> Any:
    """Max along axis 0, NaN for an empty window (a run shorter than the window start)."""
    if a.shape[0] == 0:
        return np.full(a.shape[1:], np.nan)
    return np.max(a, axis=0)


def total_variation(u: Array, mask: npt.NDArray[np.bool_] | None = None) -> Any:
    """TV = Σ|u_k − u_{k−1}| (the chattering index), over consecutive rows in ``mask``."""
    du = np.abs(np.diff(u, axis=0))
    if mask is None:
        return du.sum(axis=0)
    both = mask[1:] & mask[:-1]
    return du[both].sum(axis=0)


def settling_time(t: Array, err: Array, band: Any, margin: float = SETTLING_MARGIN) -> Any:
    """First t after which |err| ≤ band until the end; None/NaN if later than T − margin.

    Parameters
    ----------
    t : ndarray, shape (N+1,)
    err : ndarray, shape (N+1,) or (N+1, B)
    band : float or ndarray of shape (B,)
    """
    outside = np.abs(err) > band
    n = t.shape[0]
    any_out = outside.any(axis=0)
    last = n - 1 - np.argmax(outside[::-1], axis=0)  # last index outside the band
    first_in = np.where(any_out, last + 1, 0)
    idx = np.minimum(first_in, n - 1)
    ts = np.where(first_in >= n, np.inf, t[idx])
    ts = np.where(ts > t[-1] - margin, np.nan, ts)
    return _scalar_or_none(ts)


def first_time(t: Array, cond: npt.NDArray[np.bool_]) -> Any:
    """First t where ``cond`` holds (None/NaN if never)."""
    hit = cond.any(axis=0)
    idx = np.argmax(cond, axis=0)
    return _scalar_or_none(np.where(hit, t[idx], np.nan))


def _scalar_or_none(v: Any) -> Any:
    arr = np.asarray(v, dtype=float)
    if arr.ndim == 0:
        return None if not np.isfinite(arr) else float(arr)
    return arr


def _out(v: Any) -> Any:
    arr = np.asarray(v, dtype=float)
    return float(arr) if arr.ndim == 0 else arr


def regulation_overshoot_pct(x3_max: Any, x3_min: Any, x3_0: Any) -> Any:
    """Overshoot [%] of a regulation to x3d ≡ 0 (a class-(1) file, docs/design.md §9).

    The excursion past 0 on the side opposite the start, relative to the start:
    100·max(0, −min x3)/x3(0) for x3(0) > 0, 100·max(0, max x3)/|x3(0)| for x3(0) < 0
    (NaN for x3(0) = 0: nothing to regulate). ``x3_max``, ``x3_min`` are the extremes of
    x3 over [0, T]; floats or arrays of shape (B,).
    """
    x0 = np.asarray(x3_0, dtype=float)
    past = np.where(x0 > 0.0, -np.asarray(x3_min, dtype=float), np.asarray(x3_max, dtype=float))
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(x0 != 0.0, 100.0 * np.maximum(past, 0.0) / np.abs(x0), np.nan)
    return _out(out)


def fjm_metrics(
    signals: Mapping[str, Array], phi: float, window_start: float = FJM_WINDOW_START
) -> dict[str, Any]:
    """FJM metrics of docs/design.md §4 from a run's signals.

    Needs ``t``, ``q_l``, ``q_l_ref``, ``u``, ``S``, the true states ``q_m, dq_m,
    q_l, dq_l`` and the estimates ``*_hat``. ``phi`` is the boundary layer of the
    reaching-time criterion |S| ≤ φ.
    """
    t = np.asarray(signals["t"], dtype=float)
    ql, x3d = signals["q_l"], signals["q_l_ref"]
    e3 = ql - x3d
    win = t >= window_start - 1e-12
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    amp = np.max(np.abs(x3d), axis=0)
    over = np.maximum.reduce(
        [np.zeros_like(amp), ql.max(axis=0) - x3d.max(axis=0), x3d.min(axis=0) - ql.min(axis=0)]
    )
    u = signals["u"]
    obs = [
        _out(rms(signals[n] - signals[f"{n}_hat"], win)) for n in ("q_m", "dq_m", "q_l", "dq_l")
    ]
    return {
        "e3_rms": _out(rms(e3, win)),
        "e3_max": _out(_max_or_nan(np.abs(e3[win]))),
        "iae": _out(np.sum(np.abs(e3), axis=0) * dt),
        "settling_time": settling_time(t, e3, SETTLING_BAND * amp),
        "overshoot_pct": _out(100.0 * over / amp),
        "peak_effort": _out(np.max(np.abs(u), axis=0)),
        "effort_tv": _out(total_variation(u)),
        "effort_tv_ss": _out(total_variation(u, win)),
        "observer_rms": obs,
        "reaching_time": first_time(t, np.abs(signals["S"]) <= phi),
    }


def usv_metrics(
    signals: Mapping[str, Array], psi_d: float, window_start: float = USV_WINDOW_START
) -> dict[str, Any]:
    """USV metrics of docs/design.md §4 from a run's signals.

    Needs ``t, x, y, psi, x_d, y_d, z1e, z2e, z3e, tau_u, tau_r``.
    """
    t = np.asarray(signals["t"], dtype=float)
    win = t >= window_start - 1e-12
    ex = signals["x"] - signals["x_d"][(slice(None),) + (None,) * (signals["x"].ndim - 1)]
    ey = signals["y"] - signals["y_d"][(slice(None),) + (None,) * (signals["y"].ndim - 1)]
    psi = signals["psi"]
    z1e = signals["z1e"]
    heading_band = SETTLING_BAND * np.abs(psi_d - psi[0])
    along_band = SETTLING_BAND * np.abs(z1e[0])
    tu, tr = signals["tau_u"], signals["tau_r"]
    return {
        "position_error_final": _out(np.hypot(ex[-1], ey[-1])),
        "z1e_rms": _out(rms(z1e, win)),
        "z2e_rms": _out(rms(signals["z2e"], win)),
        "z3e_rms": _out(rms(signals["z3e"], win)),
        "heading_settling_time": settling_time(t, psi - psi_d, heading_band),
        "along_track_settling_time": settling_time(t, z1e, along_band),
        "tau_u_initial": _out(tu[0]),
        "tau_r_initial": _out(tr[0]),
        "peak_tau_u": _out(np.max(np.abs(tu), axis=0)),
        "peak_tau_r": _out(np.max(np.abs(tr), axis=0)),
        "tau_u_tv": _out(total_variation(tu)),
        "tau_r_tv": _out(total_variation(tr)),
    }
