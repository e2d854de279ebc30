"""A commanded reference for a system of class (1) (issue 26, docs/design.md §1.4, §9):
x1d from the commanded x3d and its derivatives by §9's rule, offline as on the FJM."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from ums_control.config import ConfigError, build_scenario, load_scenario
from ums_control.core.class1_base import Class1Error
from ums_control.core.class1_commanded import COMMANDED_NEEDS_SOLVED_X1D, Class1Feedforward
from ums_control.core.commanded import SetpointCommand, TrajectoryCommand, fjm_desired
from ums_control.core.fjm import FJMParams
from ums_control.core.simulate import simulate
from ums_control.core.trajectory import Trajectory, TrajectoryPoint

COMMANDS = (
    TrajectoryCommand(0.2, (TrajectoryPoint(1.0, 0.3), TrajectoryPoint(1.6, 0.1))),
    TrajectoryCommand(1.9, (TrajectoryPoint(0.8, -0.2),)),
)


def _commanded(name: str, source: str) -> object:
    sf = load_scenario(name)
    raw = copy.deepcopy(sf.raw)
    raw["/**/controller"]["ros__parameters"]["reference_source"] = source
    return build_scenario(raw, f"{name}.yaml").scenario


def test_fjm_written_as_expressions_gets_the_fjms_feedforward() -> None:
    """fjm_class1's x1d, x2d, ẋ2d from (q0 … q4) equal fjm_desired's to 1e-12 (a wrong
    total derivative, e.g. a missing ∂h/∂q2·q3 or q4 term, is off by O(1))."""
    ff = Class1Feedforward(load_scenario("fjm_class1").scenario.model)
    rng = np.random.default_rng(3)
    for d in rng.uniform(-2.0, 2.0, size=(50, 5)):
        got = ff(tuple(float(v) for v in d))
        want = fjm_desired(tuple(float(v) for v in d), FJMParams())
        np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("name", ["fjm_class1", "twomass_pbsmo_pbhsmc"])
def test_the_desired_states_are_consistent_along_a_trajectory(name: str) -> None:
    """Numerical derivatives of x1d and x2d along a C⁴ trajectory are x2d and ẋ2d, and
    f2(x1d, x3d) = ẍ3d (x1d solves §9's rule at every sample)."""
    model = load_scenario(name).scenario.model
    ff = Class1Feedforward(model)
    traj = Trajectory.hold(0.0).replace(
        0.0, (TrajectoryPoint(1.0, 0.4), TrajectoryPoint(2.0, 0.1))
    )
    h = 1e-4
    t = np.arange(0.0, 2.2, h)
    r = np.array([tuple(ff(traj.state(float(s)))) for s in t])
    x1d, x2d, x2d_dot, x3d, _, x4d_dot = r.T
    # away from the knots, where the 4th derivative of x3d has a corner (C4, not C5: a
    # central difference of x2d, which holds the 3rd, is off by O(h * that jump) there)
    away = np.min(np.abs(t[:, None] - np.array([0.0, 1.0, 2.0])), axis=1) > 5 * h
    np.testing.assert_allclose(np.gradient(x1d, h)[away], x2d[away], atol=2e-5)
    np.testing.assert_allclose(np.gradient(x2d, h)[away], x2d_dot[away], atol=1e-3)
    f2 = model.f2(np.stack([x1d, x2d, x3d, r[:, 4]], axis=-1))
    np.testing.assert_allclose(f2, x4d_dot, atol=1e-10)
    assert np.ptp(x2d_dot) > 0.5  # the trajectory moves (the checks are not vacuous)


def test_offline_class1_trajectory_run_equals_the_fjms() -> None:
    """fjm_class1 following two trajectories equals the FJM following them to 1e-9 (as the
    paper's reference does, docs/design.md §9) and records the commanded x3d."""
    c1 = simulate(_commanded("fjm_class1", "trajectory"), duration=3.0, commands=COMMANDS)
    fjm = simulate(_commanded("fjm_pbsmo_pbhsmc", "trajectory"), duration=3.0, commands=COMMANDS)
    for a, b in (("x1", "q_m"), ("x3", "q_l"), ("u", "u"), ("x1d", "q_m_ref"), ("x3d", "q_l_ref")):
        np.testing.assert_allclose(c1[a], fjm[b], rtol=0.0, atol=1e-9, err_msg=a)
    assert c1.meta["reference_source"] == "trajectory"
    assert c1["x3d"][200] == 0.0 and c1["x3d"][1000] != 0.0  # held x̂3(0) = 0, then followed
    assert abs(c1["x3"][-1] + 0.2) < 0.004  # within 2 % of the last point


def test_class1_setpoint_run_settles_on_the_setpoint() -> None:
    """The two-mass benchmark commanded to 0.3 m through the prefilter: mass 2 within 2 %."""
    scn = _commanded("twomass_pbsmo_pbhsmc", "setpoint")
    r = simulate(scn, duration=8.0, commands=[SetpointCommand(0.0, 0.3)])
    assert abs(r["x3"][-1] - 0.3) < 0.006
    assert np.all(np.isfinite(r["u"]))


def test_a_given_x1d_refuses_a_commanded_source_in_one_line() -> None:
    """The ball and beam gives x1d in t: trajectory/setpoint refused at load, one line; the
    feed-forward itself refuses such a model (Class1Error naming x1d)."""
    with pytest.raises(ConfigError) as err:
        _commanded("ballbeam_pbsmo_pbhsmc", "trajectory")
    msg = str(err.value)
    assert "\n" not in msg and "controller.reference_source: 'trajectory'" in msg
    assert COMMANDED_NEEDS_SOLVED_X1D in msg
    with pytest.raises(Class1Error, match="x1d: a commanded reference"):
        Class1Feedforward(load_scenario("ballbeam_pbsmo_pbhsmc").scenario.model)


def test_paper_class1_run_refuses_commands() -> None:
    with pytest.raises(ValueError, match="reference_source is 'paper'"):
        simulate(load_scenario("fjm_class1").scenario, duration=0.01, commands=COMMANDS)


def test_the_feedforward_uses_the_models_own_constants() -> None:
    """The SymPy work is cached by expression, the constants bound per model: a model with
    other values (a run-time change) solves its own f2(x1d, x3d) = ẍ3d."""
    model = load_scenario("fjm_class1").scenario.model
    other = model.with_values([1.3 * v for v in model.values])
    d = (0.4, 0.1, -0.3, 0.2, 0.5)
    a, b = Class1Feedforward(model)(d), Class1Feedforward(other)(d)
    assert a.x1d != b.x1d
    for m, r in ((model, a), (other, b)):
        assert float(m.f2(np.array([r.x1d, r.x2d, r.x3d, r.x4d]))) == pytest.approx(
            -0.3, abs=1e-12
        )
