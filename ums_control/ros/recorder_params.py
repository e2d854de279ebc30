"""What the recorder records besides the messages (docs/design.md §8): the run's parameters.

:func:`run_parameters` — the full parameter set embedded in the bag, from a scenario
file with overrides or from a YAML text; :func:`yaml_mapping` — a YAML parameter
(``overrides``, ``run_info``) as a mapping; :func:`ready_counts` — how many
publishers each topic needs before the recorder is ready (``ready_when``);
:func:`read_parameters` — the recorder's own rows of the parameter table, declared and
checked.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import yaml
from rclpy.node import Node

from ..config import ConfigError, build_scenario, load_scenario, scenario_parameters
from ..params import check_value, recorder_specs
from ..system.nodes import RECORDER_EXECUTOR, apply_overrides
from .param_declare import declare_row, plain


def yaml_mapping(text: str, what: str) -> dict[str, Any]:
    """``text`` (a YAML mapping, or blank: ``{}``) as a dict.

    Raises
    ------
    ConfigError
        Not YAML, or not a mapping (one line naming ``what``).
    """
    if not text.strip():
        return {}
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"recorder: {what}: not valid YAML ({exc})") from None
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ConfigError(f"recorder: {what}: expected a mapping, got {type(value).__name__}")
    return value


def run_parameters(
    parameters_file: str = "",
    overrides: Mapping[str, Any] | None = None,
    parameters_yaml: str = "",
) -> dict[str, Any]:
    """The run's full parameter set: ``scenario_parameters`` of the (overridden) file.

    Parameters
    ----------
    parameters_file : str
        Scenario YAML (name or path).
    overrides : mapping, optional
        ``{section: {key: value}}`` applied to the file's node sections before
        validation (e.g. ``{"plant": {"duration": 3.0}}``).
    parameters_yaml : str
        A full parameter set as YAML (``{model, scenario, plant, ...}``); used
        instead of the file when given.

    Raises
    ------
    ConfigError
        Neither given, unreadable or invalid.
    """
    if parameters_yaml.strip():
        params = yaml_mapping(parameters_yaml, "parameters_yaml")
        if "model" not in params:
            raise ConfigError("recorder: parameters_yaml: no 'model' key")
        return params
    if not parameters_file:
        raise ConfigError("recorder: set parameters_file (scenario YAML) or parameters_yaml")
    sf = load_scenario(parameters_file)
    if overrides:
        for section, values in overrides.items():
            if not isinstance(values, Mapping):
                raise ConfigError(f"recorder: overrides.{section}: expected a mapping")
        sf = build_scenario(apply_overrides(sf.raw, overrides), str(sf.path), sf.path)
    return scenario_parameters(sf)


def ready_counts(expected: Mapping[str, int], ready_when: Sequence[str]) -> dict[str, int]:
    """Publishers needed per topic: ``expected`` with the ``ready_when`` entries on top.

    Parameters
    ----------
    expected : mapping
        Topic → publishers of the node table
        (:func:`ums_control.system.nodes.expected_publishers`).
    ready_when : sequence of str
        ``topic:min_publishers`` entries; each sets its topic's count.

    Raises
    ------
    ConfigError
        An entry whose count is not an integer.
    """
    want = dict(expected)
    for entry in ready_when:
        topic, _, num = entry.rpartition(":")
        try:
            want[topic] = int(num)
        except ValueError:
            raise ConfigError(
                f"recorder: ready_when: {entry!r} is not 'topic:min_publishers'"
            ) from None
    return want


def read_parameters(node: Node) -> dict[str, Any]:
    """Declare the recorder's rows of the parameter table on ``node``; read them, checked.

    Raises
    ------
    ConfigError
        One line naming the parameter (wrong type, out of range, not a choice).
    """
    specs = recorder_specs()
    overrides: dict[str, Any] = getattr(node, "_parameter_overrides", {})
    env_exec = os.environ.get("UMS_EXECUTOR", RECORDER_EXECUTOR)
    for spec in specs.values():
        if node.has_parameter(spec.name):
            continue
        default = None
        if spec.name == "executor" and spec.choices is not None:
            default = env_exec if env_exec in spec.choices else spec.default
        declare_row(node, spec, overrides, "recorder", default)
    return {
        name: check_value(spec, plain(node.get_parameter(name).value), f"recorder: {name}")
        for name, spec in specs.items()
    }
