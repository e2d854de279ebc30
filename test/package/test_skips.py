"""The suite cannot go green by skipping: unlisted skips fail the run (test/conftest.py).

Each case runs pytest in a child process on a small test file next to a copy of our
conftest, as ``make test`` runs it (``-rs``; once with ``-n 2``, since CI uses xdist).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from _repo import SUPPORT, TEST

CASES = """
import pytest

def test_runs():
    assert True

def test_unlisted_skip():
    pytest.skip("rclpy is not importable (no ROS 2 Jazzy)")

@pytest.mark.skipif(True, reason="rclpy not installed")
def test_unlisted_skip_marker():
    pass

@pytest.mark.skip(reason="launch_ros is not importable")
def test_allowed_skip():
    pass

@pytest.mark.xfail(reason="a known failure is not a skip")
def test_xfail():
    assert False
"""

MODULE_SKIP = """
import pytest

pytest.importorskip("ums_no_such_module")

def test_never_collected():
    pass
"""


def _pytest(tmp_path: Path, *args: str, allow: bool = False) -> subprocess.CompletedProcess[str]:
    # conftest puts support/ on sys.path: its domain from _procs, its shared directory
    # from _demo_bags, the repository root from _repo
    shutil.copy(TEST / "conftest.py", tmp_path / "conftest.py")
    (tmp_path / "support").mkdir()
    for name in ("_procs.py", "_demo_bags.py", "_repo.py"):
        shutil.copy(SUPPORT / name, tmp_path / "support" / name)
    env = {k: v for k, v in os.environ.items() if k != "UMS_ALLOW_SKIPS"}
    if allow:
        env["UMS_ALLOW_SKIPS"] = "1"
    return subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider", *args],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.parametrize("workers", [[], ["-n", "2"]], ids=["serial", "xdist"])
def test_an_unlisted_skip_fails_the_run(tmp_path: Path, workers: list[str]) -> None:
    (tmp_path / "test_cases.py").write_text(CASES, encoding="utf-8")
    p = _pytest(tmp_path, *workers, "test_cases.py")
    out = p.stdout + p.stderr
    assert p.returncode == 1, out
    assert "not on ALLOWED_SKIPS" in out and "rclpy is not importable" in out, out
    assert "1 failed, 1 passed, 1 skipped, 1 xfailed, 1 error" in out, out  # skip in setup
    assert "SKIPPED" in out and "launch_ros is not importable" in out, out  # -rs


def test_a_module_level_importorskip_fails_the_run(tmp_path: Path) -> None:
    (tmp_path / "test_module.py").write_text(MODULE_SKIP, encoding="utf-8")
    p = _pytest(tmp_path, "test_module.py")
    out = p.stdout + p.stderr
    assert p.returncode != 0, out
    assert "not on ALLOWED_SKIPS" in out and "ums_no_such_module" in out, out


def test_ums_allow_skips_lets_them_pass(tmp_path: Path) -> None:
    (tmp_path / "test_cases.py").write_text(CASES, encoding="utf-8")
    (tmp_path / "test_module.py").write_text(MODULE_SKIP, encoding="utf-8")
    p = _pytest(tmp_path, "test_cases.py", "test_module.py", allow=True)
    out = p.stdout + p.stderr
    assert p.returncode == 0, out
    assert "1 passed, 4 skipped, 1 xfailed" in out, out
