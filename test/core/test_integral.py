"""The integral sliding surface (extension, not in the paper; docs/design.md §1.5).

s2 = e4 + σ2(e3) + k_i·z, ż = e3, kept by :class:`~ums_control.core.integral.FJMController`.
The equivalent control is checked as the paper's law is (test_core_reaching_law): the true
Ṡ by the chain rule from the plant's right-hand side, the surfaces re-derived here.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ums_control.core import fjm
from ums_control.core.controllers import FJMControllerGains, FJMControlOutput, fjm_control
from ums_control.core.disturbances import NoDisturbance
from ums_control.core.integral import FJMController, integral_step
from ums_control.core.montecarlo import RunSpec, run_batch
from ums_control.core.plants import FJMPlant
from ums_control.core.scenario import FJMScenario
from ums_control.core.simulate import simulate, simulate_batch

DT = 1e-3
P = fjm.FJMParams()
TOL = 1e-12
K_LOW = dataclasses.replace(P, K=0.8 * P.K)
"""The plant of issue 24: its stiffness 20 % below the controller's model."""


POLES = FJMControllerGains(
    sigma="linear", c=(16.0, 0.4643), alpha=1.0, beta=16.48, k1=10.0, k2=10.0, phi=1.0
)
"""Linear surfaces whose sliding dynamics with the integral, s⁴ + a s³ + (w + κ) s² +
(a w + κ b) s + κ k_i (docs/design.md §1.5), are (s + 4)⁴ at a 0.5 rad hold for
k_i = :data:`K_I`; switching authority J(k1 + k2) = 10 N m, enough for K ×0.8 there (the
paper's k1 + k2 = 2.15 gives 1.1 N m: S then stays outside the layer and z cannot act)."""
K_I = 3.107


def _hold(q: float, p: fjm.FJMParams = P) -> fjm.FJMReference:
    """A held link angle q [rad]: x1d from the nominal model (gravity through the spring)."""
    return fjm.FJMReference(q + p.m * p.g * p.L * math.sin(q) / p.K, 0.0, 0.0, q, 0.0, 0.0)


def _true_state_hold(
    gains: FJMControllerGains, q: float, t_end: float, plant_params: fjm.FJMParams = K_LOW
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hold q with x̂ = x on a plant of ``plant_params``, from the nominal model's
    equilibrium at q: (x3, z, u_raw) per sample."""
    ref = _hold(q)
    plant = FJMPlant(plant_params, NoDisturbance(2), (ref.x1d, 0.0, q, 0.0), DT)
    ctl = FJMController(gains, P, DT)
    x3, zs, ur = [], [], []
    for k in range(int(round(t_end / DT)) + 1):
        zs.append(ctl.z)
        out = ctl.control(plant.state, k * DT, ref)
        x3.append(plant.state[2])
        ur.append(out.u_raw)
        plant.advance(out.u, k)
    return np.array(x3), np.array(zs), np.array(ur)


# ----------------------------------------------------------------------- the surface and Ṡ


@pytest.mark.parametrize("kind", ["pbhsmc", "hsmc"])
def test_equivalent_control_gives_the_reaching_law(kind: str) -> None:
    """With the integral term, Ṡ (chain rule, ż = e3) is still the reaching law exactly."""
    gains = FJMControllerGains(kind=kind, sigma="tanh", integral_gain=3.0)  # type: ignore[arg-type]
    plant = FJMPlant(P, NoDisturbance(2), (0.5, -0.3, 0.25, 0.2), DT)
    ctl = FJMController(gains, P, DT)
    sig = "linear" if kind == "hsmc" else "tanh"
    (c1, c2), (l1, l2) = gains.c, gains.lam
    a, b = gains.alpha, gains.beta

    def pot(e: float, c: float, lam: float) -> tuple[float, float]:
        if sig == "linear":
            return c * e, c
        return c * math.tanh(lam * e), c * lam / math.cosh(lam * e) ** 2

    worst = 0.0
    z_seen = 0.0
    for k in range(3001):
        t = k * DT
        x = plant.state
        z = ctl.z
        out = ctl.control(x, t)
        r = fjm.reference(t, P)
        e1, e2, e3, e4 = x[0] - r.x1d, x[1] - r.x2d, x[2] - r.x3d, x[3] - r.x4d
        p1, z1 = pot(e1, c1, l1)
        p2, z2 = pot(e3, c2, l2)
        S = a * (e2 + p1) + b * (e4 + p2 + gains.integral_gain * z)
        assert out.S == pytest.approx(S, rel=1e-12, abs=1e-12)
        xdot = fjm.dynamics(t, np.array(x), out.u, P)
        sdot = a * (xdot[1] - r.x2d_dot + z1 * e2) + b * (
            xdot[3] - r.x4d_dot + z2 * e4 + gains.integral_gain * e3
        )
        sat = min(1.0, max(-1.0, S / gains.phi))
        if kind == "pbhsmc":
            law = -a * (gains.k1 + gains.k2) * sat
        else:
            law = -gains.k1 * sat - gains.k2 * S
        scale = abs(a * xdot[1]) + abs(b * xdot[3]) + abs(a * r.x2d_dot) + abs(b * r.x4d_dot)
        worst = max(worst, abs(sdot - law) / max(1.0, scale))
        z_seen = max(z_seen, abs(z))
        plant.advance(out.u, k)
    assert z_seen > 1e-3  # the integral term took part
    assert worst < 1e-9


def test_off_is_the_paper_law_and_z_stays_zero() -> None:
    """k_i = 0: the controller returns fjm_control's output itself and z never moves."""
    gains = FJMControllerGains(effort_limit=20.0)
    ctl = FJMController(gains, P, DT)
    rng = np.random.default_rng(0)
    for k in range(200):
        xh = tuple(float(v) for v in rng.normal(size=4))
        assert ctl.control(xh, k * DT) == fjm_control(xh, k * DT, gains, P)  # type: ignore[arg-type]
        assert ctl.z == 0.0


# ----------------------------------------------------------------------- what it is for


def test_integral_removes_the_steady_link_error_of_a_wrong_stiffness() -> None:
    """Plant K ×0.8, hold 0.5 rad: without z the link stays off; with k_i > 0 it returns."""
    q = 0.5
    x3_off, _, _ = _true_state_hold(POLES, q, 20.0)
    x3_on, z_on, _ = _true_state_hold(dataclasses.replace(POLES, integral_gain=K_I), q, 20.0)
    err_off = abs(x3_off[-1] - q)
    err_on = abs(x3_on[-1] - q)
    assert err_off > 0.05  # a steady error from the wrong K
    assert err_on < 1e-6
    assert abs(z_on[-1]) > 1e-2  # held by the integrator


def test_anti_windup_holds_z_while_saturated() -> None:
    """Effort limit 5 N m, hold 1 rad (needs ~16.5 N m): z stops once it would wind up."""
    gains = dataclasses.replace(POLES, integral_gain=K_I, effort_limit=5.0)
    x3, z, u_raw = _true_state_hold(gains, 1.0, 20.0, P)
    assert (np.abs(u_raw[-5000:]) > gains.effort_limit).all()  # saturated to the end
    assert abs(x3[-1] - 1.0) > 0.1  # the link cannot stay there
    half = len(z) // 2
    assert z[-1] == z[half] != 0.0  # frozen, not growing
    assert abs(z[-1]) < 1.0


def test_integral_limit_clamps_k_i_z() -> None:
    """integral_limit: |k_i z| never exceeds it, and it is reached (the clamp acts)."""
    gains = dataclasses.replace(POLES, integral_gain=K_I, integral_limit=0.05)
    _, z, _ = _true_state_hold(gains, 0.5, 5.0)
    kz = np.abs(gains.integral_gain * z)
    assert kz.max() <= gains.integral_limit
    assert kz.max() == pytest.approx(gains.integral_limit)


def _output(e3: float, u_raw: float) -> FJMControlOutput:
    return FJMControlOutput(0.0, u_raw, 0.0, 0.0, 0.0, (0.0, 0.0, e3, 0.0), (0.0,) * 4)


@pytest.mark.parametrize(
    ("z", "e3", "u_raw", "expected"),
    [
        (0.5, 0.1, 3.0, 0.5 + DT * 0.1),  # within the limit: integrate
        (0.5, 0.1, 30.0, 0.5),  # saturated and e3 grows |z|: hold
        (0.5, -0.1, 30.0, 0.5 - DT * 0.1),  # saturated, e3 shrinks |z|: integrate
        (-0.5, -0.1, -30.0, -0.5),  # the other sign: hold
    ],
)
def test_conditional_integration(z: float, e3: float, u_raw: float, expected: float) -> None:
    """z_{k+1} = z_k + dt e3_k unless |u_raw| > effort_limit and e3·z > 0."""
    gains = FJMControllerGains(integral_gain=1.0, effort_limit=10.0)
    assert integral_step(z, _output(e3, u_raw), gains, DT) == expected


# ----------------------------------------------------------------------- batches


def test_batch_carries_z_per_run() -> None:
    """simulate_batch over k_i in {0, 2}: each run equals its own simulate (to 1e-12, as
    test_core_batch: numpy's tanh/sin against math's)."""
    scn = FJMScenario(controller=POLES)
    gains = [dataclasses.replace(POLES, integral_gain=k) for k in (0.0, K_I)]
    batch = simulate_batch(scn, controllers=gains, duration=1.0)
    for i, g in enumerate(gains):
        one = simulate(dataclasses.replace(scn, controller=g), duration=1.0)
        for key in ("u", "q_l", "S", "s2", "z_int"):
            want = one[key] if key in one.signals else np.zeros_like(one["t"])
            np.testing.assert_allclose(batch[key][:, i], want, rtol=0, atol=TOL)
    assert "z_int" not in simulate(scn, duration=0.1).signals  # runs without it as before
    assert np.abs(batch["u"][:, 0] - batch["u"][:, 1]).max() > 1e-3
    assert np.abs(batch["z_int"][:, 1]).max() > 0.0
    assert not batch["z_int"][:, 0].any()


def test_study_batch_equals_simulate_with_the_integral() -> None:
    """montecarlo.run_batch (what tune/robustness run) steps z as simulate_batch does."""
    scn = FJMScenario(controller=POLES)  # S inside the layer: z acts on u
    on = dataclasses.replace(scn, controller=dataclasses.replace(POLES, integral_gain=K_I))
    out = run_batch(on, [RunSpec(seed=0)], duration=1.0, record=True)
    ref = simulate_batch(on, seeds=[0], duration=1.0)
    np.testing.assert_array_equal(out.runs[0]["u"], ref["u"][:, 0])
    off = run_batch(scn, [RunSpec(seed=0)], duration=1.0, record=True)
    assert np.abs(off.runs[0]["u"] - out.runs[0]["u"]).max() > 1e-3  # z acted
