"""The velocity observers of docs/design.md §1.2: formulas term by term, and convergence.

The expected right-hand sides are written out here from the SPEC (Eq. 4 for the SMO,
Eqs. 22-24 for the PBSMO) and compared with the core at random points, including
points where x̃1 or x̃3 is exactly zero (sgn(0) = 0).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ums_control.core import fjm
from ums_control.core._ops import sgn
from ums_control.core.disturbances import NoDisturbance
from ums_control.core.integrators import rk4_step
from ums_control.core.observers import ObserverGains, observer_rhs, observer_step
from ums_control.core.plants import FJMPlant
from ums_control.core.scenario import FJMScenario, RunSettings
from ums_control.core.simulate import simulate
from ums_control.core.steppers import FJMObserver

P = fjm.FJMParams()
PAPER = ObserverGains()


def sign0(v: float) -> float:
    """sgn with sgn(0) = 0 (SPEC notation)."""
    return 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)


def spec_rhs(xh, y1, y3, u, t, g: ObserverGains):
    """docs/design.md §1.2 written out independently of the core."""
    x1, x2, x3, x4 = xh
    e1, e3 = y1 - x1, y3 - x3
    f1h = (P.K / P.J) * (x3 - x1) - (P.B_m / P.J) * x2
    f2h = (P.K / P.I) * (x1 - x3) - (P.m * P.g * P.L / P.I) * math.sin(x3)
    gu = u / P.J
    (h1, h2, h3, h4), (m1, m2, m3, m4) = g.eta, g.mu
    if g.kind == "smo":  # Eq. 4
        return (
            x2 + h1 * e1 + m1 * sign0(e1),
            f1h + gu + h2 * e1 + m2 * sign0(e1),
            x4 + h3 * e3 + m3 * sign0(e3),
            f2h + h4 * e3 + m4 * sign0(e3),
        )
    (w1, w2), (g1, g2), (a1, a2) = g.w_bar, g.gamma, g.r_amplitude
    v1 = -(w1 + g1) * sign0(e1) + a1 * math.sin(t)  # Eq. 23
    v2 = -(w2 + g2) * sign0(e3) + a2 * math.sin(t)  # Eq. 24
    return (  # Eq. 22
        x2 + h1 * e1 - m1 * v1,
        f1h + gu + h2 * e1 - m2 * v1,
        x4 + h3 * e3 - m3 * v2,
        f2h + h4 * e3 - m4 * v2,
    )


finite = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False)
pos = st.floats(0.01, 5.0, allow_nan=False, allow_infinity=False)
gains_st = st.builds(
    ObserverGains,
    kind=st.sampled_from(["smo", "pbsmo"]),
    eta=st.tuples(pos, pos, pos, pos),
    mu=st.tuples(pos, pos, pos, pos),
    w_bar=st.tuples(pos, pos),
    gamma=st.tuples(pos, pos),
    r_amplitude=st.tuples(pos, pos),
)


def _close(a, b) -> None:
    for i, (x, y) in enumerate(zip(a, b)):
        assert math.isclose(x, y, rel_tol=1e-12, abs_tol=1e-12), (i, x, y)


@settings(max_examples=200, deadline=None)
@given(
    xh=st.tuples(finite, finite, finite, finite),
    y1=finite,
    y3=finite,
    u=st.floats(-50, 50),
    t=st.floats(0, 100),
    g=gains_st,
    zero1=st.booleans(),
    zero3=st.booleans(),
)
def test_observer_rhs_matches_spec(xh, y1, y3, u, t, g, zero1, zero3) -> None:
    """Each component of x̂̇ equals docs/design.md §1.2 (both kinds, random gains and points)."""
    if zero1:
        y1 = xh[0]  # x̃1 = 0 exactly: the sgn term vanishes
    if zero3:
        y3 = xh[2]
    _close(observer_rhs(xh, y1, y3, u, t, g, P), spec_rhs(xh, y1, y3, u, t, g))


@settings(max_examples=100, deadline=None)
@given(
    xh=st.tuples(finite, finite, finite, finite),
    y1=finite,
    y3=finite,
    u=st.floats(-50, 50),
    t=st.floats(0, 100),
    g=gains_st,
    dt=st.floats(1e-4, 1e-2),
)
def test_observer_step_is_explicit_euler(xh, y1, y3, u, t, g, dt) -> None:
    """x̂_{k+1} = x̂_k + dt·F(x̂_k, y_k, u_k, t_k) (docs/design.md §3, step 3)."""
    f = spec_rhs(xh, y1, y3, u, t, g)
    want = tuple(xi + dt * fi for xi, fi in zip(xh, f))
    _close(observer_step(xh, y1, y3, u, t, dt, g, P), want)


@pytest.mark.parametrize("kind", ["smo", "pbsmo"])
def test_sgn_zero_when_estimate_equals_measurement(kind: str) -> None:
    """With x̃1 = x̃3 = 0 only the model terms (and r(t) for the PBSMO) remain."""
    g = dataclasses.replace(PAPER, kind=kind)
    xh, u, t = (0.3, -0.2, 0.1, 0.4), 0.5, 1.2
    got = observer_rhs(xh, xh[0], xh[2], u, t, g, P)
    f1h = fjm.f1(xh[0], xh[1], xh[2], P) + u / P.J
    f2h = fjm.f2(xh[0], xh[2], P)
    if kind == "smo":
        want = (xh[1], f1h, xh[3], f2h)
    else:
        r1, r2 = g.r_amplitude[0] * math.sin(t), g.r_amplitude[1] * math.sin(t)
        m1, m2, m3, m4 = g.mu
        want = (xh[1] - m1 * r1, f1h - m2 * r1, xh[3] - m3 * r2, f2h - m4 * r2)
    _close(got, want)


def test_ops_sgn_of_zero() -> None:
    assert sgn(0.0) == 0.0 and sgn(-0.0) == 0.0
    assert sgn(2.5) == 1.0 and sgn(-1e-300) == -1.0
    np.testing.assert_array_equal(sgn(np.array([-2.0, 0.0, 3.0])), [-1.0, 0.0, 1.0])


@pytest.mark.parametrize("kind", ["smo", "pbsmo"])
def test_observer_rhs_batched_equals_single(kind: str) -> None:
    rng = np.random.default_rng(3)
    g = dataclasses.replace(PAPER, kind=kind)
    xh = rng.normal(size=(4, 6))
    y1, y3 = rng.normal(size=6), rng.normal(size=6)
    y1[2] = xh[0, 2]  # one exact zero of x̃1 in the batch
    u = rng.normal(size=6)
    batch = observer_rhs(tuple(xh), y1, y3, u, 0.7, g, P)
    for i in range(6):
        single = observer_rhs(
            tuple(float(v) for v in xh[:, i]), float(y1[i]), float(y3[i]), float(u[i]), 0.7, g, P
        )
        _close([float(b[i]) for b in batch], single)


def test_unknown_observer_kind_raises() -> None:
    g = dataclasses.replace(PAPER, kind="bogus")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        observer_rhs((0.0, 0.0, 0.0, 0.0), 0.0, 0.0, 0.0, 0.0, g, P)


# --------------------------------------------------------------------- convergence

OFFSET = (0.3, -0.5, -0.2, 0.4)  # x̃(0) = x(0) − x̂(0)
DT = 1e-3


def _open_loop_errors(g: ObserverGains, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Open loop with u = sin t from x(0) = 0, x̂(0) = −OFFSET; returns t, x − x̂."""
    plant = FJMPlant(P, NoDisturbance(2), (0.0, 0.0, 0.0, 0.0), DT)
    obs = FJMObserver(g, P, tuple(-o for o in OFFSET), DT)
    n = int(round(T / DT))
    err = np.empty((n + 1, 4))
    for k in range(n + 1):
        t = k * DT
        u = math.sin(t)
        y1, y3 = plant.measure()
        err[k] = np.subtract(plant.state, obs.estimate)
        if k < n:
            obs.advance(y1, y3, u, t)
            plant.advance(u, k)
    return np.arange(n + 1) * DT, err


def _assert_converged(t: np.ndarray, err: np.ndarray, after: float) -> None:
    np.testing.assert_allclose(err[0], OFFSET, rtol=0, atol=1e-15)
    late = np.abs(err[t >= after]).max(axis=0)
    # positions: within a small band (the observer chatters at the dt·μ level)
    assert late[0] < 2e-3 and late[2] < 2e-3, late
    # velocities: reduced by a large factor from their initial values
    assert late[1] < abs(OFFSET[1]) / 50 and late[3] < abs(OFFSET[3]) / 50, late


@pytest.mark.parametrize("kind", ["smo", "pbsmo"])
def test_observer_converges_open_loop(kind: str) -> None:
    t, err = _open_loop_errors(dataclasses.replace(PAPER, kind=kind), 7.0)
    _assert_converged(t, err, after=5.0)


@pytest.mark.parametrize("kind", ["smo", "pbsmo"])
def test_observer_converges_closed_loop(kind: str) -> None:
    """The same inside the closed loop of docs/design.md §3 (simulate), observer-based control."""
    scn = FJMScenario(
        observer=dataclasses.replace(PAPER, kind=kind),
        initial_estimate=tuple(-o for o in OFFSET),  # type: ignore[arg-type]
        run=RunSettings(duration=7.0),
    )
    res = simulate(scn)
    names = ("q_m", "dq_m", "q_l", "dq_l")
    err = np.stack([res[n] - res[f"{n}_hat"] for n in names], axis=1)
    _assert_converged(res["t"], err, after=5.0)


def test_observer_without_correction_does_not_converge() -> None:
    """Discrimination: with negligible gains the initial error does not die out."""
    tiny = ObserverGains(kind="smo", eta=(1e-9,) * 4, mu=(1e-9,) * 4)
    t, err = _open_loop_errors(tiny, 7.0)
    late = np.abs(err[t >= 5.0]).max(axis=0)
    assert late[0] > 2e-3 or late[2] > 2e-3


# --------------------------------------------------------------- any interval (design.md §7.1)


@pytest.mark.parametrize("kind", ["smo", "pbsmo"])
def test_interval_of_one_period_is_one_euler_step(kind: str) -> None:
    """Δ = dt: advance_interval is the offline step of docs/design.md §3, bit for bit."""
    g = dataclasses.replace(PAPER, kind=kind)
    a = FJMObserver(g, P, (0.1, -0.2, 0.3, 0.05), DT)
    b = FJMObserver(g, P, (0.1, -0.2, 0.3, 0.05), DT)
    for k in range(50):
        t = k * DT
        y1, y3, u = 0.2 * math.sin(t), 0.1 * math.cos(t), math.sin(3 * t)
        a.advance(y1, y3, u, t)
        assert b.advance_interval(y1, y3, u, t, DT) == 1
        assert a.estimate == b.estimate


def test_interval_substeps_are_equal_and_no_longer_than_dt() -> None:
    """Δ = 3.5 dt: four explicit-Euler substeps of 0.875 dt at t, t + h, ... (design.md §7.1)."""
    xh0 = (0.1, -0.2, 0.3, 0.05)
    y1, y3, u, t, interval = 0.25, -0.1, 1.5, 2.0, 3.5 * DT
    obs = FJMObserver(PAPER, P, xh0, DT)
    assert obs.advance_interval(y1, y3, u, t, interval) == 4
    xh, h = xh0, interval / 4
    for i in range(4):  # written out from the SPEC, not through the core's step
        d = spec_rhs(xh, y1, y3, u, t + i * h, PAPER)
        xh = tuple(x + h * dx for x, dx in zip(xh, d))
    _close(obs.estimate, xh)
    # a hair above dt still needs two substeps; exactly k·dt needs k
    assert FJMObserver(PAPER, P, xh0, DT).advance_interval(y1, y3, u, t, DT * 1.001) == 2
    assert FJMObserver(PAPER, P, xh0, DT).advance_interval(y1, y3, u, t, 7 * DT) == 7


def test_interval_substeps_interpolate_the_measurement_to_its_end() -> None:
    """Given y at the end of the interval (the node has it), substep i of Δ = 3.5 dt uses
    y + (i/4)(y_end − y): the measurement as if sampled at t + i·h (design.md §7.1); for
    Δ ≤ dt (one substep) y_end changes nothing, bit for bit."""
    xh0 = (0.1, -0.2, 0.3, 0.05)
    y1, y3, u, t, interval = 0.25, -0.1, 1.5, 2.0, 3.5 * DT
    end = (0.31, -0.02)
    obs = FJMObserver(PAPER, P, xh0, DT)
    assert obs.advance_interval(y1, y3, u, t, interval, end) == 4
    xh, h = xh0, interval / 4
    for i in range(4):  # written out from the SPEC, not through the core's step
        a = i / 4
        yi1, yi3 = y1 + a * (end[0] - y1), y3 + a * (end[1] - y3)
        d = spec_rhs(xh, yi1, yi3, u, t + i * h, PAPER)
        xh = tuple(x + h * dx for x, dx in zip(xh, d))
    _close(obs.estimate, xh)
    held = FJMObserver(PAPER, P, xh0, DT)
    held.advance_interval(y1, y3, u, t, interval)
    assert held.estimate != obs.estimate
    for span in (DT, 0.6 * DT):
        a, b = FJMObserver(PAPER, P, xh0, DT), FJMObserver(PAPER, P, xh0, DT)
        a.advance_interval(y1, y3, u, t, span)
        b.advance_interval(y1, y3, u, t, span, end)
        assert a.estimate == b.estimate


def test_interpolated_measurements_leave_no_phantom_disturbance() -> None:
    """The disturbance observer (extension, design.md §1.6; ω = 50 rad/s as fjm_robust.yaml)
    on an exact model, open loop u = sin t, sampled every 4-8 ms: holding y_{j−1} over the
    interval lags the measurement by up to Δ and d̂_l integrates that lag (max |d̂_l| after
    2 s: 0.22 N·m measured); interpolated to y_j, d̂_l stays near the true 0 (0.002 N·m)."""
    w = 50.0
    g = ObserverGains(
        eta=(3 * w, 3 * w**2, 3 * w, 3 * w**2),
        mu=(1e-3,) * 4,
        r_amplitude=(0.0, 0.0),
        disturbance_gain=(w**3, w**3),
    )

    def worst_d_l(interpolate: bool) -> float:
        rng = np.random.default_rng(0)
        x: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
        obs = FJMObserver(g, P, [0.0] * 4, DT)
        t, y, worst = 0.0, (0.0, 0.0), 0.0
        while t < 4.0:
            h, u = DT * rng.uniform(4.0, 8.0), math.sin(t)

            def plant_rhs(s: float, z: tuple[float, ...], u: float = u) -> tuple[float, ...]:
                return fjm.rhs(*z, u, 0.0, 0.0, P)

            n = math.ceil(h / (DT / 4))
            for i in range(n):
                x = rk4_step(plant_rhs, t + i * h / n, x, h / n)
            obs.advance_interval(y[0], y[1], u, t, h, (x[0], x[2]) if interpolate else None)
            t, y = t + h, (x[0], x[2])
            d_hat = obs.disturbance_torques()
            assert d_hat is not None
            if t > 2.0:
                worst = max(worst, abs(float(d_hat[1])))
        return worst

    held, interpolated = worst_d_l(False), worst_d_l(True)
    assert interpolated < 0.01 < 0.1 < held, (interpolated, held)


def _irregular_open_loop(
    g: ObserverGains, T: float, seed: int, gap_prob: float = 0.0
) -> tuple[np.ndarray, np.ndarray, list[float]]:
    """Open loop, u = sin t, sampled at jittered intervals (0.3..2.5 dt), 50 ms gaps.

    The plant is integrated exactly over each interval (RK4 with steps ≤ dt/4, the
    effort held); the observer sees only the samples, as from a robot (docs/design.md §7.1).
    Returns the sample times, x − x̂ at them, and the end times of the gaps.
    """
    rng = np.random.default_rng(seed)
    x: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    obs = FJMObserver(g, P, tuple(-o for o in OFFSET), DT)
    t, ts, errs, gaps = 0.0, [], [], []
    while t < T:
        gap = rng.random() < gap_prob
        interval = 0.05 if gap else DT * rng.uniform(0.3, 2.5)
        u = math.sin(t)
        y1, y3 = x[0], x[2]
        ts.append(t)
        errs.append(np.subtract(x, obs.estimate))
        obs.advance_interval(y1, y3, u, t, interval)
        n = math.ceil(interval / (DT / 4))

        def plant_rhs(s: float, z: tuple[float, ...], u: float = u) -> tuple[float, ...]:
            return fjm.rhs(*z, u, 0.0, 0.0, P)

        for i in range(n):
            x = rk4_step(plant_rhs, t + i * interval / n, x, interval / n)
        t += interval
        if gap:
            gaps.append(t)
    return np.array(ts), np.array(errs), gaps


@pytest.mark.parametrize("kind", ["smo", "pbsmo"])
def test_observer_converges_with_irregular_samples(kind: str) -> None:
    """x̂ → x with samples at jittered intervals, as from a robot's clock."""
    t, err, _ = _irregular_open_loop(dataclasses.replace(PAPER, kind=kind), 7.0, seed=4)
    _assert_converged(t, err, after=5.0)


@pytest.mark.parametrize("kind", ["smo", "pbsmo"])
def test_observer_recovers_after_short_gaps(kind: str) -> None:
    """Across 50 ms without samples (held y) the error grows, then comes back within 0.3 s."""
    g = dataclasses.replace(PAPER, kind=kind)
    t, err, gaps = _irregular_open_loop(g, 7.0, seed=4, gap_prob=0.002)
    assert len([g for g in gaps if g >= 5.0]) >= 1, gaps
    clear = np.ones(len(t), dtype=bool)
    for end in gaps:
        clear &= ~((t >= end) & (t < end + 0.3))
    _assert_converged(t[clear], err[clear], after=5.0)
    # the gaps themselves are visible (so the exclusion above is not vacuous)
    late = t >= 5.0
    assert np.abs(err[~clear & late][:, 0]).max() > np.abs(err[clear & late][:, 0]).max()
