"""``model: class1`` in Monte Carlo and sweeps: ``--vary plant.NAME`` on its constants.

A class-(1) file's constants are not schema parameters, so ``--vary plant.K=±50%``
names one by its ``system.constants`` name: the true plant's value, drawn per run, the
observer and the controller keeping ``system.values`` (a model error, as the FJM's
``plant.K``). The study's table holds the drawn values, and each row equals the batch
of that one run.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ums_control.config import ConfigError, load_scenario
from ums_control.core.montecarlo import RunSpec, run_batch
from ums_control.studies import Backend, montecarlo, parse_variations, sweep
from ums_control.studies.vary import run_spec

FILE = "fjm_class1"
K = 3  # index of K in the file's constants


@pytest.fixture(scope="module")
def sf():
    return load_scenario(FILE)


def test_vary_names_a_constant_of_the_true_plant(sf) -> None:
    (v,) = parse_variations(sf, ["plant.K=±50%"])
    assert (v.section, v.name, v.nominal, v.low, v.high) == ("plant", "K", 10.0, 5.0, 15.0)
    spec = run_spec(sf, [v], [12.5], seed=4)
    want = list(sf.scenario.true_values)
    want[K] = 12.5
    assert spec.plant == tuple(want) and spec.seed == 4
    assert spec.observer_model is None and spec.controller_model is None  # nominal model
    (g,) = parse_variations(sf, ["controller.k1=1:2"])
    assert run_spec(sf, [g], [1.5], 0).controller.k1 == 1.5


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("controller.K=±20%", "K is a constant of the system: vary the true plant's, plant.K"),
        ("plant.true_values[3]=±20%", "vary a constant by name, e.g. plant.L"),
        ("plant.Kx=±20%", "the plant's constants: L, I, m, K, B_m, J, g"),
        ("plant.K=uniform(3,1)", "uniform(a,b) needs a <= b"),
    ],
)
def test_vary_errors_name_the_key(sf, text: str, message: str) -> None:
    with pytest.raises(ConfigError) as info:
        parse_variations(sf, [text])
    assert str(info.value).startswith(f"--vary {text}: ") and message in str(info.value)


def test_sweep_rows_are_the_runs_of_their_drawn_constants(sf) -> None:
    var = parse_variations(sf, ["plant.K=[6,10,14]"])
    res = sweep(sf, var, duration=1.0, disturbance="nominal", backend=Backend(workers=0))
    assert res.finished.all() and list(res.columns["plant.K"]) == [6.0, 10.0, 14.0]
    iae = res.columns["iae"]
    assert len(set(iae.tolist())) == 3  # the plants differ
    one = run_batch(
        sf.scenario,
        [
            RunSpec(
                plant=tuple(14.0 if i == K else v for i, v in enumerate(sf.scenario.true_values))
            )
        ],
        duration=1.0,
        disturbance="nominal",
    )
    assert iae[2] == one.metrics["iae"][0]


def test_montecarlo_draws_per_run_and_chunks_do_not_matter(sf) -> None:
    var = parse_variations(sf, ["plant.K=±50%", "disturbance.scale=0:2"])
    kw = dict(variations=var, duration=0.5, disturbance="uniform", backend=Backend(workers=0))
    a = montecarlo(sf, range(5), chunk=2, **kw)
    b = montecarlo(sf, range(5), chunk=5, **kw)
    k = a.columns["plant.K"]
    assert np.all((k >= 5.0) & (k <= 15.0)) and np.ptp(k) > 1.0
    for key in a.metric_keys:
        np.testing.assert_array_equal(a.columns[key], b.columns[key], err_msg=key)


def test_cli_montecarlo_on_a_class1_file(tmp_path: Path) -> None:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    res = subprocess.run(
        [sys.executable, "-m", "ums_control.cli", "montecarlo", FILE, "--seeds", "3",
         "--duration", "0.5", "--workers", "0", "--vary", "plant.K=±50%", "--out",
         str(tmp_path), "--no-figures"],
        capture_output=True, text=True, env=env, timeout=300, check=False,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "montecarlo fjm_class1: 3/3 runs" in res.stdout
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["vary"] == {"plant.K": "±50%"} and summary["runs_finished"] == 3


def _with_tuned_gains(tmp_path: Path, duration: float = 30.0, effort_unit: str = "N m") -> Path:
    """fjm_class1.yaml with fjm_tuned.yaml's gains (they pass the design.md §5 checks)."""
    import yaml
    from _repo import REPO

    doc = yaml.safe_load((REPO / "config" / "fjm_class1.yaml").read_text(encoding="utf-8"))
    tuned = yaml.safe_load((REPO / "config" / "fjm_tuned.yaml").read_text(encoding="utf-8"))
    for sec in ("/**/observer", "/**/controller"):
        mine = doc[sec]["ros__parameters"]
        mine.update({k: v for k, v in tuned[sec]["ros__parameters"].items() if k in mine})
    doc["/**/plant"]["ros__parameters"]["duration"] = duration
    doc["/**"]["ros__parameters"]["system"]["effort_unit"] = effort_unit
    path = tmp_path / "class1_tuned.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


def test_tune_a_class1_file_writes_a_file_that_loads(tmp_path: Path) -> None:
    from ums_control.studies.tune import tune
    from ums_control.studies.tune_outputs import write_outputs

    sf = load_scenario(_with_tuned_gains(tmp_path, effort_unit="kN"))
    res = tune(
        sf, backend=Backend(workers=0), generations=1, popsize=3, screen_duration=2.0,
        duration=2.0, confirm=1, conditions=("no disturbance", "plant K x0.8"),
    )  # fmt: skip
    assert res.model == "class1" and res.evaluated >= 1
    assert res.settings["conditions"] == ["no disturbance", "plant K x0.8"]
    assert {"spr_margins", "boundary_ratio", "slowest_decay_rate"} <= set(res.constraints)
    (path,) = write_outputs(sf, res, out=None, write=str(tmp_path / "out.yaml"),
                            command="ums-control tune", force=True)  # fmt: skip
    head = path.read_text(encoding="utf-8")
    assert "peak |u| <= 25 kN." in head and " kN\n" in head  # the file's unit, not N m
    back = load_scenario(path)
    assert back.model == "class1" and back.scenario.model == sf.scenario.model
    assert back.scenario.controller == res.controller and back.scenario.observer == res.observer


def test_class1_conditions_scale_each_true_constant() -> None:
    from ums_control.core.class1_tuning import class1_conditions, class1_runs

    scn = load_scenario(FILE).scenario
    conds = {c.name: c for c in class1_conditions(scn)}
    assert len(conds) == 2 + 2 * len(scn.model.constants)
    (run,) = class1_runs(scn, conds["plant K x1.2"])
    assert run.plant[K] == pytest.approx(12.0) and run.plant[:K] == scn.true_values[:K]
    assert class1_runs(scn, conds["nominal disturbance"])[0].plant is None


def test_robustness_table_of_class1_files(tmp_path: Path) -> None:
    from ums_control.studies.robustness import measure_files, table

    files = [str(_with_tuned_gains(tmp_path, duration=0.5))]
    model, measured = measure_files(files, 2, Backend(workers=0))
    text = table(model, measured)
    lines = text.splitlines()
    assert lines[0] == "| condition | gains | e3 RMS [rad] | settling [s] | peak abs(u) [N m] |"
    assert len(lines) == 2 + 1 + 7 + 1  # disturbance, each of 7 constants, all of them
    assert "| plant K ±20 % | class1_tuned |" in text
    k_row = next(r for r, _, res in measured if r.label == "plant K ±20 %")
    assert k_row.vary == ("plant.K=±20%",)


@pytest.mark.parametrize("gains_from", ["fjm_pbsmo_pbhsmc", "fjm_tuned"])
def test_class1_sliding_check_is_the_fjm_gain_analysis_on_the_fjm_file(gains_from: str) -> None:
    """Along the FJM file's reference the generic polynomial is design.md §5's."""
    import dataclasses

    from ums_control.core.class1_tuning import sliding_decay
    from ums_control.core.gain_sliding import sliding_dynamics

    fjm = load_scenario(gains_from).scenario
    scn = dataclasses.replace(load_scenario(FILE).scenario, controller=fjm.controller)
    got = sliding_decay(scn, fjm.controller)
    want = sliding_dynamics(fjm)
    assert (got["a"], got["b"]) == (want["a"], want["b"])
    assert got["slowest_decay_rate"] == pytest.approx(want["slowest_decay_rate"], rel=1e-9)


def test_tune_searches_the_ball_and_beam_with_a_negative_beta() -> None:
    """The ball and beam needs β < 0 (κ = −B G cos x1): its start point passes the
    pre-run checks as check-gains passes it, and every candidate keeps β < 0."""
    from ums_control.studies.tune import tune

    sf = load_scenario("ballbeam_pbsmo_pbhsmc")
    res = tune(
        sf, backend=Backend(workers=0), generations=1, popsize=3, screen_duration=1.0,
        duration=1.0, confirm=1, conditions=("no disturbance",), sigma0=0.01, seed=1,
    )  # fmt: skip
    assert res.evaluated >= 1
    assert res.controller.beta < 0.0
    assert res.constraints["slowest_decay_rate"] > 0.0, res.constraints
