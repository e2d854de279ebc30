"""Shared pytest set-up of ums_control (generic: every test module may rely on it).

The tree is laid out like the package (docs/development.md): ``core/`` (numpy only,
``make check``), ``ros/``, ``bag/``, ``analysis/``, ``studies/``, ``cli/``, ``docs/``,
``package/``; the helpers are in ``support/``, which this file puts on ``sys.path``
(there are no ``__init__.py`` files: every basename in the tree is unique).

Set at import, before any test imports rclpy, for this process and every process a
test starts (they inherit ``os.environ``):

* ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` — no DDS traffic leaves the machine;
* ``ROS_DOMAIN_ID`` — unique per test process (``_procs.own_domain``): each xdist
  worker has its own lane of domains, the pid picks one in it, and the fresh domains
  the worker's tests hand out (``_procs.domain_id``) are the other ones of the same
  lane, so ``pytest -n 2`` workers never see each other (concurrent test runs are
  spread by the pid);
* ``ROS_LOG_DIR`` — a temporary directory, removed at exit;
* ``AMENT_PREFIX_PATH`` — includes the venv (``sys.prefix``): the PyPI ROS wheels
  leave it unset, and ament-index lookups (``ros2 run``-style, config lookup) need it;
* ``MPLBACKEND=Agg`` — no display;
* ``UMS_TEST_SHARED`` — a directory every process of the session shares (made by the
  controller, inherited by the xdist workers, removed at exit): session-wide fixtures
  such as ``_demo_bags.demo_bag`` are made there once, under a file lock.

Tests marked ``ros`` are skipped when rclpy cannot be imported, and **a skip fails
the run** unless its reason is on :data:`ALLOWED_SKIPS` (so a CI without rclpy cannot
go green with the ROS half of the suite skipped): every other skip, also a module's
``importorskip``, is reported as an error saying so. ``UMS_ALLOW_SKIPS=1`` turns the
check off, for a developer without ROS. ``make test`` runs pytest with ``-rs``, which
lists the reasons of the skips that remain. Fixtures: ``ros_domain_id`` (int) and
``ros_env`` (a copy of the environment for subprocesses, with the repository on
``PYTHONPATH``).
"""

from __future__ import annotations

import atexit
import os
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Final

import pytest

SUPPORT = Path(__file__).resolve().parent / "support"
"""The helpers (``_procs``, ``_scenarios``, ``_demo_bags``, ...): importable by basename."""
if str(SUPPORT) not in sys.path:
    sys.path.insert(0, str(SUPPORT))

from _demo_bags import make_shared_dir  # noqa: E402
from _procs import own_domain  # noqa: E402
from _repo import REPO  # noqa: E402


def _setup_environment() -> None:
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    # Computed in every process (xdist workers inherit the controller's environment).
    os.environ["ROS_DOMAIN_ID"] = str(own_domain())
    log_dir = tempfile.mkdtemp(prefix="ums_ros_log_")
    os.environ["ROS_LOG_DIR"] = log_dir
    atexit.register(shutil.rmtree, log_dir, True)
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if sys.prefix not in prefixes:
        prefixes.append(sys.prefix)
    os.environ["AMENT_PREFIX_PATH"] = os.pathsep.join(prefixes)
    os.environ["MPLBACKEND"] = "Agg"
    make_shared_dir()  # before xdist starts its workers: they inherit it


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


# --------------------------------------------------------------------------- skips

ALLOWED_SKIPS: Final = (
    # launch_ros is not on PyPI: the launch-file test runs only on a full Jazzy install
    # (CI checks the launch file's node table against the launcher's without it).
    "launch_ros is not importable",
    # test_launcher's domain probe needs a UDP port that another process on this shared
    # machine may hold; the probe is still tested on a port it could bind.
    "port already in use",
)
"""Substrings of the only skip reasons that do not fail the run, each with its why."""
ALLOW_SKIPS_ENV: Final = "UMS_ALLOW_SKIPS"
"""Set to 1 to let every skip pass (a developer machine without ROS)."""


def _skip_reason(report: pytest.CollectReport | pytest.TestReport) -> str:
    longrepr = report.longrepr
    if isinstance(longrepr, tuple) and len(longrepr) == 3:  # (path, line, "Skipped: ...")
        return str(longrepr[2])
    return str(longrepr)


def _refuse_unlisted_skip(report: pytest.CollectReport | pytest.TestReport) -> None:
    """Turn a skip whose reason is not on ALLOWED_SKIPS into a failure (in place)."""
    if not report.skipped or hasattr(report, "wasxfail"):
        return
    if os.environ.get(ALLOW_SKIPS_ENV) == "1":
        return
    reason = _skip_reason(report)
    if any(allowed in reason for allowed in ALLOWED_SKIPS):
        return
    report.outcome = "failed"
    report.longrepr = (
        f"skipped for a reason not on ALLOWED_SKIPS in test/conftest.py: {reason!r}. "
        f"Fix the environment, list the reason there with a comment, or set "
        f"{ALLOW_SKIPS_ENV}=1 to allow every skip (a machine without ROS)."
    )


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> object:
    """Skips of a test (markers, ``pytest.skip``, ``importorskip`` in a test)."""
    outcome = yield
    _refuse_unlisted_skip(outcome.get_result())  # type: ignore[attr-defined]
    return None


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector: pytest.Collector) -> object:
    """Skips of a whole module (``pytest.importorskip`` at import)."""
    outcome = yield
    _refuse_unlisted_skip(outcome.get_result())  # type: ignore[attr-defined]
    return None


# --------------------------------------------------------------------------- fixtures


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


def pytest_configure(config: pytest.Config) -> None:
    """``UMS_TEST_CPU=FILE``: record every test's CPU time there (``_cpu_per_test``)."""
    if os.environ.get("UMS_TEST_CPU"):
        import _cpu_per_test

        config.pluginmanager.register(_cpu_per_test, "ums_cpu_per_test")
