"""Lifecycle (managed) nodes of ums_control: the observer and the controller (docs/design.md §7).

As ros2_control's controllers, :class:`UmsLifecycleNode` follows the ROS 2 node
lifecycle (``lifecycle_msgs``; ``ros2 lifecycle set /controller activate``):

* *unconfigured*: parameters declared (types checked, the parameter-file section
  found, :mod:`.params`), nothing else; a ``param set`` is checked value by value.
* *configure*: the values are validated and built into the core dataclasses
  (:meth:`~.params.NodeParameters.load`); invalid ones fail the transition (one
  line in the log) and the node stays unconfigured. Then the node's
  :meth:`on_configured` creates its publishers, subscriptions and timers.
* *activate*: inputs are processed and commands / estimates published
  (:meth:`~.runner.UmsNode.when_active` callbacks and the timers run only while
  active; :meth:`on_activated`).
* *deactivate*: :meth:`on_deactivating` (the controller publishes one zero
  command), then nothing until the next activation.
* *cleanup* destroys what *configure* created (everything made since, timers
  recreated by a ``param set`` included) and forgets the configuration;
  *shutdown* does the same from any state (a final zero command when active) and
  ends the process (``exit_requested``).

``autostart`` (default true) configures and activates at construction, so a plain
``ros2 run``, ``ums-control run``, the launch file and :func:`~.runner.compose`
bring the nodes up as before; a configure that fails there raises
:class:`~ums_control.config.ConfigError` (the process exits with code 2 and one
line). With ``autostart: false`` the node waits, unconfigured, for an operator.
Schema parameters, diagnostics (plus ``lifecycle_state``; an unconfigured or
inactive node reports OK with its state) and reject counting are
:class:`~.runner.UmsNode`'s.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from ..config import ConfigError
from .params import NodeConfig
from .runner import UmsNode

SUCCESS = TransitionCallbackReturn.SUCCESS
FAILURE = TransitionCallbackReturn.FAILURE


class UmsLifecycleNode(UmsNode, LifecycleNode):
    """:class:`~.runner.UmsNode` as a ROS 2 lifecycle node (see the module docstring).

    Parameters
    ----------
    node_name, section, **kwargs
        As :class:`~.runner.UmsNode`; the table's rows of ``section`` must include
        ``autostart`` (docs/parameters.md).

    Raises
    ------
    ConfigError
        Invalid parameters at construction, or, with ``autostart``, a failed
        configure (the half-built node is destroyed first).
    """

    validate_at_start = False

    def __init__(self, node_name: str, section: str, **kwargs: Any) -> None:
        self._active = False
        self._starting = True
        self._base_entities: frozenset[Any] = frozenset()
        self.configure_error = ""
        super().__init__(node_name, section, **kwargs)
        try:
            if bool(self.parameters.ros_value("autostart")):
                if self.trigger_configure() != SUCCESS:  # type: ignore[no-untyped-call]
                    raise ConfigError(self.configure_error or f"{self._fqn}: configure failed")
                if self.trigger_activate() != SUCCESS:  # type: ignore[no-untyped-call]
                    raise ConfigError(f"{self._fqn}: activate failed")
            else:
                self.get_logger().info(
                    f"unconfigured (autostart false): ros2 lifecycle set {self._fqn} "
                    "configure, then activate"
                )
        except BaseException:
            self.destroy_node()
            raise
        finally:
            self._starting = False

    @property
    def _fqn(self) -> str:
        return str(self.get_fully_qualified_name())

    # ------------------------------------------------------------------ state

    @property
    def is_active(self) -> bool:
        """In the *active* state."""
        return self._active

    def lifecycle_state(self) -> str:
        """``unconfigured``, ``inactive``, ``active`` or ``finalized`` (or a transition)."""
        return str(self._state_machine.current_state[1])

    def when_active(self, callback: Callable[..., None]) -> Callable[..., None]:
        """``callback`` for a subscription, called only while *active*."""

        def gated(*args: Any) -> None:
            if self._active:
                callback(*args)

        return gated

    # ------------------------------------------------------------------ hooks

    def on_configured(self, cfg: NodeConfig) -> None:
        """Create publishers, subscriptions, timers and state (override).

        Raises
        ------
        ConfigError
            Fails the transition (the node stays unconfigured).
        """

    def on_activated(self) -> None:
        """Entering *active* (override)."""

    def on_deactivating(self) -> None:
        """Leaving *active*, still able to publish (override: the controller's zero)."""

    # ------------------------------------------------------------------ transitions

    def _entities(self) -> frozenset[Any]:
        return frozenset((*self.publishers, *self.subscriptions, *self.timers))

    def _release(self) -> None:
        """Destroy what was created since *configure*; forget the configuration."""
        for e in self._entities() - self._base_entities:
            if e in set(self.timers):
                self.destroy_timer(e)
            elif e in set(self.subscriptions):
                self.destroy_subscription(e)
            else:
                self.destroy_publisher(e)
        self.parameters.unload()

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Validate and build the parameters, then :meth:`on_configured`."""
        self._base_entities = self._entities()
        try:
            cfg = self.parameters.load()
            self.take_config(cfg)
            self.on_configured(cfg)
        except ConfigError as exc:
            self._release()
            text = str(exc).strip() or type(exc).__name__
            self.configure_error = text.splitlines()[0]
            if not self._starting:  # at start-up the process reports it (exit 2)
                self.get_logger().error(f"configure failed: {self.configure_error}")
            return FAILURE
        self.configure_error = ""
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start processing inputs."""
        self._active = True
        self.on_activated()
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """:meth:`on_deactivating`, then stop processing inputs."""
        self.on_deactivating()
        self._active = False
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Back to unconfigured: destroy what *configure* created."""
        self._release()
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Finalized: as deactivate + cleanup, then the process ends."""
        if self._active:
            self.on_deactivating()
            self._active = False
        if self.parameters.config is not None:
            self._release()
        self.exit_requested = True
        return super().on_shutdown(state)

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """An exception in a transition: release everything, back to unconfigured."""
        self._active = False
        self._release()
        return SUCCESS
