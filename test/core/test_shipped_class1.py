"""The shipped class-(1) systems: our RK4 plant against scipy on the sources' equations;
their gains against Lemma 3 and the sign rule of docs/design.md §9.

For each shipped file (two-mass, TORA, ball and beam) a closed-loop run records the
efforts u_k; the plant's equations are written out here from the sources (not from our
expressions), integrated by ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10, atol 1e-12)
over each sample interval separately with u_k held, and compared with our trajectory.
The true constants are set away from the nominal ones (the benchmark's extreme k = 2, the
TORA's ε = 0.24, a hollow ball B = 0.6), so a plant that used the nominal model would
differ, and the nominal disturbance d2 is on.

Tolerance: 1e-10 on every state at every sample. Measured with the shipped gains
(T = 3 s): the largest difference is 1.1e-13 (two-mass), 1.4e-14 (TORA), 1.5e-15 (ball and
beam); halving our RK4 step on the same input shrinks the two-mass difference at the end
13-fold (RK4's error goes as dt⁴: 16-fold), so what remains is our RK4's truncation error,
not scipy's (smaller than the ~1e-9 one might expect at dt = 1 ms: the states are of order
0.1-1 and their natural frequencies about 1 rad/s). 1e-10 leaves a margin of about 1000
and still catches small slips: a dropped d2, the nominal constants in the plant, and RK4's
third stage evaluated at t instead of t + dt/2 each fail it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np
import pytest
from _repo import REPO
from scipy.integrate import solve_ivp

from ums_control.config import load_scenario
from ums_control.core.class1_sim import Class1Scenario, run_class1

Rhs = Callable[[float, np.ndarray, float], list[float]]

DURATION = 3.0
TOLERANCE = 1e-10


def two_mass(k: float, m1: float, m2: float) -> Rhs:
    """Wie & Bernstein 1992: m1 ẍ1 = k(x3 − x1) + u, m2 ẍ3 = k(x1 − x3) + w, w = 0.1 sin 2t."""

    def rhs(t: float, s: np.ndarray, u: float) -> list[float]:
        w = 0.1 * math.sin(2.0 * t)
        return [s[1], (k * (s[2] - s[0]) + u) / m1, s[3], (k * (s[0] - s[2]) + w) / m2]

    return rhs


def tora(eps: float) -> Rhs:
    """Bupp, Bernstein & Coppola 1998, cascade form: θ̈ = u, z̈ = −z + ε sin θ + 0.02 sin 2t."""

    def rhs(t: float, s: np.ndarray, u: float) -> list[float]:
        return [s[1], u, s[3], -s[2] + eps * math.sin(s[0]) + 0.02 * math.sin(2.0 * t)]

    return rhs


def ball_beam(b: float, g: float) -> Rhs:
    """Hauser, Sastry & Kokotović 1992: θ̈ = u, r̈ = B(r θ̇² − G sin θ) + 0.02 sin 2t."""

    def rhs(t: float, s: np.ndarray, u: float) -> list[float]:
        return [
            s[1],
            u,
            s[3],
            b * (s[2] * s[1] ** 2 - g * math.sin(s[0])) + 0.02 * math.sin(2.0 * t),
        ]

    return rhs


CASES = [
    ("twomass_pbsmo_pbhsmc", two_mass, (2.0, 1.0, 1.0), "0.1*sin(2*t)/m2"),
    ("tora_pbsmo_pbhsmc", tora, (0.24,), "0.02*sin(2*t)"),
    ("ballbeam_pbsmo_pbhsmc", ball_beam, (0.6, 9.81), "0.02*sin(2*t)"),
]


def scipy_trajectory(rhs: Rhs, x0: Sequence[float], u: np.ndarray, dt: float) -> np.ndarray:
    """x_0 … x_N: DOP853 over each [t_k, t_{k+1}] separately with u_k held."""
    out = [np.asarray(x0, dtype=float)]
    for k in range(len(u) - 1):
        sol = solve_ivp(
            rhs,
            (k * dt, (k + 1) * dt),
            out[-1],
            method="DOP853",
            rtol=1e-10,
            atol=1e-12,
            args=(float(u[k]),),
        )
        assert sol.success, sol.message
        out.append(sol.y[:, -1])
    return np.asarray(out)


@pytest.mark.parametrize(("name", "source", "true_values", "d2"), CASES, ids=[c[0] for c in CASES])
def test_rk4_plant_agrees_with_dop853_on_the_source_equations(
    name: str, source: Callable[..., Rhs], true_values: tuple[float, ...], d2: str
) -> None:
    scn = load_scenario(str(REPO / "config" / f"{name}.yaml")).scenario
    assert isinstance(scn, Class1Scenario)
    assert scn.d1 == "0" and scn.d2 == d2  # the disturbance written out above
    scn = dataclasses.replace(scn, true_values=true_values)
    run = dataclasses.replace(scn.run, duration=DURATION, disturbance="nominal")
    sig = run_class1(scn, run)
    ours = np.stack([sig[f"x{i}"] for i in range(1, 5)], axis=1)
    ref = scipy_trajectory(source(*true_values), scn.initial_state, sig["u"], run.dt)
    diff = np.max(np.abs(ours - ref), axis=0)
    assert np.all(diff < TOLERANCE), diff
    assert np.max(np.ptp(ours, axis=0)) > 0.05  # the plant moved


@pytest.mark.parametrize("name", [c[0] for c in CASES])
def test_shipped_gains_meet_lemma_3_and_the_sliding_dynamics_sign_rule(name: str) -> None:
    """Lemma 3 (0 < μ2 < μ1·η1, 0 < μ4 < μ3·η3) and docs/design.md §9's Routh conditions.

    Along the reference (every 10 ms over the file's duration), with κ = ∂f2/∂x1,
    w = −∂f2/∂x3, a = c1·λ1, b = c2·λ2 (tanh σ) and r = β/α: κ·r·(a − b) > 0 and
    a·w + κ·r·b > 0; the sampled boundary layer α(k1 + k2)·dt/φ < 1 (docs/design.md §5).
    check-gains does not run class-(1) files yet; this is its verdict for ours.
    """
    scn = load_scenario(str(REPO / "config" / f"{name}.yaml")).scenario
    assert isinstance(scn, Class1Scenario)
    eta, mu = scn.observer.eta, scn.observer.mu
    assert 0 < mu[1] < mu[0] * eta[0] and 0 < mu[3] < mu[2] * eta[2], (eta, mu)
    ctl = scn.controller
    assert ctl.effective_sigma == "tanh"
    t = np.arange(0.0, scn.run.duration, 0.01)
    kappa, w = (np.asarray(v) for v in scn.model.linearisation(t))
    a, b, r = ctl.c[0] * ctl.lam[0], ctl.c[1] * ctl.lam[1], ctl.beta / ctl.alpha
    assert np.all(kappa * r * (a - b) > 0) and np.all(a * w + kappa * r * b > 0)
    assert ctl.alpha * (ctl.k1 + ctl.k2) * scn.run.dt / ctl.phi < 1.0


def test_the_ball_and_beam_needs_its_negative_beta() -> None:
    """docs/design.md §9 "Signs": κ = −B·G·cos x1 < 0, so β < 0 tracks and β > 0 does not.

    The shipped file over 10 s: its β keeps |e3| within 0.002 m (1 % of the 0.2 m
    amplitude) over the last second; the same file with β negated leaves every bound
    (the state overflows, or |e3| exceeds the amplitude).
    """
    scn = load_scenario(str(REPO / "config" / "ballbeam_pbsmo_pbhsmc.yaml")).scenario
    assert isinstance(scn, Class1Scenario) and scn.controller.beta < 0
    run = dataclasses.replace(scn.run, duration=10.0)
    late = []
    for beta in (scn.controller.beta, -scn.controller.beta):
        flipped = dataclasses.replace(
            scn, controller=dataclasses.replace(scn.controller, beta=beta)
        )
        with np.errstate(all="ignore"):
            sig = run_class1(flipped, run)
        e3 = np.abs(sig["x3"] - sig["x3d"])
        late.append(float(np.max(e3[-1000:])) if np.all(np.isfinite(e3)) else math.inf)
    assert late[0] < 0.002
    assert late[1] > 0.2
