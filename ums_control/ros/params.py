"""Schema-driven ROS 2 parameters of the ums_control nodes (docs/design.md §6, §7).

A node declares its parameters from :func:`ums_control.config.specs_for` (the same
table the offline loader validates scenario files with), each with a
``ParameterDescriptor`` (description, bounds and choices as
``additional_constraints``, ``read_only`` for the structural ones such as ``model``,
``type``, ``mode``, ``rate``; the ROS-only parameters have ranges). ``model`` is
declared first: it decides which other parameters exist.

Values come from rcl's parameter overrides, so a ``--params-file`` scenario file
applies both its ``/**`` section and the node's own section (``/**/controller``),
exactly as the offline loader merges them. Two rules on top of rcl's
(:func:`node_command_line`, read from the arguments ``rclpy.init`` and the node
got): a command-line ``-p [node:]name:=value`` wins over every file section (rcl
files a plain ``-p`` under ``/**``, which a node section beats); and a node none of
whose ``--params-file`` sections names it refuses to start with a one-line
:class:`~ums_control.config.ConfigError` naming the files and the section it needs
(:func:`own_section_error`), unless ``allow_defaults`` is set or its code passed
parameters of its own section as ``parameter_overrides``.

The node then builds the core dataclasses with the config builders
(:func:`ums_control.config.validate_section`,
:func:`ums_control.config.scenario_from_sections`), so a node and the offline
simulator read one file into identical numbers.

A ``ros2 param set`` is validated by the same validator and builders (reason in
``SetParametersResult.reason`` on rejection); accepted values are handed to the
node's ``on_change`` callback after rclpy stored them, so new gains take effect
from the next sample.

Besides the schema, every node has a few ROS-only parameters (QoS depth,
executor, diagnostics period; the plant's lock-step handshake): :data:`COMMON_ROS`,
:data:`PLANT_ROS`, :data:`CONTROLLER_ROS`.
"""

from __future__ import annotations

import dataclasses
import os
import re
import sys
import weakref
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rcl_interfaces.msg import Parameter as ParameterMsg
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter, get_parameter_value
from rclpy.utilities import get_default_context

from ..config import (
    SCHEMA,
    ConfigError,
    ParamSpec,
    did_you_mean,
    load_ros_yaml,
    missing_message,
    scenario_from_sections,
    specs_for,
    validate_section,
)
from ..core.scenario import Scenario
from ..core.simulate import NOT_ON_NODES
from ..systems import registered, system_for

_FLOAT_MAX = sys.float_info.max
_INT_MAX = 2**63 - 1


@dataclass(frozen=True)
class RosParam:
    """A ROS-only parameter (not part of the scenario schema).

    Attributes
    ----------
    name : str
    default : bool, int, float, str or list of str
        Its type is the parameter's type.
    description : str
    read_only : bool
    minimum, maximum : float or None
    choices : tuple of str or None
    length : int or None
        A list of strings must hold exactly this many distinct, non-empty names.
    """

    name: str
    default: Any
    description: str
    read_only: bool = True
    minimum: float | None = None
    choices: tuple[str, ...] | None = None
    maximum: float | None = None
    length: int | None = None


def _default_executor() -> str:
    return os.environ.get("UMS_EXECUTOR", "events")


COMMON_ROS: tuple[RosParam, ...] = (
    RosParam("allow_defaults", False,
             "start although no section of a --params-file applies to this node (the "
             "schema defaults, on purpose); otherwise such a node refuses to start"),
    RosParam("qos_depth", 1000,
             "depth of the reliable keep-last QoS of the loop topics (publisher history: a "
             "recorder may lag this many samples without losing one)", minimum=1),
    RosParam("executor", "events",
             "executor of the standalone process: events (rclpy.experimental.EventsExecutor, "
             "~3-5x the lock-step throughput) | single (SingleThreadedExecutor); default "
             "$UMS_EXECUTOR or events",
             choices=("single", "events")),
    RosParam("diagnostics_period", 1.0, "period of the /diagnostics status [s]",
             minimum=0.0),
    RosParam("realtime_priority", 0,
             "SCHED_FIFO priority (1-99) of every thread of the node's process, as "
             "ros2_control_node's thread_priority; 0 keeps the default scheduler. Needs "
             "CAP_SYS_NICE or an rtprio limit: a refused request warns and runs on",
             minimum=0, maximum=99),
)  # fmt: skip
"""ROS-only parameters of every node."""

PLANT_ROS: tuple[RosParam, ...] = (
    RosParam("exit_on_done", False,
             "exit the process once the last sample N = duration/dt is published and its "
             "command received (otherwise idle)", read_only=False),
    RosParam("wait_for", ["auto"],
             "start conditions before sample 0: 'auto' (the loop is connected) and/or "
             "'topic:min_subscribers[:min_publishers]'"),
    RosParam("wait_timeout", 30.0,
             "start anyway (with a warning) after this long waiting for wait_for [s]; "
             "0 waits forever", minimum=0.0),
    RosParam("wait_settle", 0.25,
             "delay between the start conditions being met and sample 0 [s]", minimum=0.0),
    RosParam("lockstep_resend", 3.0,
             "lockstep: re-publish sample 0 when its command has not come for this long [s] "
             "(startup handshake); 0 disables", minimum=0.0),
    RosParam("realtime_clock", False,
             "realtime: also publish /clock with the sample time t_k (the nodes run on wall "
             "time there; off saves one publication per sample)", read_only=False),
)  # fmt: skip
"""ROS-only parameters of the plant."""

INPUT_RELIABILITIES: tuple[str, ...] = ("reliable", "best_effort")
"""Values of ``input_reliability``: the names of rclpy's ``ReliabilityPolicy`` in lower case."""
DEFAULT_INPUT_RELIABILITY = INPUT_RELIABILITIES[0]
"""``input_reliability`` of a node that has no such parameter (plant, recorder)."""

INPUT_ROS: tuple[RosParam, ...] = (
    RosParam("joint_names", ["motor", "link"],
             "FJM: names of the (motor, link) joints in joint_states and the estimate; other "
             "joints in joint_states are ignored", length=2),
    RosParam("time_origin", -1.0,
             "time origin t0 of the input stamps [s]: the reference (and the PBSMO's r(t)) "
             "is evaluated at t - t0; < 0 takes the stamp of the first accepted sample "
             "(0 with our plant)"),
    RosParam("max_gap", 1.0,
             "longest interval between accepted input stamps that is integrated through "
             "[s]; a longer pause re-initialises the observer from the measurement",
             read_only=False, minimum=1e-6),
    RosParam("wait_subscribers", [""],
             "'topic:n' entries: before its first loop output the node waits (at most "
             "5 s, then warns) until its publisher of each topic has matched n "
             "subscriptions, so that a reader the graph already shows (a recorder) gets "
             "sample 0; the launcher sets them from the node table; empty: no wait"),
    RosParam("input_reliability", DEFAULT_INPUT_RELIABILITY,
             "QoS reliability of the measured-input subscription (observer: joint_states; "
             "controller: the estimate, or the vessel's odom): reliable matches reliable "
             "publishers only (our plant, ros2_control's joint_state_broadcaster); "
             "best_effort also matches a best-effort one (a sensor-data QoS driver or "
             "simulator bridge), and then a lost sample is a gap (docs/design.md §7.1)",
             choices=INPUT_RELIABILITIES),
    RosParam("max_stamp_lead", 10.0,
             "a first stamp, or one after a pause longer than max_gap, more than this ahead "
             "of the node's clock is rejected (a far-future stamp must not take the stream "
             "over) [s]; 0 disables", read_only=False, minimum=0.0),
)  # fmt: skip
"""ROS-only parameters of every node that takes a measured input (docs/design.md §7.1)."""
EFFORT_SOURCES: tuple[str, ...] = ("auto", "joint_states", "command")
OBSERVER_ROS: tuple[RosParam, ...] = (
    *INPUT_ROS,
    RosParam("effort_source", "auto",
             "effort u the observer integrates: joint_states (the motor's effort field: our "
             "plant's applied torque, or a torque sensor), command (the last command on "
             "effort_controller/commands, for robots without an effort field), auto (the "
             "effort field if the first sample has a finite one, else the command)",
             choices=EFFORT_SOURCES),
)  # fmt: skip
LIFECYCLE_ROS: tuple[RosParam, ...] = (
    RosParam("autostart", True,
             "lifecycle: configure and activate at start-up; false leaves the node "
             "unconfigured for `ros2 lifecycle set <node> configure`, then `activate`"),
)  # fmt: skip
"""ROS-only parameters of the lifecycle (managed) nodes."""
OBSERVER_ROS = (*OBSERVER_ROS, *LIFECYCLE_ROS)
"""ROS-only parameters of the observer."""
CONTROLLER_ROS: tuple[RosParam, ...] = (*INPUT_ROS, *LIFECYCLE_ROS)
"""ROS-only parameters of the controller (``watchdog_timeout`` is in the schema)."""


# --------------------------------------------------------------------------- command line

_ROS_FLAGS_WITH_VALUE = frozenset(
    ("-r", "--remap", "-e", "--enclave", "--log-level", "--log-config-file", "--log-file-name")
)
_PROCESS_ARGS: weakref.WeakKeyDictionary[Any, tuple[str, ...]] = weakref.WeakKeyDictionary()


@dataclass(frozen=True)
class CommandLine:
    """What a node's ROS arguments say about its parameters.

    Attributes
    ----------
    params_files : tuple of str
        ``--params-file`` arguments, in order.
    assignments : tuple of (str, str, str)
        ``-p [node:]name:=value`` rules, in order: (node prefix or "", name, value text).
    """

    params_files: tuple[str, ...] = ()
    assignments: tuple[tuple[str, str, str], ...] = ()


def parse_ros_arguments(argv: Sequence[str]) -> CommandLine:
    """The ``--params-file`` and ``-p`` rules of ``--ros-args ... [--]`` blocks in ``argv``."""
    files: list[str] = []
    rules: list[tuple[str, str, str]] = []
    in_ros = False
    it = iter(argv)
    for a in it:
        if a == "--ros-args":
            in_ros = True
        elif not in_ros:
            continue
        elif a == "--":
            in_ros = False
        elif a == "--params-file":
            files.append(next(it, ""))
        elif a in ("-p", "--param"):
            lhs, sep, value = next(it, "").partition(":=")
            if sep:
                prefix, _, name = lhs.rpartition(":")
                rules.append((prefix, name, value))
        elif a in _ROS_FLAGS_WITH_VALUE:
            next(it, None)
    return CommandLine(tuple(f for f in files if f), tuple(rules))


def remember_arguments(context: Any, argv: Sequence[str]) -> None:
    """Record the arguments ``rclpy.init`` got for ``context`` (rclpy does not keep them)."""
    _PROCESS_ARGS[context] = tuple(argv)


def node_command_line(
    context: Any = None, cli_args: Sequence[str] | None = None, use_global_arguments: bool = True
) -> CommandLine:
    """The ROS arguments a node built with these keyword arguments is given.

    The process-wide ones (recorded by :func:`remember_arguments`, else ``sys.argv``,
    which is what ``rclpy.init()`` without ``args`` reads), then the node's own
    ``cli_args``.
    """
    args: list[str] = []
    if use_global_arguments:
        ctx = context if context is not None else get_default_context()
        args += _PROCESS_ARGS.get(ctx, tuple(sys.argv))
    if cli_args:
        args += ["--", *cli_args]
    return parse_ros_arguments(args)


def section_matches(key: str, fqn: str) -> bool:
    """rcl's rule: does parameter-file section ``key`` apply to the node ``fqn``?

    As rclpy: a leading ``/`` is implied, ``/*`` is one namespace token and ``/**``
    any number (``/**/plant`` matches ``/plant`` and ``/robot1/plant``).
    """
    name = key if key.startswith("/") else "/" + key
    try:
        return re.fullmatch(name.replace("/*", r"(/\w+)"), fqn) is not None
    except re.error:
        return False


def _read_sections(path: str) -> dict[str, dict[str, Any]]:
    """``{section key: ros__parameters}`` of a parameter file ({} when unreadable)."""
    try:
        doc = load_ros_yaml(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return {}
    if not isinstance(doc, dict):
        return {}
    out: dict[str, dict[str, Any]] = {}
    for key, body in doc.items():
        params = body.get("ros__parameters") if isinstance(body, dict) else None
        out[str(key)] = _flatten(params) if isinstance(params, dict) else {}
    return out


def _flatten(params: Mapping[Any, Any], prefix: str = "") -> dict[str, Any]:
    """rcl's reading of nested mappings: ``markers: {rate: 5}`` is ``markers.rate``."""
    out: dict[str, Any] = {}
    for k, v in params.items():
        name = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, name + "."))
        else:
            out[name] = v
    return out


def _section_keys(path: str) -> list[str]:
    return list(_read_sections(path))


def _is_own_section(key: str, fqn: str) -> bool:
    """A section that names the node (its last token is not a wildcard) and applies to it."""
    return not key.rstrip("/").endswith("*") and section_matches(key, fqn)


@dataclass(frozen=True)
class FileSection:
    """A parameter-file section that applies to a node.

    Attributes
    ----------
    file : str
    key : str
        The section's key as written (``/**/controller``, ``/**``).
    own : bool
        It names the node (``/**/controller``), rather than every node (``/**``).
    names : tuple of str
        The parameters it sets.
    """

    file: str
    key: str
    own: bool
    names: tuple[str, ...]


def applying_sections(fqn: str, params_files: Sequence[str]) -> list[FileSection]:
    """The sections of ``params_files`` that rcl applies to node ``fqn``, in file order."""
    out = []
    for f in params_files:
        for key, params in _read_sections(f).items():
            if section_matches(key, fqn):
                out.append(FileSection(f, key, _is_own_section(key, fqn), tuple(params)))
    return out


def own_section_error(fqn: str, node_name: str, params_files: Sequence[str]) -> str | None:
    """Why no parameter-file section applies to node ``fqn`` (None: one does).

    A node's own section is a key of one of ``params_files`` that names the node
    (its last token is not a wildcard) and matches ``fqn`` by :func:`section_matches`;
    ``/**`` alone holds no gains of any one node (docs/design.md §6).
    """
    hint = "-p allow_defaults:=true runs the node on the defaults on purpose"
    wanted = f"'/**/{node_name}:'"
    if not params_files:
        return f"{fqn}: no --params-file given, so no section {wanted} sets its gains ({hint})"
    keys = [k for f in params_files for k in _section_keys(f)]
    if any(_is_own_section(k, fqn) for k in keys):
        return None
    files = ", ".join(params_files)
    near = [k for k in keys if k.rstrip("/").rsplit("/", 1)[-1] == node_name]
    why = f" ('{near[0]}:' does not match {fqn})" if near else ""
    return f"{files}: no section for {fqn}: expected {wanted}{why} ({hint})"


def command_line_overrides(cmd: CommandLine, fqn: str, node_name: str) -> list[Parameter]:
    """The ``-p`` rules that apply to this node, as parameters (later rules win).

    A plain ``-p name:=value`` and ``-p node:name:=value`` where ``node`` is this
    node's name or matches its full name (:func:`section_matches`). Values are
    typed as ``ros2 param set`` types them (YAML).
    """
    out: dict[str, Parameter] = {}
    for prefix, name, text in cmd.assignments:
        if prefix and prefix != node_name and not section_matches(prefix, fqn):
            continue
        msg = ParameterMsg(name=name, value=get_parameter_value(text))
        out[name] = Parameter.from_parameter_msg(msg)  # type: ignore[no-untyped-call]
    return list(out.values())


@dataclass(frozen=True)
class NodeConfig:
    """Everything a node reads from its parameters.

    Attributes
    ----------
    model : {"fjm", "usv"}
    section : {"plant", "observer", "controller"}
    values : dict
        The node's validated, default-completed schema section.
    ros : dict
        ROS-only parameter values.
    scenario : FJMScenario or USVScenario
        Built by the config builders; the other nodes' sections hold defaults
        plus this node's common values.
    warnings : tuple of str
    """

    model: str
    section: str
    values: dict[str, Any]
    ros: dict[str, Any]
    scenario: Scenario
    warnings: tuple[str, ...] = field(default_factory=tuple)


def nodes_of(model: str) -> tuple[str, ...]:
    """Node sections a system of ``model`` has (the USV has no observer)."""
    return system_for(model).node_roles


def _known_nodes_of(model: Any, source: str) -> tuple[str, ...]:
    """:func:`nodes_of` a registered ``model``; else one line naming ``source``."""
    try:
        system = system_for(model)
    except ConfigError:
        raise ConfigError(
            f"{source}: model: {model!r} is not one of {', '.join(registered())}"
        ) from None
    if not system.runs_on_nodes:
        raise ConfigError(f"{source}: model: {model!r} {NOT_ON_NODES}")
    return system.node_roles


def model_param_spec() -> ParamSpec:
    """The common ``model`` parameter's schema row (its choices: the registered systems)."""
    spec = next(s for s in SCHEMA if s.name == "model")
    return dataclasses.replace(spec, choices=registered())


def build_node_config(
    model: str,
    section: str,
    values: Mapping[str, Any],
    ros: Mapping[str, Any] | None = None,
    source: str = "<parameters>",
) -> NodeConfig:
    """Validate one node's values and build the scenario (docs/design.md §6).

    Raises
    ------
    ConfigError
        Unknown model or section, invalid value (message names source and key).
    """
    if section not in _known_nodes_of(model, source):
        raise ConfigError(f"{source}: model {model!r} has no {section} node")
    own = validate_section(model, section, values, source)
    common = specs_for(model, "common")
    sections: dict[str, dict[str, Any]] = {}
    for s in nodes_of(model):
        if s == section:
            sections[s] = own
        else:
            sections[s] = validate_section(
                model, s, {k: v for k, v in own.items() if k in common}, source
            )
    scenario, warnings = scenario_from_sections(model, sections, source)
    if section != "observer":
        warnings = []  # the builders' warnings are about the observer's gains (Lemma 3)
    return NodeConfig(model, section, own, dict(ros or {}), scenario, tuple(warnings))


def _schema_descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The descriptor of a schema parameter: bounds as text, not as rclpy ranges.

    rclpy checks a descriptor's ``floating_point_range`` before any callback, so a
    range would answer ``ros2 param set /controller k1 -1.0`` with rclpy's own
    message; the bounds go to ``additional_constraints`` instead and the schema's
    validator answers ("controller.k1: must be > 0, got -1").
    """
    d = ParameterDescriptor(name=spec.name, description=spec.description, read_only=spec.read_only)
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
        extra.append(f"{spec.length} values")
    if extra:
        d.additional_constraints = "; ".join(extra)
    return d


_SCHEMA_TYPES = {
    "float": Parameter.Type.DOUBLE,
    "int": Parameter.Type.INTEGER,
    "str": Parameter.Type.STRING,
    "bool": Parameter.Type.BOOL,
    "float_array": Parameter.Type.DOUBLE_ARRAY,
    "str_array": Parameter.Type.STRING_ARRAY,
}


def _ros_type(value: Any) -> Parameter.Type:
    if isinstance(value, bool):
        return Parameter.Type.BOOL
    if isinstance(value, int):
        return Parameter.Type.INTEGER
    if isinstance(value, float):
        return Parameter.Type.DOUBLE
    if isinstance(value, str):
        return Parameter.Type.STRING
    if isinstance(value, list) and all(isinstance(v, str) for v in value):
        return Parameter.Type.STRING_ARRAY
    raise TypeError(f"unsupported ROS-only parameter default {value!r}")


def _ros_descriptor(p: RosParam) -> ParameterDescriptor:
    d = ParameterDescriptor(name=p.name, description=p.description, read_only=p.read_only)
    if p.choices:
        d.additional_constraints = "one of: " + ", ".join(p.choices)
    if p.minimum is not None:
        if isinstance(p.default, float):
            d.floating_point_range = [
                FloatingPointRange(from_value=p.minimum, to_value=_FLOAT_MAX)
            ]
        elif isinstance(p.default, int) and not isinstance(p.default, bool):
            top = _INT_MAX if p.maximum is None else int(p.maximum)
            d.integer_range = [IntegerRange(from_value=int(p.minimum), to_value=top, step=1)]
    return d


def check_ros_value(p: RosParam, value: Any, where: str) -> Any:
    """Type- and range-check a ROS-only value; returns it normalised.

    Raises
    ------
    ConfigError
    """
    t = _ros_type(p.default)
    if t == Parameter.Type.DOUBLE and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if t == Parameter.Type.STRING_ARRAY:
        if isinstance(value, str) or not isinstance(value, Sequence):
            raise ConfigError(f"{where}: expected a list of strings, got {value!r}")
        value = [str(v) for v in value]
        if p.length is not None and (
            len(value) != p.length or len(set(value)) != p.length or "" in value
        ):
            raise ConfigError(
                f"{where}: expected {p.length} distinct, non-empty names, got {value!r}"
            )
    elif _ros_type(value) != t:
        raise ConfigError(f"{where}: expected {t.name.lower()}, got {value!r}")
    if p.choices is not None and value not in p.choices:
        raise ConfigError(f"{where}: {value!r} is not one of {', '.join(p.choices)}")
    if p.minimum is not None and isinstance(value, (int, float)) and value < p.minimum:
        raise ConfigError(f"{where}: must be >= {p.minimum:g}, got {value}")
    if p.maximum is not None and isinstance(value, (int, float)) and value > p.maximum:
        raise ConfigError(f"{where}: must be <= {p.maximum:g}, got {value}")
    return value


def _plain(value: Any) -> Any:
    """rclpy parameter value → plain Python (arrays as lists)."""
    if isinstance(value, (str, bytes, bool, int, float)) or value is None:
        return value
    return list(value)


class NodeParameters:
    """Declare, read and watch a node's parameters.

    Parameters
    ----------
    node : rclpy.node.Node
    section : {"plant", "observer", "controller"}
        Schema section of the node (its *role*; the node's name may differ).
    ros_params : sequence of RosParam
        ROS-only parameters besides :data:`COMMON_ROS`.
    on_change : callable, optional
        Called with the new :class:`NodeConfig` after an accepted ``param set``.
    validate : bool
        Build :attr:`config` at construction (raising :class:`ConfigError`). False (a
        lifecycle node): declare only; :meth:`load` builds it when the node is
        configured, and until then each ``param set`` is checked value by value.
    command_line : CommandLine, optional
        The node's ROS arguments (:func:`node_command_line`): their ``-p`` rules win
        over every parameter-file section, and one of their ``--params-file`` must
        hold a section for the node (:func:`own_section_error`) unless
        ``allow_defaults`` is set.
    code_overrides : sequence of Parameter
        The ``parameter_overrides`` the node was built with in code: they win over
        ``-p``; when they set a parameter of the node's own section, no file section
        is needed.

    Attributes
    ----------
    config : NodeConfig or None
        The current configuration (None while a lifecycle node is unconfigured).

    Raises
    ------
    ConfigError
        At construction: invalid overrides (wrong type, out of range, unknown model;
        with ``validate`` only the first), or no parameter-file section for the node
        (without ``allow_defaults``).
    """

    def __init__(
        self,
        node: Node,
        section: str,
        ros_params: Sequence[RosParam] = (),
        on_change: Callable[[NodeConfig], None] | None = None,
        *,
        command_line: CommandLine | None = None,
        code_overrides: Sequence[Parameter] = (),
        validate: bool = True,
    ) -> None:
        self._node = node
        self.section = section
        self.source = node.get_fully_qualified_name()
        self._on_change = on_change
        self._ros_params = {p.name: p for p in (*COMMON_ROS, *ros_params)}
        overrides: dict[str, Parameter] = getattr(node, "_parameter_overrides", {})
        # rcl lets a node's own file section beat a plain ``-p``: put the ``-p`` rules
        # back on top, then the code's overrides (rclpy's precedence for those).
        cmd = command_line if command_line is not None else CommandLine()
        for ov in (*command_line_overrides(cmd, self.source, node.get_name()), *code_overrides):
            overrides[ov.name] = ov
        model_spec = model_param_spec()
        self._declare_schema(model_spec, overrides)
        model = node.get_parameter("model").value
        roles = _known_nodes_of(model, self.source)
        self.model: str = model
        if section not in roles:
            raise ConfigError(f"{self.source}: model {model!r} has no {section} node")
        self._specs = specs_for(model, section)
        for spec in self._specs.values():
            if spec.name != "model":
                self._declare_schema(spec, overrides)
        for p in self._ros_params.values():
            default = _default_executor() if p.name == "executor" else p.default
            self._declare(p.name, default, _ros_descriptor(p))
        self._given: set[str] = set(overrides)
        own_keys = set(self._specs) - set(specs_for(model, "common"))
        self._code_chose = any(p.name in own_keys for p in code_overrides)
        self._refusal = self._file_refusal(cmd)
        self.config: NodeConfig | None = None
        if validate:
            self.load()
        self._pending: NodeConfig | None = None
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    def _known(self) -> tuple[set[str], set[str]]:
        """(this node's parameter names, the names any node of its model knows)."""
        own = {"use_sim_time", *self._specs, *self._ros_params}
        every = {"use_sim_time"} | {
            p.name for p in (*COMMON_ROS, *PLANT_ROS, *OBSERVER_ROS, *CONTROLLER_ROS)
        }
        for s in nodes_of(self.model):
            every |= set(specs_for(self.model, s))
        return own, every | own

    def _file_refusal(self, cmd: CommandLine) -> str | None:
        """Why the node must not configure on its parameter files and ``-p`` rules (None: ok).

        A file section that names this node (``/**/controller``) may set only this
        node's parameters; a section for every node (``/**``) and a plain ``-p``
        only parameters some node of the model has; ``-p controller:name:=v`` only
        this node's. Dotted names (``qos_overrides.*``, ``markers.*``) are rclpy's or
        the node's own namespaces and pass. Without ``allow_defaults`` a section of
        the node's own must exist (:func:`own_section_error`).
        """
        own, every = self._known()
        name = self._node.get_name()
        role = self.section
        for sec in applying_sections(self.source, cmd.params_files):
            for key in sec.names:
                if "." in key or key in (own if sec.own else every):
                    continue
                known = own if sec.own else every
                other = [
                    r
                    for r in nodes_of(self.model)
                    if r != role and key in specs_for(self.model, r)
                ]
                if sec.own and other:
                    why = f"is a parameter of the {other[0]}, not of the {role}"
                else:
                    scope = f"the {role}" if sec.own else f"any {self.model} node"
                    why = f"is not a parameter of {scope}{did_you_mean(key, known)}"
                return f"{sec.file}: {sec.key}: {key} {why}"
        for prefix, key, _ in cmd.assignments:
            if "." in key:
                continue
            mine = bool(prefix) and (prefix == name or section_matches(prefix, self.source))
            if prefix and not mine:
                continue
            known = own if mine else every
            if key not in known:
                scope = f"the {role}" if mine else f"any {self.model} node"
                where = f"-p {prefix + ':' if prefix else ''}{key}"
                return (
                    f"{self.source}: {where}: {key} is not a parameter of {scope}"
                    f"{did_you_mean(key, known)}"
                )
        if not self._on_defaults():
            return own_section_error(self.source, name, cmd.params_files)
        return None

    def _on_defaults(self) -> bool:
        """Schema defaults are allowed: ``allow_defaults``, or the node was built in code
        with ``parameter_overrides`` of its own section (the code chose them)."""
        return bool(self._node.get_parameter("allow_defaults").value) or self._code_chose

    def _missing_refusal(self) -> str | None:
        """The required parameters no file, ``-p`` or accepted ``param set`` gave (None: all)."""
        if self._on_defaults():
            return None
        return missing_message(
            self.model, self.section, self._given, f"{self.source}: {self.section}"
        )

    def ros_value(self, name: str) -> Any:
        """A ROS-only parameter's current value, checked.

        Raises
        ------
        ConfigError
        """
        p = self._ros_params[name]
        value = _plain(self._node.get_parameter(name).value)
        return check_ros_value(p, value, f"{self.source}: {name}")

    def load(self) -> NodeConfig:
        """Validate the current values and build :attr:`config` (a lifecycle configure).

        Raises
        ------
        ConfigError
            One line naming the node and the parameter; also a parameter file that
            sets a parameter the node does not know, or lacks a required one
            (:meth:`_file_refusal`; fail closed, as a ros2_control controller that
            refuses to configure).
        """
        refusal = self._refusal or self._missing_refusal()
        if refusal is not None:
            raise ConfigError(refusal)
        ros = {
            k: check_ros_value(p, _plain(self._node.get_parameter(k).value), f"{self.source}: {k}")
            for k, p in self._ros_params.items()
        }
        cfg = build_node_config(self.model, self.section, self.current_values(), ros, self.source)
        self.config = cfg
        return cfg

    def unload(self) -> None:
        """Forget :attr:`config` (a lifecycle cleanup); values are checked one by one again."""
        self.config = None

    # ------------------------------------------------------------------ declare

    def _declare(self, name: str, default: Any, descriptor: ParameterDescriptor) -> None:
        try:
            self._node.declare_parameter(name, default, descriptor)
        except ParameterException as exc:
            raise ConfigError(f"{self.source}: {name}: {exc}") from None

    def _declare_schema(self, spec: ParamSpec, overrides: dict[str, Parameter]) -> None:
        want = _SCHEMA_TYPES[spec.kind]
        ov = overrides.get(spec.name)
        if ov is not None and want == Parameter.Type.STRING and ov.type_ == Parameter.Type.BOOL:
            raise ConfigError(
                f"{self.source}: {spec.name}: expected a string, got the boolean "
                f"{str(ov.value).lower()} (ROS 2 reads an unquoted y, n, yes, no, on, off, true "
                "or false as a boolean: quote it)"
            )
        # YAML integers where the schema wants floats (``duration: 30``, ``[0, 0]``):
        # the offline loader accepts them, so the nodes do too.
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
        default = spec.default
        if spec.kind == "float":
            default = float(default)
        elif spec.kind == "float_array":
            default = [float(v) for v in default]
        descriptor = _schema_descriptor(spec)
        if isinstance(default, list) and not default:
            # rclpy types an empty list as a byte array and then refuses the file's
            # strings (``system.constants: [k, m]``): the schema's validator checks it
            descriptor.dynamic_typing = True
        self._declare(spec.name, default, descriptor)

    # ------------------------------------------------------------------ set

    def current_values(self) -> dict[str, Any]:
        """The node's schema parameter values as stored by rclpy."""
        return {k: _plain(self._node.get_parameter(k).value) for k in self._specs}

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        mine = [p for p in params if p.name in self._specs or p.name in self._ros_params]
        if not mine:
            return SetParametersResult(successful=True)
        values = self.current_values()
        ros = {} if self.config is None else dict(self.config.ros)
        changed: dict[str, Any] = {}
        try:
            for p in mine:
                if p.type_ == Parameter.Type.NOT_SET:
                    raise ConfigError(f"{self.source}: {p.name}: cannot be undeclared")
                if p.name in self._specs:
                    values[p.name] = changed[p.name] = _plain(p.value)
                else:
                    ros[p.name] = check_ros_value(
                        self._ros_params[p.name], _plain(p.value), f"{self.source}: {p.name}"
                    )
            if self.config is None:  # unconfigured: each value alone; configure builds
                validate_section(self.model, self.section, changed, self.source)
                self._pending = None
                return SetParametersResult(successful=True)
            cfg = build_node_config(self.model, self.section, values, ros, self.source)
        except ConfigError as exc:
            self._pending = None
            return SetParametersResult(successful=False, reason=str(exc))
        self._pending = cfg
        return SetParametersResult(successful=True)

    def _apply(self, params: list[Parameter]) -> None:
        self._given.update(p.name for p in params if p.type_ != Parameter.Type.NOT_SET)
        cfg, self._pending = self._pending, None
        if cfg is None:
            return
        self.config = cfg
        if self._on_change is not None:
            self._on_change(cfg)


def parameter_type_name(t: int) -> str:
    """Readable name of a ``rcl_interfaces/ParameterType`` constant (for help texts)."""
    for name in dir(ParameterType):
        if name.startswith("PARAMETER_") and getattr(ParameterType, name) == t:
            return name.removeprefix("PARAMETER_").lower()
    return str(t)


def describe_parameters(model: str, section: str, ros_params: Sequence[RosParam] = ()) -> str:
    """A help text listing a node's parameters (``--help`` of the node executables)."""
    lines = []
    for spec in specs_for(model, section).values():
        ro = " (read-only)" if spec.read_only else ""
        kind = _SCHEMA_TYPES[spec.kind].name.lower()  # the ROS type names, as below
        lines.append(f"  {spec.name:<20} {kind:<12} default {spec.default!r}{ro}")
        lines.append(f"      {spec.description}")
    for p in (*COMMON_ROS, *ros_params):
        ro = " (read-only)" if p.read_only else ""
        kind = _ros_type(p.default).name.lower()
        lines.append(f"  {p.name:<20} {kind:<12} default {p.default!r}{ro}")
        lines.append(f"      {p.description}")
    return "\n".join(lines)
