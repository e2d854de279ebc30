"""``model: class1`` in batches: run j of a batch is the single run of the same values.

* a batch of runs whose true constants, seeds and gains differ equals each run's own
  ``simulate`` to 1e-12 (relative to the signal's size; not bit for bit: numpy's tanh
  on arrays and math's on floats differ in the last bit, as for the FJM's batch, and the
  batch groups the constant factors first, ``core/batch_expressions.py``);
* ``config/fjm_class1.yaml`` in a batch equals the ``model: fjm`` batch of the same
  drawn plants to 1e-9 (the FJM written as expressions);
* the batch's streamed metrics equal docs/design.md §4's metrics of its stored series;
* the hoisted expressions equal the plain ones on arrays, with constants per run.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ums_control.config import load_scenario
from ums_control.core.batch_expressions import compile_hoisted
from ums_control.core.class1_sim import CLASS1_SIGNALS, Class1Scenario
from ums_control.core.expressions import (
    STATE_NAMES,
    compile_functions,
    parse_expression,
    symbol,
)
from ums_control.core.montecarlo import RunSpec, run_batch
from ums_control.core.simulate import simulate, simulate_batch
from ums_control.systems import metrics_for

T = 2.0
TOL = 1e-12
K = 3  # index of the stiffness K in fjm_class1.yaml's constants


@pytest.fixture(scope="module")
def c1() -> Class1Scenario:
    scn = load_scenario("fjm_class1").scenario
    assert isinstance(scn, Class1Scenario) and scn.model.constants[K] == "K"
    return scn


def _with(values: tuple[float, ...], i: int, v: float) -> tuple[float, ...]:
    out = list(values)
    out[i] = v
    return tuple(out)


def _close(got: np.ndarray, want: np.ndarray, tol: float, what: str) -> None:
    diff = float(np.max(np.abs(got - want)))
    bound = tol * max(1.0, float(np.max(np.abs(want))))
    assert diff <= bound, f"{what}: batch - single = {diff:.3g}"


@pytest.mark.parametrize("disturbance", ["nominal", "uniform"])
def test_a_batch_equals_the_single_runs_of_its_values(
    c1: Class1Scenario, disturbance: str
) -> None:
    stiff = (6.0, 10.0, 14.5)
    gains = (c1.controller, dataclasses.replace(c1.controller, k1=2.0), c1.controller)
    specs = [
        RunSpec(
            seed=3 + j,
            plant=_with(c1.true_values, K, k),
            controller=g,
            disturbance_scale=0.5 + j,
        )
        for j, (k, g) in enumerate(zip(stiff, gains))
    ]
    out = run_batch(c1, specs, duration=T, disturbance=disturbance, record=True)
    assert len(out.runs) == 3
    for j, spec in enumerate(specs):
        scn = dataclasses.replace(c1, true_values=spec.plant, controller=spec.controller)
        want = simulate(
            scn,
            duration=T,
            disturbance=disturbance,
            seed=spec.seed,
            disturbance_scale=spec.disturbance_scale,
        )
        got = out.runs[j]
        assert got.model == "class1" and set(got.signals) == set(CLASS1_SIGNALS)
        np.testing.assert_array_equal(got.signals["t"], want.signals["t"])
        for name in CLASS1_SIGNALS[1:]:
            _close(got.signals[name], want.signals[name], TOL, f"run {j}, {name}")
    # the runs differ: the batch carries three plants
    x3 = [r.signals["x3"] for r in out.runs]
    assert np.max(np.abs(x3[0] - x3[2])) > 1e-3


def test_a_run_does_not_depend_on_its_batch(c1: Class1Scenario) -> None:
    specs = [RunSpec(seed=s, plant=_with(c1.true_values, K, 8.0 + s)) for s in range(4)]
    whole = run_batch(c1, specs, duration=1.0, disturbance="uniform")
    part = run_batch(c1, specs[2:], duration=1.0, disturbance="uniform")
    for key, v in part.metrics.items():
        np.testing.assert_array_equal(v, whole.metrics[key][2:], err_msg=key)


def test_simulate_batch_takes_a_class1_scenario(c1: Class1Scenario) -> None:
    gains = [c1.observer, dataclasses.replace(c1.observer, eta=(1.0, 0.5, 1.0, 0.5))]
    res = simulate_batch(c1, seeds=[0, 1], observers=gains, duration=0.5, disturbance="uniform")
    assert res.model == "class1" and res.signals["x3_hat"].shape == (501, 2)
    want = simulate(dataclasses.replace(c1, observer=gains[1]), duration=0.5,
                    disturbance="uniform", seed=1)  # fmt: skip
    _close(res.signals["x3_hat"][:, 1], want.signals["x3_hat"], TOL, "x3_hat")


def test_fjm_class1_batch_equals_the_model_fjm_batch(c1: Class1Scenario) -> None:
    """The same drawn stiffnesses, nominal disturbance, 6 s (the window metrics are set)."""
    fjm = load_scenario("fjm_pbsmo_pbhsmc").scenario
    stiff = (8.0, 10.0, 12.0)
    a = run_batch(
        c1, [RunSpec(plant=_with(c1.true_values, K, k)) for k in stiff],
        duration=6.0, disturbance="nominal",
    )  # fmt: skip
    b = run_batch(
        fjm, [RunSpec(plant=dataclasses.replace(fjm.params, K=k)) for k in stiff],
        duration=6.0, disturbance="nominal",
    )  # fmt: skip
    assert set(a.metrics) == set(b.metrics)
    assert np.all(np.isfinite(a.metrics["e3_rms"]))
    assert np.ptp(a.metrics["iae"]) > 1e-4  # the three plants differ
    for key, want in b.metrics.items():
        got = a.metrics[key]
        np.testing.assert_array_equal(np.isnan(got), np.isnan(want), err_msg=key)
        ok = ~np.isnan(want)
        err = np.abs(got[ok] - want[ok]) / np.maximum(np.abs(want[ok]), 1.0)
        assert np.all(err <= 1e-9), (key, err)


def _stored(sim) -> dict[str, float]:
    m = metrics_for(sim.model, sim.signals, sim.meta)
    for name, v in zip(("q_m", "dq_m", "q_l", "dq_l"), m.pop("observer_rms")):
        m[f"observer_rms_{name}"] = v
    return {k: (np.nan if v is None else float(v)) for k, v in m.items()}


def test_streamed_metrics_equal_the_stored_series(c1: Class1Scenario) -> None:
    specs = [RunSpec(seed=s, plant=_with(c1.true_values, K, 7.0 + 3 * s)) for s in range(2)]
    out = run_batch(c1, specs, duration=7.0, disturbance="nominal", record=True)
    for j, sim in enumerate(out.runs):
        stored = _stored(sim)
        assert set(stored) == set(out.metrics)
        for key, ref in stored.items():
            got = float(out.metrics[key][j])
            if np.isnan(ref):
                assert np.isnan(got), (key, got)
            else:
                assert abs(got - ref) <= TOL * max(1.0, abs(ref)), (key, got, ref)


@pytest.mark.parametrize(
    "text",
    [
        "(K/J)*(x3 - x1) - (B_m/J)*x2",
        "(K/I)*(x1 - x3) - (m*g*L/I)*sin(x3)",
        "1/J + 0*x1",
        "exp(-K*x1**2)/(1 + J*x2**2) + sqrt(K)*tanh(x3/J) - atan2(x4, K)",
        "max(K*x1, J) - abs(x2 - K) + sign(x3)*K**2 + 2.5",
    ],
)
def test_hoisted_expressions_equal_the_plain_ones(text: str) -> None:
    names = ("K", "J", "I", "m", "g", "L", "B_m")
    expr = parse_expression("f", text, STATE_NAMES, names)
    xs = [symbol(n) for n in STATE_NAMES]
    cs = [symbol(n) for n in names]
    plain = compile_functions("f", [*xs, *cs], [expr])
    hoisted = compile_hoisted(xs, cs, [expr])
    rng = np.random.default_rng(1)
    x = rng.uniform(-2.0, 2.0, size=(4, 50))
    k_per_run = rng.uniform(5.0, 15.0, size=50)
    for values in (
        (10.0, 0.5, 2.0, 2.0, 9.81, 1.0, 0.5),
        (k_per_run, 0.5, 2.0, 2.0, 9.81, 1.0, 0.5),
    ):
        want = np.broadcast_to(plain(*x, *values)[0], (50,))
        got = np.broadcast_to(hoisted.bind(values)(*x)[0], (50,))
        np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-14)


def _regulation(tmp_path, x30: float = 0.5):
    """Two unit masses and a spring (Wie & Bernstein), mass 2 regulated to x3d ≡ 0 from a
    displacement of both masses (it settles in 7.6 s with these gains)."""
    import yaml
    from _repo import REPO

    doc = yaml.safe_load((REPO / "config" / "fjm_class1.yaml").read_text(encoding="utf-8"))
    system = doc["/**"]["ros__parameters"]["system"]
    system.update(
        name="two_mass", constants=["k"], values=[1.0], f1="k*(x3 - x1)", g="1",
        f2="k*(x1 - x3)", x3d="0", state_units=["m", "m/s", "m", "m/s"],
    )  # fmt: skip
    plant = doc["/**/plant"]["ros__parameters"]
    plant.update(true_values=[1.0], d1="0", d2="0", initial_state=[x30, 0.0, x30, 0.0])
    doc["/**/observer"]["ros__parameters"]["initial_estimate"] = [x30, 0.0, x30, 0.0]
    doc["/**/controller"]["ros__parameters"].update(c=[3.0, 1.0], alpha=1.0, beta=2.0)
    path = tmp_path / "two_mass.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return load_scenario(path).scenario


def test_regulation_metrics_use_the_initial_displacement(tmp_path) -> None:
    """x3d ≡ 0: band 2 % of |x3(0)|, overshoot past 0 relative to |x3(0)|, streamed as stored."""
    scn = _regulation(tmp_path)
    specs = [RunSpec(plant=(k,)) for k in (1.0, 1.2)]
    out = run_batch(scn, specs, duration=15.0, disturbance="none", record=True)
    for j, sim in enumerate(out.runs):
        stored = _stored(sim)
        for key, ref in stored.items():
            got = float(out.metrics[key][j])
            if np.isnan(ref):
                assert np.isnan(got), (key, got)
            else:
                assert abs(got - ref) <= TOL * max(1.0, abs(ref)), (key, got, ref)
        x3, t = sim.signals["x3"], sim.signals["t"]
        band = 0.02 * 0.5
        outside = np.flatnonzero(np.abs(x3) > band)
        want_ts = t[outside[-1] + 1] if outside.size else 0.0
        assert stored["settling_time"] == pytest.approx(want_ts, abs=1e-12)
        assert stored["overshoot_pct"] == pytest.approx(100 * max(0.0, -x3.min()) / 0.5)
        assert 0.0 < stored["overshoot_pct"] < 100.0  # it crosses 0, by a few %
    assert np.all(np.isfinite(out.metrics["settling_time"]))  # it regulates
