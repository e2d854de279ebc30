"""``launch/ums_control.launch.py``: its stop order, its description and (with launch_ros) a run.

* The stop order (:class:`ums_control.system.launcher.StopSequence`, :class:`DrainWatch`)
  and the plan of the launch arguments need neither launch nor ROS.
* The launch file's own actions and exit handlers, on a stand-in of the ``launch`` /
  ``launch_ros`` API (``test/support/_launch_standin.py``; upstream is not on PyPI, so CI has
  neither): the actions ``launch_actions`` builds (handlers before nodes, one per
  node), and :class:`StopOrder` driven through whole stop orders — a finished run, a
  node that died, a node that ignores SIGINT — with every emitted event checked in
  order. A stand-in rather than a refactor: the code under test is the launch file's
  glue itself (which handler feeds the sequence, what the coroutine emits, when),
  which a launch-free factoring would leave untested.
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
from _repo import REPO

from ums_control.config import ConfigError
from ums_control.system import nodes as system
from ums_control.system.launcher import DrainWatch, StopSequence, StopStep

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


# --------------------------------------------------------------------------- stand-in launch


@pytest.fixture()
def standin(monkeypatch: pytest.MonkeyPatch) -> Any:
    """The stand-in launch API in ``sys.modules`` (for this test only)."""
    import _launch_standin

    _launch_standin.install(monkeypatch)
    return _launch_standin


def _standin_actions(
    standin: Any, tmp_path: Path, **values: str
) -> tuple[Any, dict[str, Any], dict[str, Any], Path]:
    """(module, nodes by name, exit handlers by node name, work dir) of launch_actions()."""
    mod = _load()
    work = tmp_path / "ums_launch_test"
    work.mkdir()
    actions = mod.launch_actions({"bag": str(tmp_path / "b"), **values}, str(work))
    registered = [a for a in actions if isinstance(a, standin.RegisterEventHandler)]
    nodes = [a for a in actions if isinstance(a, standin.Node)]
    assert actions == [*registered, *nodes]  # every handler registered before any node starts
    by_name = {n.name: n for n in nodes}
    by_handler: dict[str, Any] = {}
    for r in registered:
        h = r.event_handler
        assert isinstance(h, standin.OnProcessExit)
        hits = [name for name, n in by_name.items() if h.matches(_standin_exit(standin, n, 0))]
        assert len(hits) == 1, hits  # one handler per node, matching only its node
        by_handler[hits[0]] = h
    assert sorted(by_handler) == sorted(by_name)
    return mod, by_name, by_handler, work


def _standin_exit(standin: Any, node: Any, code: int) -> Any:
    return standin.ProcessExited(action=node, returncode=code, pid=1)


def _trace(standin: Any, ctx: Any, nodes: dict[str, Any]) -> list[tuple[str, Any]]:
    """The emitted events as ("SIGINT", sorted node names) and ("shutdown", reason)."""
    out: list[tuple[str, Any]] = []
    for e in ctx.events:
        if isinstance(e, standin.SignalProcess):
            hit = tuple(sorted(name for name, n in nodes.items() if e.process_matcher(n)))
            out.append((signal.Signals(e.signal).name, hit))
        elif isinstance(e, standin.Shutdown):
            out.append(("shutdown", e.reason))
        else:
            out.append((type(e).__name__, None))
    return out


async def _until(pred: Any, what: str, ctx: Any, timeout: float = 20.0) -> None:
    end = time.monotonic() + timeout
    while not pred():
        assert time.monotonic() < end, f"timed out waiting for {what}: {ctx.events}"
        await asyncio.sleep(0.01)


LOOP_SIGINT = [("SIGINT", ("observer",)), ("SIGINT", ("controller",))]
"""The loop's stop step: one SignalProcess per node, observer first."""


def _quiet_status(work: Path) -> None:
    """A recorder status file whose counts do not change (the drain ends 0.5 s later)."""
    (work / "recorder_status.json").write_text('{"counts": {"/joint_states": 5}}')


def test_standin_actions_are_the_plans_nodes(standin: Any, tmp_path: Path) -> None:
    """launch_actions: handlers first, then one Node per node of the plan, as planned."""
    mod, nodes, _, work = _standin_actions(standin, tmp_path, namespace="robot1")
    plan_nodes = {n["name"]: n for n in mod.node_table({"namespace": "robot1", "bag": "x"})}
    assert sorted(nodes) == sorted(FJM_NODES) == sorted(plan_nodes)
    (param_file,) = {f for n in nodes.values() for f in n.parameters}  # one file for all
    assert Path(param_file).parent == work
    for name, n in nodes.items():
        assert (n.package, n.executable) == (system.PACKAGE, f"{name}_node")
        assert n.namespace == "/robot1" and n.output == "screen"
        assert n.remappings == [("/clock", "clock")]


def test_standin_stop_order_after_a_finished_run(standin: Any, tmp_path: Path) -> None:
    """Plant exits 0 → drain → SIGINT observer, controller → SIGINT recorder → shutdown.

    Each step only after the exits it waits for; the work directory removed at the end.
    """
    _, nodes, handlers, work = _standin_actions(standin, tmp_path)
    _quiet_status(work)

    async def run() -> Any:
        ctx = standin.Context()
        (sup,) = handlers["plant"].handle(_standin_exit(standin, nodes["plant"], 0), ctx)
        assert isinstance(sup, standin.OpaqueCoroutine)
        sup.execute(ctx)
        t0 = time.monotonic()
        await _until(lambda: len(ctx.events) >= 2, "the loop's SIGINT", ctx)
        assert time.monotonic() - t0 >= 0.4  # the recorder drained (0.5 s quiet) first
        assert _trace(standin, ctx, nodes) == LOOP_SIGINT
        # a second exit does not start a second supervisor
        assert (
            handlers["observer"].handle(_standin_exit(standin, nodes["observer"], 0), ctx) is None
        )
        await asyncio.sleep(0.2)
        assert len(ctx.events) == 2  # the controller still runs: the recorder waits
        handlers["controller"].handle(_standin_exit(standin, nodes["controller"], 0), ctx)
        await _until(lambda: len(ctx.events) >= 3, "the recorder's SIGINT", ctx)
        await asyncio.sleep(0.2)
        assert len(ctx.events) == 3 and work.exists()  # no shutdown before the recorder exits
        handlers["recorder"].handle(_standin_exit(standin, nodes["recorder"], 0), ctx)
        await _until(lambda: ctx.is_shutdown, "the shutdown", ctx)
        await asyncio.wait_for(sup.task, 5.0)
        return ctx

    ctx = asyncio.run(run())
    assert _trace(standin, ctx, nodes) == [
        *LOOP_SIGINT,
        ("SIGINT", ("recorder",)),
        ("shutdown", "run done"),
    ]
    assert not work.exists()
    assert standin.LOG == [("info", "run done")]


def test_standin_stop_order_after_a_node_died(standin: Any, tmp_path: Path) -> None:
    """The controller killed: SIGINT plant → drain → SIGINT observer → recorder → shutdown
    naming the controller (logged as an error)."""
    _, nodes, handlers, work = _standin_actions(standin, tmp_path)
    _quiet_status(work)

    async def run() -> Any:
        ctx = standin.Context()
        (sup,) = handlers["controller"].handle(
            _standin_exit(standin, nodes["controller"], -9), ctx
        )
        sup.execute(ctx)
        await _until(lambda: len(ctx.events) >= 1, "the plant's SIGINT", ctx)
        assert _trace(standin, ctx, nodes) == [("SIGINT", ("plant",))]
        handlers["plant"].handle(_standin_exit(standin, nodes["plant"], 0), ctx)
        await _until(lambda: len(ctx.events) >= 2, "the observer's SIGINT", ctx)
        handlers["observer"].handle(_standin_exit(standin, nodes["observer"], 0), ctx)
        await _until(lambda: len(ctx.events) >= 3, "the recorder's SIGINT", ctx)
        handlers["recorder"].handle(_standin_exit(standin, nodes["recorder"], 0), ctx)
        await _until(lambda: ctx.is_shutdown, "the shutdown", ctx)
        return ctx

    ctx = asyncio.run(run())
    trace = _trace(standin, ctx, nodes)
    assert trace[:3] == [
        ("SIGINT", ("plant",)),
        ("SIGINT", ("observer",)),
        ("SIGINT", ("recorder",)),
    ]
    assert len(trace) == 4 and trace[3][0] == "shutdown"
    assert "node 'controller' was killed by SIGKILL" in trace[3][1]
    # a failed run raises (upstream launch: one error line, return code 1), no Shutdown of its own
    assert standin.LOG == [
        ("error", f"Caught exception in launch (see debug for traceback): {trace[3][1]}")
    ]
    assert ctx.return_code == 1


def test_standin_node_ignoring_sigint_shuts_the_launch_down(
    standin: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A node that does not exit within its stop timeout after SIGINT: Shutdown naming it
    (launch then escalates to SIGTERM / SIGKILL)."""
    from ums_control.system import launcher

    monkeypatch.setattr(launcher, "NODE_STOP_TIMEOUT", 0.3)
    _, nodes, handlers, work = _standin_actions(standin, tmp_path)
    _quiet_status(work)

    async def run() -> Any:
        ctx = standin.Context()
        (sup,) = handlers["plant"].handle(_standin_exit(standin, nodes["plant"], 0), ctx)
        sup.execute(ctx)
        await _until(lambda: len(ctx.events) >= 2, "the loop's SIGINT", ctx)
        handlers["controller"].handle(_standin_exit(standin, nodes["controller"], 0), ctx)
        await _until(lambda: ctx.is_shutdown, "the shutdown", ctx)  # the observer hangs
        await asyncio.wait([sup.task], timeout=5.0)  # it raised: RunFailedError
        return ctx

    ctx = asyncio.run(run())
    trace = _trace(standin, ctx, nodes)
    assert trace[:2] == LOOP_SIGINT
    assert (
        trace[-1][0] == "shutdown" and "node 'observer' did not stop after SIGINT" in trace[-1][1]
    )
    assert ctx.return_code == 1  # upstream launch: the raised RunFailedError
    assert ("SIGINT", ("recorder",)) not in trace  # the observer never exited


def test_standin_launch_description(
    standin: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """generate_launch_description: the arguments, then the run's actions from their values."""
    mod = _load()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    ld = mod.generate_launch_description()
    declared = [a for a in ld.entities if isinstance(a, standin.DeclareLaunchArgument)]
    assert [a.name for a in declared] == list(mod.ARGUMENTS)
    (setup,) = [a for a in ld.entities if isinstance(a, standin.OpaqueFunction)]
    assert ld.entities[-1] is setup
    ctx = standin.Context({"bag": str(tmp_path / "b"), "namespace": "boat1"})
    for a in declared:
        a.execute(ctx)
    actions = setup.execute(ctx)
    nodes = [a for a in actions if isinstance(a, standin.Node)]
    assert sorted(n.name for n in nodes) == sorted(FJM_NODES)
    assert {n.namespace for n in nodes} == {"/boat1"}
    (work,) = tmp_path.glob("ums_launch_*")  # the run's work directory, removed at the end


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
    monkeypatch.delenv(system.DISCOVERY_ENV_VAR, raising=False)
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
        profile = {
            system.DISCOVERY_ENV_VAR: str(
                tmp_path / "ums_launch_test" / system.DISCOVERY_PROFILE_NAME
            )
        }
        transports = {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"} if name == "recorder" else {}
        assert env == {**transports, **profile}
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
    from ums_control.bag import topic_counts

    counts = topic_counts(bag)
    assert counts["/joint_states"] == counts["/controller/status"] == 1001, counts
    assert list(tmp.glob("ums_launch_*")) == [], out
