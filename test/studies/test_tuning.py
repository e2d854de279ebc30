"""Robust gain tuning (core.tuning, studies.tune) and the shipped tuned files' claims.

The tuned files must meet the issue's targets in every condition, as their headers say:
the headers' worst-case figures are recomputed here from the files.
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from _repo import REPO

from ums_control.config import load_scenario
from ums_control.core import tuning as tn
from ums_control.core import tuning_checks as tc
from ums_control.core import tuning_targets as tt
from ums_control.core.gain_analysis import check_gains
from ums_control.core.montecarlo import RunSpec, run_batch
from ums_control.core.scenario import FJMScenario, USVScenario

CONFIG = REPO / "config"


@pytest.fixture(scope="module")
def paper() -> FJMScenario:
    sc = load_scenario("fjm_pbsmo_pbhsmc").scenario
    assert isinstance(sc, FJMScenario)
    return sc


CLIP_LIMITS = (0.0, 25.0, 100.0)
"""effort_limit of the clipping runs (0: no limit)."""


@pytest.fixture(scope="module")
def tuned_30s() -> dict[str, tuple[list[tn.Condition], Any]]:
    """fjm_tuned over 30 s, one batch per disturbance kind, shared by three tests.

    Each 30 s batch costs the same whatever its size (the time goes into the per-step
    loop, the members are vectorised), so the undisturbed batch also carries the runs
    the other tests need: ``RunSpec()`` (the first command's peak) and the clipping
    runs (:data:`CLIP_LIMITS`), after the conditions' runs. Before, three tests ran four
    such batches (~65 s); the members are computed element by element, so a run's
    metrics do not depend on its batch-mates.
    """
    sc = load_scenario("fjm_tuned").scenario
    assert isinstance(sc, FJMScenario)
    out: dict[str, tuple[list[tn.Condition], Any]] = {}
    for kind in ("none", "nominal"):  # one batch per disturbance kind
        conds = [c for c in tn.fjm_conditions() if c.disturbance == kind]
        runs = [r for c in conds for r in tn.condition_runs(sc, c)]
        if kind == "none":
            runs.append(RunSpec())
            runs += [
                RunSpec(controller=dataclasses.replace(sc.controller, effort_limit=lim))
                for lim in CLIP_LIMITS
            ]
        out[kind] = (conds, run_batch(sc, runs, duration=30.0, disturbance=kind))
    return out


def _extra(tuned_30s: dict[str, tuple[list[tn.Condition], Any]], key: str) -> np.ndarray:
    """The metric ``key`` of the undisturbed batch's extra runs: RunSpec(), then clipping."""
    conds, out = tuned_30s["none"]
    return np.asarray(out.metrics[key])[-1 - len(CLIP_LIMITS) :]


def test_encode_decode_round_trip_and_rounding(paper: FJMScenario) -> None:
    x = tn.encode(paper, tn.FJM_SPACE)
    ctl, obs = tn.decode(paper, tn.FJM_SPACE, x)
    assert ctl == paper.controller and obs == paper.observer  # 4-digit gains survive
    ctl, obs = tn.decode(paper, tn.FJM_SPACE, x + 0.123456)
    assert ctl.alpha == tn.round_gain(7.2 * math.exp(0.123456)) and len(f"{ctl.alpha}") <= 6
    assert obs.mu[3] == tn.round_gain(0.28 * math.exp(0.123456))
    assert ctl.k2 == paper.controller.k2 and obs.gamma == paper.observer.gamma  # not searched
    lo, hi = tn.bounds(tn.FJM_SPACE)
    ctl, _ = tn.decode(paper, tn.FJM_SPACE, np.array(hi) + 5.0)  # clipped to the bounds
    assert ctl.phi == 2.0 and ctl.c == (50.0, 50.0)
    keys = tn.gains_dict(tn.FJM_SPACE, ctl, obs)
    assert "controller.lambda[0]" in keys and "observer.w_bar[1]" in keys


def test_fjm_constraints_are_the_spec_5_checks(paper: FJMScenario) -> None:
    c = tc.fjm_constraints(paper, paper.controller, paper.observer)
    # the paper's gains: Lemma 3 violated, sliding dynamics slower than 0.2 1/s
    assert not c["passed"] and c["violation"] > 0
    assert min(c["spr_margins"]) < 0 and c["slowest_decay_rate"] < 0.2
    assert c["failed"] == ["observer SPR (Lemma 3)", "sliding dynamics decay >= 0.2 1/s"]
    spr_obs = load_scenario("fjm_pbsmo_pbhsmc_spr").scenario.observer
    fast = dataclasses.replace(  # the random search's gains of an earlier fjm_tuned.yaml
        paper.controller, c=(2.786, 0.6461), lam=(2.002, 0.1085), alpha=0.6475, beta=1.108,
        k1=2.984, k2=0.3294,
    )  # fmt: skip
    ok = tc.fjm_constraints(paper, fast, spr_obs)
    assert ok["passed"] and ok["violation"] == 0.0 and ok["failed"] == []
    rep = check_gains(dataclasses.replace(paper, controller=fast, observer=spr_obs))
    assert rep["ok"] and rep["boundary_layer"]["monotone"]
    # rho = alpha (k1 + k2) dt / phi >= 1 is pruned, and a > b is needed
    hot = tc.fjm_constraints(paper, dataclasses.replace(fast, k1=200.0), spr_obs)
    assert not hot["passed"] and hot["boundary_ratio"] >= 1.0
    assert hot["failed"] == ["boundary layer rho < 1"]
    capped = tc.fjm_constraints(
        paper, dataclasses.replace(fast, k1=60.0), spr_obs, first_command=True
    )
    assert capped["first_command"] > 25.0 and capped["failed"] == ["first command <= 25 N m"]
    slow = tc.fjm_constraints(paper, dataclasses.replace(fast, c=(0.1, 6.0)), spr_obs)
    assert not slow["passed"] and slow["a"] < slow["b"]


def test_usv_constraints() -> None:
    usv = load_scenario("usv_pbhsmc").scenario
    assert isinstance(usv, USVScenario)
    c = tc.usv_constraints(usv, usv.controller)
    # the paper's k2 = k4 = 100: rho = (k1/phi + k2) dt = 2.0002 at 50 Hz
    assert not c["passed"] and c["boundary_ratios_at_odometry_rate"][0] == pytest.approx(2.0002)
    assert c["failed"] == ["boundary layers rho < 1 at 50 Hz"]
    g = dataclasses.replace(usv.controller, k2=20.0, k4=20.0)
    assert tc.usv_constraints(usv, g)["passed"]
    near = dataclasses.replace(g, alpha=0.5)  # singular horizon at 180 m < 2 x 143 m
    assert tc.usv_constraints(usv, near)["failed"] == ["singular horizon beta/alpha"]
    # on request the first wrench counts too: these gains command tau_u(0) ~ -2e5 N
    c = tc.usv_constraints(usv, g, first_command=True)
    tau_u0, _ = c["first_wrench"]
    assert abs(tau_u0) > 1000.0 and c["failed"] == ["first wrench within the peak targets"]
    limited = dataclasses.replace(g, effort_limit=(1000.0, 500.0))
    assert tc.usv_constraints(usv, limited, first_command=True)["passed"]


def test_the_first_command_bounds_every_condition_peak(
    tuned_30s: dict[str, tuple[list[tn.Condition], Any]],
) -> None:
    """u_0 is what every condition's run commands first; above the target it is pruned."""
    tuned = load_scenario("fjm_tuned").scenario
    assert isinstance(tuned, FJMScenario)
    u0 = tc.first_fjm_command(tuned, tuned.controller)
    runs = [RunSpec()]
    for cond in tn.fjm_conditions():
        runs += tn.condition_runs(tuned, cond)
    rec = run_batch(tuned, runs, duration=0.01, record=True).runs
    assert all(r["u"][0] == u0 for r in rec)
    g, p = tuned.controller, tuned.params
    closed_form = p.J * (
        2.837 * g.c[0] * g.lam[0] + g.beta / g.alpha * g.c[1] * g.lam[1] + g.k1 + g.k2
    )
    assert u0 == pytest.approx(closed_form, rel=1e-3)  # x2d(0) = 2.837 rad/s (module doc)
    full_peak = _extra(tuned_30s, "peak_effort")[0]  # RunSpec(), 30 s, no disturbance
    assert full_peak == pytest.approx(abs(u0), rel=1e-9)  # its peak is u_0
    assert tc.fjm_constraints(tuned, g, tuned.observer)["passed"]
    c = tc.fjm_constraints(tuned, g, tuned.observer, first_command=True)
    assert not c["passed"] and c["violation"] == pytest.approx(abs(u0) / 25.0 - 1.0)
    usv = load_scenario("usv_tuned").scenario
    assert isinstance(usv, USVScenario)
    w0 = tc.first_usv_wrench(usv, usv.controller)
    first = run_batch(usv, [RunSpec(seed=s) for s in (0, 5)], duration=0.01, record=True).runs
    for r in first:  # the batch's np.tanh and the scalar math.tanh may differ in the last bit
        assert (r["tau_u"][0], r["tau_r"][0]) == pytest.approx(w0, rel=1e-12)


def test_clipping_fjm_tuned_at_the_torque_target_loses_the_reference(
    tuned_30s: dict[str, tuple[list[tn.Condition], Any]],
) -> None:
    """docs/studies.md: effort_limit = 25 N·m does not make fjm_tuned meet its targets."""
    m = {k: _extra(tuned_30s, k)[1:] for k in ("peak_effort", "e3_rms", "settling_time")}
    assert m["peak_effort"][1] == pytest.approx(25.0)  # clipped
    assert m["e3_rms"][0] < 0.01 and m["e3_rms"][2] < 0.01  # unclipped, and at 100 N m
    assert m["e3_rms"][1] > 1.0 and not np.isfinite(m["settling_time"][1])


def test_ratios_and_worst_case() -> None:
    m = {
        "settling_time": np.array([0.75, np.nan, 1.2]),
        "e3_max": np.array([0.001, 0.276, 0.01]),
        "overshoot_pct": np.array([0.1, 0.2, np.nan]),
        "peak_effort": np.array([20.0, 10.0, 30.0]),
    }
    r = tt.fjm_ratios(m, 13.0, 1e-3)
    np.testing.assert_allclose(r["settling"][[0, 2]], [0.5, 0.8])
    assert r["settling"][1] == pytest.approx(13.0 * 0.276 / tt._band(13.0, 1e-3) / 1.5)
    assert r["overshoot"][2] == tt.DIVERGED and r["peak_effort"][2] == pytest.approx(1.2)
    score, target, run = tt.worst_case(r)
    assert (score, target, run) == (tt.DIVERGED, "overshoot", 2)
    score, target, run = tt.worst_case({k: v[:1] for k, v in r.items()})
    assert (score, target) == (pytest.approx(0.8), "peak_effort")


def test_a_missed_hard_target_ranks_behind_every_candidate_that_meets_it() -> None:
    """``tune --hard tau_u --hard tau_r``: the effort limits first, then the worst ratio."""
    from ums_control.studies.tune import _score, tune

    cond = tn.usv_conditions(range(2))

    def runs(position: float, tau_u: float) -> list[list[dict[str, float]]]:
        row = {"position_error_final": position, "peak_tau_u": tau_u, "peak_tau_r": 400.0,
               "z2e_rms": 0.1}  # fmt: skip
        return [[row, dict(row, position_error_final=position / 2)]]

    within, beyond = runs(0.2, 900.0), runs(0.05, 1100.0)  # worst ratios 2.0 and 1.1
    a, b = (_score("usv", cond, r, 100.0, 1e-3) for r in (within, beyond))
    assert (a.score, b.score) == (pytest.approx(2.0), pytest.approx(1.1)) and b.score < a.score
    a, b = (_score("usv", cond, r, 100.0, 1e-3, ("tau_u", "tau_r")) for r in (within, beyond))
    assert a.score == pytest.approx(2.0) and a.hard == pytest.approx(0.9)
    assert b.score == pytest.approx(tn.HARD_MISSED + 1.1) and b.hard == pytest.approx(1.1)
    assert b.targets == pytest.approx(1.1) and b.binding == "tau_u"  # the report is unchanged
    assert a.score < tt.DIVERGED < b.score < tn.PRUNED  # above a diverged run, below pruned
    with pytest.raises(ValueError, match="not a target of the usv"):
        tune(load_scenario("usv_tuned"), backend=None, hard=("settling",))  # type: ignore[arg-type]


def test_a_condition_outside_the_tuners_is_refused_before_anything_runs() -> None:
    from ums_control.studies.tune import tune

    with pytest.raises(ValueError, match=r"plant K x1\.5: not a condition of the fjm tuner"):
        tune(load_scenario("fjm_tuned"), backend=None, conditions=("plant K x1.5",))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"FJM only"):
        tune(load_scenario("usv_tuned"), backend=None, conditions=("no disturbance",))  # type: ignore[arg-type]


def test_a_search_that_never_passes_the_constraints_says_why() -> None:
    """The paper's FJM gains fail two docs/design.md §5 checks, so the first generations are all
    pruned; the error names them and what to do (it said "widen the space")."""
    from ums_control.studies import Backend
    from ums_control.studies.tune import tune

    with pytest.raises(ValueError) as err, Backend(workers=0) as backend:
        tune(load_scenario("fjm_pbsmo_pbhsmc"), backend=backend, generations=1)
    text = str(err.value)
    assert "in 1 generation(s) (12 pruned)" in text
    assert "fails observer SPR (Lemma 3) and sliding dynamics decay >= 0.2 1/s" in text
    assert "run more generations" in text


def test_conditions(paper: FJMScenario) -> None:
    conds = tn.fjm_conditions()
    assert [c.name for c in conds][:2] == ["no disturbance", "nominal disturbance"]
    assert len(conds) == 8
    runs = tn.condition_runs(paper, conds[4], controller=paper.controller)  # plant m x0.8
    assert runs[0].plant is not None and runs[0].plant.m == pytest.approx(1.6)
    assert runs[0].controller_model is None and runs[0].observer_model is None
    assert len(tn.usv_conditions(range(100))[0].seeds) == 100


def test_feedforward_peak_is_below_the_torque_target(paper: FJMScenario) -> None:
    peak = tc.feedforward_peak(paper, 30.0)
    assert peak == pytest.approx(17.268, abs=1e-3) and peak < 25.0


# --------------------------------------------------------------------------- shipped files


def _header(text: str, label: str) -> float:
    m = re.search(rf"^#.*{label}\s*=\s*([-0-9.e]+)", text, re.MULTILINE)
    assert m is not None, f"header lacks {label}"
    return float(m.group(1))


def _raw_sections(path: Path) -> set[str]:
    return set(yaml.safe_load(path.read_text(encoding="utf-8")))


def _says_met(text: str) -> bool:
    line = next(ln for ln in text.splitlines() if ln.startswith("# Result:"))
    return "NOT every target met" not in line


def test_fjm_tuned_header_is_what_the_file_does_in_every_condition(
    tuned_30s: dict[str, tuple[list[tn.Condition], Any]],
) -> None:
    """The header's worst-case figures are recomputed from the file, condition by condition,
    and its verdict (targets met or not) follows from them."""
    path = CONFIG / "fjm_tuned.yaml"
    text = path.read_text(encoding="utf-8")
    assert "ums-control tune" in text.split("/**:")[0]  # the command that found it
    assert _raw_sections(path) == {"/**", "/**/plant", "/**/observer", "/**/controller"}
    sc = load_scenario(path).scenario
    paper = load_scenario("fjm_pbsmo_pbhsmc").scenario
    assert isinstance(sc, FJMScenario) and isinstance(paper, FJMScenario)
    assert sc.params == paper.params and sc.controller.kind == "pbhsmc"
    assert tc.fjm_constraints(sc, sc.controller, sc.observer)["passed"]
    assert check_gains(sc)["ok"]
    worst = {"settling_time": 0.0, "overshoot_pct": 0.0, "peak_effort": 0.0, "e3_rms": 0.0}
    assert sc == load_scenario("fjm_tuned").scenario  # the fixture's runs are of this file
    for kind in ("none", "nominal"):  # one batch per disturbance kind
        conds, out = tuned_30s[kind]
        assert [c.disturbance for c in conds] == [kind] * len(conds) and conds
        for j, cond in enumerate(conds):
            m = {k: float(v[j]) for k, v in out.metrics.items()}
            assert all(math.isfinite(m[k]) for k in worst), cond.name  # settles, no divergence
            worst = {k: max(v, m[k]) for k, v in worst.items()}
    assert _header(text, "worst settling time") == pytest.approx(worst["settling_time"], abs=6e-4)
    assert _header(text, "worst overshoot") == pytest.approx(worst["overshoot_pct"], abs=6e-5)
    assert _header(text, "worst peak torque") == pytest.approx(worst["peak_effort"], abs=6e-4)
    met = worst["settling_time"] <= 1.5 and worst["overshoot_pct"] <= 0.5
    met = met and worst["peak_effort"] <= 25.0
    assert _says_met(text) == met


def test_usv_tuned_gains_and_header() -> None:
    path = CONFIG / "usv_tuned.yaml"
    text = path.read_text(encoding="utf-8")
    assert "ums-control tune" in text.split("/**:")[0]
    assert _raw_sections(path) == {"/**", "/**/plant", "/**/controller"}
    sc = load_scenario(path).scenario
    paper = load_scenario("usv_pbhsmc").scenario
    assert isinstance(sc, USVScenario) and isinstance(paper, USVScenario)
    assert sc.params == paper.params and sc.run == paper.run
    assert tc.usv_constraints(sc, sc.controller)["passed"]  # rho < 1 at 50 Hz, horizon
    assert check_gains(sc)["ok"]
    # the first seeds of the 100 the header covers (the README tables run all of them)
    out = run_batch(sc, tn.condition_runs(sc, tn.usv_conditions(range(2))[0]), duration=100.0)
    m = out.metrics
    pe, tu, tr = (
        _header(text, k)
        for k in ("worst final position error", "worst peak tau_u", "worst peak tau_r")
    )
    assert np.all(m["position_error_final"] <= pe + 1e-4)
    assert np.all(m["peak_tau_u"] <= tu + 0.05) and np.all(m["peak_tau_r"] <= tr + 0.05)
    assert _says_met(text) == (pe <= 0.1 and tu <= 1000.0 and tr <= 500.0)
