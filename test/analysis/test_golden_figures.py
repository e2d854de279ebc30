"""The paper's figures, drawn from full-length runs, equal the committed PNGs byte for byte.

``make figures`` runs ``ums-control simulate`` of the three paper scenarios with their
files' own durations and ``ums-control report`` of the two FJM runs and of the USV run;
this test does the same into a temporary directory and compares every ``fig*.png``
written with ``resource/figures/`` (the golden FJM and USV figures). A change of the
simulation that moves a curve by a pixel, or of the drawing, shows here (a change below a
pixel does not: the lock-step and batch tests compare the signals themselves).
test_make_figures.py checks the names ``make figures`` writes with short runs.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from _repo import REPO

FIGURES = REPO / "resource" / "figures"
SCENARIOS = ("fjm_smo_hsmc", "fjm_pbsmo_pbhsmc", "usv_pbhsmc")

pytestmark = pytest.mark.slow


def _cli(*argv: str) -> None:
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    cmd = [sys.executable, "-m", "ums_control.cli", *argv]
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=REPO, check=False)
    assert p.returncode == 0, p.stdout + p.stderr


def test_full_runs_draw_exactly_the_committed_figures(tmp_path: Path) -> None:
    for s in SCENARIOS:
        _cli("simulate", s, "-q", "--out", str(tmp_path / f"{s}.npz"))
    fjm = [str(tmp_path / f"{s}.npz") for s in SCENARIOS[:2]]
    _cli("report", *fjm, "--out", str(tmp_path / "fjm"))
    _cli("report", str(tmp_path / "usv_pbhsmc.npz"), "--out", str(tmp_path / "usv"))
    drawn = {p.name: p for d in ("fjm", "usv") for p in (tmp_path / d).glob("fig*.png")}
    golden = {p.name: p for p in FIGURES.glob("fig*.png")}
    assert sorted(drawn) == sorted(golden)
    differ = [n for n in sorted(golden) if drawn[n].read_bytes() != golden[n].read_bytes()]
    assert differ == [], f"figures differ from {FIGURES}: {differ}"
