"""The robustness score (ums_control.studies.leaderboard, docs/robustness.md).

The success criterion is tune's "met" (every target ratio <= 1) with a push judged from
the push; the score counts successes per kind and averages the kinds; the perturbation
set is what docs/robustness.md says; the rows are the systems' data; the command refuses
bad arguments in one line.
"""

from __future__ import annotations

import contextlib
import dataclasses

import numpy as np
import pytest

from ums_control import cli
from ums_control.config import load_scenario
from ums_control.core.montecarlo import RunSpec, run_batch
from ums_control.core.perturbation import Perturbation
from ums_control.studies import leaderboard as lb
from ums_control.systems import SYSTEMS
from ums_control.systems.class1_plugin import class1_plugin
from ums_control.systems.fjm import FJM

ROBUST = "fjm_robust"


def _fjm_metrics(ts, os_, peak):
    """FJM stream metrics of len(ts) runs (e3_max small: only the unsettled grade reads it)."""
    n = len(ts)
    return {
        "settling_time": np.array(ts, dtype=float),
        "overshoot_pct": np.array(os_, dtype=float),
        "peak_effort": np.array(peak, dtype=float),
        "e3_max": np.full(n, 0.01),
    }


def test_a_run_succeeds_when_every_target_is_met_and_a_push_is_judged_from_the_push() -> None:
    sf = load_scenario(ROBUST)
    sc = FJM.perturbation_scales(sf.scenario)
    assert (sc.push_time, sc.duration) == (1.5, 8.0)
    metrics = _fjm_metrics(
        [1.0, 2.0, 1.0, 1.0, 2.9, 3.1, np.nan, 2.9],
        [0.1, 0.1, 0.6, 0.1, 10.0, 0.0, 0.0, 0.0],
        [25.0, 1.0, 1.0, 25.1, 1.0, 1.0, 1.0, 26.0],
    )
    pushed = np.array([False, False, False, False, True, True, True, True])
    ok, worst, binding = lb.judge(lb.judged_ratios(FJM, sf.scenario, metrics, sc, pushed))
    # met (peak exactly 25: ratio 1); settling 2 s; overshoot 0.6 %; peak 25.1 N m;
    # pushed: back within 1.4 s, its overshoot not judged; back after 1.6 s; never; 26 N m
    assert ok.tolist() == [True, False, False, False, True, False, False, False]
    assert binding[1:4] == ["settling", "overshoot", "peak_effort"]
    assert worst[0] == 1.0 and worst[1] == pytest.approx(2.0 / 1.5)


def test_the_score_counts_successes_per_kind_and_averages_the_kinds() -> None:
    row = lb.Row(FJM, "x", ROBUST)
    sf = load_scenario(ROBUST)
    kinds = ["model", "model", "model", "model", "measurement", "effort", "delay", "push"]
    case_list = [lb.Case(k, "I ×1" if i == 0 else f"{i}", RunSpec()) for i, k in enumerate(kinds)]
    metrics = _fjm_metrics([1.0, 1.0, 1.0, 9.0, 1.0, 9.0, 9.0, 2.0], [0.0] * 8, [1.0] * 8)
    s = lb.score(row, sf, case_list, metrics)
    assert s.successes == {"model": 3, "measurement": 1, "effort": 0, "delay": 0, "push": 1}
    assert s.counts == {"model": 4, "measurement": 1, "effort": 1, "delay": 1, "push": 1}
    assert s.overall == pytest.approx((0.75 + 1 + 0 + 0 + 1) / 5)  # not 5/8 of the runs
    assert s.nominal[0] is True and len(s.failed) == 3


def test_a_simulated_run_that_must_pass_and_one_that_must_fail() -> None:
    """fjm_robust meets its targets unperturbed (8 s, nominal disturbance: its header's
    figures); a 20 rad/s push (40 x the set's largest) cannot be undone on 25 N m."""
    sf = load_scenario(ROBUST)
    sc = FJM.perturbation_scales(sf.scenario)
    big = Perturbation(push_time=sc.push_time, push=20.0)
    runs = [RunSpec(), RunSpec(perturbation=big)]
    out = run_batch(sf.scenario, runs, duration=sc.duration, disturbance=sc.disturbance)
    pushed = np.array([False, True])
    ok, _, binding = lb.judge(lb.judged_ratios(FJM, sf.scenario, out.metrics, sc, pushed))
    assert ok.tolist() == [True, False] and binding[1] == "settling"


@pytest.mark.parametrize("name", ["fjm_robust", "usv_robust", "twomass_pbsmo_pbhsmc"])
def test_the_perturbation_set_is_the_documented_one(name: str) -> None:
    sf = load_scenario(name)
    row = next(r for r in lb.rows() if r.scenario == name)
    sc = row.system.perturbation_scales(sf.scenario)
    cl = lb.cases(row.system, sf)
    count = {k: sum(c.kind == k for c in cl) for k in lb.KINDS}
    assert count == {
        "model": 11 * len(sc.constants),
        "measurement": 20,
        "effort": 20,
        "delay": 9,
        "push": 8,
    }
    assert len({c.spec.seed for c in cl}) == len(cl)
    delays = [c.spec.perturbation.delay for c in cl if c.kind == "delay"]
    assert delays == list(range(0, 41, 5))  # dt = 1 ms
    model = [c.spec for c in cl if c.kind == "model"]
    assert all(s.perturbation is None for s in model)
    nominal = row.system.plant_constants(sf.scenario) if row.system.plant_constants else None
    first = model[0].plant
    if nominal is None:  # a parameter dataclass: only the first constant differs
        diff = [
            f.name
            for f in dataclasses.fields(first)
            if getattr(first, f.name) != getattr(sf.scenario.params, f.name)
        ]
        assert diff == [sc.constants[0]]
        assert getattr(first, sc.constants[0]) == 0.75 * getattr(sf.scenario.params, diff[0])
    else:
        values = list(nominal.values())
        assert first[0] == 0.75 * values[0] and list(first[1:]) == values[1:]
    pushes = sorted(c.spec.perturbation.push for c in cl if c.kind == "push")
    assert pushes[0] == -sc.push and pushes[-1] == sc.push


def test_the_rows_are_the_systems_data_and_extensions_say_so() -> None:
    want = [(s.name, lb, n) for s in SYSTEMS.values() for lb, n in s.leaderboard]
    assert [(r.system.name, r.label, r.scenario) for r in lb.rows()] == want
    for r in lb.rows():
        sf = load_scenario(r.scenario)
        assert sf.model == r.system.name
        text = sf.path.read_text(encoding="utf-8")
        assert ("EXTENSION (not in the paper)" in text) == (
            "extension (not in the paper)" in r.label
        ), r.scenario
    extra = dataclasses.replace(FJM, leaderboard=(*FJM.leaderboard, ("one more", "fjm_class1")))
    assert lb.rows([extra])[-1].scenario == "fjm_class1"  # a row is one pair of data


def test_a_plug_in_does_not_inherit_the_class1_rows() -> None:
    def zero(*_: float) -> float:
        return 0.0

    def ref(t: float, k: float) -> tuple[float, ...]:
        return (0.0, 0.0, 0.0)

    plugin = class1_plugin(
        "some_plugin", constants=("k",), values=(1.0,), f1=zero, g=zero, f2=zero, x3d=ref, x1d=ref
    )
    assert lb.rows([plugin]) == []


@pytest.mark.parametrize(
    ("argv", "complaint"),
    [
        (["leaderboard", "no_such_row"], "no_such_row: not a row"),
        (["leaderboard", "--quick", "--readme", "docs/robustness.md"], "no --quick"),
        (["leaderboard", "--workers", "-1"], "--workers"),
    ],
)
def test_bad_arguments_are_refused_in_one_line(
    argv: list[str], complaint: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) if "--workers" in argv else contextlib.nullcontext():
        code = cli.main(argv)
        assert code == 2
    err = capsys.readouterr().err
    assert complaint in err and err.count("\n") == 1, err


def test_readme_without_markers_is_refused_before_any_run(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    page = tmp_path / "page.md"
    page.write_text("no markers\n", encoding="utf-8")
    assert cli.main(["leaderboard", "--readme", str(page), "--workers", "0"]) == 2
    assert capsys.readouterr().err.startswith(f"error: {page}: markers")


def test_quick_runs_the_pipeline_of_one_row(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["leaderboard", ROBUST, "--quick", "--workers", "0", "-q"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(lb.BEGIN) and lb.END in out
    assert "| `fjm_robust` |" in out and "(1/1)" in out and "5 runs, 1 rows" in out


def test_the_scores_do_not_depend_on_the_chunks(monkeypatch: pytest.MonkeyPatch) -> None:
    rows = lb.select([ROBUST])
    with lb.Backend(workers=0) as be:
        one = lb.measure(rows, be, limit=1)
        monkeypatch.setattr(lb, "CHUNK", 2)
        sf = load_scenario(ROBUST)
        assert len(lb._tasks([(rows[0], sf, lb.cases(FJM, sf)[:5])], None)) == 3
        split = lb.measure(rows, be, limit=1)
    assert one[0].successes == split[0].successes and one[0].failed == split[0].failed
