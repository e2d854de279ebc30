"""The base of the ums_control nodes (docs/design.md §7): :class:`UmsNode`.

Schema parameters (:mod:`ums_control.ros.params`), the loop QoS (reliable, keep-last
``qos_depth``), wall-clock timers, counted and throttled rejection of bad messages,
waiting for the readers (``wait_subscribers``) and for their acknowledgements at a
stop, and ``/diagnostics`` at ``diagnostics_period``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.duration import Duration
from rclpy.node import Node

from ...interface import TOPIC_DIAGNOSTICS, period_ns
from ...params import DEFAULT_INPUT_RELIABILITY
from .. import loop_profile
from ..command_line import node_command_line
from ..params import NodeConfig, NodeParameters
from .health import Health, diagnostic_level
from .inputs import loop_qos, parse_wait_subscribers

STOP_ACK_TIMEOUT = 3.5
"""Longest wait of :meth:`UmsNode.await_acks` at a stop [s]: above Fast DDS' 3 s
heartbeat period, below the launcher's 5 s before it kills a node that does not stop."""

WAIT_SUBSCRIBERS_TIMEOUT = 5.0
"""Longest wait of :meth:`UmsNode.await_subscribers` [s]."""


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
        then a warning. Called as the node stops (:func:`.process.run_node`): a reader that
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
