"""CI smoke test of ``ums-control benchmark --quick``: every part runs and produces rows.

Figures are not asserted (they depend on the machine); only that each part of
:data:`~ums_control.bench.parts.OFFLINE_PARTS` and
:data:`~ums_control.bench.parts.ROS_PARTS` produced rows and no ``*_error``, and that
the command exits 0. A broken part (the composed row of issue 25) fails here.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from _repo import REPO

from ums_control.bench.parts import OFFLINE_PARTS, ROS_PARTS


@pytest.mark.ros
def test_every_benchmark_part_produces_its_rows(tmp_path: Path, ros_env: dict[str, str]) -> None:
    out = tmp_path / "bench.json"
    proc = subprocess.run(
        [sys.executable, "-m", "ums_control.cli", "benchmark", "--quick", "--json", str(out)],
        cwd=REPO,
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    tail = (proc.stdout + proc.stderr)[-3000:]
    assert out.is_file(), tail
    parts = json.loads(out.read_text())["parts"]
    assert list(parts) == [*OFFLINE_PARTS, *ROS_PARTS], tail
    failed = {name: p for name, p in parts.items() if p["errors"] or p["rows"] <= 0}
    assert failed == {}, tail
    assert proc.returncode == 0, tail
