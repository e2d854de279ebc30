"""Child processes for the tests: isolated ROS environment, concurrent runs, stderr lines.

Shared by the test modules that start ``ums-control`` or node processes and check what
they print (bad parameter files, bad bags).
"""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
_DOMAINS = itertools.count()


def domain_id() -> int:
    """A fresh ROS_DOMAIN_ID (100..231) for each process this test process starts."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")[2:]
    n = int(worker) if worker.isdigit() else 0
    return 100 + (os.getpid() * 19 + n * 47 + next(_DOMAINS) * 3) % 132


def child_env(tmp: Path) -> dict[str, str]:
    """Environment of a child: localhost discovery, own domain and log dir, this repo."""
    env = dict(os.environ)
    env.update(
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        ROS_DOMAIN_ID=str(domain_id()),
        ROS_LOG_DIR=str(tmp / "ros_log"),
        PYTHONPATH=os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")])),
        MPLBACKEND="Agg",
        PYTHONUNBUFFERED="1",
    )
    return env


def run_many(
    cmds: Mapping[str, list[str]], tmp: Path, timeout: float = 60.0
) -> dict[str, subprocess.CompletedProcess[str]]:
    """Run the commands concurrently (each with its own domain id and log dir)."""
    procs = {}
    for name, cmd in cmds.items():
        (tmp / name).mkdir(parents=True, exist_ok=True)
        procs[name] = subprocess.Popen(
            cmd,
            cwd=REPO,
            env=child_env(tmp / name),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
    out = {}
    deadline = time.monotonic() + timeout
    for name, p in procs.items():
        try:
            so, se = p.communicate(timeout=max(1.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            so, se = p.communicate()
            se += "\n<killed: timeout>"
        out[name] = subprocess.CompletedProcess(p.args, p.returncode, so, se)
    return out


def message_lines(stderr: str) -> list[str]:
    """stderr without ROS log lines (``[INFO] [...]`` etc.) and blank lines."""
    return [ln for ln in stderr.splitlines() if ln.strip() and not ln.startswith("[")]


def stop_processes(procs: Sequence[subprocess.Popen[Any]], timeout: float = 20.0) -> None:
    """SIGINT every live process, wait for each (``timeout`` s), then SIGKILL what is left."""
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
