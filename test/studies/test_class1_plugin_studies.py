"""Studies of a class-(1) plug-in (issue 27): ``ums-control sweep`` and ``montecarlo``.

The plug-in of ``test/support/plugin_package`` (the two-mass benchmark as code) runs in
a study as its expression file (``config/twomass_pbsmo_pbhsmc.yaml``) does: each in a
child process that finds the plug-in only through its installed distribution, on Dask
worker processes, a sweep over a constant of the true plant (``--vary plant.k``) and a
Monte Carlo over disturbance seeds; every run's metrics equal the expression file's to
rounding (hand-written numpy against lambdified SymPy).
"""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _plugin import SCENARIO, child_env, install_plugin
from _repo import REPO

EXPRESSIONS = REPO / "config" / "twomass_pbsmo_pbhsmc.yaml"
DURATION = "6"
"""Simulated time [s]: past the metrics' 5 s window start, so e3_rms is finite."""
STUDIES = {
    "sweep": ["--vary", "plant.k=±20%", "--points", "3"],
    "montecarlo": ["--seeds", "3", "--disturbance", "uniform"],
}


def _study(kind: str, scenario: Path, out: Path, env: dict[str, str]) -> list[dict[str, str]]:
    proc = subprocess.run(
        [sys.executable, "-m", "ums_control.cli", kind, str(scenario), *STUDIES[kind],
         "--duration", DURATION, "--workers", "2", "--no-figures", "-q", "--out", str(out)],
        env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    with (out / "runs.csv").open(encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.parametrize("kind", sorted(STUDIES))
def test_a_study_runs_a_plugin_as_its_expression_file(tmp_path: Path, kind: str) -> None:
    env = child_env(install_plugin(tmp_path / "site"))
    code = _study(kind, SCENARIO, tmp_path / "code", env)
    expr = _study(kind, EXPRESSIONS, tmp_path / "expr", env)
    assert len(code) == len(expr) == 3
    assert all(r["finished"] == "1" for r in code)
    e3 = [float(r["e3_rms"]) for r in code]
    assert all(np.isfinite(e3)) and max(e3) > 0.0
    if kind == "sweep":  # the drawn stiffness reached the plant: the runs differ
        assert [r["plant.k"] for r in code] == [r["plant.k"] for r in expr]
        assert len(set(e3)) == 3
    for a, b in zip(code, expr):
        for key in ("e3_rms", "iae", "peak_effort", "effort_tv", "observer_rms_q_l"):
            np.testing.assert_allclose(float(a[key]), float(b[key]), rtol=1e-9, err_msg=key)
