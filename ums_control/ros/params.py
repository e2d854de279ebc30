"""Table-driven ROS 2 parameters of the ums_control nodes (docs/design.md §6, §7).

A node declares its parameters from the parameter table (:mod:`ums_control.params`:
the scenario rows :func:`~ums_control.params.specs_for`, the same the offline loader
validates scenario files with, and its own rows :func:`~ums_control.params.node_specs`),
each by :func:`~.param_declare.declare_row` with the row's ``ParameterDescriptor``
(:func:`~.param_declare.descriptor`: description, bounds and choices as
``additional_constraints``, ``read_only`` for the structural ones such as ``model``,
``type``, ``mode``, ``rate``; the node's own bounded rows also as rclpy ranges).
``model`` is declared first: it decides which other parameters exist.

Values come from rcl's parameter overrides, so a ``--params-file`` scenario file
applies both its ``/**`` section and the node's own section (``/**/controller``),
exactly as the offline loader merges them. Two rules on top of rcl's
(:func:`~.command_line.node_command_line`, read from the arguments ``rclpy.init`` and the node
got): a command-line ``-p [node:]name:=value`` wins over every file section (rcl
files a plain ``-p`` under ``/**``, which a node section beats); and a node none of
whose ``--params-file`` sections names it refuses to start with a one-line
:class:`~ums_control.config.ConfigError` naming the files and the section it needs
(:func:`~.command_line.own_section_error`), unless ``allow_defaults`` is set or its code passed
parameters of its own section as ``parameter_overrides``.

The node then builds the core dataclasses with the config builders
(:func:`ums_control.config.validate_section`,
:func:`ums_control.config.scenario_from_sections`), so a node and the offline
simulator read one file into identical numbers.

A ``ros2 param set`` is validated by the same validator and builders (reason in
``SetParametersResult.reason`` on rejection); accepted values are handed to the
node's ``on_change`` callback after rclpy stored them, so new gains take effect
from the next sample.

A node's own rows (QoS depth, executor, diagnostics period; the plant's lock-step
handshake; the observer's and controller's input handling) are checked by the same
:func:`ums_control.params.check_value` and handed to the node as ``NodeConfig.ros``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..config import ConfigError, scenario_from_sections, validate_section
from ..core.scenario import Scenario
from ..core.simulate import NOT_ON_NODES
from ..params import (
    LOOP_NODES,
    NODE_ROWS,
    ParamSpec,
    check_value,
    did_you_mean,
    missing_message,
    model_spec,
    node_specs,
    specs_for,
)
from ..params.render import help_text
from ..systems import registered, system_for
from .command_line import (
    CommandLine,
    applying_sections,
    command_line_overrides,
    own_section_error,
    section_matches,
)
from .param_declare import declare_row, plain


def _default_executor() -> str:
    return os.environ.get("UMS_EXECUTOR", "events")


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


class NodeParameters:
    """Declare, read and watch a node's parameters.

    Parameters
    ----------
    node : rclpy.node.Node
    section : {"plant", "observer", "controller"}
        Schema section of the node (its *role*; the node's name may differ).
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
        overrides: dict[str, Parameter] = getattr(node, "_parameter_overrides", {})
        # rcl lets a node's own file section beat a plain ``-p``: put the ``-p`` rules
        # back on top, then the code's overrides (rclpy's precedence for those).
        cmd = command_line if command_line is not None else CommandLine()
        for ov in (*command_line_overrides(cmd, self.source, node.get_name()), *code_overrides):
            overrides[ov.name] = ov
        self._declare_row(model_spec(), overrides)
        model = node.get_parameter("model").value
        roles = _known_nodes_of(model, self.source)
        self.model: str = model
        if section not in roles:
            raise ConfigError(f"{self.source}: model {model!r} has no {section} node")
        self._specs = specs_for(model, section)
        self._ros_params = node_specs(model, section)
        for spec in (*self._specs.values(), *self._ros_params.values()):
            if spec.name != "model":
                self._declare_row(spec, overrides)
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
            s.name for s in NODE_ROWS if any(s.declared_by(r) for r in LOOP_NODES)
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
        value = plain(self._node.get_parameter(name).value)
        return check_value(p, value, f"{self.source}: {name}")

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
            k: check_value(p, plain(self._node.get_parameter(k).value), f"{self.source}: {k}")
            for k, p in self._ros_params.items()
        }
        cfg = build_node_config(self.model, self.section, self.current_values(), ros, self.source)
        self.config = cfg
        return cfg

    def unload(self) -> None:
        """Forget :attr:`config` (a lifecycle cleanup); values are checked one by one again."""
        self.config = None

    # ------------------------------------------------------------------ declare

    def _declare_row(self, spec: ParamSpec, overrides: dict[str, Parameter]) -> None:
        default = _default_executor() if spec.name == "executor" else spec.default
        declare_row(self._node, spec, overrides, self.source, default)

    # ------------------------------------------------------------------ set

    def current_values(self) -> dict[str, Any]:
        """The node's schema parameter values as stored by rclpy."""
        return {k: plain(self._node.get_parameter(k).value) for k in self._specs}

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
                    values[p.name] = changed[p.name] = plain(p.value)
                else:
                    ros[p.name] = check_value(
                        self._ros_params[p.name], plain(p.value), f"{self.source}: {p.name}"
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


def describe_parameters(model: str, section: str) -> str:
    """A help text listing a node's parameters (``--help`` of the node executables).

    Its scenario rows, then its own (:func:`ums_control.params.render.help_text`).
    """
    return help_text([*specs_for(model, section).values(), *node_specs(model, section).values()])
