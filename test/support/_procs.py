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

from _repo import REPO

DOMAIN_LANES = 8
"""xdist workers get disjoint domain lanes: worker ``i`` uses the domains ≡ 1 + i (mod 8)."""
DOMAIN_SLOTS = 29
"""Domains per lane: 1 + 8·28 + 7 = 232, the highest domain Fast DDS' ports allow."""
_CHILDREN = itertools.count()


def worker_index() -> int:
    """This process's xdist worker index (``gw3`` → 3; 0 outside xdist)."""
    digits = "".join(c for c in os.environ.get("PYTEST_XDIST_WORKER", "gw0") if c.isdigit())
    return int(digits) if digits else 0


def lane_domain(worker: int, slot: int) -> int:
    """Domain ``slot`` of ``worker``'s lane (both taken modulo the lane sizes)."""
    return 1 + (slot % DOMAIN_SLOTS) * DOMAIN_LANES + worker % DOMAIN_LANES


def own_slot(pid: int) -> int:
    """The lane slot of a test process's own domain (the pid spreads concurrent runs)."""
    return (pid // 7) % DOMAIN_SLOTS


def own_domain(worker: int | None = None, pid: int | None = None) -> int:
    """The ROS domain of a test process (conftest.py sets it as ``ROS_DOMAIN_ID``)."""
    w = worker_index() if worker is None else worker
    return lane_domain(w, own_slot(os.getpid() if pid is None else pid))


def child_domain(worker: int, pid: int, n: int) -> int:
    """The ``n``-th fresh domain a test process hands out: the other 28 slots of its lane,
    in turn, never its own."""
    return lane_domain(worker, own_slot(pid) + 1 + n % (DOMAIN_SLOTS - 1))


def domain_id() -> int:
    """A fresh ROS_DOMAIN_ID for a process this test process starts (or a ROS context it
    opens): in this worker's lane, so no other worker's process can share it.

    Before, the children's domains were drawn from 100..231 whatever the worker, and a
    child of one worker could land on another worker's own domain: a fresh-clone CI run
    recorded the 301 samples of another worker's 0.3 s demo into three of test_launcher's
    bags (2302 messages per topic against 2001).
    """
    return child_domain(worker_index(), os.getpid(), next(_CHILDREN))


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


def start_nodes(
    names: Sequence[str], params: str, env: Mapping[str, str], logs_dir: Path
) -> tuple[list[subprocess.Popen[bytes]], dict[str, Path]]:
    """``python -m ums_control.ros.<name>_node --ros-args --params-file params`` for each
    name, stdout and stderr into ``logs_dir/<name>.log``; returns the processes and logs."""
    import sys

    procs, logs = [], {}
    for name in names:
        logs[name] = logs_dir / f"{name}.log"
        procs.append(
            subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    f"ums_control.ros.{name}_node",
                    "--ros-args",
                    "--params-file",
                    params,
                ],
                env=dict(env),
                stdout=logs[name].open("wb"),
                stderr=subprocess.STDOUT,
            )  # fmt: skip
        )
    return procs, logs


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
