"""What ``tune`` writes (issue 23, finding 4): the figures of the evaluation that chose the
result, "not settled" where a condition did not settle, and no parameter file that is worse
than the start without ``force``."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import pytest

from ums_control.config import load_scenario
from ums_control.core import tuning as tn
from ums_control.core import tuning_checks as tc
from ums_control.studies import Backend
from ums_control.studies.tune import Evaluation, TuneResult, _evaluate, tune
from ums_control.studies.tune_outputs import (
    WorseThanStartError,
    header_lines,
    render,
    write_outputs,
)

NAN = math.nan


def _row(name: str, settling: float, peak: float = 20.0) -> dict[str, Any]:
    return {"condition": name, "runs": 1, "score": 1.0, "binding": "settling",
            "settling_time": settling, "overshoot_pct": 0.1, "peak_effort": peak,
            "e3_rms": 0.01, "effort_tv_ss": 1.0, "ratios": {}}  # fmt: skip


def _result(confirmed: Evaluation, start: Evaluation | None) -> TuneResult:
    sf = load_scenario("fjm_tuned")
    scn: Any = sf.scenario
    return TuneResult(
        model="fjm", scenario="fjm_tuned", space=[], controller=scn.controller,
        observer=scn.observer, gains={}, constraints=tc.fjm_constraints(
            scn, scn.controller, scn.observer), screen=confirmed, confirmed=confirmed,
        confirmed_others=[], history=[], settings={
            "popsize": 2, "seed": 1, "screen_duration": 11.0, "duration": 30.0,
            "conditions": [r["condition"] for r in confirmed.per_condition],
            "screen_conditions": [], "backend": "in-process", "hard": []},
        elapsed_s=1.0, evaluated=2, pruned=0, start=start,
    )  # fmt: skip


def test_the_header_says_not_settled_where_a_condition_did_not_settle() -> None:
    """The report: 4 of 8 never settled, yet "worst settling time = 2.362 s"."""
    rows = [_row(f"c{i}", s) for i, s in enumerate([1.2, NAN, 2.362, NAN, NAN, 0.9, NAN, 1.0])]
    ev = Evaluation(290.6, 290.6, "settling", "c1", rows)
    text = "\n".join(header_lines(_result(ev, None), "CMD"))
    assert "worst settling time = not settled (in 4 of 8 conditions)" in text, text
    assert "2.362" not in text
    assert "worst peak torque = 20.000 N m" in text  # the finite ones stay the maximum
    rows[0]["peak_effort"] = NAN  # a diverged run: not finite, which is not "not settled"
    summary = render(_result(ev, None))
    assert (
        "c0: score 1.000; settling_time 1.2, overshoot_pct 0.1, peak_effort not finite" in summary
    )
    assert "c1: score 1.000; settling_time not settled," in summary


def test_a_result_worse_than_the_start_is_not_written_unless_forced(tmp_path: Path) -> None:
    rows = [_row("no disturbance", NAN)]
    worse = Evaluation(290.6, 290.6, "settling", "no disturbance", rows)
    start = Evaluation(6.9, 6.724, "peak_effort", "no disturbance", [_row("s", 1.0, 168.1)])
    res = _result(worse, start)
    assert res.worse_than_start
    sf = load_scenario("fjm_tuned")
    out, target = tmp_path / "out", tmp_path / "t.yaml"
    with pytest.raises(WorseThanStartError, match="290.6 .* against 6.724"):
        write_outputs(sf, res, out=str(out), write=str(target), command="CMD")
    assert not target.exists() and (out / "tune.json").is_file()  # the record is kept
    write_outputs(sf, res, out=None, write=str(target), command="CMD", force=True)
    assert "# WORSE THAN THE START: worst-case target ratio 290.6" in target.read_text()
    better = _result(start, worse)  # the other way round: written, nothing said
    assert not better.worse_than_start
    write_outputs(sf, better, out=None, write=str(target), command="CMD")
    assert "WORSE" not in target.read_text()


def test_tune_confirms_the_start_on_the_same_runs() -> None:
    """``start`` is the start file's own gains evaluated like the result (same conditions,
    duration): compared with an evaluation of those gains made here."""
    sf = load_scenario("fjm_tuned")
    scn: Any = sf.scenario
    be = Backend(workers=0)
    kw = dict(screen_duration=2.0, duration=2.5, confirm=1, conditions=("no disturbance",))
    res = tune(sf, backend=be, generations=1, popsize=2, seed=3, sigma0=0.05, **kw)
    cond = tuple(c for c in tn.fjm_conditions() if c.name == "no disturbance")
    ((own,), _) = _evaluate(sf, [(scn.controller, scn.observer)], cond, 2.5, be, None)
    assert res.start is not None
    same = [json.dumps(dataclasses.asdict(e), sort_keys=True) for e in (res.start, own)]
    assert same[0] == same[1]  # bit for bit (NaN where neither settled)


def test_the_header_of_an_interrupted_search_says_so() -> None:
    ev = Evaluation(0.5, 0.5, "settling", "c0", [_row("c0", 0.7)])
    res = _result(ev, None)
    res.settings["generations"] = 30
    res.history = [{"generation": g} for g in range(12)]
    assert not any("Interrupted" in ln for ln in header_lines(res, "CMD"))
    res.interrupted = True
    assert "Interrupted (Ctrl-C) after 12 of 30 generations" in "\n".join(header_lines(res, "CMD"))


@pytest.mark.parametrize("text", ["N", "y", "n", "0", "", "a: b"])
def test_a_written_string_reads_back_as_the_nodes_read_it(text: str) -> None:
    """tune --write of a file with ``effort_unit: "N"`` (the two-mass) must quote the N:
    ROS 2, and so the loader, read an unquoted N as the boolean false."""
    from ums_control.config import load_ros_yaml
    from ums_control.studies.tune_outputs import _fmt_value

    assert load_ros_yaml(f"k: {_fmt_value(text)}") == {"k": text}
