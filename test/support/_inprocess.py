"""Nodes built in this process, on a context of their own (tests that call callbacks directly).

:func:`ros_context` is an initialised rclpy context on the test process's domain, shut down
on exit; :func:`node_in_process` builds a node on it with a scenario section's values (plus
ROS-only ones) as parameter overrides, without parameter services or rosout;
:func:`controller_in_process` is the two for one ``ControllerNode``; :func:`capture`
replaces a publisher's ``publish`` by an append to a list, so a test reads what a node
would have sent without any DDS traffic.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from typing import Any


@contextmanager
def ros_context(domain_id: int | None = None) -> Iterator[Any]:
    """An initialised ``rclpy.context.Context`` on ``domain_id`` (default: this process's
    ``ROS_DOMAIN_ID``), without signal handlers, shut down when the block ends."""
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    ctx = Context()
    rclpy.init(
        context=ctx,
        domain_id=int(os.environ["ROS_DOMAIN_ID"]) if domain_id is None else domain_id,
        signal_handler_options=SignalHandlerOptions.NO,
    )
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


def node_in_process(
    cls: type,
    ctx: Any,
    name: str,
    values: Mapping[str, Any],
    services: bool = False,
    **kw: Any,
) -> Any:
    """A ``cls`` node named ``name`` on ``ctx`` with ``values`` as parameter overrides, no
    rosout, and parameter services only with ``services`` (``kw``: further node arguments,
    e.g. ``namespace``)."""
    from rclpy.parameter import Parameter

    return cls(
        node_name=name,
        context=ctx,
        parameter_overrides=[Parameter(k, value=v) for k, v in values.items()],
        start_parameter_services=services,
        enable_rosout=False,
        **kw,
    )


@contextmanager
def controller_in_process(name: str, values: Mapping[str, Any]) -> Iterator[Any]:
    """A ``ControllerNode`` named ``name`` + this process's pid, on a context of its own
    (:func:`ros_context`), with ``values`` as overrides; destroyed, and its context shut
    down, when the block ends."""
    from ums_control.ros.controller_node import ControllerNode

    with ros_context() as ctx:
        node = node_in_process(ControllerNode, ctx, f"{name}{os.getpid()}", values)
        try:
            yield node
        finally:
            node.destroy_node()


def capture(pub: Any, convert: Callable[[Any], Any]) -> list[Any]:
    """Replace ``pub.publish`` by an append of ``convert(message)`` to the list returned
    (convert to values or copy: nodes reuse their messages)."""
    out: list[Any] = []
    pub.publish = lambda m: out.append(convert(m))
    return out
