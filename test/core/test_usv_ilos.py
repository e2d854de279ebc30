"""ILOS guidance of the vessel (core/usv_ilos.py, docs/design.md §2.1; extension, not in the
paper): the moving reference of Eq. 51, a constant sway disturbance rejected by the integral
state only, a 90° turn of a commanded path followed, the parameter rows, the batch loop."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ums_control.config import ConfigError, build_scenario, load_scenario
from ums_control.core.montecarlo import RunSpec, run_batch
from ums_control.core.simulate import simulate
from ums_control.core.usv import LinePath, USVReference, usv_control
from ums_control.core.usv_ilos import (
    ILOSGuidance,
    ILOSSettings,
    ilos_command,
    ilos_integral_rate,
    moving_reference,
)
from ums_control.core.usv_path import PathCommand, PathSettings

ROBUST = "usv_robust"


def _with_guidance(name: str, g: ILOSSettings | None, **kw: object) -> object:
    sf = load_scenario(name)
    scn = sf.scenario
    ref = dataclasses.replace(scn.path_reference, guidance=g, **kw)  # type: ignore[arg-type]
    return dataclasses.replace(scn, path_reference=ref)


def test_the_law_is_fossens_ilospsi() -> None:
    """ψ_c − π_p = −atan((y_e + κ y_int)/Δ), ẏ_int = Δ y_e/(Δ² + (y_e + κ y_int)²)."""
    g = ILOSSettings(lookahead=4.0, kappa=0.5, bandwidth=1.0)
    assert ilos_command(2.0, 1.0, g) == pytest.approx(-math.atan(2.5 / 4.0))
    assert ilos_integral_rate(2.0, 1.0, g) == pytest.approx(4.0 * 2.0 / (16.0 + 2.5**2))
    with pytest.raises(ValueError, match="ilos_lookahead"):
        ILOSSettings(lookahead=0.0)
    with pytest.raises(ValueError, match="ilos_kappa"):
        ILOSSettings(kappa=-1.0)


def test_the_heading_filter_settles_on_the_los_command() -> None:
    """ψ̈_d = ω²(ψ_c − ψ_d) − 2ω ψ̇_d started at the vessel's heading: ψ_d → ψ_c, ψ̇_d → 0."""
    g = ILOSSettings(lookahead=5.0, kappa=0.0, bandwidth=2.0)
    gd = ILOSGuidance(g)
    gd.start(0.0, 0.0)
    for k in range(2001):
        psi, rate, acc = gd.step(1.0, k * 0.01)
    assert psi == pytest.approx(-math.atan(1.0 / 5.0), abs=1e-6)
    assert abs(rate) < 1e-6 and abs(acc) < 1e-6


def test_moving_reference_with_a_constant_heading_is_the_paper_line() -> None:
    line = LinePath(1.0, 1.0)
    for t in (0.0, 3.7, 100.0):
        got = moving_reference(t, t, 1.0, 1.0, line.psi_d, 0.0, 0.0)
        assert got.z == pytest.approx(line.z_reference(t), abs=1e-12)


def test_moving_reference_rates_are_the_derivatives_of_eq_51() -> None:
    """ż, z̈ of Eq. 51 on (x_d, y_d, ψ_d(t)) against central differences
    (ψ_d = 0.3 + 0.2 sin 0.7t)."""
    vx, vy = 1.2, 0.5

    def ref(t: float) -> USVReference:
        w = 0.7
        return moving_reference(
            vx * t,
            vy * t,
            vx,
            vy,
            0.3 + 0.2 * math.sin(w * t),
            0.2 * w * math.cos(w * t),
            -0.2 * w * w * math.sin(w * t),
        )

    h = 1e-4
    for t in (0.5, 7.0, 40.0):
        a, b, c = ref(t - h).z, ref(t).z, ref(t + h).z
        for i in (0, 3):  # z1d and z2d: rate, acceleration
            assert b[i + 1] == pytest.approx((c[i] - a[i]) / (2 * h), rel=1e-6, abs=1e-7)
            assert b[i + 2] == pytest.approx((c[i] - 2 * b[i] + a[i]) / h**2, rel=1e-3, abs=1e-3)


def test_usv_control_with_the_line_as_a_reference_is_the_paper_law() -> None:
    """reference = the line's z_reference and ψ̇_d = ψ̈_d = 0: the same wrench bit for bit."""
    sc = load_scenario("usv_pbhsmc").scenario
    s = (2.0, 0.3, 0.2, 0.5, -0.1, 0.05)
    want = usv_control(s, 1.5, sc.controller, sc.params, sc.path)
    ref = USVReference(sc.path.z_reference(1.5), sc.path.psi_d, 0.0, 0.0)
    got = usv_control(s, 1.5, sc.controller, sc.params, sc.path, reference=ref)
    assert (got.tau_u, got.tau_r) == (want.tau_u, want.tau_r)


def _cross_track(r: object) -> np.ndarray:
    th = math.pi / 4  # the paper's line x_d = y_d = t
    return -r["x"] * math.sin(th) + r["y"] * math.cos(th)  # type: ignore[index]


def test_ilos_rejects_a_constant_sway_disturbance_where_plain_los_keeps_an_offset() -> None:
    """d_v = 0.05 m/s² held: the vessel sideslips at v ≈ d_v·m22/d22 = 0.125 m/s. Plain LOS
    (κ = 0) needs a heading offset, so it keeps y_e ≈ Δ·tan(crab) (crab ≈ atan(0.125/1.41),
    Δ = 5 m: about 0.44 m; 0.42 m measured); the integral state of ILOS takes that offset
    and y_e → 0 (0.0003 m measured); the paper's constant heading lets y_e grow with the
    integrated sway (21 m). dt = 10 ms, 200 s, usv_robust's controller gains."""
    dt, T = 0.01, 200.0
    seq = np.zeros((int(T / dt) + 1, 3))
    seq[:, 1] = 0.05
    out = {}
    for name, g in (
        ("ilos", ILOSSettings(5.0, 0.5, 1.0)),
        ("los", ILOSSettings(5.0, 0.0, 1.0)),
        ("none", None),
    ):
        scn = _with_guidance(ROBUST, g)
        r = simulate(scn, duration=T, dt=dt, disturbance="replay", disturbance_sequence=seq)  # type: ignore[arg-type]
        ye = _cross_track(r)
        out[name] = float(np.abs(ye[r["t"] >= T - 20.0]).max())
    print({k: round(v, 4) for k, v in out.items()})
    assert out["ilos"] < 0.05
    assert out["los"] > 0.3
    assert out["none"] > 1.0


def test_a_90_degree_turn_is_followed_with_ilos_and_not_without() -> None:
    """(0, 0) → (40, 0) → (40, 60), V = 1 m/s, R = 3 m, no disturbance, usv_robust's gains,
    dt = 10 ms: the largest cross-track error to the second segment from 40 s after the turn
    to 3 m before its end. Without ILOS the paper's heading weight (α/β = 1.6e-3 here) leaves the
    vessel where the turn put it: 4.6 m measured. With ILOS: 0.041 m measured; the bound is
    0.5 m, the tolerance of the path follower's own 26.6° turn (test_usv_path.py), i.e. the
    turn is followed as well as a gentle one."""
    waypoints = ((0.0, 0.0), (40.0, 0.0), (40.0, 60.0))
    far = {}
    for name in ("ilos", "none"):
        scn = load_scenario(ROBUST).scenario
        g = scn.path_reference.guidance if name == "ilos" else None
        scn = dataclasses.replace(
            scn,
            path_reference=PathSettings("path", 1.0, 3.0, g),
            initial_state=(0.0, 0.0, 0.0, 1.0, 0.0, 0.0),
        )
        r = simulate(
            scn,
            commands=[PathCommand(None, waypoints)],
            duration=100.0,
            dt=0.01,
            disturbance="none",
        )
        t_turn = r["t"][np.argmax(r["y"] > 0.0)]
        late = (r["t"] >= t_turn + 40.0) & (r["y"] < 57.0)
        assert late.sum() > 500
        far[name] = float(np.abs(r["x"][late] - 40.0).max())
    print({k: round(v, 4) for k, v in far.items()})
    assert far["ilos"] < 0.5
    assert far["none"] > 2.0


def test_the_rows_build_the_guidance_and_refuse_bad_values_in_one_line() -> None:
    sf = load_scenario(ROBUST)
    g = sf.scenario.path_reference.guidance
    assert isinstance(g, ILOSSettings)
    assert load_scenario("usv_pbhsmc").scenario.path_reference.guidance is None
    raw = dict(sf.raw)
    ctl = dict(raw["/**/controller"]["ros__parameters"])
    raw["/**/controller"] = {"ros__parameters": {**ctl, "guidance": "los"}}
    with pytest.raises(ConfigError, match=r"guidance.*'los'.*none, ilos") as exc:
        build_scenario(raw, "usv_robust.yaml")
    assert "\n" not in str(exc.value)
    raw["/**/controller"] = {"ros__parameters": {**ctl, "ilos_lookahead": 0.0}}
    with pytest.raises(ConfigError, match="ilos_lookahead") as exc:
        build_scenario(raw, "usv_robust.yaml")
    assert "\n" not in str(exc.value)


def test_a_batch_runs_ilos_on_the_numpy_loop_as_single_runs_do() -> None:
    """run_batch with guidance: the numpy loop (compiled=True refused in one line), each
    run equal to simulate of its seed (to rounding: numpy's arctan on arrays, math.atan
    on floats)."""
    scn = load_scenario(ROBUST).scenario
    with pytest.raises(ValueError, match="numpy loop"):
        run_batch(scn, [RunSpec(seed=1)], duration=0.05, compiled=True)
    out = run_batch(scn, [RunSpec(seed=1), RunSpec(seed=2)], duration=2.0, record=True)
    for j, seed in enumerate((1, 2)):
        one = simulate(scn, duration=2.0, seed=seed)
        for key in ("x", "y", "psi", "tau_u", "tau_r"):
            assert out.runs[j].signals[key] == pytest.approx(one[key], rel=1e-9, abs=1e-9), key
    plain = dataclasses.replace(
        scn, path_reference=dataclasses.replace(scn.path_reference, guidance=None)
    )
    other = simulate(plain, duration=2.0, seed=1)
    assert not np.allclose(other["tau_r"], out.runs[0].signals["tau_r"])
