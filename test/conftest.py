"""Shared pytest set-up of ums_control (generic: every test module may rely on it).

Set at import, before any test imports rclpy, for this process and every process a
test starts (they inherit ``os.environ``):

* ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` — no DDS traffic leaves the machine;
* ``ROS_DOMAIN_ID`` — unique per test process (xdist worker index and pid), so
  ``pytest -n 2`` workers and concurrent test runs do not see each other;
* ``ROS_LOG_DIR`` — a temporary directory, removed at exit;
* ``AMENT_PREFIX_PATH`` — includes the venv (``sys.prefix``): the PyPI ROS wheels
  leave it unset, and ament-index lookups (``ros2 run``-style, config lookup) need it;
* ``MPLBACKEND=Agg`` — no display.

Tests marked ``ros`` are skipped when rclpy cannot be imported. Fixtures:
``ros_domain_id`` (int) and ``ros_env`` (a copy of the environment for subprocesses,
with the repository on ``PYTHONPATH``).
"""

from __future__ import annotations

import atexit
import os
import shutil
import sys
import tempfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def _worker_index() -> int:
    wid = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
    digits = "".join(c for c in wid if c.isdigit())
    return int(digits) if digits else 0


def _domain_id() -> int:
    """A ROS domain in 1..232, distinct for the xdist workers of one run.

    Domains 1..232 (0 is the default others may use); the worker index selects the
    residue modulo 8 and the pid spreads concurrent runs over the rest.
    """
    worker = _worker_index() % 8
    slot = (os.getpid() // 7) % 29  # 29 * 8 = 232
    return 1 + slot * 8 + worker


def _setup_environment() -> None:
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    # Computed in every process (xdist workers inherit the controller's environment).
    os.environ["ROS_DOMAIN_ID"] = str(_domain_id())
    log_dir = tempfile.mkdtemp(prefix="ums_ros_log_")
    os.environ["ROS_LOG_DIR"] = log_dir
    atexit.register(shutil.rmtree, log_dir, True)
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if sys.prefix not in prefixes:
        prefixes.append(sys.prefix)
    os.environ["AMENT_PREFIX_PATH"] = os.pathsep.join(prefixes)
    os.environ["MPLBACKEND"] = "Agg"


_setup_environment()


def _have_rclpy() -> bool:
    try:
        import rclpy  # noqa: F401
    except ImportError:
        return False
    return True


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Skip ``ros`` tests when rclpy is missing."""
    if _have_rclpy():
        return
    skip = pytest.mark.skip(reason="rclpy is not importable (no ROS 2 Jazzy)")
    for item in items:
        if "ros" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session")
def ros_domain_id() -> int:
    """The ROS domain of this test process."""
    return int(os.environ["ROS_DOMAIN_ID"])


@pytest.fixture()
def ros_env() -> dict[str, str]:
    """Environment for subprocesses: this process's, with the repository importable."""
    env = dict(os.environ)
    path = [str(REPO), *[p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]]
    env["PYTHONPATH"] = os.pathsep.join(path)
    env["PYTHONUNBUFFERED"] = "1"
    return env
