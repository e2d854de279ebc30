"""A ums_control node process (docs/design.md §7): init, executor, spin loop, exit code.

:func:`run_node` and :func:`node_main` as the package docstring (:mod:`.runner`)
describes them: rclpy without its signal handlers, the executor the ``executor``
parameter names, a spin loop with a finite timeout until a stop or a node's
``exit_requested``, the nodes' last words and acknowledgements, the teardown under a
watchdog, ``--help``; and the ``realtime_priority`` (SCHED_FIFO) of the process.
"""

from __future__ import annotations

import faulthandler
import os
import sys
from collections.abc import Callable, Iterable, Sequence
from typing import Any, cast

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import get_default_context, try_shutdown

from ...config import ConfigError
from ...systems import registered, system_for
from .. import stop
from ..command_line import remember_arguments
from ..params import describe_parameters

SPIN_TIMEOUT = 0.1
"""Timeout of every ``spin_once`` [s] (finite: see the module docstring)."""
TEARDOWN_TIMEOUT = 15.0
"""Longest clean-up after the spin loop [s] before the process is ended (exit code 1)."""
EXECUTORS = ("single", "events")


def make_executor(kind: str, context: rclpy.context.Context | None = None) -> Any:
    """``single`` → SingleThreadedExecutor, ``events`` → rclpy.experimental.EventsExecutor."""
    if kind == "single":
        return SingleThreadedExecutor(context=context)
    if kind == "events":
        from rclpy.experimental.events_executor import EventsExecutor

        return EventsExecutor(context=context)
    raise ConfigError(f"executor: {kind!r} is not one of {', '.join(EXECUTORS)}")


def _executor_kind(nodes: Sequence[Node]) -> str:
    for n in nodes:
        if n.has_parameter("executor"):
            return str(n.get_parameter("executor").value)
    return os.environ.get("UMS_EXECUTOR", "events")


def set_fifo_priority(priority: int) -> int:
    """SCHED_FIFO ``priority`` for every thread of this process (Linux).

    Threads created later inherit it from their creator. Returns the number of
    threads changed.

    Raises
    ------
    OSError
        Not permitted (no CAP_SYS_NICE / rtprio limit) or not supported.
    """
    param = os.sched_param(int(priority))
    try:
        tids = [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        tids = [0]
    changed = 0
    for tid in tids:
        try:
            os.sched_setscheduler(tid, os.SCHED_FIFO, param)
            changed += 1
        except ProcessLookupError:  # the thread ended meanwhile
            continue
    return changed


def apply_realtime_priority(nodes: Sequence[Node]) -> None:
    """Apply the highest ``realtime_priority`` of ``nodes`` to the process (0: nothing).

    A refused request is logged as a warning (the node runs on, default scheduler).
    """
    prio = 0
    for n in nodes:
        if n.has_parameter("realtime_priority"):
            prio = max(prio, int(n.get_parameter("realtime_priority").value))
    if prio <= 0 or not nodes:
        return
    logger = cast(Any, nodes[0]).get_logger()
    try:
        changed = set_fifo_priority(prio)
    except (OSError, AttributeError) as exc:
        logger.warning(
            f"realtime_priority {prio}: SCHED_FIFO refused ({exc}); running with the default "
            "scheduler (grant CAP_SYS_NICE or an rtprio limit in /etc/security/limits.conf)"
        )
        return
    logger.info(f"realtime_priority: SCHED_FIFO {prio} for {changed} threads")


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return text.splitlines()[0]


def spin_until_done(executor: Any, nodes: Iterable[Node], context: Any) -> None:
    """Spin with a finite timeout until shutdown, a stop or a node's ``exit_requested``.

    A stop signal (:func:`.stop.stop_count`) ends the loop, unless a node has a
    ``request_stop(immediate)`` (the recorder: drain, close the bag, then
    ``exit_requested``): it gets the request, ``immediate`` from the second signal
    on, and the loop spins on until it is done.
    """
    nodes = list(nodes)
    seen = 0
    while context.ok() and not any(getattr(n, "exit_requested", False) for n in nodes):
        signals = stop.stop_count()
        if signals > seen:
            seen = signals
            stoppable = [n for n in nodes if callable(getattr(n, "request_stop", None))]
            if not stoppable:
                return
            for n in stoppable:
                cast(Any, n).request_stop(immediate=signals > 1)
        executor.spin_once(timeout_sec=SPIN_TIMEOUT)


def nodes_exit_code(nodes: Iterable[Node]) -> int:
    """The process's exit code after a stop: the highest ``exit_code`` of ``nodes`` (0: none
    failed; 1: a node called :meth:`.node.UmsNode.fail`)."""
    return max((int(getattr(n, "exit_code", 0)) for n in nodes), default=0)


def _finish_nodes(nodes: Sequence[Node], context: Any) -> None:
    """Each node's last words (:meth:`.node.UmsNode.on_stop`), then what it published
    acknowledged (:meth:`.node.UmsNode.await_acks`), while the context is valid."""
    for n in nodes:
        for name in ("on_stop", "await_acks"):
            step = getattr(n, name, None)
            if callable(step) and context.ok():
                try:
                    step()
                except Exception:  # pragma: no cover - best effort at exit
                    pass


def run_node(
    node_factory: Callable[[], Node | Sequence[Node]],
    args: Sequence[str] | None = None,
    *,
    prog: str | None = None,
) -> int:
    """Run node(s) as a process; returns the exit code.

    Parameters
    ----------
    node_factory : callable
        Builds the node (or a list of nodes composed on one executor) once rclpy is
        initialised.
    args : sequence of str, optional
        Full command line (``sys.argv`` by default), ROS arguments included.
    prog : str, optional
        Program name in error messages.

    Returns
    -------
    int
        0 on a clean stop (SIGINT, SIGTERM, ``exit_requested``), 1 after a node's
        :meth:`.node.UmsNode.fail` (its ERROR line logged, no traceback), 2 on a
        configuration error (one line on stderr, no traceback).

    Notes
    -----
    rclpy is initialised without its signal handlers: SIGINT and SIGTERM only
    request a stop (:mod:`.stop`), at any moment and any number of times. The
    loop ends, every node's :meth:`.node.UmsNode.on_stop` runs while the context is still
    valid (the controller's zero command), then the nodes are destroyed and the
    context shut down; nothing raises ``KeyboardInterrupt`` into a callback or
    into the teardown. Handlers installed here (not by a node process's import of
    :mod:`.stop`) are restored on return; in a node process both signals are
    ignored from then on (:func:`.stop.ignore_from_now_on`).
    """
    argv = list(sys.argv if args is None else args)
    prog = prog or (os.path.basename(argv[0]) if argv else "ums_control")
    old_handlers = {} if stop.handlers_installed() else stop.install_stop_handlers()
    try:
        return _run(node_factory, argv, prog)
    finally:
        if old_handlers:
            stop.restore_handlers(old_handlers)
        else:  # a node process: the interpreter's exit follows
            stop.ignore_from_now_on()


def _run(node_factory: Callable[[], Node | Sequence[Node]], argv: list[str], prog: str) -> int:
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # rcl rejects an unreadable --params-file or bad --ros-args
        print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
        try_shutdown()
        return 2
    context = get_default_context()
    remember_arguments(context, argv)
    nodes: list[Node] = []
    executor: Any = None
    code = 0
    try:
        if stop.stop_count() == 0:  # not stopped during the start-up already
            built = node_factory()
            nodes = [built] if isinstance(built, Node) else list(built)
            executor = make_executor(_executor_kind(nodes), context)
            for n in nodes:
                executor.add_node(n)
            apply_realtime_priority(nodes)
            spin_until_done(executor, nodes, context)
        _finish_nodes(nodes, context)
        code = nodes_exit_code(nodes)
    except ConfigError as exc:
        print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 0
    except Exception:
        if context.ok():
            raise
        code = 0  # SIGINT/SIGTERM shut the context down while the node was being built
    finally:
        # Fast DDS 2.14 can deadlock, spinning a core, in DomainParticipant::set_listener
        # while destroying the participant when a remote participant leaves at the same
        # moment (seen when a whole system is stopped at once). The GIL may be held
        # there, so only faulthandler's C watchdog can end it: after TEARDOWN_TIMEOUT it
        # dumps the stacks to stderr and exits with code 1.
        faulthandler.dump_traceback_later(TEARDOWN_TIMEOUT, exit=True)
        if executor is not None:
            try:
                executor.shutdown(timeout_sec=1.0)
            except Exception:  # pragma: no cover - best effort at exit
                pass
        for n in nodes:
            try:
                cast(Any, n).destroy_node()
            except Exception:  # pragma: no cover
                pass
        try_shutdown()
        faulthandler.cancel_dump_traceback_later()
    return code


def wants_help(argv: Sequence[str]) -> bool:
    """True when the non-ROS arguments ask for ``-h``/``--help``."""
    in_ros = False
    for a in list(argv)[1:]:
        if a == "--ros-args":
            in_ros = True
        elif a == "--" and in_ros:
            in_ros = False
        elif not in_ros and a in ("-h", "--help"):
            return True
    return False


def print_help(prog: str, section: str, summary: str) -> None:
    """Usage and parameter list of a node executable (``--help``)."""
    print(f"usage: {prog} [--ros-args --params-file SCENARIO.yaml [-p NAME:=VALUE] ...]")
    print()
    print(summary)
    for model in registered():
        system = system_for(model)
        if not system.runs_on_nodes or section not in system.node_roles:
            continue
        print(f"\nparameters ({model}):")
        print(describe_parameters(model, section))


def node_main(
    factory: Callable[[], Node],
    prog: str,
    section: str,
    summary: str,
    args: Sequence[str] | None = None,
) -> int:
    """The ``main()`` of a node executable: ``--help``, else :func:`run_node`."""
    argv = list(sys.argv if args is None else args)
    if wants_help(argv):
        try:
            print_help(prog, section, summary)
            sys.stdout.flush()
        except BrokenPipeError:  # ``--help | head``: stop quietly, 128 + SIGPIPE
            return stop.stdout_closed()
        return 0
    return run_node(factory, argv, prog=prog)
