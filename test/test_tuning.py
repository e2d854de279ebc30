"""FJM gain search (ums_control.core.tuning) and the claim of config/fjm_tuned.yaml."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from ums_control.config import load_scenario
from ums_control.core.metrics import fjm_metrics
from ums_control.core.scenario import FJMScenario
from ums_control.core.simulate import simulate
from ums_control.core.tuning import (
    DEFAULT_SPACE,
    GAIN_NAMES,
    SearchResult,
    feedforward_peak,
    gains_from,
    meets,
    objective_key,
    precheck,
    render_search,
    search_fjm_gains,
    violation,
)

CONFIG = Path(__file__).resolve().parent.parent / "config"


@pytest.fixture(scope="module")
def scenario() -> FJMScenario:
    sc = load_scenario("fjm_pbsmo_pbhsmc").scenario
    assert isinstance(sc, FJMScenario)
    return sc


def _tiny(sc: FJMScenario, seed: int) -> SearchResult:
    return search_fjm_gains(
        sc, n_candidates=8, seed=seed, duration=2.0, batch_size=8, progress=False
    )


@pytest.fixture(scope="module")
def tiny(scenario: FJMScenario) -> tuple[SearchResult, SearchResult, SearchResult]:
    return _tiny(scenario, 11), _tiny(scenario, 11), _tiny(scenario, 12)


def test_search_is_reproducible_with_a_seed(tiny: tuple[SearchResult, ...]) -> None:
    a, b, c = tiny
    assert a.best == b.best
    assert [r["gains"] for r in a.table] == [r["gains"] for r in b.table]
    assert [r["confirm"] for r in a.table] == [r["confirm"] for r in b.table]
    assert a.best_metrics == b.best_metrics
    assert [r["gains"] for r in a.table] != [r["gains"] for r in c.table]
    assert a.best != c.best


def test_search_candidates_pass_the_prechecks_and_lie_in_the_space(
    scenario: FJMScenario, tiny: tuple[SearchResult, ...]
) -> None:
    for res in tiny:
        assert len(res.table) == res.n_candidates == 8
        assert res.n_drawn == res.n_candidates + res.n_rejected
        for row in res.table:
            g = gains_from(scenario.controller, row["gains"])
            chk = precheck(scenario, g)
            assert chk["passed"] and row["precheck"]["passed"]
            assert chk["sliding_stable"] and chk["boundary_stable"]
            for name in GAIN_NAMES:
                lo, hi = DEFAULT_SPACE[name]
                assert lo * (1 - 1e-3) <= row["gains"][name] <= hi * (1 + 1e-3)
            # phi, kind, sigma and reference are kept
            assert g.phi == scenario.controller.phi and g.sigma == scenario.controller.sigma


def test_search_best_is_the_best_of_the_table(tiny: tuple[SearchResult, ...]) -> None:
    for res in tiny:
        rows = [r for r in res.table if r["confirm"] is not None]
        keys = [objective_key(r["confirm"], res.duration, res.peak_floor) for r in rows]
        best = min(range(len(rows)), key=lambda i: keys[i])
        assert rows[best]["index"] == res.best_index
        assert gains_from(res.best, rows[best]["gains"]) == res.best
        assert res.best_metrics == rows[best]["confirm"]
        assert res.meets_claim == meets(res.best_metrics)
        text = render_search(res)
        assert f"#{res.best_index}" in text and "nominal disturbance" in text


def test_two_stage_search_confirms_only_the_best_screened(scenario: FJMScenario) -> None:
    res = search_fjm_gains(
        scenario,
        n_candidates=6,
        seed=5,
        duration=3.0,
        screen_duration=1.5,
        n_confirm=2,
        max_confirm_rounds=1,
        batch_size=6,
        progress=False,
    )
    confirmed = [r for r in res.table if r["confirm"] is not None]
    assert len(confirmed) == 2
    screen_keys = sorted(
        objective_key(r["screen"], 1.5, (1.01) * feedforward_peak(scenario, 1.5))
        for r in res.table
    )
    for r in confirmed:
        k = objective_key(r["screen"], 1.5, (1.01) * feedforward_peak(scenario, 1.5))
        assert k <= screen_keys[1]
    assert res.table[res.best_index]["confirm"] is not None


def test_objective_definitions() -> None:
    ok = {"settling_time": 2.4, "overshoot_pct": 0.1, "peak_effort": 20.0}
    assert meets(ok) and violation(ok, 30.0) == 0.0
    assert not meets({**ok, "overshoot_pct": 0.5})
    assert not meets({**ok, "settling_time": 2.51})
    assert not meets({**ok, "settling_time": None})
    assert violation({**ok, "settling_time": None}, 30.0) == pytest.approx((30 - 2.5) / 2.5)
    assert violation({**ok, "overshoot_pct": float("nan")}, 30.0) == math.inf
    # feasible beats infeasible whatever the torque; among feasible the smaller peak wins
    k_ok = objective_key(ok, 30.0)
    assert k_ok < objective_key({**ok, "settling_time": 2.6, "peak_effort": 1.0}, 30.0)
    assert k_ok < objective_key({**ok, "peak_effort": 21.0}, 30.0)
    # below the floor peaks tie and the chattering decides
    a = {**ok, "peak_effort": 17.3, "effort_tv_ss": 500.0, "e3_rms": 1e-3}
    b = {**ok, "peak_effort": 17.4, "effort_tv_ss": 400.0, "e3_rms": 1e-3}
    assert objective_key(b, 30.0, 17.45) < objective_key(a, 30.0, 17.45)
    assert objective_key(a, 30.0) < objective_key(b, 30.0)


def test_feedforward_peak(scenario: FJMScenario) -> None:
    assert feedforward_peak(scenario, 30.0) == pytest.approx(17.268, abs=1e-3)


# --------------------------------------------------------------------------- fjm_tuned.yaml


def _header_number(text: str, label: str) -> float:
    m = re.search(rf"^#.*{label}\s*=?\s*([0-9.]+)", text, re.MULTILINE)
    assert m is not None, f"header lacks {label}"
    return float(m.group(1))


def test_fjm_tuned_meets_the_claim() -> None:
    path = CONFIG / "fjm_tuned.yaml"
    sf = load_scenario(path)
    sc = sf.scenario
    assert isinstance(sc, FJMScenario)
    paper = load_scenario("fjm_pbsmo_pbhsmc").scenario
    assert isinstance(paper, FJMScenario)
    # only the searched controller gains differ from the proposed scheme
    assert sc.observer == paper.observer and sc.params == paper.params
    assert sc.controller.phi == paper.controller.phi
    assert sc.controller.kind == paper.controller.kind == "pbhsmc"
    assert sc.run.disturbance == "none"
    res = simulate(sc, duration=30.0)
    m = fjm_metrics(res.signals, float(sc.controller.phi))
    assert m["settling_time"] is not None and m["settling_time"] <= 2.5
    assert m["overshoot_pct"] < 0.5
    # the header's numbers were copied from such a run
    text = path.read_text(encoding="utf-8")
    assert _header_number(text, "settling time") == pytest.approx(m["settling_time"], abs=1e-3)
    assert _header_number(text, "overshoot") == pytest.approx(m["overshoot_pct"], abs=1e-3)
    assert _header_number(text, "peak torque") == pytest.approx(m["peak_effort"], abs=1e-3)
