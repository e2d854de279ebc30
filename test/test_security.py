"""ROS 2 security (SROS2) with the Fast DDS of the PyPI wheels: it fails closed.

The wheels' Fast DDS is built without the security plugins, so SROS2 cannot be
enabled. What matters for a robot is that asking for security never silently runs
without it: with ``ROS_SECURITY_ENABLE=true`` a node refuses to start. This test
records that behaviour so a future wheel with security support is noticed.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

pytestmark = pytest.mark.ros

PROBE = textwrap.dedent(
    """
    import rclpy
    rclpy.init(args=["--ros-args", "--enclave", "/ums_control"])
    try:
        rclpy.create_node("security_probe")
    except Exception as exc:
        print("REFUSED:", str(exc).splitlines()[0])
    else:
        print("STARTED")
    """
)


@pytest.mark.parametrize("strategy", ["Enforce", "Permissive"])
def test_security_requested_means_no_insecure_node(tmp_path: Path, strategy: str) -> None:
    (tmp_path / "enclaves" / "ums_control").mkdir(parents=True)
    env = dict(os.environ)
    env.update(
        ROS_SECURITY_KEYSTORE=str(tmp_path),
        ROS_SECURITY_ENABLE="true",
        ROS_SECURITY_STRATEGY=strategy,
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        ROS_LOG_DIR=str(tmp_path / "log"),
    )
    proc = subprocess.run(
        [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=60
    )
    assert "REFUSED:" in proc.stdout, proc.stdout + proc.stderr
    assert "security" in proc.stdout.lower()
    assert "STARTED" not in proc.stdout


def test_without_security_the_node_starts(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if not k.startswith("ROS_SECURITY")}
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_LOG_DIR=str(tmp_path / "log"))
    proc = subprocess.run(
        [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=60
    )
    assert "STARTED" in proc.stdout, proc.stdout + proc.stderr
