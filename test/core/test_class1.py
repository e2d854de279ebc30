"""Systems of class (1) from expressions: parser, model, reference, laws, closed loop.

The FJM written as expressions must give core/fjm.py's f1, g, f2 and reference to
1e-12 and its closed loop to 1e-9 over 30 s; the generic laws on the FJM's own
functions must give the FJM's laws bit for bit; the RK4 plant is checked against
scipy's DOP853 on a two-mass plant whose right-hand side is written out here.
"""

from __future__ import annotations

import math
import pickle
import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ums_control.core.class1 import Class1Model
from ums_control.core.class1_base import Class1Error
from ums_control.core.class1_laws import (
    FJMSystem,
    class1_control,
    class1_observer_rhs,
)
from ums_control.core.class1_sim import Class1Disturbance, Class1Plant, simulate_class1
from ums_control.core.controllers import FJMControllerGains, fjm_control
from ums_control.core.disturbances import NominalFJM
from ums_control.core.expressions import (
    STATE_NAMES,
    ExpressionError,
    check_constant_names,
    parse_expression,
)
from ums_control.core.fjm import FJMParams, f1, f2, reference
from ums_control.core.fjm_run import run_fjm
from ums_control.core.observers import ObserverGains, observer_rhs
from ums_control.core.scenario import FJMScenario, RunSettings

P = FJMParams()
FJM_CONSTANTS = ("L", "I", "m", "K", "B_m", "J", "g")
FJM_VALUES = (P.L, P.I, P.m, P.K, P.B_m, P.J, P.g)


def fjm_model(values: tuple[float, ...] = FJM_VALUES) -> Class1Model:
    """The FJM of docs/design.md §1 as expressions (no x1d: solved from f2)."""
    return Class1Model.build(
        name="fjm",
        constants=FJM_CONSTANTS,
        values=values,
        f1="(K/J)*(x3 - x1) - (B_m/J)*x2",
        g="1/J",
        f2="(K/I)*(x1 - x3) - (m*g*L/I)*sin(x3)",
        x3d="0.5*sin(t) + sin(0.5*t)",
    )


def tora(x3d: str = "0", eps: float = 0.2) -> Class1Model:
    """The TORA in cascade form: f1 = 0, g = 1, f2 = −x3 + ε sin x1."""
    return Class1Model.build(
        name="tora",
        constants=["eps"],
        values=[eps],
        f1="0",
        g="1",
        f2="-x3 + eps*sin(x1)",
        x3d=x3d,
    )


RNG = np.random.default_rng(27)
STATES = RNG.uniform(-2.0, 2.0, size=(200, 4))
TIMES = np.concatenate([[0.0], RNG.uniform(0.0, 30.0, size=199)])


def close(a: object, b: object, rtol: float = 1e-12) -> None:
    """|a − b| ≤ rtol·max(|b|, 1): relative, with values near 0 compared absolutely."""
    aa, bb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert np.all(np.abs(aa - bb) <= rtol * np.maximum(np.abs(bb), 1.0)), (aa, bb)


# --------------------------------------------------------------------------- the FJM


def test_fjm_expressions_give_the_fjm_model_on_a_grid() -> None:
    m = fjm_model()
    for x in STATES:
        got = m.drift(*(float(v) for v in x))  # floats: the math path
        close(got[0], f1(x[0], x[1], x[2], P))
        close(got[1], P.input_gain)
        close(got[2], f2(x[0], x[2], P))
    # arrays: the numpy path, and the (..., 4) API
    close(m.f1(STATES), f1(STATES[:, 0], STATES[:, 1], STATES[:, 2], P))
    close(m.g(STATES), np.full(len(STATES), P.input_gain))
    close(m.f2(STATES), f2(STATES[:, 0], STATES[:, 2], P))
    assert m.f1(STATES).shape == m.g(STATES).shape == (len(STATES),)


def test_fjm_reference_is_solved_from_f2_and_equals_the_feedforward() -> None:
    m = fjm_model()
    assert m.x1d_source == "solved"
    for t in TIMES:
        got, want = m.reference(float(t)), reference(float(t), P)
        for name in want._fields:
            close(getattr(got, name), getattr(want, name))
    got_b, want_b = m.reference(TIMES), reference(TIMES, P)
    for name in want_b._fields:
        close(getattr(got_b, name), getattr(want_b, name))


def test_fjm_linearisation_is_the_gain_analysis_polynomial() -> None:
    """κ = K/I, w = K/I + (m g L/I) cos x3d (the FJM's sliding dynamics)."""
    m = fjm_model()
    kappa, w = m.linearisation(TIMES)
    x3d = reference(TIMES, P).x3d
    assert np.shape(kappa) == TIMES.shape  # constant, broadcast to the times
    close(kappa, np.full(TIMES.shape, P.K / P.I))
    close(w, P.K / P.I + P.m * P.g * P.L / P.I * np.cos(x3d))


def test_values_are_arguments_not_baked_in() -> None:
    m = fjm_model()
    p2 = FJMParams(K=12.5, J=0.4)
    m2 = m.with_values((p2.L, p2.I, p2.m, p2.K, p2.B_m, p2.J, p2.g))
    close(m2.drift(0.1, 0.2, 0.3, 0.4)[0], f1(0.1, 0.2, 0.3, p2))
    close(m2.reference(1.7).x1d, reference(1.7, p2).x1d)
    close(m.drift(0.1, 0.2, 0.3, 0.4)[0], f1(0.1, 0.2, 0.3, P))


GAINS = [
    (ObserverGains(kind="smo"), FJMControllerGains(kind="hsmc")),
    (ObserverGains(kind="pbsmo"), FJMControllerGains(kind="pbhsmc", sigma="tanh")),
    (ObserverGains(kind="pbsmo"), FJMControllerGains(kind="pbhsmc", sigma="saturation")),
    (
        ObserverGains(kind="pbsmo", eta=(2.0, 1.0, 2.0, 1.0)),
        FJMControllerGains(kind="pbhsmc", sigma="linear", k1=2.0, effort_limit=30.0),
    ),
]
IDS = ["smo-hsmc", "pbsmo-pbhsmc-tanh", "pbsmo-pbhsmc-sat", "pbsmo-pbhsmc-linear-limit"]


@pytest.mark.parametrize(("obs", "ctl"), GAINS, ids=IDS)
def test_generic_laws_on_the_fjm_functions_are_the_fjm_laws_bit_for_bit(
    obs: ObserverGains, ctl: FJMControllerGains
) -> None:
    system = FJMSystem(P)
    for x, t in zip(STATES, TIMES):
        xh = (float(x[0]), float(x[1]), float(x[2]), float(x[3]))
        y1, y3, u, tf = float(x[0]) + 0.01, float(x[2]) - 0.02, float(x[1]) * 3.0, float(t)
        want = observer_rhs(xh, y1, y3, u, tf, obs, P)
        assert class1_observer_rhs(xh, y1, y3, u, tf, obs, system) == want
        assert class1_control(xh, tf, ctl, system) == fjm_control(xh, tf, ctl, P)


class AccelerationNominal:
    """The FJM's nominal torques as the accelerations (d_m/J, d_l/I) FJMPlant applies."""

    channels = 2

    def __init__(self) -> None:
        self.torques = NominalFJM()

    def value(self, t: float, k: int) -> tuple[float, ...]:
        d_m, d_l = self.torques.value(t, k)
        return (d_m * (1.0 / P.J), d_l * (1.0 / P.I))  # type: ignore[operator]


def fjm_run(obs: ObserverGains, ctl: FJMControllerGains, duration: float) -> dict[str, np.ndarray]:
    sc = FJMScenario(
        observer=obs,
        controller=ctl,
        initial_state=(0.1, 0.0, -0.05, 0.0),
        initial_estimate=(0.0, 0.2, 0.0, -0.1),
    )
    res = run_fjm(sc, RunSettings(duration=duration, disturbance="nominal"))
    return {
        "x1": res["q_m"],
        "x2": res["dq_m"],
        "x3": res["q_l"],
        "x4": res["dq_l"],
        "x2_hat": res["dq_m_hat"],
        "x4_hat": res["dq_l_hat"],
        "u": res["u"],
        "S": res["S"],
        "x1d": res["q_m_ref"],
    }


@pytest.mark.parametrize(("obs", "ctl"), GAINS[:2], ids=IDS[:2])
def test_generic_closed_loop_on_the_fjm_functions_is_run_fjm_bit_for_bit(
    obs: ObserverGains, ctl: FJMControllerGains
) -> None:
    want = fjm_run(obs, ctl, 3.0)
    got = simulate_class1(
        FJMSystem(P),
        FJMSystem(P),
        obs,
        ctl,
        duration=3.0,
        initial_state=(0.1, 0.0, -0.05, 0.0),
        initial_estimate=(0.0, 0.2, 0.0, -0.1),
        disturbance=AccelerationNominal(),
    )
    for name, arr in want.items():
        assert np.array_equal(got[name], arr), name


@pytest.mark.slow
@pytest.mark.parametrize(("obs", "ctl"), GAINS, ids=IDS)
def test_fjm_as_expressions_closes_the_loop_as_the_fjm_over_30_s(
    obs: ObserverGains, ctl: FJMControllerGains
) -> None:
    """The same numbers to ≤ 1e-9 over 30 s, disturbed (design: issue 27)."""
    want = fjm_run(obs, ctl, 30.0)
    m = fjm_model()
    got = simulate_class1(
        m,
        m,
        obs,
        ctl,
        duration=30.0,
        initial_state=(0.1, 0.0, -0.05, 0.0),
        initial_estimate=(0.0, 0.2, 0.0, -0.1),
        disturbance=Class1Disturbance("0.1*sin(2*t)/J", "0.2*sin(3*t)/I", m),
    )
    assert np.max(np.abs(want["x3"])) > 0.5  # the loop tracks something
    for name, arr in want.items():
        err = np.max(np.abs(got[name] - arr) / np.maximum(np.abs(arr), 1.0))
        assert err <= 1e-9, (name, err)


# --------------------------------------------------------------------------- the parser

REFUSED = [
    ("__import__('os')", "function '__import__' is not allowed"),
    ("x1.real", "attribute access is not allowed"),
    ("(lambda: 1)()", "call of lambda is not allowed"),
    ("lambda: x1", "lambda is not allowed"),
    ("x1[0]", "subscript is not allowed"),
    ("os", "unknown name 'os'"),
    ("x1 + t", "'t' is not allowed in f1"),
    ("foo(x1)", "function 'foo' is not allowed"),
    ("eval('1')", "function 'eval' is not allowed"),
    ("x1 if x2 else x3", "conditional expression is not allowed"),
    ("x1 < x2", "comparison is not allowed"),
    ("x1 // 2", "operator '//' is not allowed"),
    ("+x1", "operator unary '+' is not allowed"),
    ("'x1'", "literal 'x1' is not a number"),
    ("sin(x=x1)", "sin() takes positional arguments only"),
    ("atan2(x1)", "atan2() takes 2 argument(s), got 1"),
    ("9**9**9**9", "number too large"),
    ("1/0", "division by zero"),
    ("x1 +", "syntax error"),
    ("", "empty expression"),
]


@pytest.mark.parametrize(("text", "reason"), REFUSED, ids=[r for _, r in REFUSED])
def test_parser_refuses_with_one_line_naming_key_and_text(text: str, reason: str) -> None:
    with pytest.raises(ExpressionError) as info:
        parse_expression("f1", text, STATE_NAMES, ("K",))
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith("f1: ") and reason in msg, msg
    assert repr(" ".join(text.split())) in msg, msg
    assert isinstance(info.value, ValueError)


def test_parser_accepts_the_grammar() -> None:
    text = (
        "-K*x1**2/(x2 - 3.5) + sin(x3) + cos(x4) + tan(x1) + asin(x1) + acos(x1) + atan(x1)"
        " + atan2(x1, x2) + sinh(x1) + cosh(x1) + tanh(x1) + exp(x1) + log(x1) + sqrt(x1)"
        " + abs(x1) + sign(x1) + min(x1, x2) + max(x1, x2, x3) + 1e-3"
    )
    expr = parse_expression("f1", text, STATE_NAMES, ("K",))
    assert {s.name for s in expr.free_symbols} == {"K", "x1", "x2", "x3", "x4"}


def test_model_refusal_names_the_key() -> None:
    with pytest.raises(ExpressionError, match=r"^x3d: 'x1' is not allowed in x3d"):
        Class1Model.build(
            name="bad", constants=[], values=[], f1="0", g="1", f2="x1 - x3", x3d="x1"
        )
    with pytest.raises(ExpressionError, match=r"^f1: 't' is not allowed in f1"):
        Class1Model.build(
            name="bad", constants=[], values=[], f1="t", g="1", f2="x1 - x3", x3d="0"
        )


@pytest.mark.parametrize("name", ["t", "x1", "sin", "_k", "1k", "for", "numpy"])
def test_constant_names_are_checked(name: str) -> None:
    with pytest.raises(ExpressionError, match=r"^constants: "):
        check_constant_names(["k", name])
    with pytest.raises(ExpressionError, match="declared twice"):
        check_constant_names(["k", "k"])


def test_values_must_match_constants() -> None:
    with pytest.raises(Class1Error, match=r"^values: 1 values for 2 constants"):
        Class1Model.build(
            name="bad", constants=["a", "b"], values=[1.0], f1="0", g="1", f2="x1", x3d="0"
        )
    with pytest.raises(Class1Error, match=r"^values: a = nan is not a finite number"):
        Class1Model.build(
            name="bad", constants=["a"], values=[math.nan], f1="0", g="1", f2="x1", x3d="0"
        )


def test_float_domain_errors_become_nan_and_inf_as_in_a_batch() -> None:
    m = Class1Model.build(
        name="dom", constants=[], values=[], f1="sqrt(x1)", g="1/x2", f2="x1 - x3", x3d="0"
    )
    a, g, _ = m.drift(-1.0, 0.0, 0.0, 0.0)
    assert math.isnan(a) and math.isinf(g)


# --------------------------------------------------------------------------- the x1d rule


def test_x1d_refused_when_f2_depends_on_x2() -> None:
    with pytest.raises(Class1Error, match=r"^x1d: f2 depends on x2,") as info:
        Class1Model.build(name="bad", constants=[], values=[], f1="0", g="1", f2="x2*x3", x3d="0")
    assert "\n" not in str(info.value)


BALLBEAM = dict(
    name="ballbeam",
    constants=["B", "G"],
    values=[0.7143, 9.81],
    f1="0",
    g="1",
    f2="B*(x3*x2**2 - G*sin(x1))",
    x3d="0.2*sin(0.5*t)",
)


def test_ball_and_beam_requires_x1d_and_runs_with_it() -> None:
    with pytest.raises(Class1Error, match=r"^x1d: f2 depends on x2"):
        Class1Model.build(**BALLBEAM)  # type: ignore[arg-type]
    m = Class1Model.build(**BALLBEAM, x1d="asin(0.05*sin(0.5*t)/(B*G))")  # type: ignore[arg-type]
    assert m.x1d_source == "given"
    m.check_reference(30.0, 1e-3)
    t = np.linspace(0.0, 30.0, 301)
    r = m.reference(t)
    close(r.x1d, np.arcsin(0.05 * np.sin(0.5 * t) / (0.7143 * 9.81)))
    kappa, _ = m.linearisation(t)
    close(kappa, -0.7143 * 9.81 * np.cos(r.x1d))  # κ = −B·G·cos x1 < 0: β < 0
    assert np.all(np.asarray(kappa) < 0.0)


def test_tora_x1d_is_the_asin_branch_nearest_zero() -> None:
    m = tora()
    assert m.x1d_source == "solved"
    assert m.reference(0.0).x1d == 0.0 and m.reference(7.0).x1d == 0.0  # not π
    assert m.reference(TIMES).x1d.shape == TIMES.shape  # constant, broadcast to the times
    m2 = tora("0.05*sin(2*t)")
    t = np.linspace(0.0, 10.0, 1001)
    r = m2.reference(t)
    close(r.x1d, np.arcsin(-0.75 * np.sin(2.0 * t)))  # (ẍ3d + x3d)/ε = −0.75 sin 2t
    close(r.x2d, -1.5 * np.cos(2.0 * t) / np.sqrt(1.0 - (0.75 * np.sin(2.0 * t)) ** 2))
    m3 = tora("0.1")  # sin x1 = 0.5: π/6 and 5π/6, nearest 0 is π/6
    assert len({str(m3.symbolic["x1d"]), "pi"}) == 2
    close(m3.reference(3.0).x1d, math.pi / 6.0)


def test_reference_leaving_its_domain_is_refused_with_the_time() -> None:
    m = tora("0.1*sin(2*t)")  # asin(−1.5 sin 2t): beyond ±1 from sin 2t = 2/3
    with pytest.raises(Class1Error, match=r"^x1d: leaves its domain at t = 0\.365 s"):
        m.check_reference(30.0, 1e-3)
    pole = Class1Model.build(
        name="pole", constants=[], values=[], f1="0", g="1", f2="x1 - x3", x3d="1/(t - 1)"
    )
    with pytest.raises(Class1Error, match=r"^x3d: leaves its domain at t = 1 s"):
        pole.check_reference(30.0, 1e-3)


def test_g_zero_along_the_reference_is_refused() -> None:
    m = Class1Model.build(
        name="g0", constants=[], values=[], f1="0", g="x3", f2="x1 - x3", x3d="cos(t)"
    )
    with pytest.raises(
        Class1Error, match=r"^g: is zero or undefined along the reference at t = 1\.571 s"
    ):
        m.check_reference(30.0, 1e-3)
    tora("0.05*sin(2*t)").check_reference(30.0, 1e-3)  # g = 1: accepted


def test_unsolvable_f2_is_refused() -> None:
    with pytest.raises(Class1Error, match=r"^x1d: SymPy cannot solve"):
        Class1Model.build(
            name="bad",
            constants=[],
            values=[],
            f1="0",
            g="1",
            f2="x1 + exp(x1) * sin(x1) - x3",
            x3d="0",
        )
    with pytest.raises(Class1Error, match=r"^x1d: f2 does not depend on x1"):
        Class1Model.build(name="bad", constants=[], values=[], f1="0", g="1", f2="-x3", x3d="0")


# --------------------------------------------------------------------------- the plant


def test_two_mass_rk4_plant_agrees_with_dop853() -> None:
    """Our RK4 with held input against scipy on the right-hand side written out here."""
    nominal = Class1Model.build(
        name="two_mass",
        constants=["k", "m1", "m2"],
        values=[1.0, 1.0, 1.0],
        f1="k*(x3 - x1)/m1",
        g="1/m1",
        f2="k*(x1 - x3)/m2",
        x3d="0.5*sin(t)",
    )
    k, m1, m2 = 1.25, 1.0, 0.8
    true = nominal.with_values([k, m1, m2])
    dist = Class1Disturbance("0.1*sin(2*t)/m1", "0.05*cos(3*t)", true)
    dt, n = 0.01, 1000
    plant = Class1Plant(true, dist, [0.1, 0.0, -0.2, 0.3], dt)
    x = np.array([0.1, 0.0, -0.2, 0.3])
    for i in range(n):
        u = math.sin(0.7 * i * dt)

        def rhs(t: float, s: np.ndarray, u: float = u) -> list[float]:
            return [
                s[1],
                k * (s[2] - s[0]) / m1 + u / m1 + 0.1 * math.sin(2 * t) / m1,
                s[3],
                k * (s[0] - s[2]) / m2 + 0.05 * math.cos(3 * t),
            ]

        sol = solve_ivp(rhs, (i * dt, (i + 1) * dt), x, method="DOP853", rtol=1e-12, atol=1e-12)
        x = sol.y[:, -1]
        plant.advance(u, i)
    assert np.max(np.abs(np.asarray(plant.state) - x)) < 1e-8
    assert np.max(np.abs(x)) > 0.3  # it moved


def test_batched_drift_equals_single_runs() -> None:
    m = fjm_model()
    cols = [STATES[:, i] for i in range(4)]
    batch = m.drift(*cols)
    for j in range(0, len(STATES), 17):
        single = m.drift(*(float(c[j]) for c in cols))
        for b, s in zip(batch, single):
            close(np.broadcast_to(b, (len(STATES),))[j], s, rtol=1e-15)


@pytest.mark.parametrize(("obs", "ctl"), GAINS, ids=IDS)
def test_laws_on_a_batch_equal_the_single_runs(
    obs: ObserverGains, ctl: FJMControllerGains
) -> None:
    """Components of shape (B,) (the numpy path) give each run's float result (math)."""
    m = fjm_model()
    xh = (STATES[:, 0], STATES[:, 1], STATES[:, 2], STATES[:, 3])
    y1, y3, u = STATES[:, 0] + 0.01, STATES[:, 2] - 0.02, STATES[:, 1] * 3.0
    batch_obs = class1_observer_rhs(xh, y1, y3, u, 1.3, obs, m)
    batch_ctl = class1_control(xh, 1.3, ctl, m)
    for j in range(0, len(STATES), 13):
        xj = (float(xh[0][j]), float(xh[1][j]), float(xh[2][j]), float(xh[3][j]))
        single = class1_observer_rhs(xj, float(y1[j]), float(y3[j]), float(u[j]), 1.3, obs, m)
        for b, s in zip(batch_obs, single):
            close(np.asarray(b)[j], s, rtol=1e-13)
        out = class1_control(xj, 1.3, ctl, m)
        close(np.asarray(batch_ctl.u)[j], out.u, rtol=1e-13)
        close(np.asarray(batch_ctl.S)[j], out.S, rtol=1e-13)


# --------------------------------------------------------------------------- corner cases


def test_corners_of_abs_sign_min_max_are_differentiated_almost_everywhere() -> None:
    """SymPy's DiracDelta at a corner is dropped: numpy could not evaluate it."""
    m = Class1Model.build(
        name="abs", constants=[], values=[], f1="0", g="1", f2="x1 - x3", x3d="0.3*abs(sin(t))"
    )
    t = np.array([0.5, 2.0, 4.0, 5.5])
    r = m.reference(t)
    close(r.x4d_dot, -0.3 * np.abs(np.sin(t)))
    close(r.x1d, 0.0)  # x1d = x3d + ẍ3d, 0 between the corners
    m.check_reference(10.0, 1e-3)


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("sqrt(-1)", "I is not a real number"),
        ("asin(2)", "asin(2) is not a real number"),
        ("log(0)", "undefined"),
    ],
)
def test_constants_that_are_not_real_are_refused(text: str, reason: str) -> None:
    with pytest.raises(ExpressionError, match=re.escape(reason)):
        parse_expression("x1d", text, ("t",), ())


def test_equally_near_solutions_keep_the_positive_one() -> None:
    m = Class1Model.build(
        name="sq", constants=[], values=[], f1="0", g="1", f2="x1**2 - x3", x3d="1 + 0.5*sin(t)"
    )
    assert m.reference(2.0).x1d == 1.0  # ±1: SymPy lists −1 first


def test_undefined_solution_is_refused() -> None:
    with pytest.raises(Class1Error, match=r"^x1d: f2\(x1, x3d\) = ẍ3d gives an undefined x1d"):
        Class1Model.build(
            name="e", constants=[], values=[], f1="0", g="1", f2="exp(x1) - x3", x3d="sin(t)"
        )


def test_fractional_powers_give_nan_not_complex_on_floats() -> None:
    m = Class1Model.build(
        name="p", constants=[], values=[], f1="x1**(1/3)", g="1", f2="x1 - x3", x3d="0"
    )
    a, g, _ = m.drift(-8.0, 0.0, 0.0, 0.0)
    assert type(a) is float and math.isnan(a)
    close(m.drift(8.0, 0.0, 0.0, 0.0)[0], 2.0)
    assert type(g) is float  # a constant expression is a float, not SymPy's int
    assert type(tora().reference(1.0).x1d) is float


def test_a_model_pickles_as_its_description() -> None:
    """Studies send models to other processes; the compiled functions do not travel."""
    m = fjm_model().with_values((1.0, 2.5, 2.0, 12.0, 0.5, 0.4, 9.81))
    m.drift(0.1, 0.2, 0.3, 0.4)  # compiled and cached on this instance
    back = pickle.loads(pickle.dumps(m))
    assert back == m
    assert back.drift(0.1, 0.2, 0.3, 0.4) == m.drift(0.1, 0.2, 0.3, 0.4)
    assert back.reference(2.0) == m.reference(2.0)


def test_long_and_deep_expressions_are_refused_in_one_line() -> None:
    for text, reason in [
        ("x1 + " * 500 + "x1", "longer than 2000 characters"),
        ("(" * 300 + "x1" + ")" * 300, "syntax error"),
        ("x1**1001", "exponent too large"),
    ]:
        with pytest.raises(ExpressionError, match=reason) as info:
            parse_expression("f2", text, STATE_NAMES, ())
        assert "\n" not in str(info.value) and len(str(info.value)) < 200
