"""Reference sources of issue 26: C⁴ trajectories, the setpoint prefilter, the FJM feed-forward.

Independent checks: central differences for every derivative, left/right limits at knots and
at a replacement, scipy's expm and solve_ivp for the prefilter, and the FJM plant integrated
by solve_ivp under the feed-forward torque alone (no feedback) following the link reference.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ums_control.core import fjm
from ums_control.core.fjm import FJMParams
from ums_control.core.reference_model import (
    H_PEAK,
    SETTLING_98,
    ReferenceModel,
    SetpointReference,
)
from ums_control.core.references import (
    PaperSinusoid,
    Reference,
    feedforward_effort,
    fjm_feedforward,
    peak_feedforward_effort,
    reference_peaks,
)
from ums_control.core.trajectory import Trajectory, TrajectoryPoint

P = TrajectoryPoint
H = 1e-4  # central-difference step [s]

TRAJECTORIES = {
    "2 points": [P(1.0, 0.4), P(2.5, 0.1)],
    "3 points": [P(0.8, 0.3), P(2.0, -0.2), P(3.0, 0.25)],
    "5 points": [P(0.5, 0.2), P(1.2, 0.5), P(2.0, 0.6), P(2.6, 0.1), P(4.0, -0.3)],
    "5 points, velocities": [
        P(0.5, 0.2, 0.6),
        P(1.2, 0.5, 0.2, -0.4),
        P(2.0, 0.6, -0.1),
        P(2.6, 0.1, -0.8, 0.5),
        P(4.0, -0.3, 0.0),
    ],
    "3 points, velocities": [P(0.7, 0.3, 0.5), P(1.9, 0.6, 0.0), P(3.2, 0.0)],
}


def _build(points: list[TrajectoryPoint], t_r: float = 0.5, hold: float = 0.05) -> Trajectory:
    return Trajectory.hold(hold, t0=0.0).replace(t_r, points)


def _away_from(knots: np.ndarray, t: np.ndarray, gap: float) -> np.ndarray:
    return t[np.min(np.abs(t[:, None] - knots[None, :]), axis=1) > gap]


def _check_derivatives(ref: Reference, t: np.ndarray, safety: float = 4.0) -> None:
    """Each analytic derivative equals the central difference of the one below it.

    Tolerance from the error of the central difference of f^(d): h²/6·max|f^(d+3)|
    (truncation) plus eps·|f^(d)|/h (rounding); f^(5), f^(6) are estimated by differences of
    the analytic f^(4).
    """
    ana = [np.asarray(a) for a in ref.derivatives(t)]
    plus = [np.asarray(a) for a in ref.derivatives(t + H)]
    minus = [np.asarray(a) for a in ref.derivatives(t - H)]
    f5 = (plus[4] - minus[4]) / (2 * H)
    f6 = (plus[4] - 2 * ana[4] + minus[4]) / H**2
    higher = [*ana, f5, f6]
    for d in range(4):
        num = (plus[d] - minus[d]) / (2 * H)
        trunc = H**2 / 6 * np.max(np.abs(higher[d + 3]))
        tol = safety * (trunc + 1e-15 * (1 + np.abs(ana[d])) / H + 1e-12)
        err = np.abs(num - ana[d + 1])
        i = int(np.argmax(err / tol))
        assert err[i] <= tol[i], (
            f"derivative {d + 1} at t = {t[i]:.4f}: {err[i]:.3g} > {tol[i]:.3g}"
        )


def _segment_limits(tr: Trajectory) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """Exact left and right limits of the value and 4 derivatives at every knot.

    Computed from the coefficients with numpy.polynomial, independently of
    Trajectory.derivatives; outside the knots the reference is a hold (position, zeros).
    """
    from numpy.polynomial import polynomial as npoly

    k, c = tr.knots, tr.coefficients
    segs = [(float(k[i]), float(k[i + 1]), c[i]) for i in range(c.shape[0]) if k[i + 1] > k[i]]

    def at(seg: tuple[float, float, np.ndarray], tau: float) -> np.ndarray:
        a, b, coef = seg
        return np.array(
            [npoly.polyval(tau, npoly.polyder(coef, d)) / (b - a) ** d for d in range(5)]
        )

    def hold(v: np.ndarray) -> np.ndarray:
        return np.array([v[0], 0.0, 0.0, 0.0, 0.0])

    out = [(segs[0][0], hold(at(segs[0], 0.0)), at(segs[0], 0.0))]
    for left, right in zip(segs[:-1], segs[1:], strict=True):
        assert left[1] == right[0]
        out.append((left[1], at(left, 1.0), at(right, 0.0)))
    out.append((segs[-1][1], at(segs[-1], 1.0), hold(at(segs[-1], 1.0))))
    return out


def _scale(ref: Reference, t0: float, t1: float) -> np.ndarray:
    return 1.0 + np.max(np.abs(np.array(ref.derivatives(np.linspace(t0, t1, 4001)))), axis=1)


def _assert_c4(tr: Trajectory) -> None:
    scale = _scale(tr, tr.start_time - 1.0, tr.end_time + 1.0)
    for t, left, right in _segment_limits(tr):
        jump = np.abs(right - left)
        assert np.all(jump <= 1e-10 * scale), f"jump at t = {t}: {jump} (scale {scale})"


def _jumps(ref: Reference, t: float, eps: float) -> np.ndarray:
    return np.abs(np.array(ref.derivatives(t + eps)) - np.array(ref.derivatives(t - eps)))


def _assert_continuous(ref: Reference, t: float, scale: np.ndarray) -> None:
    """The change over t ± ε shrinks with ε where a function is continuous, not at a jump."""
    coarse, fine = _jumps(ref, t, 1e-6), _jumps(ref, t, 1e-8)
    assert np.all(fine <= 0.05 * coarse + 1e-10 * scale), (t, coarse, fine)


@pytest.mark.parametrize("name", sorted(TRAJECTORIES))
def test_trajectory_derivatives_are_numerical_derivatives(name: str) -> None:
    tr = _build(TRAJECTORIES[name])
    t = _away_from(tr.knots, np.linspace(-0.5, tr.end_time + 1.0, 701), 3 * H)
    _check_derivatives(tr, t)


@pytest.mark.parametrize("name", sorted(TRAJECTORIES))
def test_trajectory_passes_its_points(name: str) -> None:
    pts = TRAJECTORIES[name]
    tr = _build(pts, t_r=0.5)
    for pt in pts:
        x, v, a, j, s = tr.derivatives(0.5 + pt.time_from_start)
        assert x == pytest.approx(pt.position, abs=1e-12)
        if pt.velocity is not None:
            assert v == pytest.approx(pt.velocity, abs=1e-10)
        assert a == pytest.approx(pt.acceleration or 0.0, abs=1e-9)
        if pt is not pts[-1]:
            assert abs(j) < 1e-7 and abs(s) < 1e-6


@pytest.mark.parametrize("name", sorted(TRAJECTORIES))
def test_every_derivative_is_continuous_at_the_knots(name: str) -> None:
    tr = _build(TRAJECTORIES[name])
    _assert_c4(tr)
    scale = _scale(tr, 0.0, tr.end_time + 1.0)
    for k in tr.knots:
        _assert_continuous(tr, float(k), scale)


def test_replacement_keeps_every_derivative_continuous_and_the_past() -> None:
    first = _build(TRAJECTORIES["5 points"])
    t_r = 1.9  # inside a segment, moving: every derivative is non-zero there
    state = np.array(first.derivatives(t_r))
    assert np.all(np.abs(state[1:]) > 1e-3), state
    second = first.replace(t_r, [P(1.0, -0.4), P(2.0, 0.0)])
    assert t_r in second.knots
    _assert_c4(second)
    _assert_continuous(second, t_r, _scale(second, 0.0, t_r + 3.0))
    before = np.linspace(-1.0, t_r - 1e-6, 400)
    np.testing.assert_allclose(
        np.array(second.derivatives(before)),
        np.array(first.derivatives(before)),
        rtol=1e-9,
        atol=1e-9,
    )
    assert second.derivatives(t_r + 2.0)[0] == pytest.approx(0.0, abs=1e-12)
    t = _away_from(second.knots, np.linspace(0.0, t_r + 3.0, 601), 3 * H)
    _check_derivatives(second, t)


def test_replacement_during_the_hold_after_the_end() -> None:
    first = _build(TRAJECTORIES["2 points"])  # ends at 3.0 s on 0.1 rad
    second = first.replace(5.0, [P(1.0, 0.7)])
    assert second.derivatives(4.0) == (pytest.approx(0.1, abs=1e-12), 0.0, 0.0, 0.0, 0.0)
    assert second.derivatives(6.0)[0] == pytest.approx(0.7, abs=1e-12)
    _assert_c4(second)
    for t in (3.0, 5.0):
        _assert_continuous(second, t, _scale(second, 0.0, 7.0))


def test_hold_before_and_after() -> None:
    tr = Trajectory.hold(0.25, t0=1.0)
    for t in (-3.0, 1.0, 10.0):
        assert tr.derivatives(t) == (0.25, 0.0, 0.0, 0.0, 0.0)
    tr = tr.replace(2.0, [P(1.0, -0.5)])
    for t in (0.0, 1.5, 2.0):
        assert tr.derivatives(t) == (0.25, 0.0, 0.0, 0.0, 0.0)
    after = np.array(tr.derivatives(np.array([3.0, 3.5, 100.0])))
    np.testing.assert_allclose(after[0], -0.5, atol=1e-12)
    assert np.all(after[1:] == 0.0)


def test_scalar_and_array_evaluation_agree() -> None:
    tr = _build(TRAJECTORIES["5 points"])
    t = np.linspace(-1.0, 6.0, 57)
    arr = np.array(tr.derivatives(t))
    assert arr.shape == (5, 57)
    one = np.array([tr.derivatives(float(x)) for x in t]).T
    np.testing.assert_array_equal(arr, one)
    assert all(type(v) is float for v in tr.derivatives(1.3))


@pytest.mark.parametrize(
    ("points", "match"),
    [
        ([], "empty"),
        ([P(1.0, 0.1), P(1.0, 0.2)], "strictly increasing"),
        ([P(2.0, 0.1), P(1.0, 0.2)], "strictly increasing"),
        ([P(-1.0, 0.1)], "strictly increasing"),
        ([P(1.0, 0.1, 0.3)], "at rest"),
        ([P(1.0, 0.1, None, 0.2)], "at rest"),
        ([P(0.0, 0.4), P(1.0, 0.1)], "jump"),
        ([P(1.0, math.nan)], "not finite"),
    ],
)
def test_bad_trajectories_are_refused(points: list[TrajectoryPoint], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        Trajectory.hold(0.0).replace(0.0, points)


def test_first_point_at_zero_on_the_current_reference_is_accepted() -> None:
    tr = Trajectory.hold(0.2).replace(1.0, [P(0.0, 0.2), P(1.0, 0.5)])
    assert tr.derivatives(2.0)[0] == pytest.approx(0.5, abs=1e-12)


# --- setpoint prefilter -------------------------------------------------------------------


def _companion(w: float) -> np.ndarray:
    a = np.diag(np.ones(4), 1)
    a[-1] = [-(w**5), -5 * w**4, -10 * w**3, -10 * w**2, -5 * w]
    return a


@pytest.mark.parametrize(("w", "dt"), [(2.0, 0.01), (5.0, 0.002), (0.7, 0.05)])
def test_prefilter_transition_is_the_matrix_exponential(w: float, dt: float) -> None:
    from scipy.linalg import expm

    m = ReferenceModel(bandwidth=w, dt=dt)
    np.testing.assert_allclose(m.phi, expm(_companion(w) * dt), rtol=1e-12, atol=1e-13)


def test_prefilter_matches_an_ode_solver_with_the_ramped_input() -> None:
    from scipy.integrate import solve_ivp

    m = ReferenceModel(bandwidth=3.0, dt=0.01, max_velocity=0.4)
    ref = SetpointReference.build(m, 0.1, [(0.2, 1.0), (1.5, -0.5)], horizon=6.0)
    a, w = _companion(3.0), 3.0
    b = np.zeros(5)
    b[-1] = w**5

    def r(t: float) -> float:
        k = min(int(math.floor(t / m.dt)), ref.rates.shape[0] - 1)
        return float(ref.inputs[k] + ref.rates[k] * (t - k * m.dt))

    t_eval = np.linspace(0.0, 6.0, 301)
    sol = solve_ivp(
        lambda t, z: a @ z + b * r(t),
        (0.0, 6.0),
        [0.1, 0, 0, 0, 0],
        method="DOP853",
        rtol=1e-11,
        atol=1e-12,
        max_step=m.dt / 2,
        t_eval=t_eval,
    )
    assert sol.success
    got = np.array(ref.derivatives(t_eval))
    scale = 1.0 + np.max(np.abs(got), axis=1, keepdims=True)
    assert np.max(np.abs(got - sol.y) / scale) < 1e-7


@pytest.mark.parametrize("w", [1.0, 2.0, 8.0])
def test_step_response_is_monotone_and_settles_when_the_bandwidth_says(w: float) -> None:
    dt, t_cmd, step = 0.005, 0.3, 0.8
    m = ReferenceModel(bandwidth=w, dt=dt)
    t_end = t_cmd + 2 * SETTLING_98 / w
    ref = SetpointReference.build(m, -0.2, [(t_cmd, -0.2 + step)], horizon=t_end)
    t = np.arange(0.0, t_end, dt / 4)
    x = np.asarray(ref.derivatives(t)[0])
    # Rounding of z(τ) = e^{Aτ}(z − p(0)) + p(τ) is ~eps·5ρ/ω with ρ = step/dt: ~1e-13 here.
    assert np.all(np.diff(x) >= -1e-11 * step), "overshoot or ringing: not critically damped"
    assert np.max(x) <= -0.2 + step + 1e-12
    frac = (x + 0.2) / step
    t98 = float(t[np.argmax(frac >= 0.98)])
    predicted = t_cmd + SETTLING_98 / w
    # The input ramps over one sample (a step delayed by dt/2 on average).
    assert predicted - dt <= t98 <= predicted + dt, (t98, predicted)


def test_prefilter_derivatives_are_numerical_derivatives() -> None:
    m = ReferenceModel(bandwidth=2.5, dt=0.01, max_velocity=0.5, max_acceleration=0.6)
    ref = SetpointReference.build(m, 0.0, [(0.1, 1.0), (2.0, 0.2), (2.5, 0.6)], horizon=8.0)
    t = np.linspace(0.1, 7.9, 397)
    _check_derivatives(ref, t)


def test_prefilter_state_is_continuous_at_samples_and_commands() -> None:
    m = ReferenceModel(bandwidth=4.0, dt=0.02)
    ref = SetpointReference.build(m, 0.0, [(0.2, 1.0), (0.9, -1.0)], horizon=3.0)
    scale = _scale(ref, 0.0, 3.0)
    for t in (0.2, 0.21, 0.22, 0.9, 0.91, 0.92, 1.5):
        _assert_continuous(ref, t, scale)


@pytest.mark.parametrize(("vmax", "amax"), [(0.3, math.inf), (math.inf, 0.5), (0.4, 0.2)])
def test_prefilter_respects_its_limits(vmax: float, amax: float) -> None:
    w = 2.0
    m = ReferenceModel(bandwidth=w, dt=0.01, max_velocity=vmax, max_acceleration=amax)
    assert m.rate == pytest.approx(min(vmax, amax / (2 * H_PEAK * w)))
    cmds = [(0.5, 2.0), (6.0, -1.5), (6.5, 1.0), (12.0, 1.0)]
    ref = SetpointReference.build(m, 0.0, cmds, horizon=40.0)
    t = np.arange(0.0, 40.0, 0.002)
    x, v, a = (np.asarray(d) for d in ref.derivatives(t)[:3])
    assert np.max(np.abs(v)) <= vmax + 1e-9
    assert np.max(np.abs(a)) <= amax + 1e-9
    assert x[-1] == pytest.approx(1.0, abs=1e-9)
    # The limits bite: the binding one is (nearly) reached, and without them it is exceeded.
    if m.rate == vmax:
        assert np.max(np.abs(v)) >= 0.95 * vmax
    else:
        assert np.max(np.abs(a)) >= 0.5 * amax
    free = SetpointReference.build(ReferenceModel(bandwidth=w, dt=0.01), 0.0, cmds, horizon=40.0)
    fv, fa = (np.asarray(d) for d in free.derivatives(t)[1:3])
    assert np.max(np.abs(fv)) > vmax or np.max(np.abs(fa)) > amax


def test_prefilter_step_equals_reference_at_samples() -> None:
    m = ReferenceModel(bandwidth=2.0, dt=0.01)
    ref = SetpointReference.build(m, 0.0, [(0.0, 1.0)], horizon=1.0)
    s = m.at_rest(0.0)
    for _ in range(50):
        s = m.step(s, 1.0)
    np.testing.assert_allclose(s.z, np.array(ref.derivatives(0.5)), rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"bandwidth": 0.0, "dt": 0.01},
        {"bandwidth": 2.0, "dt": -1.0},
        {"bandwidth": math.nan, "dt": 0.01},
        {"bandwidth": 2.0, "dt": 0.01, "max_velocity": 0.0},
        {"bandwidth": 2.0, "dt": 0.01, "max_acceleration": math.nan},
    ],
)
def test_bad_prefilters_are_refused(kwargs: dict[str, float]) -> None:
    with pytest.raises(ValueError):
        ReferenceModel(**kwargs)


def test_setpoint_reference_refuses_time_past_its_horizon() -> None:
    ref = SetpointReference.build(ReferenceModel(2.0, 0.01), 0.0, [(0.0, 1.0)], horizon=1.0)
    with pytest.raises(ValueError, match="defined on"):
        ref.derivatives(1.5)
    assert ref.derivatives(-1.0) == (0.0, 0.0, 0.0, 0.0, 0.0)


# --- the protocol and the FJM feed-forward --------------------------------------------------


def test_all_sources_satisfy_the_protocol() -> None:
    sp = SetpointReference.build(ReferenceModel(2.0, 0.01), 0.0, [], horizon=1.0)
    for ref in (PaperSinusoid(), Trajectory.hold(0.0), sp):
        assert isinstance(ref, Reference)


@pytest.mark.parametrize("p", [FJMParams(), FJMParams(K=7.0, m=2.6, I=1.4, L=0.8)])
def test_paper_sinusoid_feedforward_equals_core_fjm(p: FJMParams) -> None:
    t = np.linspace(0.0, 30.0, 3001)
    got = fjm_feedforward(PaperSinusoid(), t, p)
    want = fjm.reference(t, p, "feedforward")
    for g, w in zip(got, want, strict=True):
        assert np.max(np.abs(np.asarray(g) - np.asarray(w))) <= 1e-12
    for ts in (0.0, 1.234, 17.5):
        for g, w in zip(
            fjm_feedforward(PaperSinusoid(), ts, p), fjm.reference(ts, p), strict=True
        ):
            assert abs(g - w) <= 1e-12


def _trajectory_for_plant() -> Trajectory:
    # 0 → 0.3 rad in 2 s, hold, → −0.2 rad (issue 26's client), then a replacement mid-way.
    tr = Trajectory.hold(0.0).replace(0.0, [P(2.0, 0.3), P(3.0, 0.3), P(5.0, -0.2)])
    return tr.replace(4.2, [P(1.3, 0.1)])


@pytest.mark.parametrize("source", ["trajectory", "setpoint", "paper"])
def test_feedforward_alone_moves_the_plant_along_the_reference(source: str) -> None:
    """Plant of Eq. 48 integrated by solve_ivp, u = u_ff(t) only, from the desired state."""
    from scipy.integrate import solve_ivp

    p = FJMParams()
    ref: Reference
    if source == "trajectory":
        ref = _trajectory_for_plant()
    elif source == "setpoint":
        m = ReferenceModel(bandwidth=3.0, dt=0.01, max_velocity=0.5)
        ref = SetpointReference.build(m, 0.0, [(0.2, 0.3), (3.0, -0.2)], horizon=6.0)
    else:
        ref = PaperSinusoid()
    r0 = fjm_feedforward(ref, 0.0, p)
    x0 = [r0.x1d, r0.x2d, r0.x3d, r0.x4d]
    sol = solve_ivp(
        lambda t, x: fjm.dynamics(t, x, feedforward_effort(ref, float(t), p), p),
        (0.0, 6.0),
        x0,
        method="DOP853",
        rtol=1e-11,
        atol=1e-12,
        max_step=0.005,
        dense_output=True,
    )
    assert sol.success
    t = np.linspace(0.0, 6.0, 601)
    x = sol.sol(t)
    want = fjm_feedforward(ref, t, p)
    assert np.max(np.abs(x[2] - want.x3d)) < 1e-8  # measured ~3e-12
    assert np.max(np.abs(x[0] - want.x1d)) < 1e-8
    moved = float(np.max(np.abs(np.asarray(want.x3d) - r0.x3d)))
    assert moved > 0.2  # the reference goes somewhere


def test_peak_effort_of_a_hold_is_the_gravity_torque() -> None:
    p = FJMParams()
    peak = peak_feedforward_effort(Trajectory.hold(0.3), p, 0.0, 2.0, dt=0.01)
    assert peak.effort == pytest.approx(p.m * p.g * p.L * math.sin(0.3), rel=1e-12)


def test_peak_effort_of_a_move_exceeds_the_static_torques() -> None:
    p = FJMParams()
    tr = Trajectory.hold(0.0).replace(0.0, [P(1.0, 0.3)])
    peak = peak_feedforward_effort(tr, p, 0.0, 3.0, dt=1e-3)
    dense = np.abs(np.asarray(feedforward_effort(tr, np.linspace(0.0, 3.0, 30001), p)))
    assert peak.effort == pytest.approx(float(np.max(dense)), rel=1e-4)
    assert 0.0 < peak.time < 1.0
    assert peak.effort > p.m * p.g * p.L * math.sin(0.3) * 1.5


@pytest.mark.parametrize(
    ("t0", "t1", "dt"), [(0.0, -1.0, 0.01), (0.0, 1.0, 0.0), (0, math.inf, 1)]
)
def test_peak_effort_refuses_a_bad_horizon(t0: float, t1: float, dt: float) -> None:
    with pytest.raises(ValueError):
        peak_feedforward_effort(PaperSinusoid(), FJMParams(), t0, t1, dt)


def test_setpoint_scalar_and_array_evaluation_agree() -> None:
    m = ReferenceModel(bandwidth=2.0, dt=0.01, max_velocity=0.5)
    ref = SetpointReference.build(m, 0.1, [(0.3, 1.0), (1.0, -0.4)], horizon=4.0)
    t = np.concatenate([np.linspace(-1.0, 4.0, 71), [0.3, 1.0, 4.0]])
    arr = np.array(ref.derivatives(t))
    one = np.array([ref.derivatives(float(x)) for x in t]).T
    np.testing.assert_allclose(one, arr, rtol=1e-12, atol=1e-12)
    assert all(type(v) is float for v in ref.derivatives(1.3))
    with pytest.raises(ValueError, match="defined on"):
        ref.derivatives(4.5)


def test_reference_peaks() -> None:
    assert reference_peaks(Trajectory.hold(-0.4), 0.0, 5.0) == (0.4, 0.0, 0.0, 0.0, 0.0)
    # x3d = 0.5 sin t + sin 0.5t: |ẋ3d| peaks at 1 (t = 0); the others against a dense grid.
    peaks = reference_peaks(PaperSinusoid(), 0.0, 4 * math.pi, dt=1e-3)
    assert peaks[1] == pytest.approx(1.0, abs=1e-12)
    t = np.linspace(0.0, 4 * math.pi, 400001)
    want = [float(np.max(np.abs(x))) for x in fjm.link_reference(t)]
    np.testing.assert_allclose(peaks, want, rtol=1e-6)
    with pytest.raises(ValueError):
        reference_peaks(PaperSinusoid(), 1.0, 0.0)


def test_a_point_without_velocity_gets_the_harmonic_mean_of_its_slopes() -> None:
    tr = Trajectory.hold(0.0).replace(0.0, [P(1.0, 0.2), P(3.0, 1.0), P(4.0, 0.5)])
    left, right = 0.2 / 1.0, 0.8 / 2.0
    assert tr.derivatives(1.0)[1] == pytest.approx(2 * left * right / (left + right), rel=1e-12)
    assert tr.derivatives(3.0)[1] == pytest.approx(0.0, abs=1e-12)  # slopes 0.4, -0.5
    assert tr.derivatives(4.0)[1] == 0.0
