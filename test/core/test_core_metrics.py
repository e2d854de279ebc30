"""Metrics of docs/design.md §4 on synthetic signals whose answers are known by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ums_control.core import metrics as mt
from ums_control.systems import metrics_for

DT = 0.01


def grid(T: float, dt: float = DT) -> np.ndarray:
    return np.arange(int(round(T / dt)) + 1) * dt


# --------------------------------------------------------------------- elementary


@pytest.mark.parametrize("c", [0.0, 0.37, -2.5])
def test_rms_constant(c: float) -> None:
    assert mt.rms(np.full(101, c)) == pytest.approx(abs(c), rel=1e-14, abs=0)


@pytest.mark.parametrize("A", [1.0, 0.25, 3.0])
def test_rms_sinusoid_whole_periods(A: float) -> None:
    """A sin over whole periods (sampled uniformly, end excluded) has RMS A/√2."""
    per, periods = 200, 3
    k = np.arange(per * periods)
    assert mt.rms(A * np.sin(2 * np.pi * k / per)) == pytest.approx(A / math.sqrt(2), rel=1e-12)


def test_rms_mask_selects_rows() -> None:
    a = np.array([10.0, 10.0, 3.0, -3.0, 3.0])
    mask = np.array([False, False, True, True, True])
    assert mt.rms(a, mask) == pytest.approx(3.0, rel=1e-15)


@pytest.mark.parametrize(("A", "hold", "n"), [(1.0, 50, 1001), (0.3, 7, 100), (2.0, 1, 11)])
def test_total_variation_square_wave(A: float, hold: int, n: int) -> None:
    """A square wave ±A flipping every ``hold`` samples: TV = 2A·(number of flips)."""
    k = np.arange(n)
    u = A * (-1.0) ** (k // hold)
    flips = (n - 1) // hold
    assert mt.total_variation(u) == pytest.approx(2 * A * flips, rel=1e-14)


def test_total_variation_ramp_and_mask() -> None:
    u = np.array([0.0, 1.0, 3.0, 2.0, 2.0, 10.0])
    assert mt.total_variation(u) == pytest.approx(1 + 2 + 1 + 0 + 8)
    # only consecutive pairs with both samples in the mask count
    mask = np.array([True, True, False, True, True, True])
    assert mt.total_variation(u, mask) == pytest.approx(1 + 0 + 8)


@pytest.mark.parametrize("band", [0.02, 0.1, 0.5])
def test_settling_time_exponential(band: float) -> None:
    """e^{−t} stays within b from t = ln(1/b) on: the first sample at or after it."""
    t = grid(20.0)
    ts = mt.settling_time(t, np.exp(-t), band)
    assert ts is not None
    assert math.log(1 / band) <= ts + 1e-12 <= math.log(1 / band) + DT + 1e-12


def test_settling_time_negative_error_and_immediate() -> None:
    t = grid(20.0)
    ts = mt.settling_time(t, -3.0 * np.exp(-2.0 * t), 0.03)
    assert ts == pytest.approx(math.log(100.0) / 2.0, abs=DT)
    assert mt.settling_time(t, 0.001 * np.sin(t), 0.01) == 0.0  # inside from the start


def test_settling_time_never_settles() -> None:
    t = grid(20.0)
    assert mt.settling_time(t, np.sin(t), 0.5) is None
    # leaving the band at the very end is not settling either
    e = np.zeros_like(t)
    e[-1] = 1.0
    assert mt.settling_time(t, e, 0.1) is None


def test_settling_time_later_than_margin_is_none() -> None:
    """Settled at ln 50 ≈ 3.9 s but T = 8 s: later than T − 5 s → "not settled"."""
    t = grid(8.0)
    assert mt.settling_time(t, np.exp(-t), 0.02) is None
    assert mt.settling_time(t, np.exp(-t), 0.02, margin=1.0) is not None


def test_first_time() -> None:
    t = grid(10.0)
    S = 2.0 * np.exp(-t)
    ft = mt.first_time(t, np.abs(S) <= 0.1)
    assert math.log(20.0) <= ft + 1e-12 <= math.log(20.0) + DT + 1e-12
    assert mt.first_time(t, np.zeros_like(t, dtype=bool)) is None
    assert mt.first_time(t, np.ones_like(t, dtype=bool)) == 0.0


# --------------------------------------------------------------------- FJM


def fjm_signals(T: float = 20.0, e_big: float = 0.3, obs=(0.1, 0.2, 0.3, 0.4)) -> dict:
    """x3d = sin(πt/2) (peaks ±1 on the grid); e3 = e_big for t < 2.5 s then 0.01."""
    t = grid(T)
    n = t.size
    x3d = np.sin(np.pi * t / 2.0)
    e3 = np.where(np.arange(n) < 250, e_big, 0.01)
    ql = x3d + e3
    u = np.where(np.arange(n) % 2 == 0, 1.0, -1.0) * np.where(t >= 5.0 - 1e-12, 0.5, 2.0)
    u[0] = 7.0  # the peak
    S = 2.0 * np.exp(-t)
    sig = {
        "t": t,
        "q_l": ql,
        "q_l_ref": x3d,
        "u": u,
        "S": S,
        "q_m": np.cos(t),
        "dq_m": np.sin(3 * t),
        "dq_l": np.cos(2 * t),
    }
    for name, off in zip(("q_m", "dq_m", "q_l", "dq_l"), obs):
        sig[f"{name}_hat"] = sig[name] - off
    return sig


def test_fjm_metrics_by_hand() -> None:
    sig = fjm_signals()
    m = mt.fjm_metrics(sig, phi=0.1)
    assert set(m) == set(mt.FJM_METRIC_KEYS)
    n = sig["t"].size  # 2001
    assert m["e3_rms"] == pytest.approx(0.01, rel=1e-12)  # window [5, 20]: e3 = 0.01
    assert m["e3_max"] == pytest.approx(0.01, rel=1e-12)
    assert m["iae"] == pytest.approx((250 * 0.3 + (n - 250) * 0.01) * DT, rel=1e-12)
    # |e3| ≤ 0.02·max|x3d| = 0.02 from sample 250 (t = 2.5 s) on
    assert m["settling_time"] == pytest.approx(2.5, abs=1e-9)
    # q_l peaks at 1.3 (t = 1) against max x3d = 1: 30 %
    assert m["overshoot_pct"] == pytest.approx(30.0, rel=1e-12)
    assert m["peak_effort"] == 7.0
    # TV: |7 − (−2)| then 2000 alternations; amplitude 2 before 5 s, 0.5 after
    u = sig["u"]
    want_tv = float(np.sum(np.abs(np.diff(u))))
    assert m["effort_tv"] == pytest.approx(want_tv, rel=1e-12)
    n_win = int(np.sum(sig["t"] >= 5.0 - 1e-12))  # 1501 samples, 1500 pairs of ±0.5
    assert m["effort_tv_ss"] == pytest.approx((n_win - 1) * 1.0, rel=1e-12)
    assert m["observer_rms"] == pytest.approx([0.1, 0.2, 0.3, 0.4], rel=1e-12)
    assert math.log(20.0) <= m["reaching_time"] <= math.log(20.0) + DT + 1e-12


def test_fjm_overshoot_of_undershoot_and_scaled_link() -> None:
    sig = fjm_signals()
    # the link follows 1.1·x3d: 10 % above the max and 10 % below the min
    sig["q_l"] = 1.1 * sig["q_l_ref"]
    assert mt.fjm_metrics(sig, 0.1)["overshoot_pct"] == pytest.approx(10.0, rel=1e-12)
    # a link that stays inside the reference's range has no overshoot
    sig["q_l"] = 0.9 * sig["q_l_ref"]
    assert mt.fjm_metrics(sig, 0.1)["overshoot_pct"] == 0.0
    # only undershoot: min q_l = −1.25 against min x3d = −1
    ql = sig["q_l_ref"].copy()
    ql[np.argmin(ql)] = -1.25
    sig["q_l"] = ql
    assert mt.fjm_metrics(sig, 0.1)["overshoot_pct"] == pytest.approx(25.0, rel=1e-12)


def test_fjm_not_settled_is_none() -> None:
    sig = fjm_signals(T=20.0)
    e = np.where(sig["t"] < 16.0, 0.5, 0.0)  # settles at 16 s > T − 5 s
    sig["q_l"] = sig["q_l_ref"] + e
    assert mt.fjm_metrics(sig, 0.1)["settling_time"] is None


def test_fjm_reaching_never() -> None:
    sig = fjm_signals()
    sig["S"] = np.full_like(sig["t"], 1.0)
    assert mt.fjm_metrics(sig, 0.1)["reaching_time"] is None


# --------------------------------------------------------------------- USV


PSI_D = math.pi / 4


def usv_signals(T: float = 60.0, dx: float = 3.0, dy: float = 4.0, zoff=(0.2, 0.1, 0.05)):
    t = grid(T)
    n = t.size
    xd, yd = t.copy(), t.copy()
    ramp = np.clip(t / 10.0, 0.0, 1.0)  # position error grows to (dx, dy) by 10 s
    tau_u = np.linspace(100.0, 40.0, n)
    tau_u[3] = -250.0
    tau_r = np.where(np.arange(n) % 2 == 0, 1.5, -1.5)
    tau_r[0] = 30.0
    return {
        "t": t,
        "x": xd + dx * ramp,
        "y": yd + dy * ramp,
        "x_d": xd,
        "y_d": yd,
        "psi": PSI_D * (1.0 - np.exp(-t)),
        "z1e": np.where(t < 20.0, 2.0 * np.exp(-2.0 * t), zoff[0]),
        "z2e": np.where(t < 20.0, 1.0, zoff[1]),
        "z3e": np.where(t < 20.0, 1.0, -zoff[2]),
        "tau_u": tau_u,
        "tau_r": tau_r,
    }


def test_usv_metrics_by_hand() -> None:
    sig = usv_signals(zoff=(0.0, 0.1, 0.05))
    m = mt.usv_metrics(sig, PSI_D)
    assert set(m) == set(mt.USV_METRIC_KEYS)
    n = sig["t"].size
    assert m["position_error_final"] == pytest.approx(5.0, rel=1e-12)
    assert m["z1e_rms"] == 0.0
    assert m["z2e_rms"] == pytest.approx(0.1, rel=1e-12)
    assert m["z3e_rms"] == pytest.approx(0.05, rel=1e-12)
    # heading: ψ − ψ_d = −ψ_d e^{−t}, band 2 % of |ψ_d − ψ(0)| → ln 50
    assert math.log(50.0) <= m["heading_settling_time"] <= math.log(50.0) + DT + 1e-12
    # along track: z1e = 2 e^{−2t}, band 2 % of 2 → ln(50)/2
    lo = math.log(50.0) / 2
    assert lo <= m["along_track_settling_time"] <= lo + DT + 1e-12
    assert m["tau_u_initial"] == 100.0
    assert m["tau_r_initial"] == 30.0
    assert m["peak_tau_u"] == 250.0
    assert m["peak_tau_r"] == 30.0
    # τr: |−1.5 − 30| then n − 2 alternations of 3
    assert m["tau_r_tv"] == pytest.approx(31.5 + 3.0 * (n - 2), rel=1e-12)
    # τu: a monotone ramp from 100 to 40 with one spike to −250 at sample 3
    step = 60.0 / (n - 1)
    want = 60.0 - 2 * step + abs(-250.0 - (100 - 2 * step)) + abs(100 - 4 * step + 250.0)
    assert m["tau_u_tv"] == pytest.approx(want, rel=1e-12)


def test_usv_along_track_never_settles() -> None:
    sig = usv_signals()
    sig["z1e"] = 2.0 * np.cos(sig["t"])
    assert mt.usv_metrics(sig, PSI_D)["along_track_settling_time"] is None


# --------------------------------------------------------------------- batch == columns


def _same(a, b) -> None:
    if b is None:
        assert np.isnan(a)
    elif isinstance(b, list):
        for ai, bi in zip(a, b):
            _same(ai, bi)
    else:
        assert a == pytest.approx(b, rel=1e-12, abs=1e-15)


def test_elementary_batch_equals_columns() -> None:
    t = grid(20.0)
    cols = [np.exp(-t), np.sin(t), -3.0 * np.exp(-2.0 * t), 0.001 * np.cos(t)]
    batch = np.stack(cols, axis=1)
    bands = np.array([0.02, 0.5, 0.03, 0.01])
    st = mt.settling_time(t, batch, bands)
    ft = mt.first_time(t, np.abs(batch) <= 0.05)
    mask = t >= 5.0
    for i, c in enumerate(cols):
        _same(mt.rms(batch)[i], mt.rms(c))
        _same(mt.rms(batch, mask)[i], mt.rms(c, mask))
        _same(mt.total_variation(batch)[i], mt.total_variation(c))
        _same(mt.total_variation(batch, mask)[i], mt.total_variation(c, mask))
        _same(st[i], mt.settling_time(t, c, bands[i]))
        _same(ft[i], mt.first_time(t, np.abs(c) <= 0.05))
    assert np.isnan(st[1])  # the sinusoid never settles


def _stack(runs: list[dict]) -> dict:
    out = {}
    for key, v in runs[0].items():
        if key in ("t", "x_d", "y_d"):
            out[key] = v
        else:
            out[key] = np.stack([r[key] for r in runs], axis=1)
    return out


def test_fjm_metrics_batch_equals_columns() -> None:
    runs = [
        fjm_signals(),
        fjm_signals(e_big=0.6, obs=(0.0, 0.5, 0.01, 0.02)),
        fjm_signals(e_big=0.1),
    ]
    runs[2]["q_l"] = runs[2]["q_l_ref"] + np.where(runs[2]["t"] < 16.0, 0.5, 0.0)  # unsettled
    runs[1]["S"] = np.full_like(runs[1]["t"], 3.0)  # never reaches
    batch = mt.fjm_metrics(_stack(runs), phi=0.1)
    for i, r in enumerate(runs):
        single = mt.fjm_metrics(r, phi=0.1)
        for key in mt.FJM_METRIC_KEYS:
            got = batch[key]
            _same([g[i] for g in got] if key == "observer_rms" else got[i], single[key])


def test_usv_metrics_batch_equals_columns() -> None:
    runs = [usv_signals(), usv_signals(dx=-1.0, dy=0.5, zoff=(0.3, 0.0, 0.2)), usv_signals()]
    runs[2]["z1e"] = 2.0 * np.cos(runs[2]["t"])
    runs[2]["psi"] = runs[2]["psi"] + 0.3
    batch = mt.usv_metrics(_stack(runs), PSI_D)
    for i, r in enumerate(runs):
        single = mt.usv_metrics(r, PSI_D)
        for key in mt.USV_METRIC_KEYS:
            _same(batch[key][i], single[key])


def test_metrics_for_dispatch() -> None:
    sig = fjm_signals()
    assert metrics_for("fjm", sig, {"controller": {"phi": 0.1}}) == mt.fjm_metrics(sig, 0.1)
    with pytest.raises(ValueError, match="registered systems: fjm, usv, class1"):
        metrics_for("robot", sig, {})
