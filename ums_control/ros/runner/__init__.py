"""The shared Jazzy ``main()`` idiom and node plumbing of ums_control (docs/design.md §7).

* :func:`run_node` — ``rclpy.init(args)``, construct the node(s), spin with the
  executor chosen by the ``executor`` parameter (``single`` = SingleThreadedExecutor,
  ``events`` = ``rclpy.experimental.EventsExecutor``; default ``$UMS_EXECUTOR`` or
  ``events``), always with a finite timeout (``EventsExecutor.spin()`` without one
  never fires timers and ignores SIGTERM in this rclpy), and stop cleanly on SIGINT /
  SIGTERM / a node's ``exit_requested``: nodes destroyed, ``try_shutdown()``.
  Exit code 0 on a clean stop, 1 when a node failed (:meth:`UmsNode.fail`: one
  ERROR line, e.g. a diverged simulator), 2 with a one-line message (no traceback) on a
  configuration error (:class:`ums_control.config.ConfigError`, an unreadable
  ``--params-file``); 1 with a stack dump if the DDS teardown hangs for more than
  :data:`TEARDOWN_TIMEOUT` (a Fast DDS 2.14 race, see :func:`run_node`).
* :class:`UmsNode` — the base of the plant, observer and controller nodes:
  schema parameters (:mod:`ums_control.ros.params`), the loop QoS (reliable, keep-last
  ``qos_depth``), wall-clock timers, counted and throttled rejection of bad
  messages, and ``/diagnostics`` at ``diagnostics_period``.

The package's modules, one concept each (everything above is importable from
:mod:`ums_control.ros.runner` itself): :mod:`.node` (:class:`UmsNode`),
:mod:`.health` (the counters, the diagnostic levels), :mod:`.inputs` (loop QoS, input
stamps, ``wait_subscribers``, finite values), :mod:`.process` (:func:`run_node`,
:func:`node_main`, the executor, the spin loop, ``realtime_priority``).

The nodes import this package; it imports none of them. Composing them in one process
is :mod:`ums_control.ros.compose` (``python -m ums_control.ros.compose``); ``python -m
ums_control.ros.runner`` still starts it, through :mod:`ums_control.ros.runner.__main__`
(a module of its own, which nothing imports: no import circle, ``__main__`` blocks
included, ``test/package/test_layers.py``).
"""

from .health import Health, diagnostic_level
from .inputs import all_finite, input_tracker, loop_qos, parse_wait_subscribers
from .node import STOP_ACK_TIMEOUT, WAIT_SUBSCRIBERS_TIMEOUT, UmsNode
from .process import (
    EXECUTORS,
    SPIN_TIMEOUT,
    TEARDOWN_TIMEOUT,
    apply_realtime_priority,
    make_executor,
    node_main,
    nodes_exit_code,
    print_help,
    run_node,
    set_fifo_priority,
    spin_until_done,
    wants_help,
)

__all__ = [
    "EXECUTORS",
    "SPIN_TIMEOUT",
    "STOP_ACK_TIMEOUT",
    "TEARDOWN_TIMEOUT",
    "WAIT_SUBSCRIBERS_TIMEOUT",
    "Health",
    "UmsNode",
    "all_finite",
    "apply_realtime_priority",
    "diagnostic_level",
    "input_tracker",
    "loop_qos",
    "make_executor",
    "node_main",
    "nodes_exit_code",
    "parse_wait_subscribers",
    "print_help",
    "run_node",
    "set_fifo_priority",
    "spin_until_done",
    "wants_help",
]
