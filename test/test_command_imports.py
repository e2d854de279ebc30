"""Each command imports what it uses: ``simulate --json`` loads no plotting, bags or ROS.

The commands run as a user types them, ``python -X importtime -m ums_control.cli ...``
in a fresh process; the interpreter's import log (stderr) names every module imported.
``report`` of an ``.npz`` run, which draws figures, shows matplotlib in the same log, so
the check can fail.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
HEAVY = ("matplotlib", "rosbags", "mcap", "mcap_ros2", "rclpy", "distributed", "dask", "scipy")


def imported(*args: str, cwd: Path = REPO) -> set[str]:
    """Top-level packages the command ``ums-control ARGS`` imports (it must succeed)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    proc = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "ums_control.cli", *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
        timeout=300,
        check=False,
    )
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
        ("check-gains", "fjm_pbsmo_pbhsmc", "--json", "-"),
        ("scenarios",),
    ],
    ids=["simulate-fjm", "simulate-usv", "check-gains", "scenarios"],
)
def test_offline_commands_import_nothing_heavy(args: tuple[str, ...]) -> None:
    assert sorted(imported(*args) & set(HEAVY)) == []


def test_a_command_that_draws_imports_matplotlib(tmp_path: Path) -> None:
    run = tmp_path / "run.npz"
    imported("simulate", "fjm_pbsmo_pbhsmc", "--duration", "0.2", "--out", str(run), "-q")
    names = imported("report", str(run), "--out", str(tmp_path / "report"))
    assert "matplotlib" in names
    assert not {"rosbags", "rclpy"} & names  # an .npz run needs no bag reader
