"""The reaching laws of design.md §1.3 and §2 hold exactly with true states and no disturbance.

The closed loop is built here from the core's plant and controller, with the true state
fed to the controller as the estimate. At every sample the true time derivative of the
sliding variable is computed by the chain rule from the plant's right-hand side under
the commanded input, the surfaces and the potential slopes being re-derived in this file
from the SPEC formulas (not taken from the controller), and compared with the reaching
law the controller is designed to impose.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from ums_control.core import fjm, usv
from ums_control.core.controllers import FJMControllerGains, fjm_control
from ums_control.core.disturbances import NoDisturbance
from ums_control.core.plants import FJMPlant
from ums_control.core.steppers import USVPlant

DT = 1e-3
T_FJM = 3.0
T_USV = 2.0
RTOL = 1e-9
ATOL = 1e-9

P = fjm.FJMParams()


# --------------------------------------------------------------------- independent SPEC maths


def pot(e: float, c: float, lam: float, kind: str) -> float:
    """σ(e; c, λ) of docs/design.md §1.3."""
    if kind == "linear":
        return c * e
    if kind == "saturation":
        return min(lam, max(-lam, c * e))
    return c * math.tanh(lam * e)


def pot_slope(e: float, c: float, lam: float, kind: str) -> float:
    """dσ/de (the true derivative, away from the saturation kinks)."""
    if kind == "linear":
        return c
    if kind == "saturation":
        return c if abs(c * e) < lam else 0.0
    return c * lam / math.cosh(lam * e) ** 2


def unit_sat(z: float) -> float:
    return min(1.0, max(-1.0, z))


def link_ref(t: float) -> tuple[float, float, float, float, float]:
    """x3d = 0.5 sin t + sin 0.5t and its derivatives 1..4 (docs/design.md §1.1)."""
    return (
        0.5 * math.sin(t) + math.sin(0.5 * t),
        0.5 * math.cos(t) + 0.5 * math.cos(0.5 * t),
        -0.5 * math.sin(t) - 0.25 * math.sin(0.5 * t),
        -0.5 * math.cos(t) - 0.125 * math.cos(0.5 * t),
        0.5 * math.sin(t) + 0.0625 * math.sin(0.5 * t),
    )


def fjm_ref(t: float, kind: str) -> tuple[float, float, float, float, float, float]:
    """(x1d, x2d, ẋ2d, x3d, x4d, ẋ4d) of docs/design.md §1.1, differentiated by hand."""
    q, q1, q2, q3, q4 = link_ref(t)
    if kind == "naive":
        return q, q1, q2, q, q1, q2
    mgl = P.m * P.g * P.L
    # x1d = q + (I q'' + mgl sin q)/K
    x1d = q + (P.I * q2 + mgl * math.sin(q)) / P.K
    x2d = q1 + (P.I * q3 + mgl * math.cos(q) * q1) / P.K
    x2d_dot = q2 + (P.I * q4 + mgl * (math.cos(q) * q2 - math.sin(q) * q1**2)) / P.K
    return x1d, x2d, x2d_dot, q, q1, q2


# --------------------------------------------------------------------- FJM


def run_fjm_true_state(
    gains: FJMControllerGains, x0: tuple[float, ...], true: fjm.FJMParams = P
) -> dict[str, np.ndarray]:
    """Closed loop with x̂ = x (true state), no disturbance; per-sample true Ṡ and law.

    ``true`` is the plant's parameters; the controller and the reference keep ``P``.
    """
    plant = FJMPlant(true, NoDisturbance(2), x0, DT)
    kind = "linear" if gains.kind == "hsmc" else gains.sigma
    (c1, c2), (l1, l2) = gains.c, gains.lam
    a, b = gains.alpha, gains.beta
    rows = []
    n = int(round(T_FJM / DT))
    for k in range(n + 1):
        t = k * DT
        x = plant.state
        out = fjm_control(x, t, gains, P)
        xdot = fjm.dynamics(t, np.array(x), out.u, true)
        x1d, x2d, x2d_dot, x3d, x4d, x4d_dot = fjm_ref(t, gains.reference)
        e1, e2, e3, e4 = x[0] - x1d, x[1] - x2d, x[2] - x3d, x[3] - x4d
        S = a * (e2 + pot(e1, c1, l1, kind)) + b * (e4 + pot(e3, c2, l2, kind))
        z1 = pot_slope(e1, c1, l1, kind)
        z2 = pot_slope(e3, c2, l2, kind)
        t1 = a * (xdot[1] - x2d_dot + z1 * e2)
        t2 = b * (xdot[3] - x4d_dot + z2 * e4)
        sdot = t1 + t2
        if gains.kind == "pbhsmc":
            law = -a * (gains.k1 + gains.k2) * unit_sat(S / gains.phi)
        else:
            law = -gains.k1 * unit_sat(S / gains.phi) - gains.k2 * S
        scale = abs(a * xdot[1]) + abs(a * x2d_dot) + abs(b * xdot[3]) + abs(b * x4d_dot)
        kinks = (abs(c1 * e1) - l1, abs(c2 * e3) - l2)
        rows.append((t, S, out.S, sdot, law, scale, *kinks, out.u, x[0], x[2]))
        if k < n:
            plant.advance(out.u, k)
    arr = np.array(rows)
    names = ("t", "S", "S_ctl", "sdot", "law", "scale", "kink1", "kink2", "u", "x1", "x3")
    return {nm: arr[:, i] for i, nm in enumerate(names)}


X0_OFFSET = (0.5, -0.3, 0.25, 0.2)


def _assert_reaching(r: dict[str, np.ndarray], mask: np.ndarray | None = None) -> None:
    sel = np.ones_like(r["t"], dtype=bool) if mask is None else mask
    sdot, law = r["sdot"][sel], r["law"][sel]
    tol = ATOL * np.maximum(1.0, r["scale"][sel]) + RTOL * np.abs(law)
    bad = np.abs(sdot - law) > tol
    assert not bad.any(), (
        f"reaching law violated at {bad.sum()} samples, first t = {r['t'][sel][bad][0]:.3f}: "
        f"Sdot = {sdot[bad][0]!r}, law = {law[bad][0]!r}"
    )


@pytest.mark.parametrize("sigma", ["linear", "saturation", "tanh"])
@pytest.mark.parametrize("x0", [(0.0, 0.0, 0.0, 0.0), X0_OFFSET], ids=["x0=0", "x0=offset"])
def test_pbhsmc_reaching_law(sigma: str, x0: tuple[float, ...]) -> None:
    """PBHSMC: Ṡ = −α(k1 + k2)·sat(S/φ) at every sample (design.md §1.3, with the factor α)."""
    gains = FJMControllerGains(kind="pbhsmc", sigma=sigma)  # type: ignore[arg-type]
    r = run_fjm_true_state(gains, x0)
    # the controller's S is the surface of Eq. 41 built from the SPEC's σ
    np.testing.assert_allclose(r["S_ctl"], r["S"], rtol=1e-12, atol=1e-12)
    # the loop does something non-trivial: S is not identically inside the layer
    if x0 != (0.0, 0.0, 0.0, 0.0):
        assert np.abs(r["S"]).max() > 10 * gains.phi
    # away from the saturation kinks (ζ is discontinuous there)
    mask = (np.abs(r["kink1"]) > 1e-9) & (np.abs(r["kink2"]) > 1e-9)
    assert mask.mean() > 0.99
    _assert_reaching(r, mask)


def test_saturation_run_covers_both_regimes() -> None:
    """The saturation case above visits |c e| ≥ λ and |c e| < λ on both surfaces."""
    gains = FJMControllerGains(kind="pbhsmc", sigma="saturation")
    r = run_fjm_true_state(gains, X0_OFFSET)
    for key in ("kink1", "kink2"):
        assert (r[key] > 1e-6).sum() > 10, f"{key}: never saturated"
        assert (r[key] < -1e-6).sum() > 10, f"{key}: never inside the linear zone"


@pytest.mark.parametrize("sigma", ["linear", "tanh"])
@pytest.mark.parametrize("x0", [(0.0, 0.0, 0.0, 0.0), X0_OFFSET], ids=["x0=0", "x0=offset"])
def test_hsmc_reaching_law(sigma: str, x0: tuple[float, ...]) -> None:
    """HSMC: Ṡ = −k1·sat(S/φ) − k2·S, with linear surfaces whatever ``sigma`` says."""
    gains = FJMControllerGains(kind="hsmc", sigma=sigma)  # type: ignore[arg-type]
    r = run_fjm_true_state(gains, x0)
    np.testing.assert_allclose(r["S_ctl"], r["S"], rtol=1e-12, atol=1e-12)
    _assert_reaching(r)


def test_pbhsmc_naive_reference_reaching_law() -> None:
    """The reaching law does not depend on the motor reference being consistent."""
    gains = FJMControllerGains(kind="pbhsmc", sigma="tanh", reference="naive")
    r = run_fjm_true_state(gains, X0_OFFSET)
    _assert_reaching(r)


def test_pbhsmc_reaching_law_discriminates() -> None:
    """Sanity check of the harness: with a wrong gain in the law the check fails."""
    gains = FJMControllerGains(kind="pbhsmc", sigma="tanh")
    r = run_fjm_true_state(gains, X0_OFFSET)
    wrong = dict(r)
    wrong["law"] = r["law"] / gains.alpha  # the paper's proof, which drops α
    with pytest.raises(AssertionError):
        _assert_reaching(wrong)


def test_pbhsmc_sliding_variable_decays() -> None:
    """Consequence of the law: S reaches the boundary layer and stays in it."""
    gains = FJMControllerGains(kind="pbhsmc", sigma="tanh")
    r = run_fjm_true_state(gains, X0_OFFSET)
    inside = np.abs(r["S"]) <= gains.phi
    first = int(np.argmax(inside))
    assert inside.any() and inside[first:].all()
    # inside the layer the continuous law is linear (rate α(k1+k2)/φ ≈ 155/s); what is
    # left is the O(dt) drift of the zero-order hold between samples
    late = r["t"] >= 2.0
    assert np.abs(r["S"][late]).max() < 0.05 * gains.phi


@pytest.mark.parametrize(
    ("error", "true"),
    [("K x1.2", replace(P, K=1.2 * P.K)), ("m x0.8", replace(P, m=0.8 * P.m))],
    ids=["K", "m"],
)
@pytest.mark.parametrize("ratio", [P.I / P.J, 14.0], ids=["beta/alpha=I/J", "beta/alpha=14"])
def test_pbhsmc_model_error_enters_the_reaching_law_as_derived(
    error: str, true: fjm.FJMParams, ratio: float
) -> None:
    """A K or m model error adds ΔK(x3 − x1)(α/J − β/I) − β Δm g L sin x3 / I to Ṡ.

    docs/studies.md derives this from Eq. 43 and uses it: the K error drops out at
    β/α = I/J, the m error does not, so holding |S| ≤ φ with m off needs k1 + k2 of
    at least (β/α)·|Δm| g L max|sin x3| / I.
    """
    gains = FJMControllerGains(kind="pbhsmc", sigma="tanh", alpha=1.0, beta=ratio)
    r = run_fjm_true_state(gains, X0_OFFSET, true)
    a, b = gains.alpha, gains.beta
    dk, dm = true.K - P.K, true.m - P.m
    extra = (
        dk * (r["x3"] - r["x1"]) * (a / P.J - b / P.I) - b * dm * P.g * P.L * np.sin(r["x3"]) / P.I
    )
    tol = ATOL * np.maximum(1.0, r["scale"]) + RTOL * np.abs(r["law"])
    off = np.abs(r["sdot"] - r["law"] - extra)
    assert (off <= tol).all(), f"{error}: Ṡ − law − extra up to {off.max():.3g}"
    if error.startswith("K") and ratio == P.I / P.J:
        # the plant's own Ṡ obeys the nominal reaching law, K error and all
        assert (np.abs(r["sdot"] - r["law"]) <= tol).all()
    else:
        assert np.abs(extra).max() > 0.5  # the term is there, so the check above has teeth


# --------------------------------------------------------------------- USV


UP = usv.USVParams()


def run_usv_true_state(
    gains: usv.USVControllerGains, s0: tuple[float, ...], path: usv.LinePath
) -> dict[str, np.ndarray]:
    """USV closed loop (full state), no disturbance; per-sample true Ṡ1, Ṡ2 and laws."""
    plant = USVPlant(UP, NoDisturbance(3), s0, DT)
    kind = gains.sigma
    (c1, c2, c3), (l1, l2, l3) = gains.c, gains.lam
    a, b = gains.alpha, gains.beta
    psi_d = math.atan2(path.vy, path.vx)
    rows = []
    n = int(round(T_USV / DT))
    for k in range(n + 1):
        t = k * DT
        s = plant.state
        out = usv.usv_control(s, t, gains, UP, path)
        x, y, psi, u, v, r = s
        xd, yd, psid, ud, vd, rd = usv.dynamics(t, np.array(s), (out.tau_u, out.tau_r), UP)
        cs, sn = math.cos(psi), math.sin(psi)
        # Eq. 51 and its time derivatives from the plant's true derivative
        z1, z2 = x * cs + y * sn, -x * sn + y * cs
        z1_dot = xd * cs + yd * sn + psid * z2
        z2_dot = -xd * sn + yd * cs - psid * z1
        # desired path: Eq. 51 applied to (x_d, y_d, ψ_d) = (vx t, vy t, ψ_d)
        z1d_dot = path.vx * math.cos(psi_d) + path.vy * math.sin(psi_d)
        z2d_dot = -path.vx * math.sin(psi_d) + path.vy * math.cos(psi_d)
        z1d, z2d = z1d_dot * t, z2d_dot * t
        z1e, z2e, z3e = z1 - z1d, z2 - z2d, psi - psi_d
        z1e_dot = u + z2 * r - z1d_dot
        z2e_dot = v - z1 * r - z2d_dot
        z3e_dot = r
        # second derivatives (z̈1d = z̈2d = ψ̈_d = 0 on a straight line)
        z1e_ddot = ud + z2_dot * r + z2 * rd
        z2e_ddot = vd - z1_dot * r - z1 * rd
        z3e_ddot = rd
        S1 = a * (z2e_dot + pot(z2e, c1, l1, kind)) + b * (z3e_dot + pot(z3e, c2, l2, kind))
        S2 = z1e_dot + pot(z1e, c3, l3, kind)
        S1_dot = a * (z2e_ddot + pot_slope(z2e, c1, l1, kind) * z2e_dot) + b * (
            z3e_ddot + pot_slope(z3e, c2, l2, kind) * z3e_dot
        )
        S2_dot = z1e_ddot + pot_slope(z1e, c3, l3, kind) * z1e_dot
        law1 = -gains.k2 * S1 - gains.k1 * unit_sat(S1 / gains.phi)
        law2 = -gains.k4 * S2 - gains.k3 * unit_sat(S2 / gains.phi)
        scale1 = abs(a * vd) + abs(a * z1 * rd) + abs(a * z1_dot * r) + abs(b * rd)
        scale2 = abs(ud) + abs(z2_dot * r) + abs(z2 * rd)
        kinks = (abs(c1 * z2e) - l1, abs(c2 * z3e) - l2, abs(c3 * z1e) - l3)
        rows.append(
            (t, S1, out.S1, S2, out.S2, S1_dot, law1, S2_dot, law2, scale1, scale2, *kinks)
        )
        if k < n:
            plant.advance(out.tau_u, out.tau_r, k)
    arr = np.array(rows)
    names = (
        "t", "S1", "S1_ctl", "S2", "S2_ctl", "S1_dot", "law1", "S2_dot", "law2",
        "scale1", "scale2", "kink1", "kink2", "kink3",
    )  # fmt: skip
    return {nm: arr[:, i] for i, nm in enumerate(names)}


def _assert_close(r: dict[str, np.ndarray], got: str, want: str, scale: str, mask) -> None:
    g, w = r[got][mask], r[want][mask]
    tol = ATOL * np.maximum(1.0, r[scale][mask]) + RTOL * np.abs(w)
    bad = np.abs(g - w) > tol
    assert not bad.any(), (
        f"{got} != {want} at {bad.sum()} samples, first t = {r['t'][mask][bad][0]:.3f}: "
        f"{g[bad][0]!r} vs {w[bad][0]!r}"
    )


@pytest.mark.parametrize("sigma", ["tanh", "saturation", "linear"])
@pytest.mark.parametrize(
    "s0",
    [(2.0, 0.0, 0.0, 0.0, 0.0, 0.0), (1.0, -1.5, 0.3, 0.5, -0.2, 0.1)],
    ids=["paper", "offset"],
)
def test_usv_reaching_laws(sigma: str, s0: tuple[float, ...]) -> None:
    """USV: Ṡ1 = −k2 S1 − k1 sat(S1/φ), Ṡ2 = −k4 S2 − k3 sat(S2/φ) (docs/design.md §2)."""
    gains = usv.USVControllerGains(sigma=sigma)  # type: ignore[arg-type]
    r = run_usv_true_state(gains, s0, usv.LinePath())
    np.testing.assert_allclose(r["S1_ctl"], r["S1"], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(r["S2_ctl"], r["S2"], rtol=1e-12, atol=1e-12)
    mask = np.ones_like(r["t"], dtype=bool)
    for key in ("kink1", "kink2", "kink3"):
        mask &= np.abs(r[key]) > 1e-9
    assert mask.mean() > 0.99
    _assert_close(r, "S1_dot", "law1", "scale1", mask)
    _assert_close(r, "S2_dot", "law2", "scale2", mask)


def test_usv_reaching_laws_other_line() -> None:
    """The same on a line of another direction (ψ_d = atan2(0.5, 1))."""
    gains = usv.USVControllerGains(sigma="tanh")
    r = run_usv_true_state(gains, (2.0, 0.0, 0.0, 0.0, 0.0, 0.0), usv.LinePath(1.0, 0.5))
    mask = np.ones_like(r["t"], dtype=bool)
    _assert_close(r, "S1_dot", "law1", "scale1", mask)
    _assert_close(r, "S2_dot", "law2", "scale2", mask)


def test_usv_saturation_run_covers_both_regimes() -> None:
    """The saturation USV run visits both sides of the kink of σ3 (along-track)."""
    gains = usv.USVControllerGains(sigma="saturation")
    r = run_usv_true_state(gains, (2.0, 0.0, 0.0, 0.0, 0.0, 0.0), usv.LinePath())
    assert (r["kink3"] > 1e-6).sum() > 10
    assert (r["kink3"] < -1e-6).sum() > 10
