"""``params/``: every parameter of ums_control, declared once (docs/design.md §6).

In the spirit of ros2_controllers' generate_parameter_library: one row per parameter
(:class:`~.spec.ParamSpec`: name, type, default or *required*, bounds, description
with its unit, read-only, which nodes, whether a scenario file carries it), and from
that one table come the scenario-file validation (:mod:`ums_control.config`), the
nodes' ROS declarations and descriptors and their ``ros2 param set`` checks
(:mod:`ums_control.ros.params`), the recorder's parameters, ``--help`` and the table
of ``docs/parameters.md`` (:mod:`.render`).

* :mod:`.spec` — the row type and the value check;
* :mod:`.scenario_rows` — the rows of a scenario file (model, rate, physics, gains);
* :mod:`.node_rows` — the nodes' own rows (QoS, executor, start-up, the recorder's);
* :mod:`.table` — :data:`~.table.SCHEMA` and its look-ups by model and node;
* :mod:`.render` — ``--help`` text and the docs table.

Imports: ``core``, ``systems``, ``markers``; never ``rclpy``, ``yaml``.
"""

from .node_rows import (
    DEFAULT_INPUT_RELIABILITY,
    EFFORT_SOURCES,
    EXECUTORS,
    INPUT_RELIABILITIES,
    NODE_ROWS,
    TAKE_MODES,
)
from .scenario_rows import SCENARIO_ROWS
from .spec import LOOP_NODES, ROS_TYPE_NAMES, ParamKind, ParamSpec, check_value, constraints
from .table import (
    SCHEMA,
    did_you_mean,
    missing_message,
    model_spec,
    node_specs,
    recorder_specs,
    required_names,
    specs_for,
)

__all__ = [
    "DEFAULT_INPUT_RELIABILITY",
    "EFFORT_SOURCES",
    "EXECUTORS",
    "INPUT_RELIABILITIES",
    "LOOP_NODES",
    "NODE_ROWS",
    "ROS_TYPE_NAMES",
    "SCENARIO_ROWS",
    "SCHEMA",
    "TAKE_MODES",
    "ParamKind",
    "ParamSpec",
    "check_value",
    "constraints",
    "did_you_mean",
    "missing_message",
    "model_spec",
    "node_specs",
    "recorder_specs",
    "required_names",
    "specs_for",
]
