"""``launch/ums_control.launch.py``: its stop order, its description and (with launch_ros) a run.

* The stop order (:class:`ums_control.launcher.StopSequence`, :class:`DrainWatch`)
  and the plan of the launch arguments need neither launch nor ROS.
* With ``launch`` and ``launch_ros`` importable, the launch description is built and
  inspected: the nodes (package, executable, name, namespace, parameter file,
  remappings, environment), one ``OnProcessExit`` handler per node, and the handlers
  driven through a whole stop order on a real ``LaunchContext``; and a short
  lock-step launch runs for real (``LaunchService``): it ends by itself, writes the
  bag and leaves no temporary folder. Without them these tests are skipped with the
  reason "launch_ros is not importable" (launch_ros is not on PyPI; see the README).
"""

from __future__ import annotations

import asyncio
import importlib.util
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

from ums_control import system
from ums_control.config import ConfigError
from ums_control.launcher import DrainWatch, StopSequence, StopStep

REPO = Path(__file__).resolve().parent.parent
LAUNCH_FILE = REPO / "launch" / "ums_control.launch.py"
FJM_NODES = ["recorder", "controller", "observer", "plant"]


def _have_launch_ros() -> bool:
    try:
        import launch_ros  # noqa: F401

        import launch  # noqa: F401
    except ImportError:
        return False
    return True


needs_launch = pytest.mark.skipif(not _have_launch_ros(), reason="launch_ros is not importable")


def _load() -> Any:
    spec = importlib.util.spec_from_file_location("ums_control_launch_file", LAUNCH_FILE)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _signal(*nodes: str) -> StopStep:
    return StopStep("signal", tuple(nodes))


# --------------------------------------------------------------------------- stop order


def test_stop_order_after_a_finished_run() -> None:
    """plant done → recorder drained → observer, controller → recorder → shutdown."""
    seq = StopSequence(FJM_NODES)
    assert seq.exited("plant", 0) == [StopStep("drain")]
    assert seq.drained() == [_signal("observer", "controller")]
    assert seq.exited("observer", 0) == []  # the controller was signalled already
    assert seq.exited("controller", 0) == [_signal("recorder")]
    assert not seq.finished
    assert seq.exited("recorder", 0) == [StopStep("shutdown", reason="run done")]
    assert seq.finished and seq.failed_node is None
    assert seq.exited("recorder", 0) == []  # nothing after the end


def test_stop_order_after_a_node_died() -> None:
    seq = StopSequence(FJM_NODES)
    assert seq.exited("controller", -9) == [_signal("plant")]
    assert seq.failed_node == "controller" and "SIGKILL" in seq.reason
    assert seq.exited("plant", 0) == [StopStep("drain")]
    assert seq.drained() == [_signal("observer")]
    assert seq.exited("observer", 0) == [_signal("recorder")]
    (end,) = seq.exited("recorder", 0)
    assert end.action == "shutdown" and "node 'controller' was killed by SIGKILL" in end.reason


def test_stop_order_without_recorder_and_when_the_recorder_dies() -> None:
    seq = StopSequence(["controller", "plant"])  # record:=false, USV
    assert seq.exited("plant", 0) == [_signal("controller")]  # nothing to drain
    assert seq.exited("controller", 0) == [StopStep("shutdown", reason="run done")]
    seq = StopSequence(FJM_NODES)
    assert seq.exited("recorder", 1) == [_signal("plant")]
    assert seq.exited("plant", 0) == [_signal("observer", "controller")]
    assert seq.exited("controller", 0) == []
    (end,) = seq.exited("observer", 0)
    assert end.action == "shutdown" and end.reason == "node 'recorder' exited with code 1"


def test_drain_watch() -> None:
    def st(n: int, diag: int = 0) -> dict[str, Any]:
        return {"counts": {"/joint_states": n, "/diagnostics": diag}}

    w = DrainWatch(0.0, quiet=0.5, timeout=10.0)
    assert not w.update(st(10), 0.1)
    assert not w.update(st(20), 0.4)  # still recording
    assert not w.update(st(20, diag=1), 0.8)  # diagnostics do not count, 0.4 s quiet
    assert w.update(st(20, diag=2), 0.95)
    w = DrainWatch(0.0, quiet=0.5, timeout=2.0)
    assert not w.update(None, 0.1)  # no status yet
    assert w.update(st(99), 2.0)  # never quiet: the timeout ends it


# --------------------------------------------------------------------------- plan


def test_plan_of_the_arguments(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    mod = _load()
    monkeypatch.chdir(tmp_path)
    work = tmp_path / "work"
    work.mkdir()
    plan = mod.plan_from_arguments({"duration": "2", "bag": "b1"}, str(work))
    rec = plan.parameters["/**/recorder"]["ros__parameters"]
    assert rec["bag"] == str(tmp_path / "b1")  # resolved against the working directory
    assert rec["status_file"] == str(work / mod.STATUS_FILE)
    plant = plan.parameters["/**/plant"]["ros__parameters"]
    assert plant["duration"] == 2.0 and plant["exit_on_done"] is True
    (tmp_path / "b1").mkdir()
    with pytest.raises(ConfigError, match="already exists"):
        mod.plan_from_arguments({"bag": "b1"}, str(work))
    default = mod.plan_from_arguments({}, str(work)).parameters["/**/recorder"]
    assert Path(default["ros__parameters"]["bag"]).parent == tmp_path / "bags"
    plan = mod.plan_from_arguments({"record": "false"}, str(work))
    assert [n.name for n in plan.nodes] == ["controller", "observer", "plant"]
    # node_table without a work directory leaves no temporary folder behind
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    assert [n["name"] for n in mod.node_table({"bag": "b2"})] == FJM_NODES
    assert list((tmp_path / "tmp").iterdir()) == []


# --------------------------------------------------------------------------- description


def _actions(tmp_path: Path, **values: str) -> tuple[Any, dict[str, Any], dict[str, Any]]:
    """(module, nodes by name, exit handlers by node name) of launch_actions()."""
    from launch.actions import RegisterEventHandler
    from launch_ros.actions import Node

    from launch import LaunchContext

    mod = _load()
    work = tmp_path / "ums_launch_test"
    work.mkdir()
    actions = mod.launch_actions(values, str(work))
    registered = [a for a in actions if isinstance(a, RegisterEventHandler)]
    assert actions[: len(registered)] == registered  # handlers before any node starts
    nodes = [a for a in actions if isinstance(a, Node)]
    assert len(registered) + len(nodes) == len(actions)
    handlers = [a.event_handler for a in registered]
    by_name: dict[str, Any] = {}
    for n in nodes:
        n._perform_substitutions(LaunchContext())  # expands name, namespace, parameters
        by_name[n.node_name.rsplit("/", 1)[-1]] = n
    by_handler: dict[str, Any] = {}
    for h in handlers:
        hits = [name for name, n in by_name.items() if h.matches(_exited(n, 0))]
        assert len(hits) == 1, hits  # one handler per node, matching only its node
        by_handler[hits[0]] = h
    return mod, by_name, by_handler


def _exited(node: Any, code: int) -> Any:
    from launch.events.process import ProcessExited

    return ProcessExited(
        action=node, name="x", cmd=["x"], cwd=None, env=None, pid=1, returncode=code
    )


@needs_launch
def test_launch_description_arguments() -> None:
    from launch.actions import DeclareLaunchArgument, OpaqueFunction

    mod = _load()
    ld = mod.generate_launch_description()
    declared = {a.name: a for a in ld.entities if isinstance(a, DeclareLaunchArgument)}
    assert list(declared) == list(mod.ARGUMENTS)
    assert {"bag", "duration", "mode", "namespace", "scenario"} <= set(declared)
    assert declared["scenario"].default_value[0].text == "fjm_pbsmo_pbhsmc"
    assert isinstance(ld.entities[-1], OpaqueFunction)


@needs_launch
def test_launch_description_nodes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from launch.utilities import perform_substitutions

    from launch import LaunchContext

    monkeypatch.delenv("FASTDDS_BUILTIN_TRANSPORTS", raising=False)
    values = {
        "namespace": "robot1",
        "mode": "lockstep",
        "duration": "2",
        "bag": str(tmp_path / "b"),
    }
    _, nodes, handlers = _actions(tmp_path, **values)
    assert sorted(nodes) == sorted(FJM_NODES) and sorted(handlers) == sorted(FJM_NODES)
    files = set()
    for name, n in nodes.items():
        assert n.node_package == system.PACKAGE and n.node_executable == f"{name}_node"
        assert n.node_name == f"/robot1/{name}" and n.expanded_node_namespace == "/robot1"
        assert n.expanded_remapping_rules == [("/clock", "clock")]  # its own sim clock
        (param,) = n._Node__expanded_parameter_arguments
        assert param[1] is True  # a parameter file
        files.add(param[0])
        env = {
            perform_substitutions(LaunchContext(), k): perform_substitutions(LaunchContext(), v)
            for k, v in (n.process_description.additional_env or [])
        }
        assert env == ({"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"} if name == "recorder" else {})
    (path,) = files  # one parameter file for all
    assert Path(path).parent == tmp_path / "ums_launch_test"
    doc = yaml.safe_load(Path(path).read_text())
    plant = doc["/**/plant"]["ros__parameters"]
    assert plant["duration"] == 2.0 and plant["use_sim_time"] is True
    assert plant["exit_on_done"] is True and "recorder/ready:0:1" in plant["wait_for"]
    rec = doc["/**/recorder"]["ros__parameters"]
    assert rec["bag"] == str(tmp_path / "b")
    assert Path(rec["status_file"]).parent == tmp_path / "ums_launch_test"


@needs_launch
def test_exit_handlers_carry_out_the_stop_order(tmp_path: Path) -> None:
    """Plant exits 0 → drain (status file quiet) → SIGINT observer, controller → SIGINT
    recorder → Shutdown("run done"), and the work directory is gone."""
    from launch.actions import OpaqueCoroutine
    from launch.events import Shutdown
    from launch.events.process import SignalProcess

    from launch import LaunchContext

    _, nodes, handlers = _actions(tmp_path, bag=str(tmp_path / "b"))
    work = tmp_path / "ums_launch_test"
    (work / "recorder_status.json").write_text('{"counts": {"/joint_states": 5}}')

    async def run() -> list[Any]:
        ctx = LaunchContext()
        ctx._set_asyncio_loop(asyncio.get_running_loop())
        events: list[Any] = []

        async def until(pred: Any, what: str) -> None:
            end = time.monotonic() + 20.0
            while not pred():
                while not ctx._event_queue.empty():
                    events.append(ctx._event_queue.get_nowait())
                assert time.monotonic() < end, f"timed out waiting for {what}: {events}"
                await asyncio.sleep(0.01)

        def signalled() -> set[str]:
            out = set()
            for e in events:
                if isinstance(e, SignalProcess):
                    assert e.signal == signal.SIGINT
                    out |= {name for name, n in nodes.items() if e.process_matcher(n)}
            return out

        (supervisor,) = handlers["plant"].handle(_exited(nodes["plant"], 0), ctx)
        assert isinstance(supervisor, OpaqueCoroutine)
        supervisor.execute(ctx)
        await until(lambda: signalled() == {"observer", "controller"}, "the loop's SIGINT")
        assert handlers["observer"].handle(_exited(nodes["observer"], 0), ctx) is None
        handlers["controller"].handle(_exited(nodes["controller"], 0), ctx)
        await until(lambda: "recorder" in signalled(), "the recorder's SIGINT")
        assert not any(isinstance(e, Shutdown) for e in events)
        handlers["recorder"].handle(_exited(nodes["recorder"], 0), ctx)
        await until(lambda: any(isinstance(e, Shutdown) for e in events), "the shutdown")
        return events

    events = asyncio.run(run())
    (end,) = [e for e in events if isinstance(e, Shutdown)]
    assert end.reason == "run done"
    assert not work.exists()  # the temporary folder is removed at the end


# --------------------------------------------------------------------------- a real launch

_LAUNCH = """
import sys
from launch import LaunchDescription, LaunchService
from launch.actions import IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
args = dict(a.split(":=", 1) for a in sys.argv[2:])
ls = LaunchService()
ls.include_launch_description(LaunchDescription([IncludeLaunchDescription(
    PythonLaunchDescriptionSource(sys.argv[1]), launch_arguments=args.items())]))
sys.exit(ls.run())
"""


def _prefix(root: Path) -> Path:
    """An install prefix for ``ExecutableInPackage``: ament index marker and node wrappers."""
    (root / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (root / "share" / "ament_index" / "resource_index" / "packages" / "ums_control").touch()
    (root / "share" / "ums_control").mkdir()
    (root / "share" / "ums_control" / "package.xml").write_bytes(
        (REPO / "package.xml").read_bytes()
    )
    lib = root / "lib" / "ums_control"
    lib.mkdir(parents=True)
    for role in system.node_roles("fjm"):
        exe = lib / role.executable
        exe.write_text(
            f"#!{sys.executable}\nimport sys\nfrom {role.module} import main\nsys.exit(main())\n"
        )
        exe.chmod(0o755)
    return root


@needs_launch
@pytest.mark.slow
def test_a_real_launch_ends_by_itself(tmp_path: Path, ros_env: dict[str, str]) -> None:
    env = dict(ros_env)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env["TMPDIR"] = str(tmp)
    prefix = _prefix(tmp_path / "prefix")
    env["AMENT_PREFIX_PATH"] = os.pathsep.join([str(prefix), env.get("AMENT_PREFIX_PATH", "")])
    bag = tmp_path / "bag"
    args = ["scenario:=fjm_pbsmo_pbhsmc", "mode:=lockstep", "duration:=1", f"bag:={bag}"]
    p = subprocess.run(
        [sys.executable, "-c", _LAUNCH, str(LAUNCH_FILE), *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=180,  # never ending = this test fails here
        check=False,
    )
    out = p.stdout + p.stderr
    assert p.returncode == 0, out
    assert "run done" in out, out
    assert "Traceback" not in out, out
    assert (bag / "metadata.yaml").is_file(), out
    from ums_control.bagio import topic_counts

    counts = topic_counts(bag)
    assert counts["/joint_states"] == counts["/controller/status"] == 1001, counts
    assert list(tmp.glob("ums_launch_*")) == [], out
