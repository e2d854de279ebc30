"""The launch file's stop coroutine ends a failed run with an exception (issue 23, item 2).

Under ``ros2 launch`` a run whose node died printed "node 'plant' exited with code 1"
and returned 0: a ``Shutdown`` event returns 0 whatever its reason. Upstream launch's
``LaunchService`` turns an exception of an action's future into one logged line and
return code 1, so :meth:`StopOrder.supervise` raises ``RunFailedError`` at the end of a
failed run (every node has exited) and emits ``Shutdown`` only after a clean one.

``launch`` is not installed here (it is not on PyPI): the coroutine runs against
stand-ins of the four names it imports (``Shutdown``, ``matches_action``,
``SignalProcess``, ``launch.logging.get_logger``) and a context that records the
events; a node "exits" when it gets its SIGINT. With launch installed,
``test/ros/test_launch_file.py`` drives the real classes.
"""

from __future__ import annotations

import asyncio
import importlib.util
import signal
import sys
import types
from pathlib import Path
from typing import Any

import pytest
from _repo import REPO

LAUNCH_FILE = REPO / "launch" / "ums_control.launch.py"


class _Shutdown:
    def __init__(self, reason: str = "") -> None:
        self.reason = reason


class _SignalProcess:
    def __init__(self, signal_number: int, process_matcher: Any) -> None:
        self.signal_number = signal_number
        self.process_matcher = process_matcher


class _Logger:
    def __init__(self) -> None:
        self.lines: list[tuple[str, str]] = []

    def info(self, text: str) -> None:
        self.lines.append(("info", text))

    def error(self, text: str) -> None:
        self.lines.append(("error", text))


@pytest.fixture()
def launch_file(monkeypatch: pytest.MonkeyPatch) -> Any:
    """The launch file as a module, with stand-ins of the launch names it imports."""
    logger = _Logger()
    launch = types.ModuleType("launch")
    events = types.ModuleType("launch.events")
    process = types.ModuleType("launch.events.process")
    logging = types.ModuleType("launch.logging")
    events.Shutdown = _Shutdown  # type: ignore[attr-defined]
    events.matches_action = lambda action: action  # type: ignore[attr-defined]
    process.SignalProcess = _SignalProcess  # type: ignore[attr-defined]
    logging.get_logger = lambda name: logger  # type: ignore[attr-defined]
    launch.events = events  # type: ignore[attr-defined]
    launch.logging = logging  # type: ignore[attr-defined]
    for name, mod in (
        ("launch", launch),
        ("launch.events", events),
        ("launch.events.process", process),
        ("launch.logging", logging),
    ):
        monkeypatch.setitem(sys.modules, name, mod)
    spec = importlib.util.spec_from_file_location("ums_control_launch_exit", LAUNCH_FILE)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.test_logger = logger
    return mod


class _Context:
    """Records the events; a SIGINT-ed node exits with code 0 at once."""

    def __init__(self, order: Any) -> None:
        self.order = order
        self.is_shutdown = False
        self.events: list[Any] = []

    async def emit_event(self, event: Any) -> None:
        self.events.append(event)
        if isinstance(event, _SignalProcess):
            assert event.signal_number == signal.SIGINT
            self.order.steps += self.order.sequence.exited(event.process_matcher, 0)


def _run(launch_file: Any, tmp_path: Path, first: str, code: int) -> tuple[_Context, Any]:
    work = tmp_path / "ums_launch_x"
    work.mkdir()
    names = ("recorder", "controller", "observer", "plant")
    order = launch_file.StopOrder({n: n for n in names}, str(work), str(work / "status.json"))
    ctx = _Context(order)
    order.steps += order.sequence.exited(first, code)
    error: BaseException | None = None
    try:
        asyncio.run(asyncio.wait_for(order.supervise(ctx), timeout=20.0))
    except launch_file.RunFailedError as exc:
        error = exc
    assert not work.exists()  # removed either way
    return ctx, error


def test_a_failed_run_ends_with_an_exception(launch_file: Any, tmp_path: Path) -> None:
    """The plant died (exit 1): the stop order runs, then RunFailedError, no Shutdown."""
    ctx, error = _run(launch_file, tmp_path, "plant", 1)
    signalled = {e.process_matcher for e in ctx.events if isinstance(e, _SignalProcess)}
    assert signalled == {"recorder", "controller", "observer"}  # the rest stopped in order
    assert error is not None and str(error) == "node 'plant' exited with code 1"
    assert not any(isinstance(e, _Shutdown) for e in ctx.events)


def test_a_finished_run_ends_with_shutdown(launch_file: Any, tmp_path: Path) -> None:
    """The plant exited 0 (run done): Shutdown("run done"), no exception."""
    ctx, error = _run(launch_file, tmp_path, "plant", 0)
    assert error is None
    (end,) = [e for e in ctx.events if isinstance(e, _Shutdown)]
    assert end.reason == "run done"
    assert ("info", "run done") in launch_file.test_logger.lines
