"""The model-error region in the loop (ums_control.studies.region, `ums-control region`)."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

from ums_control.config import load_scenario
from ums_control.core.gain_analysis import (
    REGION_COLUMNS,
    boundary_layer,
    model_error,
    model_error_region,
)
from ums_control.core.montecarlo import RunSpec, run_batch
from ums_control.core.tuning import condition_params, fjm_conditions
from ums_control.core.tuning_checks import first_fjm_command
from ums_control.core.tuning_targets import FJMTargets, fjm_ratios
from ums_control.studies.region import REGION_LAYER_RATE, region_controller, region_in_loop


@pytest.fixture(scope="module")
def tuned_file():  # type: ignore[no-untyped-def]
    return load_scenario("fjm_tuned")


def test_a_kept_point_built_as_a_controller_is_that_point(tuned_file) -> None:  # type: ignore[no-untyped-def]
    """Its first command, switching need and layer rate are the region's."""
    scn = tuned_file.scenario
    region = model_error_region(scn, 25.0, points=30, return_points=True)
    rows = region["points"]
    assert rows.shape == (region["kept"], len(REGION_COLUMNS)) and region["kept"] > 0
    for row in rows[[0, len(rows) // 2, -1]]:
        point = dict(zip(REGION_COLUMNS, row))
        ctl = region_controller(scn.controller, row)
        built = dataclasses.replace(scn, controller=ctl)
        assert abs(first_fjm_command(built, ctl)) == pytest.approx(point["first_command"])
        assert boundary_layer(ctl)["rate"] == pytest.approx(REGION_LAYER_RATE)
        needs = [model_error(built, q)["switching_needed"] for q in ("m", "K")]
        assert max(needs) == pytest.approx(point["k"], rel=1e-12)


def test_region_in_loop_grades_each_point_as_the_tuner_would(tuned_file) -> None:  # type: ignore[no-untyped-def]
    """The counts are the runs' own: one condition's counts equal those of every kept point
    run in one batch and graded with fjm_ratios, and the best point, rerun on every
    condition, has the reported worst-case ratio and binding condition. A generous budget
    lets some points settle; none meets every target in every condition.

    The reruns share batches (a batch's cost is per step, not per run): one batch per
    disturbance kind, each run with its condition's plant, the kept points first (17 s
    of CPU here, against 28 s for a batch per condition).
    """
    duration = 6.5
    out = region_in_loop(tuned_file, 200.0, points=16, duration=duration)
    assert out["kept"] > 0 and not out["interrupted"]
    conditions = fjm_conditions()
    assert list(out["conditions"]) == [c.name for c in conditions]
    scn = tuned_file.scenario
    targets = FJMTargets(peak_effort=200.0)
    best = out["best"]
    assert best["layer_rate"] == out["layer_rate"] == REGION_LAYER_RATE
    ctl = region_controller(scn.controller, [best[c] for c in REGION_COLUMNS])
    assert ctl.alpha * (ctl.k1 + ctl.k2) / ctl.phi == pytest.approx(best["layer_rate"])
    rows = model_error_region(scn, 200.0, points=16, return_points=True)["points"]
    assert len(rows) == out["kept"]
    kept = [RunSpec(controller=region_controller(scn.controller, row)) for row in rows]
    rerun: dict[str, dict[str, float]] = {}  # condition name -> its target ratios
    for kind in dict.fromkeys(c.disturbance for c in conditions):
        conds = [c for c in conditions if c.disturbance == kind]
        first = kept if kind == "none" else []
        reruns = [
            RunSpec(plant=condition_params(scn.params, c) if c.plant else None, controller=ctl)
            for c in conds
        ]
        metrics = run_batch(scn, first + reruns, duration=duration, disturbance=kind).metrics
        ratios = fjm_ratios(metrics, duration, scn.run.dt, targets)
        if first:
            # one condition's counts, from every kept point run in a batch of our own
            n = len(first)
            counted = out["conditions"]["no disturbance"]
            assert counted["settled"] == int(np.sum(ratios["settling"][:n] <= 1.0)) > 0
            top = np.max([r[:n] for r in ratios.values()], axis=0)
            assert counted["meets"] == int(np.sum(top <= 1.0))
            assert counted["lost"] == int(np.sum(~(metrics["e3_max"][:n] <= 1.0)))
        for j, cond in enumerate(conds, start=len(first)):
            rerun[cond.name] = {key: float(ratio[j]) for key, ratio in ratios.items()}
    worst, binding = 0.0, ""
    for cond in conditions:  # in the conditions' order, as the first of equal ratios binds
        for key, value in rerun[cond.name].items():
            if value > worst:
                worst, binding = value, f"{cond.name}: {key}"
    assert out["meets_every_condition"] == 0
    assert best["ratio"] == pytest.approx(worst, rel=1e-12)
    assert best["binding"] == binding
    with pytest.raises(ValueError, match="vessel"):
        region_in_loop(load_scenario("usv_pbhsmc"), 25.0, points=8)


def test_the_region_command_writes_its_counts() -> None:
    """The command's JSON: counts per condition, kept points, a best point.

    2 s runs (not 6): what is checked here is the command's output, not the counts'
    values (test_region_in_loop_grades_each_point_as_the_tuner_would checks those on
    6.5 s runs); a 2 s run grades every kept point too (no settled window: every ratio
    is the finite DIVERGED penalty), ~3.6 s of CPU against ~12 s.
    """
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "ums_control.cli",
            "region",
            "fjm_tuned",
            "--points",
            "16",
            "--duration",
            "2",
            "--workers",
            "0",
            "--json",
            "-",
            "-q",
        ],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["points"] == 16 and report["duration"] == 2.0
    assert set(report["conditions"]) == {c.name for c in fjm_conditions()}
    assert report["kept"] > 0 and np.isfinite(report["best"]["ratio"])
    bad = subprocess.run(
        [sys.executable, "-m", "ums_control.cli", "region", "usv_pbhsmc", "--workers", "0"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert bad.returncode == 2 and "FJM" in bad.stderr


def test_the_region_commands_defaults_are_the_functions() -> None:
    """The CLI's defaults, typed in the parser (importing studies at parser build costs
    ~0.4 s), are region_in_loop's."""
    import argparse
    import inspect

    from ums_control.cli.parser import build_parser
    from ums_control.studies.region import REGION_CHUNK

    args = build_parser().parse_args(["region"])
    defaults = inspect.signature(region_in_loop).parameters
    assert args.points == defaults["points"].default
    assert args.duration == defaults["duration"].default
    assert args.scenario == "fjm_tuned" and args.peak == 25.0
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert f"at most {REGION_CHUNK}" in " ".join(sub.choices["region"].format_help().split())
