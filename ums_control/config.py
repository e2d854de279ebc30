"""Scenario parameter files (docs/design.md §6): load, validate, build frozen dataclasses.

A scenario file is a ROS 2 parameter file (``ros__parameters`` format) with a
common section ``/**`` (model and physical parameters, rate) and one section per
node keyed ``/**/plant``, ``/**/observer``, ``/**/controller``, so rcl applies it
to the nodes in any namespace (a plain ``plant:`` key, which rcl matches only in
the root namespace, is accepted too; both name the section ``plant`` here). The
same file feeds ``--params-file`` of the nodes and the offline simulator.
Validation is table driven: the scenario rows of :data:`ums_control.params.SCHEMA`
give every parameter's type, bounds and description; the ROS nodes declare their
parameters from the same table and validate ``ros2 param set`` with the same builders.

Errors are :class:`ConfigError` with a one-line message naming the file and the
key; a violation of the observer's SPR condition (Lemma 3) is a warning.

Imports: ``core``, ``systems``, ``params``; never ``rclpy``.
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .core.scenario import RunSettings, Scenario
from .params import (
    LOOP_NODES,
    SCENARIO_ROWS,
    check_value,
    did_you_mean,
    missing_message,
    specs_for,
)
from .systems import ConfigError, registered, system_for
from .systems.builders import (
    SPR_POINTER,
    fjm_controller_gains,
    fjm_params,
    observer_gains,
    spr_warnings,
    usv_controller_gains,
    usv_params,
)

__all__ = [
    "NODE_SECTIONS",
    "SPR_POINTER",
    "ConfigError",
    "ScenarioFile",
    "available_scenarios",
    "build_scenario",
    "config_dirs",
    "fjm_controller_gains",
    "fjm_params",
    "load_scenario",
    "observer_gains",
    "resolve_scenario",
    "scenario_from_sections",
    "scenario_parameters",
    "spr_warnings",
    "usv_controller_gains",
    "usv_params",
    "validate_section",
]

NODE_SECTIONS: tuple[str, ...] = LOOP_NODES
"""The node sections of a scenario file (``/**`` is the common one)."""


def validate_section(
    model: str, section: str, values: Mapping[str, Any], source: str = "<parameters>"
) -> dict[str, Any]:
    """Check a node section's values; returns them merged over the defaults.

    Raises
    ------
    ConfigError
        Unknown key, wrong type, out-of-range value or wrong array length.
    """
    specs = specs_for(model, section)
    out: dict[str, Any] = {}
    for key, value in values.items():
        where = f"{source}: {section}.{key}"
        if key not in specs:
            raise ConfigError(
                f"{where}: unknown parameter for model {model!r}{did_you_mean(key, specs)}"
            )
        out[key] = check_value(specs[key], value, where)
    for key, spec in specs.items():
        if key not in out:
            out[key] = spec.default if not isinstance(spec.default, list) else list(spec.default)
    return out


# --------------------------------------------------------------------------- files


@dataclass(frozen=True)
class ScenarioFile:
    """A loaded scenario file.

    Attributes
    ----------
    path : Path
    model : {"fjm", "usv"}
    sections : dict
        Validated, default-completed values per node section (what each node sees).
    raw : dict
        The file's YAML content.
    scenario : FJMScenario or USVScenario
    warnings : list of str
    """

    path: Path
    model: str
    sections: dict[str, dict[str, Any]]
    raw: dict[str, Any]
    scenario: Scenario
    warnings: list[str] = field(default_factory=list)

    @property
    def name(self) -> str:
        """Scenario name (file stem)."""
        return self.path.stem


def config_dirs() -> list[Path]:
    """Where scenario names are looked up, in order.

    ``$UMS_CONTROL_CONFIG_DIR``; the ament index share directory of every prefix
    in ``$AMENT_PREFIX_PATH``; ``<sys.prefix>/share/ums_control/config`` (a pip
    install); the source tree's ``config/``.
    """
    dirs: list[Path] = []
    env = os.environ.get("UMS_CONTROL_CONFIG_DIR")
    if env:
        dirs.append(Path(env))
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        dirs.append(Path(prefix) / "share" / "ums_control" / "config")
    dirs.append(Path(sys.prefix) / "share" / "ums_control" / "config")
    dirs.append(Path(__file__).resolve().parent.parent / "config")
    return dirs


def resolve_scenario(name_or_path: str | Path) -> Path:
    """A scenario file from a path or a name such as ``fjm_pbsmo_pbhsmc``.

    Raises
    ------
    ConfigError
        Not found: the message suggests the closest name (``difflib``), lists the
        available ones and where it looked.
    """
    p = Path(name_or_path)
    if p.is_file():
        return p
    if p.suffix in (".yaml", ".yml") or len(p.parts) > 1:
        raise ConfigError(f"{name_or_path}: no such scenario file")
    stem = p.name
    for d in config_dirs():
        cand = d / f"{stem}.yaml"
        if cand.is_file():
            return cand
    import difflib

    looked = ", ".join(dict.fromkeys(str(d) for d in config_dirs()))
    names = available_scenarios()
    close = difflib.get_close_matches(stem, names, n=1, cutoff=0.6)
    hint = f"did you mean {close[0]}? " if close else ""
    raise ConfigError(
        f"{name_or_path}: no such scenario file or name; {hint}"
        f"available: {', '.join(names) or 'none'} (looked in {looked})"
    )


def available_scenarios() -> list[str]:
    """Names of the scenarios found in :func:`config_dirs`."""
    names: set[str] = set()
    for d in config_dirs():
        if d.is_dir():
            names.update(p.stem for p in d.glob("*.yaml"))
    return sorted(names)


def _sections_of(raw: Mapping[str, Any], source: str) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for key, body in raw.items():
        name = str(key)
        norm = {"/**": "common"}.get(name, name.removeprefix("/**/").lstrip("/"))
        if norm not in ("common", *NODE_SECTIONS):
            raise ConfigError(
                f"{source}: {name}: unknown section (expected /**, plant, observer, controller)"
            )
        if not isinstance(body, Mapping) or set(body) != {"ros__parameters"}:
            raise ConfigError(f"{source}: {name}: a section must hold exactly 'ros__parameters'")
        params = body["ros__parameters"]
        if params is None:
            params = {}
        if not isinstance(params, Mapping):
            raise ConfigError(f"{source}: {name}.ros__parameters: expected a mapping")
        out.setdefault(norm, {}).update(_flatten(params))
    return out


def _flatten(params: Mapping[Any, Any]) -> dict[str, Any]:
    """A block of dotted schema names as rcl reads it: ``system: {f1: ...}`` is ``system.f1``.

    Only a block the schema has (``system``) is flattened; any other mapping stays a
    value, refused as the wrong type by its key.
    """
    out: dict[str, Any] = {}
    for k, v in params.items():
        name = str(k)
        if isinstance(v, Mapping) and name in _BLOCKS:
            out.update(_flatten({f"{name}.{kk}": vv for kk, vv in v.items()}))
        else:
            out[name] = v
    return out


_BLOCKS = frozenset(
    s.name.rsplit(".", i)[0]
    for s in SCENARIO_ROWS
    for i in range(1, s.name.count(".") + 1)
    if "." in s.name
)
"""Prefixes of dotted scenario names (``system``, ``system.targets``)."""


class _RosYamlLoader(yaml.SafeLoader):
    """PyYAML's safe loader with the booleans of ROS 2's parameter-file parser.

    rcl_yaml_param_parser also reads an unquoted ``y``, ``Y``, ``n``, ``N`` (and the YAML 1.1
    words PyYAML knows) as booleans; so that a file means the same offline as on the nodes
    (``effort_unit: N`` is the boolean false to both), they are booleans here too.
    """

    bool_values = {**yaml.SafeLoader.bool_values, "y": True, "n": False}


_RosYamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:y|Y|n|N)$"), list("yYnN")
)


def load_ros_yaml(text: str) -> Any:
    """Parse a parameter file's text as the ROS 2 nodes will (:class:`_RosYamlLoader`)."""
    return yaml.load(text, Loader=_RosYamlLoader)  # noqa: S506 - a SafeLoader subclass


def load_scenario(name_or_path: str | Path) -> ScenarioFile:
    """Load, validate and build a scenario file.

    Raises
    ------
    ConfigError
        One line naming the file and the key: not found, not YAML, empty, unknown
        section or key, wrong type, non-positive gain, wrong array length.
    """
    path = resolve_scenario(name_or_path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{source}: cannot read: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{source}: not a text (UTF-8) file") from None
    try:
        raw = load_ros_yaml(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{source}: not valid YAML{at}") from None
    if raw is None:
        raise ConfigError(f"{source}: the file is empty")
    if not isinstance(raw, dict):
        raise ConfigError(f"{source}: expected a mapping of sections, got {type(raw).__name__}")
    return build_scenario(raw, source, path)


def build_scenario(
    raw: Mapping[str, Any], source: str, path: Path | None = None, *, complete: bool = True
) -> ScenarioFile:
    """Validate the content of a scenario file (already parsed) and build it.

    Parameters
    ----------
    raw : mapping
        The file's YAML content.
    source : str
        Named in error messages (the file's path).
    path : Path, optional
    complete : bool
        Every required parameter (:attr:`ParamSpec.required`: model, rate, physical
        parameters, every gain) must be given; False completes missing ones from the
        schema defaults (a bag's embedded parameter set, which is complete already).

    Raises
    ------
    ConfigError
    """
    secs = _sections_of(raw, source)
    common = secs.get("common", {})
    model = common.get("model")
    where_model = "/**.model"
    for s in NODE_SECTIONS:
        m = secs.get(s, {}).get("model")
        if m is None:
            continue
        if model is not None and m != model:
            raise ConfigError(
                f"{source}: {s}.model: {m!r} conflicts with {where_model} = {model!r}"
            )
        model, where_model = m, f"{s}.model"
    if model is None:
        raise ConfigError(
            f"{source}: /**.model: missing (expected one of {', '.join(registered())})"
        )
    try:
        nodes = system_for(model).node_roles
    except ConfigError:
        raise ConfigError(
            f"{source}: /**.model: {model!r} is not one of {', '.join(registered())}"
        ) from None
    for s in secs:
        if s not in ("common", *nodes):
            raise ConfigError(f"{source}: {s}: model {model!r} has no {s} node")
    common_specs = specs_for(model, "common")
    for key, value in common.items():
        if key not in common_specs:
            raise ConfigError(
                f"{source}: /**.{key}: unknown common parameter for {model!r}"
                f"{did_you_mean(key, common_specs)}"
            )
        check_value(common_specs[key], value, f"{source}: /**.{key}")
    merged: dict[str, dict[str, Any]] = {}
    for s in nodes:
        values = {**common, **secs.get(s, {})}
        merged[s] = validate_section(model, s, values, source)
        missing = missing_message(model, s, values, f"{source}: {s}") if complete else None
        if missing is not None:
            raise ConfigError(missing)
        if merged[s]["model"] != model:
            raise ConfigError(f"{source}: {s}.model: {merged[s]['model']!r} != {model!r}")
    scenario, warnings = scenario_from_sections(model, merged, source, path)
    return ScenarioFile(
        path=path if path is not None else Path(source),
        model=model,
        sections=merged,
        raw=dict(raw),
        scenario=scenario,
        warnings=warnings,
    )


def scenario_from_sections(
    model: str,
    sections: Mapping[str, Mapping[str, Any]],
    source: str = "<parameters>",
    path: Path | None = None,
) -> tuple[Scenario, list[str]]:
    """Build the scenario dataclass from validated node sections.

    Returns the scenario and its warnings.
    """
    plant = sections["plant"]
    name = path.stem if path is not None else model
    run = RunSettings(
        dt=1.0 / float(plant["rate"]),
        duration=float(plant["duration"]),
        disturbance=str(plant["disturbance"]),
        disturbance_scale=float(plant["disturbance_scale"]),
        seed=int(plant["seed"]),
    )
    return system_for(model).build_scenario(sections, run, name, source)


def scenario_parameters(sf: ScenarioFile) -> dict[str, Any]:
    """The full parameter set of a run (for bags and JSON): sections + model."""
    return {"model": sf.model, "scenario": sf.name, **{k: dict(v) for k, v in sf.sections.items()}}
