"""The control core and the config layer never import rclpy (checked in a fresh process)."""

from __future__ import annotations

import json
import os
import pkgutil
import subprocess
import sys

import pytest
from _repo import REPO

import ums_control.core

ROOT = REPO
CORE_MODULES = sorted(
    f"ums_control.core.{m.name}" for m in pkgutil.iter_modules(ums_control.core.__path__)
)

PROBE = """
import importlib, json, sys
mods = sys.argv[1:]
for m in mods:
    importlib.import_module(m)
bad = sorted(n for n in sys.modules if n == "rclpy" or n.startswith(("rclpy.", "rclpy_")))
ros = sorted(n for n in sys.modules if n.split(".")[0] in ("rclpy", "rosbag2_py", "rcl"))
print(json.dumps({"rclpy": bad, "ros": ros, "loaded": [m for m in mods if m in sys.modules]}))
"""


def _probe(modules: list[str]) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    out = subprocess.run(
        [sys.executable, "-c", PROBE, *modules],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
        timeout=60,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_core_modules_found() -> None:
    for m in ("fjm", "usv", "observers", "controllers", "simulate", "metrics", "scenario"):
        assert f"ums_control.core.{m}" in CORE_MODULES


def test_core_config_metrics_do_not_import_rclpy() -> None:
    mods = ["ums_control", "ums_control.core", *CORE_MODULES, "ums_control.config"]
    res = _probe(mods)
    assert res["loaded"] == mods
    assert res["rclpy"] == [], res
    assert res["ros"] == [], res


@pytest.mark.parametrize("module", ["ums_control.config", "ums_control.core.metrics"])
def test_module_alone_does_not_import_rclpy(module: str) -> None:
    res = _probe([module])
    assert res["rclpy"] == [], (module, res)


def test_probe_detects_rclpy_when_present() -> None:
    """The probe is able to fail: a module that does import rclpy is reported."""
    try:
        import rclpy  # noqa: F401
    except ImportError:
        pytest.skip("rclpy not installed")
    res = _probe(["rclpy"])
    assert "rclpy" in res["rclpy"]
