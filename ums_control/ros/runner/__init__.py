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

The nodes import this module; it imports none of them. Composing them in one process
is :mod:`ums_control.ros.compose` (``python -m ums_control.ros.compose``); ``python -m
ums_control.ros.runner`` still starts it, through :mod:`ums_control.ros.runner.__main__`
(a module of its own, which nothing imports: no import circle, ``__main__`` blocks
included, ``test/package/test_layers.py``).
"""

from __future__ import annotations

import faulthandler
import math
import os
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import get_default_context, try_shutdown

from ...config import ConfigError
from ...interface import NS_PER_S, TOPIC_DIAGNOSTICS, StampTracker, period_ns
from ...params import DEFAULT_INPUT_RELIABILITY, INPUT_RELIABILITIES
from ...systems import registered, system_for
from .. import loop_profile, stop
from ..command_line import node_command_line, remember_arguments
from ..params import NodeConfig, NodeParameters, describe_parameters

SPIN_TIMEOUT = 0.1
"""Timeout of every ``spin_once`` [s] (finite: see the module docstring)."""
TEARDOWN_TIMEOUT = 15.0
"""Longest clean-up after the spin loop [s] before the process is ended (exit code 1)."""
EXECUTORS = ("single", "events")


# --------------------------------------------------------------------------- health


@dataclass
class Health:
    """Counters a node reports on ``/diagnostics``.

    Attributes
    ----------
    samples : int
        Valid inputs processed (or samples published, for the plant).
    rejected : int
        Messages rejected by validation (never entered any state).
    saturations : int
        Samples whose effort hit the controller's limit.
    deadline_misses : int
        Samples whose processing took longer than one sample period (the realtime
        plant: ticks more than 1.5 periods after the previous one).
    last_input : float or None
        ``time.monotonic()`` of the last valid input.
    last_reason : str
        Reason of the last rejection.
    extra : dict
        Node-specific counters.
    """

    samples: int = 0
    rejected: int = 0
    saturations: int = 0
    deadline_misses: int = 0
    last_input: float | None = None
    last_reason: str = ""
    extra: dict[str, int] = field(default_factory=dict)
    _rate_mark: tuple[float, int] = (0.0, 0)

    def count(self, key: str, n: int = 1) -> None:
        """Add ``n`` to the node-specific counter ``key``."""
        self.extra[key] = self.extra.get(key, 0) + n

    def rate(self, now: float) -> float:
        """Samples per second since the previous call."""
        t0, n0 = self._rate_mark
        self._rate_mark = (now, self.samples)
        if t0 == 0.0 or now <= t0:
            return 0.0
        return (self.samples - n0) / (now - t0)


def loop_qos(depth: int, reliability: str = DEFAULT_INPUT_RELIABILITY) -> QoSProfile:
    """QoS of the control-loop topics: reliable, keep-last ``depth``, volatile (docs/design.md §7).

    ``reliability="best_effort"`` is for a measured input only (``input_reliability``): a
    best-effort subscription also matches a best-effort publisher (a driver or simulator
    bridge on the sensor-data QoS), which a reliable one never does.
    """
    if reliability not in INPUT_RELIABILITIES:
        raise ValueError(f"reliability {reliability!r}: expected one of {INPUT_RELIABILITIES}")
    policy = ReliabilityPolicy[reliability.upper()]
    return QoSProfile(  # type: ignore[no-untyped-call]
        reliability=policy,
        history=HistoryPolicy.KEEP_LAST,
        depth=int(depth),
        durability=DurabilityPolicy.VOLATILE,
    )


class UmsNode(Node):
    """Base class of the ums_control nodes.

    Parameters
    ----------
    node_name : str
        Default node name (``plant``, ``observer``, ``controller``); the parameter
        file section of that name applies (and ``/**``).
    section : str
        Schema section (the node's role).
        It declares the scenario rows and its own rows of the parameter table
        (:func:`ums_control.params.node_specs`) for this role.
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``namespace``,
        ``cli_args``, ``parameter_overrides``, ...), so the nodes compose in one
        process.

    Raises
    ------
    ConfigError
        Invalid parameters (the half-built node is destroyed first).

    Notes
    -----
    The lifecycle nodes (:class:`~ums_control.ros.managed.UmsLifecycleNode`) share
    all of this; they validate at *configure* instead of at construction
    (:attr:`validate_at_start`), and their timers and gated callbacks run only while
    *active* (:meth:`wall_timer`, :meth:`when_active`).
    """

    validate_at_start: bool = True
    """Build the configuration at construction (a lifecycle node: at configure)."""

    def __init__(self, node_name: str, section: str, **kwargs: Any) -> None:
        command_line = node_command_line(
            kwargs.get("context"), kwargs.get("cli_args"), kwargs.get("use_global_arguments", True)
        )
        code_overrides = list(kwargs.get("parameter_overrides") or ())
        super().__init__(node_name, **kwargs)
        self.health = Health()
        self._warned: set[str] = set()
        self.exit_requested = False
        self.exit_code = 0
        """The process's exit code once the node stops (1 after :meth:`fail`)."""
        self.failure = ""
        """What :meth:`fail` said ("" while none)."""
        self._subscribers_awaited = False
        self._wait_subscribers: list[tuple[str, int]] = []
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        try:
            self.parameters = NodeParameters(
                self,
                section,
                self._config_changed,
                command_line=command_line,
                code_overrides=code_overrides,
                validate=self.validate_at_start,
            )
            self.model: str = self.parameters.model
            if self.parameters.config is not None:
                self.take_config(self.parameters.config)
            period = float(self.parameters.ros_value("diagnostics_period"))
        except BaseException:
            self.destroy_node()
            raise
        self._diag_pub = self.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS, 10)
        if period > 0.0:
            self.wall_timer(period, self.publish_diagnostics, always=True)

    def await_subscribers(self) -> None:
        """Before the node's first loop output: wait until its publishers have matched the
        subscriptions ``wait_subscribers`` names (once; at most
        :data:`WAIT_SUBSCRIBERS_TIMEOUT` s, then a warning).

        The plant's ``wait_for`` sees a reader in the graph; this process's *writer* may
        match it a little later (discovery runs per process), and a sample published
        before that is lost to the reader (volatile durability). Waiting here, on the
        writer's own match count, closes that window (inferred from one CI bag that
        lacked its first commands; not reproduced on demand).
        """
        if self._subscribers_awaited:
            return
        self._subscribers_awaited = True
        wanted = self._wait_subscribers
        if not wanted:
            return
        prof = loop_profile.PROFILE
        token = prof.pause() if prof is not None else None
        try:
            self._await_subscribers(wanted)
        finally:
            if prof is not None and token is not None:
                prof.resume(token)

    def _await_subscribers(self, wanted: Sequence[tuple[str, int]]) -> None:
        pubs = {p.topic_name: p for p in self.publishers}
        pending = []
        for topic, n in wanted:
            pub = pubs.get(self.resolve_topic_name(topic))
            if pub is None:
                self.get_logger().warning(f"wait_subscribers: this node publishes no {topic}")
                continue
            pending.append((topic, pub, n))
        deadline = time.monotonic() + WAIT_SUBSCRIBERS_TIMEOUT
        while pending:
            pending = [e for e in pending if e[1].get_subscription_count() < e[2]]
            if pending and time.monotonic() > deadline:
                missing = ", ".join(
                    f"{t} ({p.get_subscription_count()}/{n})" for t, p, n in pending
                )
                self.get_logger().warning(
                    f"publishing after {WAIT_SUBSCRIBERS_TIMEOUT:g} s without every "
                    f"subscriber matched: {missing}"
                )
                return
            if pending:
                time.sleep(0.001)

    def await_acks(self, timeout: float | None = None) -> None:
        """Block until every reliable reader acknowledged what this node published.

        At most ``timeout`` s (default :data:`STOP_ACK_TIMEOUT`) over all its publishers,
        then a warning. Called as the node stops (:func:`_finish_nodes`): a reader that
        lagged (a recorder stalled near the end of a run) would otherwise lose what the
        writer still had to repeat — Fast DDS repeats lost samples on its heartbeat, every
        3 s by default, and the writer goes with the process.
        """
        prof = loop_profile.PROFILE
        token = prof.pause() if prof is not None else None
        try:
            self._await_acks(STOP_ACK_TIMEOUT if timeout is None else float(timeout))
        finally:
            if prof is not None and token is not None:
                prof.resume(token)

    def _await_acks(self, limit: float) -> None:
        deadline = time.monotonic() + limit
        for pub in self.publishers:
            if pub.topic_name in ("/parameter_events", "/rosout"):
                continue
            left = deadline - time.monotonic()
            if left <= 0.0 or not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                self.get_logger().warning(
                    f"stopping with {pub.topic_name} data not acknowledged by every reader "
                    f"within {limit:g} s"
                )
                return

    def take_config(self, cfg: NodeConfig) -> None:
        """Sample period, QoS and the builders' warnings of a (new) configuration."""
        self.dt: float = cfg.scenario.run.dt
        self.dt_ns: int = period_ns(float(cfg.values["rate"]))
        self.qos = loop_qos(cfg.ros["qos_depth"])
        self.input_qos = loop_qos(
            cfg.ros["qos_depth"], cfg.ros.get("input_reliability", DEFAULT_INPUT_RELIABILITY)
        )
        if "wait_subscribers" in cfg.ros:
            self._wait_subscribers = parse_wait_subscribers(cfg.ros["wait_subscribers"])
        for w in cfg.warnings:  # once per node, not at every configure or param set
            if w not in self._warned:
                self._warned.add(w)
                self.get_logger().warning(w)

    def get_logger(self) -> Any:
        """The node's logger (typed wrapper of :meth:`rclpy.node.Node.get_logger`)."""
        return super().get_logger()  # type: ignore[no-untyped-call]

    def create_publisher(self, msg_type: Any, topic: str, *args: Any, **kwargs: Any) -> Any:
        """:meth:`rclpy.node.Node.create_publisher`; timed under ``$UMS_LOOP_PROFILE``
        (:mod:`.loop_profile`)."""
        pub = super().create_publisher(msg_type, topic, *args, **kwargs)
        prof = loop_profile.PROFILE
        if prof is not None:
            prof.publisher(self.get_name(), topic, pub)
        return pub

    def create_subscription(
        self, msg_type: Any, topic: str, callback: Callable[..., None], *args: Any, **kwargs: Any
    ) -> Any:
        """:meth:`rclpy.node.Node.create_subscription`; the callback timed under
        ``$UMS_LOOP_PROFILE`` (:mod:`.loop_profile`)."""
        prof = loop_profile.PROFILE
        if prof is not None:
            callback = prof.callback(self.get_name(), topic, callback)
            if self.get_name() not in prof.nodes:
                prof.nodes.append(self.get_name())
        return super().create_subscription(msg_type, topic, callback, *args, **kwargs)

    def destroy_node(self) -> None:
        """Destroy the node (typed wrapper of :meth:`rclpy.node.Node.destroy_node`); under
        ``$UMS_LOOP_PROFILE`` the process's profile is written first."""
        prof = loop_profile.PROFILE
        if prof is not None:
            try:
                prof.dump()
            except OSError as exc:
                self.get_logger().warning(f"{loop_profile.ENV}: profile not written: {exc}")
        super().destroy_node()  # type: ignore[no-untyped-call]

    @property
    def config(self) -> NodeConfig:
        """The current configuration (updated by accepted ``param set``).

        Raises
        ------
        RuntimeError
            A lifecycle node that is not configured.
        """
        cfg = self.parameters.config
        if cfg is None:
            raise RuntimeError(f"{self.get_fully_qualified_name()} is not configured")
        return cfg

    @property
    def is_active(self) -> bool:
        """Processing inputs and publishing (a plain node: always; see the lifecycle nodes)."""
        return True

    def lifecycle_state(self) -> str | None:
        """Label of the lifecycle state (None: not a lifecycle node)."""
        return None

    def _config_changed(self, cfg: NodeConfig) -> None:
        self.get_logger().info("parameters updated; effective from the next sample")
        self.on_config(cfg)

    def on_config(self, cfg: NodeConfig) -> None:
        """Apply a new configuration (override; called after an accepted ``param set``)."""

    def on_stop(self) -> None:
        """Last words before the process ends, the context still valid (override)."""

    def when_active(self, callback: Callable[..., None]) -> Callable[..., None]:
        """``callback`` for a subscription, called only while :attr:`is_active`."""
        return callback

    def wall_timer(
        self, period: float, callback: Callable[[], None], *, always: bool = False
    ) -> Any:
        """A timer on the steady clock: fires even while sim time is paused.

        The callback is skipped once the context is shutting down (SIGINT/SIGTERM), so a
        timer that fires during shutdown does not publish on an invalid context, and,
        unless ``always``, while the node is not :attr:`is_active` (a lifecycle node
        that is not active).
        """

        def guarded() -> None:
            if self.context.ok() and (always or self.is_active):
                callback()

        return self.create_timer(period, guarded, clock=self._steady)

    def reject(self, what: str, reason: str) -> None:
        """Count a rejected message and warn (throttled to one line per second)."""
        self.health.rejected += 1
        self.health.last_reason = f"{what}: {reason}"
        self.get_logger().warning(
            f"rejected {what}: {reason} ({self.health.rejected} rejected so far)",
            throttle_duration_sec=1.0,
        )

    def fail(self, message: str) -> None:
        """Stop the node as failed: one ERROR line, ``/diagnostics`` at ERROR, exit code 1.

        The message is logged once and becomes the diagnostic status' message; the spin
        loop ends (``exit_requested``) and the process exits with code 1 after the usual
        stop (:func:`run_node`: readers' acknowledgements awaited, nodes destroyed).
        """
        if self.failure:
            return
        self.failure = message
        self.exit_code = 1
        self.get_logger().error(message)
        if self.context.ok():
            self.publish_diagnostics()
        self.exit_requested = True

    # ------------------------------------------------------------------ diagnostics

    def diagnostic_values(self) -> dict[str, Any]:
        """Node-specific key/values for ``/diagnostics`` (override to extend)."""
        return {}

    def diagnostic_level(self) -> tuple[int, str]:
        """(level, message) of the node's diagnostic status (override to refine)."""
        return int.from_bytes(DiagnosticStatus.OK, "little"), "ok"

    def publish_diagnostics(self) -> None:
        """Publish one ``diagnostic_msgs/DiagnosticArray`` with this node's status."""
        now = time.monotonic()
        h = self.health
        age = -1.0 if h.last_input is None else now - h.last_input
        values: dict[str, Any] = {
            "model": self.model,
            "rate_hz": f"{h.rate(now):.1f}",
            "samples": h.samples,
            "last_sample_age_s": f"{age:.3f}",
            "rejected": h.rejected,
            "saturations": h.saturations,
            "deadline_misses": h.deadline_misses,
        }
        values.update(h.extra)
        state = self.lifecycle_state()
        if state is not None:
            values["lifecycle_state"] = state
        if self.parameters.config is not None:
            values.update(self.diagnostic_values())
        if h.last_reason:
            values["last_rejection"] = h.last_reason
        if self.failure:
            level, message = diagnostic_level("ERROR"), self.failure
        elif state is None or state == "active":
            level, message = self.diagnostic_level()
        else:  # unconfigured or inactive on purpose: not a fault
            level, message = diagnostic_level("OK"), state
        st = DiagnosticStatus()
        st.level = level.to_bytes(1, "little")
        st.name = self.get_fully_qualified_name()
        st.message = message
        st.hardware_id = "ums_control"
        st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [st]
        self._diag_pub.publish(msg)


STOP_ACK_TIMEOUT = 3.5
"""Longest wait of :meth:`UmsNode.await_acks` at a stop [s]: above Fast DDS' 3 s
heartbeat period, below the launcher's 5 s before it kills a node that does not stop."""

WAIT_SUBSCRIBERS_TIMEOUT = 5.0
"""Longest wait of :meth:`UmsNode.await_subscribers` [s]."""


def parse_wait_subscribers(entries: Sequence[str]) -> list[tuple[str, int]]:
    """``wait_subscribers`` entries ``topic:n`` as (topic, n); blanks are skipped.

    Raises
    ------
    ConfigError
        An entry that is not ``topic:n`` with n >= 0.
    """
    out = []
    for entry in entries:
        text = str(entry).strip()
        if not text:
            continue
        topic, _, count = text.rpartition(":")
        if not topic or not count.isdigit():
            raise ConfigError(f"wait_subscribers: {text!r} is not 'topic:n' (n >= 0)")
        out.append((topic, int(count)))
    return out


def input_tracker(dt_ns: int, dt: float, ros: Mapping[str, Any]) -> StampTracker:
    """The :class:`~ums_control.interface.StampTracker` of a node's input (docs/design.md §7.1).

    From the node's ROS-only parameters ``max_gap``, ``time_origin`` (< 0: the first
    accepted stamp) and ``max_stamp_lead`` [s].
    """
    origin = float(ros["time_origin"])
    return StampTracker(
        dt_ns,
        dt,
        max_gap_ns=round(float(ros["max_gap"]) * NS_PER_S),
        time_origin_ns=None if origin < 0.0 else round(origin * NS_PER_S),
        max_lead_ns=round(float(ros["max_stamp_lead"]) * NS_PER_S),
    )


def all_finite(values: Iterable[Any]) -> bool:
    """Every value is a finite number (scalars of a core state tuple)."""
    try:
        return all(math.isfinite(v) for v in values)
    except TypeError:
        return False


def diagnostic_level(name: str) -> int:
    """``DiagnosticStatus`` level constant (``OK``, ``WARN``, ``ERROR``, ``STALE``) as int."""
    return int.from_bytes(getattr(DiagnosticStatus, name), "little")


# --------------------------------------------------------------------------- main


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
    failed; 1: a node called :meth:`UmsNode.fail`)."""
    return max((int(getattr(n, "exit_code", 0)) for n in nodes), default=0)


def _finish_nodes(nodes: Sequence[Node], context: Any) -> None:
    """Each node's last words (:meth:`UmsNode.on_stop`), then what it published
    acknowledged (:meth:`UmsNode.await_acks`), while the context is valid."""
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
        :meth:`UmsNode.fail` (its ERROR line logged, no traceback), 2 on a
        configuration error (one line on stderr, no traceback).

    Notes
    -----
    rclpy is initialised without its signal handlers: SIGINT and SIGTERM only
    request a stop (:mod:`.stop`), at any moment and any number of times. The
    loop ends, every node's :meth:`UmsNode.on_stop` runs while the context is still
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
