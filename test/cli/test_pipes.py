"""Output piped into a reader that stops early (``ums-control scenarios | head -1``).

A closed pipe is not an error of ours: the command stops writing, prints no traceback and
exits with 141 (128 + SIGPIPE, what a C tool killed by SIGPIPE reports to the shell).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from _procs import child_env

BIN = Path(sys.executable).parent


def _into_a_closed_pipe(argv: list[str], tmp: Path) -> subprocess.CompletedProcess[str]:
    """Run ``argv`` with its stdout a pipe whose reading end is already closed."""
    p = subprocess.Popen(
        argv,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=child_env(tmp),
        cwd=tmp,
    )
    assert p.stdout is not None and p.stderr is not None
    p.stdout.close()  # the reader is gone before the first line is written
    err = p.stderr.read()
    return subprocess.CompletedProcess(argv, p.wait(timeout=120), "", err)


@pytest.mark.parametrize(
    "argv",
    [
        ["ums-control", "scenarios"],
        ["ums-control", "check-gains", "fjm_pbsmo_pbhsmc"],
    ],
    ids=["scenarios", "check-gains"],
)
def test_the_command_line_stops_quietly(argv: list[str], tmp_path: Path) -> None:
    res = _into_a_closed_pipe([str(BIN / argv[0]), *argv[1:]], tmp_path)
    assert "Traceback" not in res.stderr and "Exception ignored" not in res.stderr, res.stderr
    assert res.returncode == 141, (res.returncode, res.stderr)


def test_a_node_help_stops_quietly(tmp_path: Path) -> None:
    pytest.importorskip("rclpy")
    res = _into_a_closed_pipe([str(BIN / "ums-plant-node"), "--help"], tmp_path)
    assert "Traceback" not in res.stderr and "Exception ignored" not in res.stderr, res.stderr
    assert res.returncode == 141, (res.returncode, res.stderr)
