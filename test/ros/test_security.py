"""ROS 2 security (SROS2) with the Fast DDS of the PyPI wheels: it fails closed.

The wheels' Fast DDS is built without the security plugins, so SROS2 cannot be
enabled. What matters for a robot is that asking for security never silently runs
without it: with ``ROS_SECURITY_ENABLE=true`` a node refuses to start, with the
exact reason :data:`NO_SECURITY` — a bare rclpy node and our controller node alike.
The reason is asserted word for word: a Fast DDS *with* security would refuse the
empty test enclave too, for another reason (no certificates), so a future wheel with
security support fails this test and is noticed.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from _repo import REPO

pytest.importorskip("rclpy")

pytestmark = pytest.mark.ros

NO_SECURITY = "This Fast DDS version doesn't have the security libraries"
"""Fast DDS's refusal (``participant.cpp``) when security is asked of a build without it."""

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


def _secure_env(tmp_path: Path, strategy: str) -> dict[str, str]:
    (tmp_path / "enclaves" / "ums_control").mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    env.update(
        ROS_SECURITY_KEYSTORE=str(tmp_path),
        ROS_SECURITY_ENABLE="true",
        ROS_SECURITY_STRATEGY=strategy,
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        ROS_LOG_DIR=str(tmp_path / "log"),
        PYTHONPATH=os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])),
    )
    return env


@pytest.mark.parametrize("strategy", ["Enforce", "Permissive"])
def test_security_requested_means_no_insecure_node(tmp_path: Path, strategy: str) -> None:
    proc = subprocess.run(
        [sys.executable, "-c", PROBE],
        env=_secure_env(tmp_path, strategy),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.stdout.strip() == f"REFUSED: error creating node: {NO_SECURITY}", (
        proc.stdout + proc.stderr
    )


def test_our_node_refuses_to_start_without_security(tmp_path: Path) -> None:
    """controller_node with security requested: exits non-zero, naming the reason."""
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "ums_control.ros.controller_node",
            "--ros-args",
            "--params-file",
            str(REPO / "config" / "fjm_pbsmo_pbhsmc.yaml"),
            "--enclave",
            "/ums_control",
        ],
        env=_secure_env(tmp_path, "Enforce"),
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode not in (0, None), proc.stdout + proc.stderr
    assert NO_SECURITY in proc.stderr, proc.stderr


def test_without_security_the_node_starts(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if not k.startswith("ROS_SECURITY")}
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_LOG_DIR=str(tmp_path / "log"))
    proc = subprocess.run(
        [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=60
    )
    assert proc.stdout.strip() == "STARTED", proc.stdout + proc.stderr
