"""Gain analysis of docs/design.md §5 (core.gain_analysis; its text: analysis.gains_text)."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable

import numpy as np
import pytest

from ums_control.analysis.gains_text import render_check_gains
from ums_control.config import load_scenario
from ums_control.core.controllers import FJMControllerGains
from ums_control.core.gain_analysis import (
    boundary_layer,
    check_gains,
    error_loop_polynomial,
    link_share,
    model_error,
    model_error_region,
    re_h,
    sliding_dynamics,
    sliding_polynomial,
    spr_analysis,
    usv_analysis,
    usv_boundary_layer,
)
from ums_control.core.montecarlo import RunSpec, run_batch
from ums_control.core.observers import ObserverGains
from ums_control.core.scenario import FJMScenario, USVScenario
from ums_control.core.tuning_checks import first_fjm_command


@pytest.fixture(scope="module")
def paper() -> FJMScenario:
    sc = load_scenario("fjm_pbsmo_pbhsmc").scenario
    assert isinstance(sc, FJMScenario)
    return sc


def _obs(mu: tuple[float, ...], eta: tuple[float, ...]) -> ObserverGains:
    return ObserverGains(mu=mu, eta=eta)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- SPR


def test_paper_observer_gains_violate_lemma3(paper: FJMScenario) -> None:
    m1, m2, m3, m4 = paper.observer.mu
    e1, _, e3, _ = paper.observer.eta
    spr = spr_analysis(paper.observer)
    assert spr["margins"] == pytest.approx([m1 * e1 - m2, m3 * e3 - m4], rel=1e-12)
    assert spr["margins"][0] < 0 and spr["margins"][1] < 0
    assert spr["satisfied"] is False
    assert spr["channels"] == [False, False]
    assert all(v < 0 for v in spr["min_re_h"])
    # the reported minimum is a value of Re H at the reported frequency
    for i, (ma, mb, ea, eb) in enumerate(
        [(m1, m2, e1, paper.observer.eta[1]), (m3, m4, e3, paper.observer.eta[3])]
    ):
        w = spr["omega_at_min"][i]
        assert float(re_h(ma, mb, ea, eb, w)) == pytest.approx(spr["min_re_h"][i], rel=1e-12)
        assert float(re_h(ma, mb, ea, eb, w)) < 0
    assert spr["hurwitz"] == [True, True]


def test_spr_compliant_set_satisfies_lemma3() -> None:
    sc = load_scenario("fjm_pbsmo_pbhsmc_spr").scenario
    assert isinstance(sc, FJMScenario)
    spr = spr_analysis(sc.observer)
    assert spr["satisfied"] is True
    assert all(m > 0 for m in spr["margins"])
    assert all(v > 0 for v in spr["min_re_h"])
    assert spr["re_h_zero_crossing"] == [None, None]


def test_re_h_formula_against_complex_evaluation() -> None:
    rng = np.random.default_rng(0)
    for _ in range(50):
        ma, mb, ea, eb = np.exp(rng.uniform(-3, 2, 4))
        w = np.exp(rng.uniform(-3, 3, 20))
        s = 1j * w
        h = (ma * s + mb) / (s * s + ea * s + eb)
        np.testing.assert_allclose(re_h(ma, mb, ea, eb, w), h.real, rtol=1e-10, atol=1e-14)


def test_min_re_h_is_the_minimum_on_a_dense_grid() -> None:
    rng = np.random.default_rng(1)
    grid = np.concatenate([[0.0], np.logspace(-4, math.log10(math.pi / 1e-3), 200001)])
    for _ in range(40):
        mu = tuple(float(v) for v in np.exp(rng.uniform(-3, 1.5, 4)))
        eta = tuple(float(v) for v in np.exp(rng.uniform(-3, 1.5, 4)))
        spr = spr_analysis(_obs(mu, eta))
        for i, (ma, mb, ea, eb) in enumerate(
            [(mu[0], mu[1], eta[0], eta[1]), (mu[2], mu[3], eta[2], eta[3])]
        ):
            vals = re_h(ma, mb, ea, eb, grid)
            exact = spr["min_re_h"][i]
            assert exact <= vals.min() + 1e-12 * max(1.0, abs(vals.min()))
            assert exact == pytest.approx(vals.min(), rel=1e-4, abs=1e-12)


def test_lemma3_iff_min_re_h_positive_on_random_gains() -> None:
    rng = np.random.default_rng(2)
    seen = {True: 0, False: 0}
    skipped = 0
    for _ in range(2000):
        mu = tuple(float(v) for v in np.exp(rng.uniform(-3, 1.5, 4)))
        eta = tuple(float(v) for v in np.exp(rng.uniform(-3, 1.5, 4)))
        spr = spr_analysis(_obs(mu, eta))
        for i in range(2):
            zc = spr["re_h_zero_crossing"][i]
            if zc is not None and zc > spr["omega_max"]:
                skipped += 1  # violation only above the Nyquist band (within ~1e-7 of the bound)
                continue
            ok = spr["channels"][i]
            assert ok == (spr["min_re_h"][i] > 0), (mu, eta, i)
            seen[ok] += 1
    assert seen[True] > 100 and seen[False] > 100
    assert skipped < 5


# --------------------------------------------------------------------------- sliding dynamics


def test_sliding_roots_are_roots_of_the_polynomial(paper: FJMScenario) -> None:
    sd = sliding_dynamics(paper)
    g = paper.controller
    p = paper.params
    a = g.c[0] * g.lam[0]  # tanh: sigma'(0) = c*lambda
    b = g.c[1] * g.lam[1]
    assert sd["a"] == pytest.approx(a) and sd["b"] == pytest.approx(b)
    assert sd["beta_over_alpha"] == pytest.approx(g.beta / g.alpha)
    mgl_i = p.m * p.g * p.L / p.I
    t = np.linspace(0, 4 * np.pi, 100001)
    x3d = 0.5 * np.sin(t) + np.sin(0.5 * t)
    assert sd["G_range"][0] == pytest.approx(mgl_i * np.cos(x3d).min(), rel=1e-5)
    assert sd["G_range"][1] == pytest.approx(mgl_i, rel=1e-9)
    for key, G in (("G_min", sd["G_range"][0]), ("G_max", sd["G_range"][1])):
        roots = [complex(re, im) for re, im in sd["roots"][key]]
        assert len(roots) == 3
        # (s + a)(s^2 + K/I + G) + (K/I)(beta/alpha)(s + b), written out independently
        ki, ba = p.K / p.I, g.beta / g.alpha
        for s in roots:
            val = (s + a) * (s * s + ki + G) + ki * ba * (s + b)
            assert abs(val) < 1e-9 * (1 + abs(s) ** 3)
        assert np.polyval(sliding_polynomial(a, b, ki, ba, G), roots) == pytest.approx(
            np.zeros(3), abs=1e-9
        )
    assert sd["max_real_part"] == pytest.approx(
        max(r[0] for k in ("G_min", "G_max") for r in sd["roots"][k]), abs=1e-3
    )
    assert sd["slowest_decay_rate"] == -sd["max_real_part"]
    assert sd["stable"] is True  # a = 2.115 > b = 0.75
    json.dumps(sd)


def test_routh_a_gt_b_iff_stable_on_random_values() -> None:
    rng = np.random.default_rng(3)
    n_stable = 0
    for _ in range(3000):
        a, b, ki, ratio, G = np.exp(rng.uniform(-3, 3, 5))
        if abs(a - b) < 1e-6 * (a + b):
            continue
        re = np.roots(sliding_polynomial(a, b, ki, ratio, G)).real.max()
        assert (re < 0) == (a > b), (a, b, ki, ratio, G)
        n_stable += re < 0
    assert 500 < n_stable < 2500


def test_routh_a_gt_b_is_not_sufficient_with_a_soft_spring() -> None:
    # the claim needs a(K/I + G) + (K/I)(beta/alpha) b > 0: with K/I + G < 0 it fails
    a, b, ki, ratio, G = 1.0, 0.1, 1.0, 1.0, -3.0
    assert a > b and a * (ki + G) + ki * ratio * b < 0
    assert np.roots(sliding_polynomial(a, b, ki, ratio, G)).real.max() > 0


def test_sliding_dynamics_routh_on_random_controllers(paper: FJMScenario) -> None:
    rng = np.random.default_rng(4)
    for _ in range(60):
        c1, c2, l1, l2, al, be = np.exp(rng.uniform(-2, 2.5, 6))
        kind = ["tanh", "saturation", "linear"][int(rng.integers(3))]
        g = dataclasses.replace(
            paper.controller, sigma=kind, c=(c1, c2), lam=(l1, l2), alpha=al, beta=be
        )
        sd = sliding_dynamics(dataclasses.replace(paper, controller=g), samples=401)
        a = c1 * l1 if kind == "tanh" else c1
        b = c2 * l2 if kind == "tanh" else c2
        assert sd["a"] == pytest.approx(a) and sd["b"] == pytest.approx(b)
        assert sd["routh_exact"] is True
        if abs(a - b) > 1e-6:
            assert sd["stable"] == (a > b) == sd["routh_a_gt_b"] == sd["routh_stable"]


def test_hsmc_uses_linear_sigma_and_the_paper_baseline_is_not_stable() -> None:
    sc = load_scenario("fjm_smo_hsmc").scenario
    assert isinstance(sc, FJMScenario)
    sd = sliding_dynamics(sc)
    assert sd["sigma"] == "linear"
    assert sd["a"] == sc.controller.c[0] and sd["b"] == sc.controller.c[1]
    assert sd["stable"] == (sc.controller.c[0] > sc.controller.c[1])


# --------------------------------------------------------------------------- boundary layer


def test_boundary_layer_ratio_formulas() -> None:
    rng = np.random.default_rng(5)
    for _ in range(100):
        k1, k2, phi, alpha = np.exp(rng.uniform(-3, 4, 4))
        dt = float(np.exp(rng.uniform(-9, -3)))
        pb = FJMControllerGains(kind="pbhsmc", k1=k1, k2=k2, phi=phi, alpha=alpha)
        hs = FJMControllerGains(kind="hsmc", k1=k1, k2=k2, phi=phi, alpha=alpha)
        r_pb = boundary_layer(pb, dt)
        r_hs = boundary_layer(hs, dt)
        assert r_pb["ratio"] == pytest.approx(alpha * (k1 + k2) * dt / phi)
        assert r_hs["ratio"] == pytest.approx((k1 / phi + k2) * dt)
        for r in (r_pb, r_hs):
            assert r["stable"] == (r["ratio"] < 2)
            assert r["monotone"] == (r["ratio"] < 1)


def test_boundary_layer_paper_values(paper: FJMScenario) -> None:
    r = boundary_layer(paper.controller, paper.run.dt)
    assert r["ratio"] == pytest.approx(7.2 * (1.15 + 1.0) * 1e-3 / 0.1)
    assert r["stable"] is True
    big = dataclasses.replace(paper.controller, k1=30.0)
    assert boundary_layer(big, 1e-3)["stable"] is False  # 7.2*31*1e-3/0.1 = 2.23


def test_usv_boundary_layer() -> None:
    sc = load_scenario("usv_pbhsmc").scenario
    assert isinstance(sc, USVScenario)
    g = sc.controller
    r = usv_boundary_layer(g, sc.run.dt)
    assert r["ratios"]["S1"] == pytest.approx((g.k1 / g.phi + g.k2) * sc.run.dt)
    assert r["ratios"]["S2"] == pytest.approx((g.k3 / g.phi + g.k4) * sc.run.dt)
    assert r["stable"] is True


# --------------------------------------------------------------------------- USV


def test_usv_singular_horizon() -> None:
    sc = load_scenario("usv_pbhsmc").scenario
    assert isinstance(sc, USVScenario)
    u = usv_analysis(sc)
    g = sc.controller
    assert u["z1_singular"] == pytest.approx(g.beta / g.alpha)
    assert u["z1d_rate"] == pytest.approx(math.sqrt(2))
    assert u["time_to_singular"] == pytest.approx(g.beta / g.alpha / math.sqrt(2))
    assert u["within_duration"] is False
    near = dataclasses.replace(sc, controller=dataclasses.replace(g, alpha=1.0, beta=100.0))
    u2 = usv_analysis(near)
    assert u2["z1_singular"] == pytest.approx(100.0)
    assert u2["time_to_singular"] == pytest.approx(100.0 / math.sqrt(2))
    assert u2["within_duration"] is True
    rep = check_gains(near)
    assert rep["ok"] is False
    assert "INSIDE the run" in render_check_gains(rep)


# --------------------------------------------------------------------------- model error


def _with_controller(base: FJMScenario, **gains: object) -> FJMScenario:
    return dataclasses.replace(base, controller=dataclasses.replace(base.controller, **gains))


def _error_runs(scn: FJMScenario, parameter: str, duration: float = 15.0) -> dict[str, np.ndarray]:
    """``parameter`` at x0.8 and x1.2 in the plant only, no disturbance (the observer and the
    controller keep the nominal model)."""
    nominal = getattr(scn.params, parameter)
    runs = [
        RunSpec(plant=dataclasses.replace(scn.params, **{parameter: f * nominal}))
        for f in (0.8, 1.2)
    ]
    return run_batch(scn, runs, duration=duration, disturbance="none").metrics


@pytest.fixture(scope="module")
def tuned() -> FJMScenario:
    sc = load_scenario("fjm_tuned").scenario
    assert isinstance(sc, FJMScenario)
    return sc


LINEAR_TRIAL = dict(sigma="linear", c=(6.0, 0.3), alpha=1.0, beta=14.0, k1=26.0, k2=1.0, phi=0.05)
"""docs/studies.md's linear-sigma trial: the layer holds against m and K, the band does not."""

TANH_TRIAL = dict(
    sigma="tanh", c=(6.0, 5.0), lam=(0.5, 0.5), alpha=1.0, beta=14.0, k1=4.0, k2=1.0, phi=0.5
)
"""docs/studies.md's tanh trial: k1 + k2 = 5 against the 26.5 the m error needs."""


WIDE_LAYER_TRIAL = {**LINEAR_TRIAL, "phi": 3.0}
"""The linear-sigma trial with a boundary layer 60 times as wide: κ = α(k1 + k2)/φ = 9 1/s."""

HOLDING_CASES: list[tuple[dict | None, str]] = [
    (LINEAR_TRIAL, "m"),
    (LINEAR_TRIAL, "K"),
    (None, "m"),
    ({}, "m"),
    (WIDE_LAYER_TRIAL, "m"),
    (WIDE_LAYER_TRIAL, "K"),
]
"""(gains, parameter) of test_model_error_estimates_the_simulated_link_error."""

LOSING_CASES: list[tuple[dict | None, str]] = [(TANH_TRIAL, "m"), (None, "K")]
"""(gains, parameter) of test_a_switching_gain_below_the_model_error_loses_the_link."""

SLOPES = (1.0, 0.8)
"""Slopes of test_the_error_loop_decides_whether_the_link_is_kept (its parameter is K)."""


def _case(tuned: FJMScenario, paper: FJMScenario, gains: dict | None) -> FJMScenario:
    """fjm_tuned with ``gains``; ``None``: with the paper's controller."""
    if gains is None:
        return dataclasses.replace(tuned, controller=paper.controller)
    return _with_controller(tuned, **gains)


def _sloped(tuned: FJMScenario, slope: float) -> FJMScenario:
    """fjm_tuned's surface with linear σ, a = slope·c1·λ1, b = c2·λ2."""
    g = tuned.controller
    a = slope * float(g.c[0]) * float(g.lam[0])
    b = float(g.c[1]) * float(g.lam[1])
    return _with_controller(tuned, sigma="linear", c=(a, b), lam=(1.0, 1.0))


ErrorRuns = Callable[[FJMScenario, str], dict[str, np.ndarray]]


@pytest.fixture(scope="module")
def error_runs(tuned: FJMScenario, paper: FJMScenario) -> ErrorRuns:
    """:func:`_error_runs` of every case of the three tests below, from shared batches.

    A 15 s batch costs per step, not per run (2 runs: 2.0 s of CPU here, 20 runs: 2.4 s),
    so the cases' runs share one batch per form of the controller (its text fields: σ,
    reference), which a batch cannot mix: two batches for the ten cases, against ten.
    Every case is fjm_tuned with another controller; a run's metrics are computed element
    by element, whatever its batch-mates. A case not listed is run on its own.
    """
    cases = [(_case(tuned, paper, g), q) for g, q in HOLDING_CASES + LOSING_CASES]
    cases += [(_sloped(tuned, slope), "K") for slope in SLOPES]
    forms: dict[tuple[object, ...], list[tuple[FJMScenario, str]]] = {}
    for scn, q in cases:
        c = scn.controller
        key = tuple(
            getattr(c, f.name)
            for f in dataclasses.fields(c)
            if isinstance(getattr(c, f.name), (str, bool))
        )
        forms.setdefault(key, []).append((scn, q))
    table: list[tuple[FJMControllerGains, str, dict[str, np.ndarray]]] = []
    for group in forms.values():
        runs = [
            RunSpec(
                plant=dataclasses.replace(tuned.params, **{q: f * getattr(tuned.params, q)}),
                controller=scn.controller,
            )
            for scn, q in group
            for f in (0.8, 1.2)
        ]
        metrics = run_batch(tuned, runs, duration=15.0, disturbance="none").metrics
        for i, (scn, q) in enumerate(group):
            rows = {k: np.asarray(v)[2 * i : 2 * i + 2] for k, v in metrics.items()}
            table.append((scn.controller, q, rows))

    def lookup(scn: FJMScenario, parameter: str) -> dict[str, np.ndarray]:
        if dataclasses.replace(scn, controller=tuned.controller) == tuned:
            for ctl, q, rows in table:
                if q == parameter and ctl == scn.controller:
                    return rows
        return _error_runs(scn, parameter)

    return lookup


@pytest.mark.parametrize(
    "gains, parameter",
    HOLDING_CASES,
    ids=["linear-trial-m", "linear-trial-K", "paper-controller-m", "tuned-m", "wide-m", "wide-K"],
)
def test_model_error_estimates_the_simulated_link_error(
    tuned: FJMScenario,
    paper: FJMScenario,
    error_runs: ErrorRuns,
    gains: dict | None,
    parameter: str,
) -> None:
    """Where S stays in the layer, the linearised estimate is what a plant with m or K at
    x0.8 / x1.2 leaves on the link (max |e3| over [5, 15] s, the worse side). ``None``: the
    paper's controller (fjm_pbsmo_pbhsmc.yaml) with the tuned file's observer; ``{}``:
    fjm_tuned itself. The layer rates run from 9 (wide) to 540 1/s. With S held at 0
    (φ → 0, the estimate before the layer's terms) the slow layers (κ < 50 1/s: fjm_tuned
    and the wide trial) fall outside the window (measured 1.48-2.73)."""
    scn = _case(tuned, paper, gains)
    est = model_error(scn, parameter)  # type: ignore[arg-type]
    assert est["holds_layer"] and est["loop_stable"]
    g = scn.controller
    assert est["layer_rate"] == pytest.approx(g.alpha * (g.k1 + g.k2) / g.phi)  # all PBHSMC
    e3_max = error_runs(scn, parameter)["e3_max"]
    assert bool(np.all(e3_max > est["band"])) == (not est["within_band"])  # the same verdict
    ratio = e3_max.max() / est["link_error"]
    held = model_error(_with_controller(scn, phi=1e-9), parameter)  # type: ignore[arg-type]
    held_ratio = e3_max.max() / held["link_error"]
    print(f"simulated / estimated: {ratio:.3f}; with S held at 0: {held_ratio:.3f}")
    assert 0.75 < ratio < 1.3, ratio
    if est["layer_rate"] < 50.0:
        assert held_ratio > 1.3, held_ratio


@pytest.mark.parametrize("slope", SLOPES, ids=["full-slope", "slope-x0.8"])
def test_the_error_loop_decides_whether_the_link_is_kept(
    tuned: FJMScenario, error_runs: ErrorRuns, slope: float
) -> None:
    """fjm_tuned's surface with linear σ (a = c1·λ1, b = c2·λ2): its sliding dynamics have a
    lightly damped 13.5 rad/s pair, which K x1.2 damps less through E's ΔK(α/J − β/I)(x3 − x1).
    At the full slope the loop with the error stays stable and the link is kept; with a at
    x0.8 (still stable on the nominal plant) the loop with the error grows and the link is
    lost, although the layer holds against the error on the reference in both."""
    scn = _sloped(tuned, slope)
    assert sliding_dynamics(scn)["stable"]
    est = model_error(scn, "K")
    assert est["holds_layer"] and est["loop_factor"] == 1.2
    e3_max = error_runs(scn, "K")["e3_max"]
    if slope == 1.0:
        assert est["loop_stable"] and e3_max.max() < 2.0 * est["band"]
    else:
        assert not est["loop_stable"] and e3_max[1] > 1.0  # rad: K x1.2 loses the link
        assert "grows" in render_check_gains(check_gains(scn))


@pytest.mark.parametrize("q1, q2", [(0.0, 0.0), (-26.8, 0.0), (0.0, 14.2), (3.0, -2.0)])
def test_error_loop_is_the_state_space_of_its_three_equations(q1: float, q2: float) -> None:
    """D(s) and the share, against the state-space model they solve: x = (e1, e3, ė3, S/α),
    ė1 = −a e1 − r(ė3 + b e3) + S/α, ë3 = (K/I) e1 − w e3 + F/I,
    (S/α)˙ = −κ S/α + c F/I − q1 (e1 − e3) − q2 e3, with F/I = −(K/I) δ."""
    a, b, r, k_i, w, kap, c = 10.7, 7.8, 30.8, 6.0, 15.0, 9.9, 26.8
    A = np.array(
        [
            [-a, -r * b, -r, 1.0],
            [0.0, 0.0, 1.0, 0.0],
            [k_i, -w, 0.0, 0.0],
            [-q1, q1 - q2, 0.0, -kap],
        ]
    )
    roots = np.sort_complex(np.roots(error_loop_polynomial(a, b, r, k_i, w, kap, q1, q2)))
    assert np.allclose(roots, np.sort_complex(np.linalg.eigvals(A)), atol=1e-9)
    B = np.array([0.0, 0.0, 1.0, c])  # F/I enters the link and S
    for om in (0.5, 1.0, 13.0):
        e3 = np.linalg.solve(1j * om * np.eye(4) - A, B)[1]
        share = link_share(a, b, r, k_i, w, om, kap, c, q1, q2)
        assert share == pytest.approx(abs(k_i * e3), rel=1e-12)


def test_link_share_with_an_infinitely_fast_layer_is_the_sliding_share() -> None:
    """κ → inf leaves (K/I)|jω + a|/|p(jω)|; a finite κ adds (K/I)c/(jω + κ) to jω + a."""
    a, b, r, k_i, w, om = 2.0, 0.5, 10.0, 5.0, 14.0, 0.5
    s = 1j * om
    poly = s**3 + a * s**2 + (w + k_i * r) * s + (a * w + k_i * r * b)
    assert link_share(a, b, r, k_i, w, om) == pytest.approx(abs(k_i * (s + a) / poly))
    assert link_share(a, b, r, k_i, w, om, 1e12, r) == pytest.approx(abs(k_i * (s + a) / poly))
    slow = link_share(a, b, r, k_i, w, om, 3.0, r)
    assert slow == pytest.approx(abs(k_i * (s + a + k_i * r / (s + 3.0)) / poly))
    assert slow > 2.0 * link_share(a, b, r, k_i, w, om)


@pytest.mark.parametrize("gains, parameter", LOSING_CASES, ids=["tanh-trial-m", "paper-K"])
def test_a_switching_gain_below_the_model_error_loses_the_link(
    tuned: FJMScenario,
    paper: FJMScenario,
    error_runs: ErrorRuns,
    gains: dict | None,
    parameter: str,
) -> None:
    """Where k1 + k2 cannot hold S in the layer against the error, the link is lost."""
    scn = _case(tuned, paper, gains)
    est = model_error(scn, parameter)  # type: ignore[arg-type]
    assert not est["holds_layer"]
    if gains is TANH_TRIAL:
        assert est["switching"] == pytest.approx(5.0)
        assert est["switching_needed"] == pytest.approx(26.46, abs=0.01)
    assert error_runs(scn, parameter)["e3_rms"].max() > 1.0  # rad: the link is lost
    title = {"m": "link-mass", "K": "spring-stiffness"}[parameter]
    text = render_check_gains(check_gains(scn))
    assert "does NOT hold" in text and f"[WARNING] {title} error of +-20 % ({parameter};" in text


def test_model_error_scales_and_is_information_only(paper: FJMScenario) -> None:
    for parameter in ("m", "K"):
        small, large = model_error(paper, parameter, 0.1), model_error(paper, parameter, 0.2)
        assert large["switching_needed"] == pytest.approx(2.0 * small["switching_needed"])
        assert large["link_error"] == pytest.approx(2.0 * small["link_error"], rel=0.15)
    m = model_error(paper, "m", 0.2)
    assert m["reference_shift"] == pytest.approx(0.4 * 9.81 * math.sin(1.299038) / 10.0, rel=1e-6)
    spr = load_scenario("fjm_pbsmo_pbhsmc_spr").scenario
    rep = check_gains(spr)
    assert rep["ok"] is True and rep["model_error"]["m"]["within_band"] is False
    with pytest.raises(ValueError, match="model error"):
        model_error(paper, "m", 0.0)
    with pytest.raises(ValueError, match="model parameter"):
        model_error(paper, "J")  # type: ignore[arg-type]
    # with the naive motor reference x1d = x3d the link needs the whole spring deflection
    naive = model_error(_with_controller(paper, reference="naive"), "m")
    assert naive["reference_shift"] > 5.0 * m["reference_shift"]


def test_the_stiffness_error_drops_out_at_beta_over_alpha_equal_to_I_over_J(
    paper: FJMScenario,
) -> None:
    """docs/studies.md: at β/α = I/J the K error leaves nothing in Ṡ to hold against."""
    scn = _with_controller(paper, alpha=1.0, beta=paper.params.I / paper.params.J)
    assert model_error(scn, "K")["switching_needed"] == pytest.approx(0.0, abs=1e-12)
    assert model_error(scn, "m")["switching_needed"] > 1.0


@pytest.mark.parametrize(
    "parameters, peak, layer_rates",
    [(("m",), 25.0, (math.inf,)), (("m", "K"), 25.0, (math.inf,)), (("m", "K"), 100.0, (100.0,))],
    ids=["m", "m+K", "m+K-layer"],
)
def test_model_error_region_fastest_point_passes_the_per_gain_checks(
    tuned: FJMScenario,
    parameters: tuple[str, ...],
    peak: float,
    layer_rates: tuple[float, ...],
) -> None:
    """The region's fastest gain set, built as a controller, is what the region says it is:
    the layer held and the link error in the band for each error, u_0 within the budget,
    the same decay (with a finite layer rate κ, φ = α(k1 + k2)/κ)."""
    region = model_error_region(
        tuned,
        peak,
        parameters=parameters,  # type: ignore[arg-type]
        points=60 if math.isinf(layer_rates[0]) else 40,
        layer_rates=layer_rates,
    )
    best = region["fastest"]
    assert region["kept"] > 0 and best is not None and region["parameters"] == list(parameters)
    assert best["layer_rate"] == region["min_layer_rate"] == layer_rates[0]
    scn = _with_controller(
        tuned,
        sigma="linear",
        c=(best["a"], best["b"]),
        alpha=1.0,
        beta=best["beta_over_alpha"],
        k1=best["k"] - 1.0,
        k2=1.0,
        phi=best["phi"],
    )
    if not math.isinf(layer_rates[0]):
        assert boundary_layer(scn.controller)["rate"] == pytest.approx(layer_rates[0])
    needed = []
    for parameter in parameters:
        est = model_error(scn, parameter)  # type: ignore[arg-type]
        assert est["holds_layer"], parameter
        assert est["link_error"] <= 1.03 * est["band"], parameter  # the region samples t
        needed.append(est["switching_needed"])
    assert max(needed) == pytest.approx(best["k"], rel=1e-12)
    assert first_fjm_command(scn, scn.controller) == pytest.approx(best["first_command"])
    assert abs(best["first_command"]) <= peak
    decay = min(sliding_dynamics(scn)["slowest_decay_rate"], layer_rates[0])
    assert decay == pytest.approx(best["decay_rate"], rel=0.02)
    assert best["decay_rate"] <= best["a"] / 3.0 + 1e-12  # the roots sum to -a


def test_a_boundary_layer_buys_no_speed_under_the_cap(tuned: FJMScenario) -> None:
    """With S in a layer of finite rate κ the link keeps more of the m and K errors (the
    layer's term adds to jω + a), so at 25 N·m only fast layers are kept, and none is
    faster than S held at 0 on the same grid; a slow layer is kept nowhere."""
    held = model_error_region(tuned, 25.0, points=40)
    layered = model_error_region(tuned, 25.0, points=40, layer_rates=(1.0, 10.0, 100.0, 1e3, 1e4))
    assert layered["kept"] > 0 and layered["min_layer_rate"] >= 100.0
    assert layered["fastest"]["decay_rate"] <= held["fastest"]["decay_rate"]
    slow = model_error_region(tuned, 100.0, points=40, layer_rates=(1.0, 3.0))
    assert slow["kept"] == 0
    with pytest.raises(ValueError, match="layer rates"):
        model_error_region(tuned, 25.0, layer_rates=(0.0,))


def test_model_error_region_narrows_with_more_errors_and_grows_with_the_budget(
    tuned: FJMScenario,
) -> None:
    m_only = model_error_region(tuned, 25.0, parameters=("m",), points=60)
    both = model_error_region(tuned, 25.0, points=60)
    assert both["kept"] < m_only["kept"]  # the same grid, one more condition to meet
    assert both["fastest"]["decay_rate"] <= m_only["fastest"]["decay_rate"]
    loose = model_error_region(tuned, 100.0, points=60)
    assert loose["fastest"]["decay_rate"] > 5.0 * both["fastest"]["decay_rate"]
    none = model_error_region(tuned, 2.0, points=40)
    assert none["kept"] == 0 and none["fastest"] is None
    text = render_check_gains(check_gains(tuned, region_peak=2.0))
    assert "no gain set keeps the link error within the 2 % band" in text
    with pytest.raises(ValueError, match="vessel"):
        check_gains(load_scenario("usv_pbhsmc").scenario, region_peak=25.0)
    with pytest.raises(ValueError, match="parameters"):
        model_error_region(tuned, 25.0, parameters=("K",))


# --------------------------------------------------------------------------- combined


@pytest.mark.parametrize(
    "name", ["fjm_pbsmo_pbhsmc", "fjm_pbsmo_pbhsmc_spr", "fjm_smo_hsmc", "usv_pbhsmc"]
)
def test_check_gains_is_json_ready_and_rendered(name: str) -> None:
    sc = load_scenario(name).scenario
    rep = check_gains(sc)
    assert json.loads(json.dumps(rep)) == rep
    text = render_check_gains(rep)
    assert "overall:" in text and ("PASS" in text or "FAIL" in text)
    if isinstance(sc, FJMScenario):
        for k in ("satisfied", "margins", "min_re_h"):
            assert k in rep["spr"]
        for k in ("stable", "max_real_part", "roots"):
            assert k in rep["sliding_dynamics"]
        for k in ("ratio", "stable"):
            assert k in rep["boundary_layer"]
    else:
        assert rep["singular_horizon"]["z1_singular"] == pytest.approx(90000.0)
        assert "ratio" in rep["boundary_layer"]


def test_check_gains_verdicts(paper: FJMScenario) -> None:
    rep = check_gains(paper)
    assert rep["ok"] is False  # SPR violated by the paper's observer gains
    text = render_check_gains(rep)
    assert "[FAIL] observer SPR condition" in text
    # stable, but its slowest mode has a 12 s time constant: WARNING
    assert "[WARNING] linearised sliding dynamics" in text
    assert rep["sliding_dynamics"]["slowest_decay_rate"] < 0.2
    tuned = render_check_gains(check_gains(load_scenario("fjm_tuned").scenario))
    assert "[PASS] linearised sliding dynamics" in tuned
    spr = check_gains(load_scenario("fjm_pbsmo_pbhsmc_spr").scenario)
    assert spr["ok"] is True
