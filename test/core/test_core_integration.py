"""The plant integrators, the reference trajectory and the python-control style dynamics.

* FJMPlant / USVPlant (classical RK4, zero-order hold) agree with scipy's DOP853 at tight
  tolerances, with a constant input, a piecewise-constant input and a smooth
  time-varying disturbance evaluated inside the integrator;
* the global error of RK4 scales as dt⁴;
* the feed-forward reference is an exact solution of Eq. 48 and its derivatives are
  consistent (finite differences); the naive reference is not (the test discriminates);
* ``dynamics()`` returns the right shapes and values for single and batched inputs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ums_control.core import fjm, usv
from ums_control.core.controllers import fjm_control
from ums_control.core.disturbances import NoDisturbance, NominalFJM
from ums_control.core.plants import FJMPlant
from ums_control.core.scenario import FJMScenario, RunSettings
from ums_control.core.simulate import simulate
from ums_control.core.steppers import FJMObserver, USVPlant

P = fjm.FJMParams()
UP = usv.USVParams()
IVP = {"method": "DOP853", "rtol": 1e-11, "atol": 1e-11}


# --------------------------------------------------------------------- independent models


def fjm_rhs_spec(t: float, x: np.ndarray, u: float, dm: float = 0.0, dl: float = 0.0):
    """ẋ of docs/design.md §1 written out from Eq. 48 (torque disturbances d_m, d_l)."""
    x1, x2, x3, x4 = x
    return np.array(
        [
            x2,
            (P.K * (x3 - x1) - P.B_m * x2 + u + dm) / P.J,
            x4,
            (P.K * (x1 - x3) - P.m * P.g * P.L * math.sin(x3) + dl) / P.I,
        ]
    )


def usv_rhs_spec(t: float, s: np.ndarray, tau_u: float, tau_r: float, d=(0.0, 0.0, 0.0)):
    """Eq. 50 written out, with disturbance accelerations added to u̇, v̇, ṙ."""
    _, _, psi, u, v, r = s
    return np.array(
        [
            u * math.cos(psi) - v * math.sin(psi),
            u * math.sin(psi) + v * math.cos(psi),
            r,
            (UP.m22 * v * r - UP.d11 * u + tau_u) / UP.m11 + d[0],
            (-UP.m11 * u * r - UP.d22 * v) / UP.m22 + d[1],
            ((UP.m11 - UP.m22) * u * v - UP.d33 * r + tau_r) / UP.m33 + d[2],
        ]
    )


class SmoothUSVDisturbance:
    """A smooth time-varying disturbance (accelerations) to check it is sampled in RK4."""

    channels = 3

    def value(self, t: float, k: int) -> tuple[float, ...]:
        return (0.1 * math.sin(t), 0.2 * math.cos(2.0 * t), 0.05 * math.sin(3.0 * t))


def run_fjm_plant(x0, u_of_k, dt: float, T: float, disturbance=None) -> np.ndarray:
    plant = FJMPlant(P, disturbance or NoDisturbance(2), tuple(x0), dt)
    for k in range(int(round(T / dt))):
        plant.advance(u_of_k(k), k)
    return np.array(plant.state, dtype=float)


# --------------------------------------------------------------------- RK4 vs DOP853


X0 = (0.2, -0.1, -0.3, 0.5)


def test_fjm_constant_input_matches_dop853() -> None:
    T, dt, u = 3.0, 1e-3, 0.7
    got = run_fjm_plant(X0, lambda k: u, dt, T)
    ref = solve_ivp(fjm_rhs_spec, (0.0, T), X0, args=(u,), **IVP).y[:, -1]
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-8)


def test_fjm_nominal_disturbance_inside_integrator() -> None:
    """The time-varying disturbance is evaluated at the RK4 stage times (docs/design.md §1)."""
    T, dt, u = 3.0, 1e-3, -0.4

    def f(t, x):
        return fjm_rhs_spec(t, x, u, 0.1 * math.sin(2 * t), 0.2 * math.sin(3 * t))

    got = run_fjm_plant(X0, lambda k: u, dt, T, NominalFJM(1.0))
    ref = solve_ivp(f, (0.0, T), X0, **IVP).y[:, -1]
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-8)
    # the disturbance matters at this tolerance (the check discriminates)
    undist = run_fjm_plant(X0, lambda k: u, dt, T)
    assert np.abs(undist - ref).max() > 1e-4


def test_fjm_disturbance_scale() -> None:
    T, dt = 2.0, 1e-3

    def f(t, x):
        return fjm_rhs_spec(t, x, 0.0, 2.5 * 0.1 * math.sin(2 * t), 2.5 * 0.2 * math.sin(3 * t))

    got = run_fjm_plant(X0, lambda k: 0.0, dt, T, NominalFJM(2.5))
    ref = solve_ivp(f, (0.0, T), X0, **IVP).y[:, -1]
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-8)


def test_fjm_piecewise_constant_input_zero_order_hold() -> None:
    """u changes every 100 samples and is held over [t_k, t_k+1) (docs/design.md §3, step 4)."""
    T, dt, hold = 3.0, 1e-3, 100

    def u_at(j: int) -> float:
        return math.sin(0.1 * j) + 0.3

    got = run_fjm_plant(X0, lambda k: u_at(k // hold), dt, T)
    x = np.array(X0, dtype=float)
    for j in range(int(round(T / (hold * dt)))):
        t0 = j * hold * dt
        x = solve_ivp(fjm_rhs_spec, (t0, t0 + hold * dt), x, args=(u_at(j),), **IVP).y[:, -1]
    np.testing.assert_allclose(got, x, rtol=0, atol=1e-8)


def test_fjm_plant_batched_components() -> None:
    """A batch of initial states in one plant equals the single runs (arrays (B,))."""
    T, dt = 1.0, 1e-3
    x0s = np.array([X0, (0.0, 0.0, 0.0, 0.0), (-0.5, 0.3, 0.1, -0.2)])
    us = np.array([0.7, -0.2, 1.5])
    plant = FJMPlant(P, NoDisturbance(2), tuple(x0s.T.copy()), dt)
    for k in range(int(round(T / dt))):
        plant.advance(us, k)
    got = np.array(plant.state).T
    for i in range(3):
        single = run_fjm_plant(x0s[i], lambda k, i=i: float(us[i]), dt, T)
        np.testing.assert_allclose(got[i], single, rtol=0, atol=1e-12)


S0 = (2.0, -1.0, 0.3, 0.5, -0.2, 0.1)


@pytest.mark.parametrize("tau", [(0.0, 0.0), (100.0, 5.0), (-40.0, -12.0)])
def test_usv_constant_input_matches_dop853(tau: tuple[float, float]) -> None:
    T, dt = 3.0, 1e-3
    plant = USVPlant(UP, NoDisturbance(3), S0, dt)
    for k in range(int(round(T / dt))):
        plant.advance(tau[0], tau[1], k)
    ref = solve_ivp(usv_rhs_spec, (0.0, T), S0, args=tau, **IVP).y[:, -1]
    np.testing.assert_allclose(np.array(plant.state), ref, rtol=0, atol=1e-8)


def test_usv_smooth_disturbance_inside_integrator() -> None:
    T, dt, tau = 3.0, 1e-3, (60.0, 3.0)
    dist = SmoothUSVDisturbance()
    plant = USVPlant(UP, dist, S0, dt)
    for k in range(int(round(T / dt))):
        plant.advance(tau[0], tau[1], k)

    def f(t, s):
        return usv_rhs_spec(t, s, *tau, d=dist.value(t, 0))

    ref = solve_ivp(f, (0.0, T), S0, **IVP).y[:, -1]
    np.testing.assert_allclose(np.array(plant.state), ref, rtol=0, atol=1e-8)


# --------------------------------------------------------------------- RK4 order


def _fjm_error(dt: float, T: float = 2.0) -> float:
    u = 0.7
    got = run_fjm_plant(X0, lambda k: u, dt, T, NominalFJM(1.0))

    def f(t, x):
        return fjm_rhs_spec(t, x, u, 0.1 * math.sin(2 * t), 0.2 * math.sin(3 * t))

    ref = solve_ivp(f, (0.0, T), X0, **IVP).y[:, -1]
    return float(np.abs(got - ref).max())


def _usv_error(dt: float, T: float = 2.0) -> float:
    tau = (100.0, 5.0)
    plant = USVPlant(UP, NoDisturbance(3), S0, dt)
    for k in range(int(round(T / dt))):
        plant.advance(tau[0], tau[1], k)
    ref = solve_ivp(usv_rhs_spec, (0.0, T), S0, args=tau, **IVP).y[:, -1]
    return float(np.abs(np.array(plant.state) - ref).max())


@pytest.mark.parametrize(
    ("error", "dts"),
    [(_fjm_error, (0.04, 0.02, 0.01)), (_usv_error, (0.2, 0.1, 0.05))],
    ids=["fjm", "usv"],
)
def test_rk4_global_error_is_fourth_order(error, dts) -> None:
    """Halving dt divides the global error by ≈ 2⁴ = 16 (dt large enough to beat round-off)."""
    e = [error(dt) for dt in dts]
    ratios = [e[0] / e[1], e[1] / e[2]]
    for r in ratios:
        assert 12.0 < r < 20.0, (e, ratios)


# --------------------------------------------------------------------- reference


T_GRID = np.linspace(0.0, 30.0, 3001)


def test_feedforward_reference_solves_eq48() -> None:
    """I·ẋ4d + m g L sin x3d − K(x1d − x3d) = 0 along the feed-forward reference."""
    mgl = P.m * P.g * P.L
    for t in T_GRID:
        r = fjm.reference(float(t), P, "feedforward")
        res = P.I * r.x4d_dot + mgl * math.sin(r.x3d) - P.K * (r.x1d - r.x3d)
        assert abs(res) < 1e-12, (t, res)


def test_feedforward_reference_array_input() -> None:
    """The reference accepts an array of times and agrees with the float evaluation."""
    r = fjm.reference(T_GRID, P, "feedforward")
    mgl = P.m * P.g * P.L
    res = P.I * r.x4d_dot + mgl * np.sin(r.x3d) - P.K * (r.x1d - r.x3d)
    assert np.abs(res).max() < 1e-12
    for i in (0, 17, 1500, 3000):
        ri = fjm.reference(float(T_GRID[i]), P, "feedforward")
        for name in ("x1d", "x2d", "x2d_dot", "x3d", "x4d", "x4d_dot"):
            assert abs(getattr(r, name)[i] - getattr(ri, name)) < 1e-13


def test_link_reference_is_the_papers() -> None:
    for t in T_GRID[::50]:
        r = fjm.reference(float(t), P)
        assert abs(r.x3d - (0.5 * math.sin(t) + math.sin(0.5 * t))) < 1e-15


def test_naive_reference_violates_eq48() -> None:
    mgl = P.m * P.g * P.L
    res = []
    for t in T_GRID:
        r = fjm.reference(float(t), P, "naive")
        assert r.x1d == r.x3d and r.x2d == r.x4d
        res.append(P.I * r.x4d_dot + mgl * math.sin(r.x3d) - P.K * (r.x1d - r.x3d))
    assert np.abs(res).max() > 1.0


@pytest.mark.parametrize("kind", ["feedforward", "naive"])
def test_reference_derivatives_are_consistent(kind: str) -> None:
    """x2d = d x1d/dt, ẋ2d = d x2d/dt, x4d = d x3d/dt, ẋ4d = d x4d/dt (central differences)."""
    h = 1e-5
    for t in T_GRID[::10]:
        lo = fjm.reference(float(t) - h, P, kind)  # type: ignore[arg-type]
        hi = fjm.reference(float(t) + h, P, kind)  # type: ignore[arg-type]
        mid = fjm.reference(float(t), P, kind)  # type: ignore[arg-type]
        for pos, vel in (("x1d", "x2d"), ("x2d", "x2d_dot"), ("x3d", "x4d"), ("x4d", "x4d_dot")):
            fd = (getattr(hi, pos) - getattr(lo, pos)) / (2 * h)
            assert abs(fd - getattr(mid, vel)) < 1e-7, (kind, t, pos, fd, getattr(mid, vel))


def test_unknown_reference_kind_raises() -> None:
    with pytest.raises(ValueError):
        fjm.reference(0.0, P, "bogus")  # type: ignore[arg-type]


# --------------------------------------------------------------------- dynamics()


def test_fjm_dynamics_shapes_and_values() -> None:
    rng = np.random.default_rng(1)
    xs = rng.normal(size=(5, 4))
    us = rng.normal(size=5)
    ds = rng.normal(size=(5, 2))
    one = fjm.dynamics(0.0, xs[0], us[0], P)
    assert one.shape == (4,)
    np.testing.assert_allclose(one, fjm_rhs_spec(0.0, xs[0], us[0]), rtol=1e-13, atol=1e-13)
    batch = fjm.dynamics(0.0, xs, us, P, ds)
    assert batch.shape == (5, 4)
    for i in range(5):
        want = fjm_rhs_spec(0.0, xs[i], us[i], ds[i, 0], ds[i, 1])
        np.testing.assert_allclose(batch[i], want, rtol=1e-13, atol=1e-13)
    # a scalar input broadcasts over a batch of states
    assert fjm.dynamics(0.0, xs, 0.3, P).shape == (5, 4)


def test_usv_dynamics_shapes_and_values() -> None:
    rng = np.random.default_rng(2)
    ss = rng.normal(size=(5, 6))
    taus = rng.normal(size=(5, 2)) * 50
    ds = rng.normal(size=(5, 3))
    one = usv.dynamics(0.0, ss[0], taus[0], UP)
    assert one.shape == (6,)
    np.testing.assert_allclose(one, usv_rhs_spec(0.0, ss[0], *taus[0]), rtol=1e-13, atol=1e-13)
    batch = usv.dynamics(0.0, ss, taus, UP, ds)
    assert batch.shape == (5, 6)
    for i in range(5):
        want = usv_rhs_spec(0.0, ss[i], *taus[i], d=ds[i])
        np.testing.assert_allclose(batch[i], want, rtol=1e-13, atol=1e-13)


# --------------------------------------------------------------------- docs/design.md §3 order


def test_simulate_follows_the_spec3_scheme() -> None:
    """simulate() = (1) measure y_k, (2) u_k from x̂_k, (3) Euler observer, (4) RK4 plant."""
    scn = FJMScenario(
        initial_state=(0.1, 0.0, -0.1, 0.0),
        initial_estimate=(0.0, 0.2, 0.0, -0.1),
        run=RunSettings(duration=1.0, disturbance="nominal"),
    )
    res = simulate(scn)
    dt, n = scn.run.dt, scn.run.steps
    plant = FJMPlant(P, NominalFJM(1.0), scn.initial_state, dt)
    obs = FJMObserver(scn.observer, P, scn.initial_estimate, dt)
    for k in range(n + 1):
        t = k * dt
        y1, y3 = plant.state[0], plant.state[2]
        out = fjm_control(obs.estimate, t, scn.controller, P)
        assert res["q_l"][k] == plant.state[2] and res["q_m"][k] == plant.state[0]
        assert res["q_l_hat"][k] == obs.estimate[2] and res["dq_m_hat"][k] == obs.estimate[1]
        assert res["u"][k] == out.u and res["S"][k] == out.S
        if k < n:
            obs.advance(y1, y3, out.u, t)
            plant.advance(out.u, k)
    assert res["t"].shape == (n + 1,) and res["t"][-1] == pytest.approx(1.0)
    # the estimate in use at t_k was built from data up to t_{k-1}: x̂_0 is the initial one
    assert res["dq_m_hat"][0] == 0.2
