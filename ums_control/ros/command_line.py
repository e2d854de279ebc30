"""A node's ROS arguments and parameter files as rcl reads them (docs/design.md §6).

What ``--params-file`` and ``-p [node:]name:=value`` say to a node
(:func:`node_command_line`), which sections of a parameter file rcl applies to it
(:func:`section_matches`, :func:`applying_sections`), and why a node none of whose
file sections names it refuses to start (:func:`own_section_error`).
:class:`~ums_control.ros.params.NodeParameters` builds on these.
"""

from __future__ import annotations

import re
import sys
import weakref
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml
from rcl_interfaces.msg import Parameter as ParameterMsg
from rclpy.parameter import Parameter, get_parameter_value
from rclpy.utilities import get_default_context

from ..config import load_ros_yaml

__all__ = [
    "CommandLine",
    "FileSection",
    "applying_sections",
    "command_line_overrides",
    "node_command_line",
    "own_section_error",
    "parse_ros_arguments",
    "remember_arguments",
    "section_matches",
]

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
