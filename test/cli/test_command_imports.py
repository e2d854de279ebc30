"""Each command imports what it uses: ``simulate --json`` loads no plotting, bags or ROS.

The commands run as a user types them, ``python -X importtime -m ums_control.cli ...``
in a fresh process; the interpreter's import log (stderr) names every module imported.
``report`` of an ``.npz`` run, which draws figures, shows matplotlib in the same log, so
the check can fail.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from _procs import REPO, child_env

HEAVY = ("matplotlib", "rosbags", "mcap", "mcap_ros2", "rclpy", "distributed", "dask", "scipy")


def imported(tmp: Path, *args: str) -> set[str]:
    """Top-level packages the command ``ums-control ARGS`` imports (it must succeed)."""
    cmd = [sys.executable, "-X", "importtime", "-m", "ums_control.cli", *args]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=child_env(tmp), cwd=REPO)
    assert proc.returncode == 0, proc.stderr[-2000:]
    names = set()
    for line in proc.stderr.splitlines():
        if line.startswith("import time:") and "|" in line:
            names.add(line.rsplit("|", 1)[1].strip().split(".")[0])
    assert "ums_control" in names and "numpy" in names, sorted(names)  # the log was read
    return names


@pytest.mark.parametrize(
    "args",
    [
        ("simulate", "fjm_pbsmo_pbhsmc", "--duration", "0.05", "--json", "-", "-q"),
        ("simulate", "usv_pbhsmc", "--duration", "0.05", "--json", "-", "-q"),
        ("check-gains", "fjm_tuned", "--json", "-"),  # PASS: exit 0 (FAIL exits 1)
        ("scenarios",),
    ],
    ids=["simulate-fjm", "simulate-usv", "check-gains", "scenarios"],
)
def test_offline_commands_import_nothing_heavy(tmp_path: Path, args: tuple[str, ...]) -> None:
    assert sorted(imported(tmp_path, *args) & set(HEAVY)) == []


def test_a_command_that_draws_imports_matplotlib(tmp_path: Path) -> None:
    run = tmp_path / "run.npz"
    imported(tmp_path, "simulate", "fjm_pbsmo_pbhsmc", "--duration", "0.2", "--out", str(run))
    names = imported(tmp_path, "report", str(run), "--out", str(tmp_path / "report"))
    assert "matplotlib" in names
    assert not {"rosbags", "rclpy"} & names  # an .npz run needs no bag reader
