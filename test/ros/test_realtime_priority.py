"""``realtime_priority``: SCHED_FIFO for the loop nodes, a warning when refused.

The node processes are real (``python -m ums_control.ros.plant_node``, realtime mode,
no peers); the scheduling policy of every thread is read from the kernel.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from _procs import REPO, child_env, message_lines

from ums_control.config import ConfigError
from ums_control.system import nodes as system


def _fifo_permitted() -> bool:
    """Whether this machine lets an unprivileged-by-default child use SCHED_FIFO."""
    code = (
        "import os\n"
        "try:\n"
        "    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))\n"
        "except OSError:\n"
        "    raise SystemExit(1)\n"
    )
    return subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


def test_prepare_run_sets_the_priority_of_the_loop_nodes_only(tmp_path: Path) -> None:
    plan = system.prepare_run("fjm_pbsmo_pbhsmc", tmp_path, mode="realtime", realtime_priority=42)
    doc = yaml.safe_load(plan.params_file.read_text(encoding="utf-8"))
    for node in ("plant", "observer", "controller"):
        assert doc[f"/**/{node}"]["ros__parameters"]["realtime_priority"] == 42
    assert "realtime_priority" not in doc["/**/recorder"]["ros__parameters"]
    plain = system.prepare_run("fjm_pbsmo_pbhsmc", tmp_path, mode="realtime")
    doc = yaml.safe_load(plain.params_file.read_text(encoding="utf-8"))
    assert all("realtime_priority" not in sec["ros__parameters"] for sec in doc.values())
    with pytest.raises(ConfigError, match="realtime_priority"):
        system.prepare_run("fjm_pbsmo_pbhsmc", tmp_path, mode="realtime", realtime_priority=100)


def _start_plant(tmp_path: Path, priority: int) -> subprocess.Popen[str]:
    doc = yaml.safe_load((REPO / "config" / "fjm_pbsmo_pbhsmc.yaml").read_text(encoding="utf-8"))
    doc["/**"]["ros__parameters"]["rate"] = 100.0
    doc["/**/plant"]["ros__parameters"].update(mode="realtime", realtime_priority=priority)
    params = tmp_path / f"plant_{priority}.yaml"
    params.write_text(yaml.safe_dump(doc), encoding="utf-8")
    cmd = [sys.executable, "-m", "ums_control.ros.plant_node", "--ros-args", "--params-file"]
    return subprocess.Popen(
        [*cmd, str(params)],
        cwd=REPO,
        env=child_env(tmp_path),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _policies(pid: int) -> set[int]:
    out = set()
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            out.add(os.sched_getscheduler(int(tid)))
        except OSError:
            continue
    return out


@pytest.mark.ros
def test_plant_process_runs_sched_fifo_or_warns(tmp_path: Path) -> None:
    proc = _start_plant(tmp_path, 20)
    try:
        deadline = time.monotonic() + 20.0
        policies: set[int] = set()
        while time.monotonic() < deadline and proc.poll() is None:
            policies = _policies(proc.pid)
            if os.SCHED_FIFO in policies:
                break
            time.sleep(0.1)
        permitted = _fifo_permitted()
        if permitted:
            assert policies == {os.SCHED_FIFO}, policies  # every thread, DDS ones included
            assert os.sched_getparam(proc.pid).sched_priority == 20
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30.0)
    assert proc.returncode == 0, err
    if permitted:
        assert "realtime_priority: SCHED_FIFO 20" in err
    else:
        assert "SCHED_FIFO refused" in err


@pytest.mark.ros
def test_plant_process_keeps_the_default_scheduler_without_it(tmp_path: Path) -> None:
    proc = _start_plant(tmp_path, 0)
    try:
        time.sleep(3.0)
        assert proc.poll() is None
        assert os.SCHED_FIFO not in _policies(proc.pid)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=30.0)


@pytest.mark.ros
def test_priority_out_of_range_is_a_one_line_error(tmp_path: Path) -> None:
    proc = _start_plant(tmp_path, 100)
    _, err = proc.communicate(timeout=60.0)
    assert proc.returncode == 2, err
    lines = message_lines(err)
    assert len(lines) == 1 and "realtime_priority" in lines[0] and "99" in lines[0], err
