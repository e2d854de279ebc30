"""One parameter-table row as one ROS 2 parameter declaration (docs/design.md §6, §7).

:func:`declare_row` declares a row of :mod:`ums_control.params` on a node with the row's
``ParameterDescriptor`` (:func:`descriptor`: description, bounds and choices as
``additional_constraints``, ``read_only`` for the structural ones, the node's own bounded
rows also as rclpy ranges); :func:`plain` turns a parameter value back into Python
values. The only place a ums_control node declares a parameter
(``test/package/test_param_declarations.py``); :mod:`.params` and
:mod:`.recorder_params` declare through it.
"""

from __future__ import annotations

import sys
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..config import ConfigError
from ..params import ParamSpec, constraints

__all__ = ["declare_row", "descriptor", "plain"]


_FLOAT_MAX = sys.float_info.max
_INT_MAX = 2**63 - 1


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The descriptor of a row: description, read-only, bounds and choices as text.

    A scenario row's bounds are text only (``additional_constraints``): rclpy checks a
    descriptor's ``floating_point_range`` before any callback, so a range would answer
    ``ros2 param set /controller k1 -1.0`` with rclpy's own message; the table's check
    answers instead ("controller.k1: must be > 0, got -1"). A row with
    :attr:`~ums_control.params.ParamSpec.ros_range` (the nodes' own: ``qos_depth``,
    ``max_gap``, ...) also carries them as an rclpy range.
    """
    d = ParameterDescriptor(name=spec.name, description=spec.description, read_only=spec.read_only)
    extra = constraints(spec)
    if extra:
        d.additional_constraints = extra
    if spec.ros_range and (spec.minimum is not None or spec.maximum is not None):
        lo, hi = spec.minimum, spec.maximum
        if spec.kind == "float":
            d.floating_point_range = [
                FloatingPointRange(
                    from_value=-_FLOAT_MAX if lo is None else float(lo),
                    to_value=_FLOAT_MAX if hi is None else float(hi),
                )
            ]
        elif spec.kind == "int":
            d.integer_range = [
                IntegerRange(
                    from_value=-_INT_MAX - 1 if lo is None else int(lo),
                    to_value=_INT_MAX if hi is None else int(hi),
                    step=1,
                )
            ]
    return d


_ROS_TYPES = {
    "float": Parameter.Type.DOUBLE,
    "int": Parameter.Type.INTEGER,
    "str": Parameter.Type.STRING,
    "bool": Parameter.Type.BOOL,
    "float_array": Parameter.Type.DOUBLE_ARRAY,
    "str_array": Parameter.Type.STRING_ARRAY,
}
"""A row's ``kind`` → its rclpy parameter type (``ROS_TYPE_NAMES`` names them)."""


def declare_row(
    node: Node,
    spec: ParamSpec,
    overrides: dict[str, Parameter],
    source: str,
    default: Any = None,
) -> None:
    """Declare one row of the parameter table on ``node``, with its :func:`descriptor`.

    Parameters
    ----------
    node : rclpy.node.Node
    spec : ParamSpec
    overrides : dict
        The node's parameter overrides (rclpy's ``_parameter_overrides``); a YAML
        integer where the row wants a float (``duration: 30``, ``[0, 0]``) is made one
        there, as the offline loader accepts it.
    source : str
        Named in error messages (the node's name).
    default : optional
        Instead of the row's default (``executor``: ``$UMS_EXECUTOR``).

    Raises
    ------
    ConfigError
        An override of the wrong type (a boolean for a string: "quote it"), or one
        rclpy refuses (its message).
    """
    want = _ROS_TYPES[spec.kind]
    ov = overrides.get(spec.name)
    if ov is not None and want == Parameter.Type.STRING and ov.type_ == Parameter.Type.BOOL:
        raise ConfigError(
            f"{source}: {spec.name}: expected a string, got the boolean "
            f"{str(ov.value).lower()} (ROS 2 reads an unquoted y, n, yes, no, on, off, true "
            "or false as a boolean: quote it)"
        )
    if ov is not None and want == Parameter.Type.DOUBLE and ov.type_ == Parameter.Type.INTEGER:
        overrides[spec.name] = Parameter(  # type: ignore[no-untyped-call]
            spec.name, Parameter.Type.DOUBLE, float(ov.value)
        )
    elif (
        ov is not None
        and want == Parameter.Type.DOUBLE_ARRAY
        and ov.type_ == Parameter.Type.INTEGER_ARRAY
    ):
        overrides[spec.name] = Parameter(  # type: ignore[no-untyped-call]
            spec.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in ov.value]
        )
    value = spec.default if default is None else default
    if spec.kind == "float":
        value = float(value)
    elif spec.kind == "float_array":
        value = [float(v) for v in value]
    desc = descriptor(spec)
    if isinstance(value, list) and not value:
        # rclpy types an empty list as a byte array and then refuses the file's
        # strings (``system.constants: [k, m]``): the table's check checks it
        desc.dynamic_typing = True
    try:
        node.declare_parameter(spec.name, value, desc)
    except ParameterException as exc:
        raise ConfigError(f"{source}: {spec.name}: {exc}") from None


def plain(value: Any) -> Any:
    """rclpy parameter value → plain Python (arrays as lists)."""
    if isinstance(value, (str, bytes, bool, int, float)) or value is None:
        return value
    return list(value)
