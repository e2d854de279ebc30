"""A minimal stand-in of the ``launch`` / ``launch_ros`` API the launch file uses.

Upstream ``launch`` and ``launch_ros`` are not on PyPI (and we may not vendor them),
so without a ROS install the launch file's stop order would never run. These
classes mirror the signatures and the behaviour the file relies on (keyword-only
arguments as upstream, ``OnProcessExit.matches`` / ``handle``, ``OpaqueCoroutine``
running ``coroutine(context)`` on the context's loop, ``matches_action``,
``SignalProcess.signal``, ``Shutdown.reason``) and record what the file builds and
emits. :func:`install` puts them into ``sys.modules`` for one test (pytest's
``monkeypatch``); with the real packages the tests marked ``needs_launch`` check the
same behaviour against upstream.

Nothing here is upstream code: each class is written from the documented API.
"""

from __future__ import annotations

import asyncio
import sys
import types
from collections.abc import Callable
from typing import Any

import pytest

# --------------------------------------------------------------------------- events


class Event:
    """Base of the stand-in events."""


class ProcessExited(Event):
    """``launch.events.process.ProcessExited`` (the fields the file reads)."""

    def __init__(self, *, action: Any, returncode: int, **_: Any) -> None:
        self.action = action
        self.returncode = returncode


class SignalProcess(Event):
    """``launch.events.process.SignalProcess(signal_number=, process_matcher=)``."""

    def __init__(self, *, signal_number: int, process_matcher: Callable[[Any], bool]) -> None:
        self.signal = signal_number
        self.process_matcher = process_matcher


class Shutdown(Event):
    """``launch.events.Shutdown(reason=)``."""

    def __init__(self, *, reason: str = "reason not given", due_to_sigint: bool = False) -> None:
        self.reason = reason
        self.due_to_sigint = due_to_sigint


def matches_action(target_action: Any) -> Callable[[Any], bool]:
    """``launch.events.matches_action``: a matcher true for that very action."""
    return lambda action: action is target_action


# --------------------------------------------------------------------------- actions


class Action:
    """Base of the stand-in actions: ``execute(context)`` returns follow-up actions."""

    def execute(self, context: Any) -> list[Any] | None:
        return None


class RegisterEventHandler(Action):
    """``launch.actions.RegisterEventHandler(event_handler)``."""

    def __init__(self, event_handler: Any) -> None:
        self.event_handler = event_handler


class OnProcessExit:
    """``launch.event_handlers.OnProcessExit(target_action=, on_exit=)``."""

    def __init__(self, *, target_action: Any = None, on_exit: Callable[..., Any]) -> None:
        self.target_action = target_action
        self.on_exit = on_exit

    def matches(self, event: Any) -> bool:
        return isinstance(event, ProcessExited) and (
            self.target_action is None or event.action is self.target_action
        )

    def handle(self, event: Any, context: Any) -> Any:
        assert self.matches(event), "handle() of an event the handler does not match"
        return self.on_exit(event, context)


class OpaqueCoroutine(Action):
    """``launch.actions.OpaqueCoroutine(coroutine=)``: runs ``coroutine(context)`` as a task."""

    def __init__(
        self,
        *,
        coroutine: Callable[..., Any],
        args: Any = None,
        kwargs: Any = None,
        ignore_context: bool = False,
    ) -> None:
        self.coroutine = coroutine
        self.args = list(args or [])
        self.kwargs = dict(kwargs or {})
        self.ignore_context = ignore_context
        self.task: asyncio.Task[Any] | None = None

    def execute(self, context: Any) -> None:
        args = self.args if self.ignore_context else [context, *self.args]
        self.task = asyncio.get_running_loop().create_task(self.coroutine(*args, **self.kwargs))
        self.task.add_done_callback(lambda task: _launch_service_catches(task, context))


def _launch_service_catches(task: asyncio.Task[Any], context: Any) -> None:
    """What upstream ``LaunchService`` does with an exception of an action's future: one
    error line "Caught exception in launch (see debug for traceback): <exception>", a
    shutdown, and return code 1 (``context.return_code``)."""
    if task.cancelled() or task.exception() is None:
        return
    exc = task.exception()
    LOG.append(("error", f"Caught exception in launch (see debug for traceback): {exc}"))
    context.return_code = 1
    context.events.append(Shutdown(reason=str(exc)))
    context.is_shutdown = True


class OpaqueFunction(Action):
    """``launch.actions.OpaqueFunction(function=)``."""

    def __init__(self, *, function: Callable[..., Any]) -> None:
        self.function = function

    def execute(self, context: Any) -> list[Any] | None:
        result: list[Any] | None = self.function(context)
        return result


class DeclareLaunchArgument(Action):
    """``launch.actions.DeclareLaunchArgument(name, default_value=, description=)``."""

    def __init__(
        self, name: str, *, default_value: str | None = None, description: str = ""
    ) -> None:
        self.name = name
        self.default_value = default_value
        self.description = description

    def execute(self, context: Any) -> None:
        if self.name not in context.launch_configurations and self.default_value is not None:
            context.launch_configurations[self.name] = self.default_value


class LaunchConfiguration:
    """``launch.substitutions.LaunchConfiguration(name)``."""

    def __init__(self, name: str) -> None:
        self.name = name

    def perform(self, context: Any) -> str:
        return str(context.launch_configurations[self.name])


class LaunchDescription:
    """``launch.LaunchDescription(entities)``."""

    def __init__(self, entities: list[Any]) -> None:
        self.entities = list(entities)


class Node(Action):
    """``launch_ros.actions.Node``: records its keyword arguments."""

    def __init__(
        self,
        *,
        package: str,
        executable: str,
        name: str | None = None,
        namespace: str | None = None,
        parameters: list[Any] | None = None,
        remappings: list[tuple[str, str]] | None = None,
        additional_env: dict[str, str] | None = None,
        output: str = "log",
        emulate_tty: bool = False,
        **_: Any,
    ) -> None:
        self.package = package
        self.executable = executable
        self.name = name
        self.namespace = namespace
        self.parameters = list(parameters or [])
        self.remappings = list(remappings or [])
        self.additional_env = dict(additional_env or {})
        self.output = output


class _Logger:
    def __init__(self, records: list[tuple[str, str]]) -> None:
        self._records = records

    def info(self, msg: str) -> None:
        self._records.append(("info", msg))

    def error(self, msg: str) -> None:
        self._records.append(("error", msg))


# --------------------------------------------------------------------------- context


class Context:
    """A ``LaunchContext`` stand-in: records emitted events; a Shutdown shuts it down."""

    def __init__(self, configurations: dict[str, str] | None = None) -> None:
        self.events: list[Event] = []
        self.is_shutdown = False
        self.return_code = 0
        self.launch_configurations: dict[str, str] = dict(configurations or {})

    async def emit_event(self, event: Event) -> None:
        self.events.append(event)
        if isinstance(event, Shutdown):
            self.is_shutdown = True


LOG: list[tuple[str, str]] = []
"""What the launch file logged through ``launch.logging.get_logger`` (cleared by install)."""


def install(monkeypatch: pytest.MonkeyPatch) -> None:
    """Put the stand-in ``launch`` and ``launch_ros`` modules into ``sys.modules``."""
    LOG.clear()

    def module(name: str, **attrs: Any) -> types.ModuleType:
        mod = types.ModuleType(name)
        mod.__dict__.update(attrs)
        monkeypatch.setitem(sys.modules, name, mod)
        return mod

    pkg = module("launch", LaunchDescription=LaunchDescription, LaunchContext=Context)
    pkg.__path__ = []
    pkg.actions = module(  # type: ignore[attr-defined]
        "launch.actions",
        RegisterEventHandler=RegisterEventHandler,
        OpaqueCoroutine=OpaqueCoroutine,
        OpaqueFunction=OpaqueFunction,
        DeclareLaunchArgument=DeclareLaunchArgument,
    )
    pkg.event_handlers = module("launch.event_handlers", OnProcessExit=OnProcessExit)  # type: ignore[attr-defined]
    events = module("launch.events", Shutdown=Shutdown, matches_action=matches_action)
    events.__path__ = []
    pkg.events = events  # type: ignore[attr-defined]
    events.process = module(  # type: ignore[attr-defined]
        "launch.events.process", SignalProcess=SignalProcess, ProcessExited=ProcessExited
    )
    pkg.substitutions = module("launch.substitutions", LaunchConfiguration=LaunchConfiguration)  # type: ignore[attr-defined]
    pkg.logging = module("launch.logging", get_logger=lambda name: _Logger(LOG))  # type: ignore[attr-defined]
    ros = module("launch_ros")
    ros.__path__ = []
    ros.actions = module("launch_ros.actions", Node=Node)  # type: ignore[attr-defined]
