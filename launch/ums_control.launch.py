"""Launch a ums_control system (plant, observer for the FJM, controller, recorder).

For ROS 2 users with a full Jazzy install::

    ros2 launch ums_control ums_control.launch.py scenario:=fjm_pbsmo_pbhsmc mode:=lockstep \\
        duration:=5 bag:=/tmp/pbhsmc
    ros2 launch ums_control ums_control.launch.py scenario:=usv_pbhsmc duration:=20 \\
        namespace:=boat1 bag:=/tmp/boat1_run

The nodes, their executables and their one parameter file come from
:func:`ums_control.system.prepare_run`, the table ``ums-control run`` starts its
processes from, so both start the same nodes with the same parameters (``ums-control
run`` adds a private domain and progress on top).

The launch ends by itself in the order of ``ums-control run``
(:class:`ums_control.system.launcher.StopSequence`, driven by one ``OnProcessExit`` handler
per node): the plant exits when its run is done (``exit_on_done``), the recorder
drains (its counts unchanged for 0.5 s, :class:`~ums_control.system.launcher.DrainWatch`
on its status file), observer and controller get SIGINT, then the recorder, which
closes the bag; once all have exited the launch shuts down ("run done"). A node that
dies first starts the same order (the reason names it); a node that does not stop
within 5 s (recorder 30 s) makes the launch shut down, which escalates to SIGTERM and
SIGKILL. A run that failed so (a node died, or did not stop) ends by raising
:class:`RunFailedError` from the stop coroutine instead of a plain ``Shutdown``: upstream
launch's ``LaunchService`` catches an exception of an action's future, logs one line,
``Caught exception in launch (see debug for traceback): <reason>``, shuts down and
returns 1, the exit status of ``ros2 launch`` (its only way to a non-zero status: a
``Shutdown`` event, whatever its reason, returns 0). The run's parameter file and the
recorder's status file live in a ``ums_launch_*`` temporary directory, removed when the
run ends and at the launch process's exit.

Arguments: ``scenario`` (name or YAML path), ``mode`` (``lockstep`` | ``realtime``;
default: the scenario's), ``duration`` [s], ``disturbance``, ``seed``, ``namespace``,
``bag`` (bag directory to create; default ``bags/<scenario>_<date-time>``; an
existing one is refused), ``record`` (start the recorder, default true),
``executor`` (``events`` | ``single``).
"""

from __future__ import annotations

import asyncio
import atexit
import os
import shutil
import signal
import tempfile
import time
from pathlib import Path
from typing import Any

STATUS_FILE = "recorder_status.json"

ARGUMENTS = {
    "scenario": ("fjm_pbsmo_pbhsmc", "scenario name in config/ or a path to a YAML file"),
    "mode": ("", "lockstep | realtime (default: the scenario's plant.mode)"),
    "duration": ("", "simulated time T [s] (default: the scenario's)"),
    "disturbance": ("", "none | nominal | uniform (default: the scenario's)"),
    "seed": ("", "seed of the uniform disturbance"),
    "namespace": ("", "namespace of every node"),
    "bag": ("", "bag directory to create (default bags/<scenario>_<date-time>)"),
    "record": ("true", "start the recorder"),
    "executor": ("events", "executor of every node: events | single"),
}


class RunFailedError(RuntimeError):
    """The run failed (a node died or did not stop): makes ``ros2 launch`` exit with 1."""


def _truthy(text: str) -> bool:
    return text.strip().lower() in ("1", "true", "yes", "on")


def plan_from_arguments(values: dict[str, str], work_dir: str) -> Any:
    """The :class:`ums_control.system.RunPlan` of the launch arguments (no launch import).

    Writes the run's parameter file into ``work_dir``; the recorder's status file
    goes there too (:data:`STATUS_FILE`).

    Raises
    ------
    ConfigError
        Invalid arguments, or the bag directory exists.
    """
    from ums_control.config import ConfigError, load_scenario
    from ums_control.system import prepare_run
    from ums_control.system.launcher import default_bag

    def opt(key: str) -> str | None:
        v = str(values.get(key, ARGUMENTS[key][0])).strip()
        return v or None

    duration = opt("duration")
    seed = opt("seed")
    scenario = str(opt("scenario"))
    record = _truthy(str(opt("record") or "true"))
    rec_params: dict[str, Any] = {}
    bag = ""
    if record:
        bag_path = Path(opt("bag") or default_bag(load_scenario(scenario).name)).resolve()
        if bag_path.exists():
            raise ConfigError(f"{bag_path}: already exists (choose another bag:=)")
        bag = str(bag_path)
        rec_params["status_file"] = str(Path(work_dir) / STATUS_FILE)
    return prepare_run(
        scenario,
        work_dir,
        mode=opt("mode"),
        duration=float(duration) if duration is not None else None,
        disturbance=opt("disturbance"),
        seed=int(seed) if seed is not None else None,
        namespace=opt("namespace") or "",
        bag=bag,
        run_info={"launcher": "launch/ums_control.launch.py"},
        recorder_parameters=rec_params or None,
        executor=opt("executor"),
        recorder=record,
    )


def node_table(values: dict[str, str] | None = None, work_dir: str | None = None) -> list[Any]:
    """The nodes this launch file starts, as plain data (for tests and tools)."""
    if work_dir is not None:
        return list(plan_from_arguments(dict(values or {}), work_dir).node_table())
    with tempfile.TemporaryDirectory(prefix="ums_launch_") as tmp:
        return list(plan_from_arguments(dict(values or {}), tmp).node_table())


class StopOrder:
    """The ``OnProcessExit`` side of :class:`ums_control.system.launcher.StopSequence`.

    Every node's exit handler feeds the sequence; the first exit starts one
    coroutine (:meth:`supervise`) that carries out the steps: SIGINT a node
    (``SignalProcess``), wait for the recorder's drain, and finally remove the work
    directory and emit ``Shutdown``.
    """

    def __init__(self, nodes: dict[str, Any], work_dir: str, status_file: str) -> None:
        from ums_control.system.launcher import StopSequence

        self.nodes = nodes
        self.work_dir = work_dir
        self.status_file = status_file
        self.sequence = StopSequence(list(nodes))
        self.steps: list[Any] = []
        self._started = False
        self._watch: Any = None  # DrainWatch while the recorder drains
        self._deadlines: dict[str, float] = {}  # node -> when it must have exited

    def handler(self, name: str) -> Any:
        """``RegisterEventHandler(OnProcessExit)`` for node ``name``."""
        from launch.actions import RegisterEventHandler
        from launch.event_handlers import OnProcessExit

        def on_exit(event: Any, context: Any) -> list[Any] | None:
            self.steps += self.sequence.exited(name, event.returncode)
            if self._started or context.is_shutdown:
                return None
            self._started = True
            from launch.actions import OpaqueCoroutine

            return [OpaqueCoroutine(coroutine=self.supervise)]

        return RegisterEventHandler(OnProcessExit(target_action=self.nodes[name], on_exit=on_exit))

    async def supervise(self, context: Any) -> None:
        """Carry out the steps of the sequence until it is finished (or launch shuts down).

        Raises
        ------
        RunFailedError
            The run failed: a node died, or did not stop in time after SIGINT.
        """
        from ums_control.system.launcher import POLL, read_status

        seq = self.sequence
        while not context.is_shutdown:
            while self.steps:
                if await self._do(self.steps.pop(0), context):
                    return
            now = time.monotonic()
            watch = self._watch
            if watch is not None and (
                seq.RECORDER not in seq.alive or watch.update(read_status(self.status_file), now)
            ):
                self._watch = None
                self.steps += seq.drained()
                continue
            late = sorted(n for n, t in self._deadlines.items() if n in seq.alive and now > t)
            if late:
                reason = f"{seq.reason}; node '{late[0]}' did not stop after SIGINT"
                raise RunFailedError(reason)  # launch shuts down: SIGTERM, SIGKILL the rest
            await asyncio.sleep(POLL)

    @staticmethod
    def _log() -> Any:
        import launch.logging

        return launch.logging.get_logger("ums_control")

    async def _do(self, step: Any, context: Any) -> bool:
        """Carry out one :class:`~ums_control.system.launcher.StopStep`; True at ``shutdown``.

        Raises
        ------
        RunFailedError
            At ``shutdown`` of a failed run (instead of the ``Shutdown`` event).
        """
        from launch.events import Shutdown, matches_action
        from launch.events.process import SignalProcess

        from ums_control.system.launcher import (
            NODE_STOP_TIMEOUT,
            RECORDER_STOP_TIMEOUT,
            DrainWatch,
        )

        seq = self.sequence
        if step.action == "signal":
            for name in step.nodes:
                limit = RECORDER_STOP_TIMEOUT if name == seq.RECORDER else NODE_STOP_TIMEOUT
                self._deadlines[name] = time.monotonic() + limit
                matcher = matches_action(self.nodes[name])
                await context.emit_event(
                    SignalProcess(signal_number=signal.SIGINT, process_matcher=matcher)
                )
        elif step.action == "drain":
            self._watch = DrainWatch(time.monotonic())
        elif step.action == "shutdown":
            shutil.rmtree(self.work_dir, ignore_errors=True)
            if seq.failed_node is not None:  # every node has exited: launch's exit status 1
                raise RunFailedError(step.reason)
            self._log().info(step.reason)
            await context.emit_event(Shutdown(reason=step.reason))
            return True
        return False


def launch_actions(values: dict[str, str], work_dir: str) -> list[Any]:
    """The actions of one run: an exit handler per node, then the nodes in start order."""
    from launch_ros.actions import Node

    from ums_control.system import PACKAGE

    plan = plan_from_arguments(values, work_dir)
    nodes = {
        n.name: Node(
            package=PACKAGE,
            executable=n.executable,
            name=n.name,
            namespace=n.namespace or "",
            parameters=list(n.params_files),
            remappings=[tuple(r) for r in n.remappings],
            additional_env={k: v for k, v in n.env if k not in os.environ},
            output="screen",
            emulate_tty=True,
        )
        for n in plan.nodes
    }
    order = StopOrder(nodes, work_dir, str(Path(work_dir) / STATUS_FILE))
    return [*(order.handler(name) for name in nodes), *nodes.values()]


def generate_launch_description() -> Any:
    """The launch description: the arguments, then the run's actions (:func:`launch_actions`)."""
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    from launch.substitutions import LaunchConfiguration

    from launch import LaunchDescription

    def setup(context: Any) -> list[Any]:
        values = {k: LaunchConfiguration(k).perform(context) for k in ARGUMENTS}
        work = tempfile.mkdtemp(prefix="ums_launch_")
        atexit.register(shutil.rmtree, work, True)
        try:
            return launch_actions(values, work)
        except BaseException:
            shutil.rmtree(work, ignore_errors=True)
            raise

    args = [
        DeclareLaunchArgument(k, default_value=d, description=h) for k, (d, h) in ARGUMENTS.items()
    ]
    return LaunchDescription([*args, OpaqueFunction(function=setup)])
