"""The disturbance observer and its compensation (extension, not in the paper).

docs/design.md §1.6: the extended PBSMO's d̂1, d̂2 (``observer.disturbance_gain``) and the
PBHSMC that uses them (``controller.disturbance_compensation``). The same keys on a
class-(1) file (docs/design.md §9.2): ``test_class1_dob.py``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ums_control.core import fjm
from ums_control.core.controllers import FJMControllerGains
from ums_control.core.disturbance_observer import check_compensation
from ums_control.core.integral import refuse_integral
from ums_control.core.montecarlo import RunSpec, run_batch
from ums_control.core.observers import ObserverGains
from ums_control.core.scenario import FJMScenario
from ums_control.core.simulate import FJMPlant, simulate, simulate_batch
from ums_control.core.steppers import FJMObserver

DT = 1e-3
P = fjm.FJMParams()
W = 30.0
"""Observer bandwidth [rad/s]: each channel's error polynomial (s + W)³."""
OBSERVER = ObserverGains(
    eta=(3 * W, 3 * W**2, 3 * W, 3 * W**2),
    mu=(1e-3, 1e-3, 1e-3, 1e-3),
    r_amplitude=(0.0, 0.0),
    disturbance_gain=(W**3, W**3),
)
CONTROLLER = FJMControllerGains(
    sigma="linear",
    c=(16.0, 0.4643),
    alpha=1.0,
    beta=16.48,
    k1=10.0,
    k2=10.0,
    phi=1.0,
    effort_limit=25.0,
    disturbance_compensation=True,
)
D_M, D_L = 0.3, -0.8
"""Constant disturbance torques on motor and link [N·m]."""


class _Constant:
    """A constant (d_m, d_l) [N·m] (the Disturbance protocol)."""

    def value(self, t: float, k: int) -> tuple[float, float]:
        return (D_M, D_L)


def test_estimates_converge_to_a_constant_disturbance_on_the_plant() -> None:
    """Open loop (u = 0.5 N·m), constant d_m, d_l: d̂_m → d_m and d̂_l → d_l within 3 s."""
    plant = FJMPlant(P, _Constant(), [0.0, 0.0, 0.0, 0.0], DT)  # type: ignore[arg-type]
    obs = FJMObserver(OBSERVER, P, [0.0, 0.0, 0.0, 0.0], DT)
    for k in range(3000):
        x = plant.state
        obs.advance(x[0], x[2], 0.5, k * DT)
        plant.advance(0.5, k)
    d = obs.disturbance_torques()
    assert d is not None
    assert abs(d[0] - D_M) < 0.02 * abs(D_M)  # measured 0.6 %: Euler against RK4
    assert abs(d[1] - D_L) < 0.02 * abs(D_L)
    x = plant.state
    assert max(abs(x[i] - obs.estimate[i]) for i in range(4)) < 1e-3


def test_without_the_gain_the_observer_is_the_papers() -> None:
    """disturbance_gain (0, 0): no estimate, and x̂ as the paper's observer computes it."""
    off = FJMObserver(ObserverGains(), P, [0.0] * 4, DT)
    assert off.disturbance_torques() is None
    scn = FJMScenario()
    a = simulate(scn, duration=0.2)
    assert "d_m_hat" not in a.signals and "extension" not in a.meta


def _k_low_e3_rms(compensate: bool) -> float:
    ctl = dataclasses.replace(CONTROLLER, disturbance_compensation=compensate)
    scn = FJMScenario(observer=OBSERVER, controller=ctl)
    plant = dataclasses.replace(P, K=0.8 * P.K)
    out = run_batch(scn, [RunSpec(plant=plant)], duration=6.0, record=True)
    e3 = out.runs[0]["q_l"] - out.runs[0]["q_l_ref"]
    t = out.runs[0]["t"]
    return float(np.sqrt(np.mean(e3[t >= 3.0] ** 2)))


def test_compensation_reduces_the_tracking_error_under_a_wrong_stiffness() -> None:
    """Plant K ×0.8 (issue 24): with d̂ compensated the link error is smaller than with
    the same observer and law without it (measured: 0.0061 against 0.20 rad RMS over
    [3 s, 6 s])."""
    on, off = _k_low_e3_rms(True), _k_low_e3_rms(False)
    assert on < 0.1 * off  # without the moved x1d (d̂ in u only): 0.085 rad


def test_the_law_cancels_d_m_and_moves_the_motor_reference_with_d_l() -> None:
    """u − d̂_m for d̂ = (d̂_m, 0); for (0, d̂_l) the flat output of docs/design.md §1.6:
    f2(x1d, x3d) + d̂_l/I = ẍ3d, and x2d moved by −(rate of d̂_l)/K."""
    from ums_control.core.controllers import fjm_control

    xh, t = (0.3, -0.2, 0.25, 0.4), 0.7
    base = fjm_control(xh, t, CONTROLLER, P)
    with_m = fjm_control(xh, t, CONTROLLER, P, d_hat=(0.4, 0.0))
    assert with_m.u_raw == pytest.approx(base.u_raw - 0.4, abs=1e-12)
    with_l = fjm_control(xh, t, CONTROLLER, P, d_hat=(0.0, -1.5), d_hat_rate=2.0)
    r = fjm.reference(t, P)
    x1d, x2d = with_l.ref[0], with_l.ref[1]
    assert fjm.f2(x1d, r.x3d, P) + (-1.5) / P.I == pytest.approx(r.x4d_dot, abs=1e-12)
    assert x2d == pytest.approx(r.x2d - 2.0 / P.K, abs=1e-12)
    off = dataclasses.replace(CONTROLLER, disturbance_compensation=False)
    assert fjm_control(xh, t, off, P, d_hat=(0.4, -1.5)) == fjm_control(xh, t, off, P)


def test_the_rate_of_d_l_is_the_filtered_difference_of_its_samples() -> None:
    """A ramp d̂_l = 2t [N·m]: the controller's rate → 2 N·m/s (low-pass ω_f = 30 rad/s,
    within 0.5 s), 0 on the first sample, and 0 throughout with ω_f = 0."""
    from ums_control.core.integral import FJMController

    def last_rate(wf: float) -> list[float]:
        ctl = FJMController(dataclasses.replace(CONTROLLER, disturbance_rate_filter=wf), P, DT)
        rates = []
        for k in range(500):
            ctl.control((0.0, 0.0, 0.0, 0.0), k * DT, d_hat=(0.0, 2.0 * k * DT))
            rates.append(float(ctl.d_rate))
        return rates

    on = last_rate(30.0)
    assert on[0] == 0.0
    assert on[-1] == pytest.approx(2.0, rel=1e-5)
    assert 0.0 < on[30] < 1.9  # filtered: after 30 ms about 1 − e^{−0.9} of the slope
    assert last_rate(0.0) == [0.0] * 500


def test_the_rate_of_d_l_divides_by_the_measured_interval() -> None:
    """A plant we did not write (docs/design.md §7.1): samples 1-5 ms apart, d̂_l = 2t
    [N·m]. With each sample's interval the rate is 2 N·m/s; with dt instead (the node before
    2026-12-24) it is 2·Δ/dt, several times too large. interval = dt is the offline step."""
    from ums_control.core.integral import FJMController

    rng = np.random.default_rng(3)
    ts = np.concatenate([[0.0], np.cumsum(DT * rng.uniform(1.0, 5.0, 400))])

    def rates(measured: bool) -> list[float]:
        ctl = FJMController(CONTROLLER, P, DT)
        out = []
        for k, t in enumerate(ts):
            h = float(t - ts[k - 1]) if (k and measured) else None
            ctl.control((0.0, 0.0, 0.0, 0.0), float(t), d_hat=(0.0, 2.0 * t), interval=h)
            out.append(float(ctl.d_rate))
        return out

    assert rates(True)[-1] == pytest.approx(2.0, rel=1e-6)
    assert rates(False)[-1] > 4.0
    a, b = FJMController(CONTROLLER, P, DT), FJMController(CONTROLLER, P, DT)
    for k in range(50):
        d = (0.1, 0.3 * np.sin(k * DT))
        ua = a.control((0.0, 0.0, 0.0, 0.0), k * DT, d_hat=d)
        ub = b.control((0.0, 0.0, 0.0, 0.0), k * DT, d_hat=d, interval=DT)
        assert ua == ub


def test_the_batch_runs_the_offline_loop() -> None:
    """montecarlo.run_batch (tune --evaluate, montecarlo) computes what simulate does."""
    scn = FJMScenario(observer=OBSERVER, controller=CONTROLLER)
    out = run_batch(scn, [RunSpec(seed=0)], duration=0.5, disturbance="nominal", record=True)
    ref = simulate_batch(scn, seeds=[0], duration=0.5, disturbance="nominal")
    np.testing.assert_array_equal(out.runs[0]["u"], ref["u"][:, 0])
    single = simulate(scn, duration=0.5, disturbance="nominal")
    np.testing.assert_array_equal(single["u"], ref["u"][:, 0])
    assert "disturbance observer" in single.meta["extension"]
    assert np.abs(single["d_l_hat"]).max() > 0.0


def test_compensation_needs_the_observer_and_closed_forms_refuse_it() -> None:
    """Fail closed: no estimates to use; no closed form of §5 for the compensated law."""
    with pytest.raises(ValueError, match="disturbance_gain > 0"):
        check_compensation(ObserverGains(), CONTROLLER)
    with pytest.raises(ValueError, match="disturbance_compensation"):
        refuse_integral(CONTROLLER, "the sliding-dynamics check")


def test_an_interval_of_any_length_advances_the_estimates_too() -> None:
    """A plant we did not write (docs/design.md §7.1): ``advance_interval`` steps d̂ with x̂ —
    one interval of dt is one ``advance``; 2.5 dt is three substeps of the same equations."""
    a = FJMObserver(OBSERVER, P, [0.0] * 4, DT)
    b = FJMObserver(OBSERVER, P, [0.0] * 4, DT)
    a.advance(0.01, -0.02, 1.0, 0.0)
    assert b.advance_interval(0.01, -0.02, 1.0, 0.0, DT) == 1
    assert (a.estimate, a.disturbance) == (b.estimate, b.disturbance)
    assert b.advance_interval(0.01, -0.02, 1.0, DT, 2.5 * DT) == 3
    assert b.disturbance != a.disturbance and all(v != 0.0 for v in b.disturbance)
