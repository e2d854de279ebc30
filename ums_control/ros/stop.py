"""Quiet stop of the node processes on SIGINT / SIGTERM (standard library only).

rclpy's own signal handlers shut the context down from inside the signal and then
raise ``KeyboardInterrupt`` wherever the main thread happens to be: in a callback
that publishes ("publisher's context is invalid"), in ``destroy_node()``, in a log
call ("Failed to publish log message to rosout"). Under ``ros2 launch`` a node gets
SIGINT twice (terminal and launch), so the second one lands in the teardown of
the first. Here a signal only *requests* a stop: :func:`install_stop_handlers`
replaces the handlers of SIGINT and SIGTERM by one that counts the signal and
returns, and :func:`ums_control.ros.runner.run_node` (which initialises rclpy
without its handlers) polls :func:`stop_count` between executor turns, lets the
nodes finish (:meth:`~ums_control.ros.runner.UmsNode.on_stop`: the controller's
zero command; the recorder drains and closes its bag, a second signal closes at
once), tears down and exits with 0. A signal during the teardown only counts; one
during the interpreter's exit is ignored (:func:`ignore_from_now_on`).

The handlers must be in place before the node modules import rclpy and numpy
(about 0.7 s), so that a stop during start-up is quiet too: importing
:mod:`ums_control.ros` imports this module, which installs them at once when the
process is a node executable (:func:`is_node_process`: ``python -m`` of a node
module, a console script ``ums-*-node``, or a ``lib/ums_control/*_node`` wrapper).
Only the interpreter's own start, before any of our code runs, is not covered.

A closed stdout (``ums-plant-node --help | head``, ``ums-control scenarios | head -1``)
stops a process quietly too: :func:`stdout_closed`, used by the node executables'
``--help`` and by the ``ums-control`` command line, which imports it from here.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from typing import Any

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
NODE_MODULES = frozenset(
    f"ums_control.ros.{m}"
    for m in (
        "plant_node",
        "observer_node",
        "controller_node",
        "recorder_node",
        "compose",
        "fuse",
        "runner",
    )
)
"""Modules run as ``python -m`` node processes (``compose``, and ``runner`` that starts
it: the composed system; ``fuse``: observer and controller fused)."""
NODE_SCRIPTS = frozenset(
    name
    for n in ("plant", "observer", "controller", "recorder")
    for name in (f"ums-{n}-node", f"{n}_node")
)
"""Executable names of the node processes (console scripts and ament wrappers)."""

EXIT_BROKEN_PIPE = 141
"""Exit status when the reader of stdout went away (``| head``): 128 + SIGPIPE, as a C tool
killed by SIGPIPE reports it."""

_count = 0
_installed = False


def _on_signal(signum: int, frame: Any) -> None:
    global _count
    _count += 1


def stop_count() -> int:
    """Stop signals received since the handlers were installed."""
    return _count


def handlers_installed() -> bool:
    """Whether :func:`install_stop_handlers` has run in this process."""
    return _installed


def install_stop_handlers() -> dict[int, Any]:
    """Make SIGINT and SIGTERM request a stop (main thread only); returns the old handlers.

    Idempotent; from a thread other than the main one (where Python refuses to set
    handlers) nothing happens.
    """
    global _installed
    old: dict[int, Any] = {}
    if threading.current_thread() is not threading.main_thread():
        return old
    for sig in STOP_SIGNALS:
        old[sig] = signal.signal(sig, _on_signal)
    _installed = True
    return old


def restore_handlers(old: dict[int, Any]) -> None:
    """Put back the handlers :func:`install_stop_handlers` returned."""
    global _installed
    if not old:
        return
    for sig, handler in old.items():
        signal.signal(sig, handler)
    _installed = False


def ignore_from_now_on() -> None:
    """SIGINT and SIGTERM ignored for the rest of the process (main thread only).

    For the interpreter's exit after the teardown: Python's finalisation puts the
    default action back for signals that have a Python handler (a late second
    signal would then kill the process with -2 / -15), but leaves ignored ones
    ignored. SIGKILL still ends a process stuck there.
    """
    if threading.current_thread() is threading.main_thread():
        for sig in STOP_SIGNALS:
            signal.signal(sig, signal.SIG_IGN)


def stdout_closed() -> int:
    """Stop writing to a stdout whose reader went away; :data:`EXIT_BROKEN_PIPE`.

    Call it where ``BrokenPipeError`` was caught. Python's recipe (the ``signal``
    module's notes on SIGPIPE): point stdout at ``/dev/null`` so that the flush at
    interpreter exit does not fail again.
    """
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    return EXIT_BROKEN_PIPE


def is_node_process() -> bool:
    """Whether this process is one of the node executables (see the module docstring)."""
    argv = list(getattr(sys, "orig_argv", ()))
    if "-m" in argv:
        i = argv.index("-m")
        if i + 1 < len(argv) and argv[i + 1] in NODE_MODULES:
            return True
    return bool(sys.argv) and os.path.basename(sys.argv[0]) in NODE_SCRIPTS


if is_node_process():
    install_stop_handlers()
