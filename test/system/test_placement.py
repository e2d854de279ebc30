"""Where the node processes run: ``run --cpus``, ``--recorder-cpus``, ``--nice``,
``--recorder-nice`` (docs/ros.md, "Real-time scheduling").

The node table carries each process's CPU affinity and niceness; a process started from it
(:func:`ums_control.system.processes.start_process`, the launcher's own start) has them
from its first instruction on; values a process could not get are refused in one line
before anything starts.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import pytest

from ums_control.cli import args as num
from ums_control.config import ConfigError
from ums_control.system import nodes as system
from ums_control.system.processes import check_cpus, start_process

PROBE = """import os, sys
print(os.getpriority(os.PRIO_PROCESS, 0), sorted(os.sched_getaffinity(0)), flush=True)
"""


def test_the_node_table_places_the_loop_and_the_recorder_apart(tmp_path: Path) -> None:
    cpu = min(os.sched_getaffinity(0))
    plan = system.prepare_run(
        "fjm_pbsmo_pbhsmc",
        tmp_path,
        mode="realtime",
        fuse=True,
        loop_cpus=(cpu,),
        recorder_nice=10,
        loop_nice=0,
    )
    placed = {n.name: (n.cpus, n.nice) for n in plan.nodes}
    assert placed == {"recorder": ((), 10), "controller": ((cpu,), 0), "plant": ((cpu,), 0)}
    plain = system.prepare_run("fjm_pbsmo_pbhsmc", tmp_path / "..", mode="realtime")
    assert {(n.cpus, n.nice) for n in plain.nodes} == {((), 0)}
    assert "cpus" not in plain.nodes[0].as_dict()  # the launch file's table is unchanged


def test_a_started_process_has_its_affinity_and_niceness(tmp_path: Path) -> None:
    (tmp_path / "placement_probe.py").write_text(PROBE, encoding="utf-8")
    cpu = max(os.sched_getaffinity(0))
    spec = system.NodeLaunch("probe", "placement_probe", "", "", (), cpus=(cpu,), nice=7)
    env = dict(os.environ, PYTHONPATH=str(tmp_path))
    proc = start_process(spec, tmp_path, env)
    assert proc.proc.wait(timeout=60) == 0
    proc.log.close()
    nice, cpus = proc.log_path.read_text().split(" ", 1)
    assert int(nice) == os.getpriority(os.PRIO_PROCESS, 0) + 7 or int(nice) == 7
    assert cpus.strip() == str([cpu])


def test_placements_a_process_cannot_get_are_refused_in_one_line(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="--cpus: CPU 4096 is not one of"):
        check_cpus((4096,))
    with pytest.raises(ConfigError, match="not in -20..19"):
        system.check_nice("--nice", -21)
    with pytest.raises(argparse.ArgumentTypeError):
        num.cpu_list("0,0")
    with pytest.raises(argparse.ArgumentTypeError):
        num.cpu_list("one")
    assert num.cpu_list("0,1") == (0, 1)


def test_a_negative_niceness_without_the_right_is_refused(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from ums_control.system import nodes as nodes_module

    monkeypatch.setattr(nodes_module, "_may_raise_priority", lambda: False)  # an ordinary user
    with pytest.raises(ConfigError, match="CAP_SYS_NICE"):
        system.check_nice("--nice", -5)
    system.check_nice("--recorder-nice", 10)  # lowering one's own priority needs no right


def test_the_cli_takes_the_placement_options() -> None:
    from ums_control.cli.parser import build_parser

    a = build_parser().parse_args(
        ["run", "fjm_pbsmo_pbhsmc", "--fuse", "--cpus", "1", "--recorder-cpus", "0",
         "--nice", "-10", "--recorder-nice", "10"]
    )  # fmt: skip
    assert (a.fuse, a.cpus, a.recorder_cpus, a.nice, a.recorder_nice) == (
        True, (1,), (0,), -10, 10,
    )  # fmt: skip
    assert sys.executable  # the started probe above runs on this interpreter
