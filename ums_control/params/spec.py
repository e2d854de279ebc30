"""One parameter's declaration and its value check (docs/design.md §6).

:class:`ParamSpec` is the one declaration type of every parameter of ums_control:
the scenario schema's (model, rate, physical parameters, gains) and the nodes' own
(QoS depth, executor, the plant's start-up handshake, the recorder's bag). From a row
come the scenario-file validation (:func:`check_value`), the nodes' ROS declarations
and descriptors, ``--help``, the run-time ``ros2 param set`` checks and the table of
``docs/parameters.md``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

from ..systems.base import ConfigError

__all__ = [
    "LOOP_NODES",
    "ROS_TYPE_NAMES",
    "ParamKind",
    "ParamSpec",
    "check_value",
    "constraints",
]

ParamKind = Literal["float", "int", "str", "float_array", "str_array", "bool"]

LOOP_NODES: tuple[str, ...] = ("plant", "observer", "controller")
"""The nodes of a closed loop (the sections of a scenario file); ``common`` means all of them."""

ROS_TYPE_NAMES: dict[str, str] = {
    "float": "double",
    "int": "integer",
    "str": "string",
    "bool": "bool",
    "float_array": "double_array",
    "str_array": "string_array",
}
"""A row's ``kind`` → the name of its ``rcl_interfaces/ParameterType`` (``--help``, docs)."""


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: declared once, for every node that has it.

    Attributes
    ----------
    name : str
        Parameter name (the paper's symbol where there is one).
    kind : {"float", "int", "str", "float_array", "str_array", "bool"}
        Its type (the ROS type: :data:`ROS_TYPE_NAMES`).
    default : Any
        Declared value; a ``required`` row's default is the paper's value, used only
        with ``allow_defaults``.
    description : str
        Shown by ``ros2 param describe`` and ``--help``; includes the unit in brackets.
    models : tuple of str
        Models (systems' ``param_tag``) the parameter applies to.
    nodes : tuple of str
        Nodes that declare it: ``plant``, ``observer``, ``controller``, ``recorder``;
        ``common`` is every node of the model's loop (and, in a scenario file, the
        ``/**`` section).
    minimum : float or None
        Inclusive lower bound.
    maximum : float or None
        Inclusive upper bound (keeps derived quantities such as dt or N representable).
    positive : bool
        Strictly positive (every element for arrays).
    length : int or None
        Required array length.
    choices : tuple of str or None
    read_only : bool
        Structural: cannot be changed at run time.
    required : bool
        A scenario file, and the parameters of a node that uses it, must give it: the
        model, the sample rate, the physical parameters and every observer and
        controller gain. A node or file without it refuses to start (fail closed).
    scenario : bool
        Part of the scenario: a scenario file may carry it, the offline loader
        validates it and it reaches the core dataclasses. False: a node's own
        parameter (QoS, executor, start-up), in ``NodeConfig.ros``.
    unique : bool
        A list of distinct, non-empty names (``joint_names``).
    ros_range : bool
        The bounds also go to the descriptor as an rclpy range, so rclpy refuses an
        out-of-range value before the node's check (with its own message). False:
        the bounds are descriptor text and :func:`check_value` answers.
    """

    name: str
    kind: ParamKind
    default: Any
    description: str
    models: tuple[str, ...] = ("fjm", "usv", "class1")
    nodes: tuple[str, ...] = ("common",)
    minimum: float | None = None
    maximum: float | None = None
    positive: bool = False
    length: int | None = None
    choices: tuple[str, ...] | None = None
    read_only: bool = False
    required: bool = False
    scenario: bool = True
    unique: bool = False
    ros_range: bool = False

    def declared_by(self, node: str) -> bool:
        """Whether node ``node`` (a loop role or ``recorder``) declares this row."""
        return node in self.nodes or ("common" in self.nodes and node in LOOP_NODES)


def constraints(spec: ParamSpec) -> str:
    """The row's bounds and choices as text (``one of: a, b; > 0; 2 values``), "" if none."""
    extra = []
    if spec.choices:
        extra.append("one of: " + ", ".join(spec.choices))
    if spec.positive:
        extra.append("> 0")
    if spec.minimum is not None:
        extra.append(f">= {spec.minimum:g}")
    if spec.maximum is not None:
        extra.append(f"<= {spec.maximum:g}")
    if spec.length is not None:
        extra.append(f"{spec.length} {'distinct names' if spec.unique else 'values'}")
    return "; ".join(extra)


def check_value(spec: ParamSpec, value: Any, where: str) -> Any:
    """Type- and range-check one value; returns it normalised (floats, lists).

    Raises
    ------
    ConfigError
        One line starting with ``where``.
    """
    k = spec.kind
    if k == "str":
        if isinstance(value, bool):
            raise ConfigError(
                f"{where}: expected a string, got the boolean {str(value).lower()} (ROS 2 reads "
                "an unquoted y, n, yes, no, on, off, true or false as a boolean: quote it)"
            )
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {type(value).__name__}")
        if spec.choices is not None and value not in spec.choices:
            raise ConfigError(f"{where}: {value!r} is not one of {', '.join(spec.choices)}")
        return value
    if k == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true/false, got {value!r}")
        return value
    if k == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        if spec.minimum is not None and value < spec.minimum:
            raise ConfigError(f"{where}: must be >= {spec.minimum:g}, got {value}")
        if spec.maximum is not None and value > spec.maximum:
            raise ConfigError(f"{where}: must be <= {spec.maximum:g}, got {value}")
        return value
    if k == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        v = _to_float(value, where)
        _check_number(spec, v, where)
        return v
    if k == "str_array":
        return _check_names(spec, value, where)
    # float_array
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ConfigError(f"{where}: expected a list of numbers, got {value!r}")
    vals = []
    for i, item in enumerate(value):
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            raise ConfigError(f"{where}[{i}]: expected a number, got {item!r}")
        v = _to_float(item, f"{where}[{i}]")
        _check_number(spec, v, f"{where}[{i}]")
        vals.append(v)
    if spec.length is not None and len(vals) != spec.length:
        raise ConfigError(f"{where}: expected {spec.length} values, got {len(vals)}")
    return vals


def _check_names(spec: ParamSpec, value: Any, where: str) -> list[str]:
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise ConfigError(f"{where}: expected a list of strings, got {value!r}")
    bad = next((i for i, item in enumerate(value) if not isinstance(item, str)), None)
    if bad is not None:
        raise ConfigError(f"{where}[{bad}]: expected a string, got {value[bad]!r}")
    names = [str(item) for item in value]
    if spec.unique and spec.length is not None:
        if len(names) != spec.length or len(set(names)) != spec.length or "" in names:
            raise ConfigError(
                f"{where}: expected {spec.length} distinct, non-empty names, got {names!r}"
            )
    elif spec.length is not None and len(names) != spec.length:
        raise ConfigError(f"{where}: expected {spec.length} names, got {len(names)}")
    return names


def _check_number(spec: ParamSpec, v: float, where: str) -> None:
    if not math.isfinite(v):
        raise ConfigError(f"{where}: must be finite, got {v}")
    if spec.positive and v <= 0.0:
        raise ConfigError(f"{where}: must be > 0, got {v:g}")
    if spec.minimum is not None and v < spec.minimum:
        raise ConfigError(f"{where}: must be >= {spec.minimum:g}, got {v:g}")
    if spec.maximum is not None and v > spec.maximum:
        raise ConfigError(f"{where}: must be <= {spec.maximum:g}, got {v:g}")


def _to_float(value: int | float, where: str) -> float:
    try:
        return float(value)
    except OverflowError:
        raise ConfigError(f"{where}: number too large for a float") from None
