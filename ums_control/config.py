"""Scenario parameter files (docs/design.md §6): load, validate, build frozen dataclasses.

A scenario file is a ROS 2 parameter file (``ros__parameters`` format) with a
common section ``/**`` (model and physical parameters, rate) and one section per
node keyed ``/**/plant``, ``/**/observer``, ``/**/controller``, so rcl applies it
to the nodes in any namespace (a plain ``plant:`` key, which rcl matches only in
the root namespace, is accepted too; both name the section ``plant`` here). The
same file feeds ``--params-file`` of the nodes and the offline simulator.
Validation is schema driven: :data:`SCHEMA` lists every parameter
with its type, bounds and description; the ROS nodes declare their parameters
from the same table and validate ``ros2 param set`` with the same builders.

Errors are :class:`ConfigError` with a one-line message naming the file and the
key; a violation of the observer's SPR condition (Lemma 3) is a warning.

Imports: ``core``, ``systems``; never ``rclpy``.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
import re
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from .core.commanded import REFERENCE_SOURCES
from .core.controllers import CONTROLLER_KINDS
from .core.disturbances import DISTURBANCE_KINDS
from .core.fjm import FJMParams
from .core.observers import OBSERVER_KINDS
from .core.potentials import SIGMA_KINDS
from .core.scenario import PLANT_ENGINES, RunSettings, Scenario
from .core.usv import USVParams
from .systems import SYSTEMS, ConfigError, registered, system_for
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
    "SCHEMA",
    "SPR_POINTER",
    "ConfigError",
    "ParamSpec",
    "ScenarioFile",
    "available_scenarios",
    "build_scenario",
    "config_dirs",
    "did_you_mean",
    "fjm_controller_gains",
    "fjm_params",
    "load_scenario",
    "missing_message",
    "observer_gains",
    "required_names",
    "resolve_scenario",
    "scenario_from_sections",
    "scenario_parameters",
    "specs_for",
    "spr_warnings",
    "usv_controller_gains",
    "usv_params",
    "validate_section",
]

Section = Literal["common", "plant", "observer", "controller"]
NODE_SECTIONS: tuple[str, ...] = ("plant", "observer", "controller")
ParamKind = Literal["float", "int", "str", "float_array", "str_array", "bool"]


@dataclass(frozen=True)
class ParamSpec:
    """One parameter of the schema.

    Attributes
    ----------
    name : str
        Parameter name (the paper's symbol where there is one).
    kind : {"float", "int", "str", "float_array", "bool"}
    default : Any
    description : str
        Shown by ``ros2 param describe``; includes the unit.
    models : tuple of str
        Models the parameter applies to.
    sections : tuple of str
        Where it may appear (``common`` parameters may appear in any section).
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
    """

    name: str
    kind: ParamKind
    default: Any
    description: str
    models: tuple[str, ...] = ("fjm", "usv", "class1")
    sections: tuple[str, ...] = ("common",)
    minimum: float | None = None
    maximum: float | None = None
    positive: bool = False
    length: int | None = None
    choices: tuple[str, ...] | None = None
    read_only: bool = False
    required: bool = False


_FJM = ("fjm",)
_FJM1 = ("fjm", "class1")
"""Rows the FJM shares with a class-(1) system (its observer, controller, state)."""
_USV = ("usv",)
_P = ("plant",)
_O = ("observer",)
_C = ("controller",)


def _model_params() -> list[ParamSpec]:
    out = []
    docs = {
        "L": "joint-to-centroid distance L [m] (Table 1, link length 2L)",
        "I": "link inertia I [kg m^2] (Table 1)",
        "m": "link mass m [kg] (Table 1)",
        "K": "joint stiffness K [N m/rad] (Table 1)",
        "B_m": "motor damping B_m [N m s/rad] (Table 1)",
        "J": "motor inertia J [kg m^2] (Table 1)",
        "g": "gravitational acceleration g [m/s^2] (Table 1)",
    }
    for f in dataclasses.fields(FJMParams):
        out.append(
            ParamSpec(f.name, "float", f.default, docs[f.name], _FJM, positive=True, required=True)
        )
    for f in dataclasses.fields(USVParams):
        unit = "kg" if f.name.startswith("m") else "kg/s"
        out.append(
            ParamSpec(
                f.name,
                "float",
                f.default,
                f"vessel {f.name} [{unit}] (Sec. 5.2)",
                _USV,
                positive=True,
                required=True,
            )
        )
    return out


_CLASS1 = ("class1",)


def _class1_params() -> list[ParamSpec]:
    """The ``system.*`` block of a class-(1) file and its plant's and controller's own keys."""
    expr = "read-only: an expression (docs/systems.md)"
    out = [
        ParamSpec(
            "system.name",
            "str",
            "",
            "label in reports and figures",
            _CLASS1,
            read_only=True,
            required=True,
        ),
        ParamSpec(
            "system.constants",
            "str_array",
            [],
            "names the expressions may use",
            _CLASS1,
            read_only=True,
            required=True,
        ),
        ParamSpec(
            "system.values",
            "float_array",
            [],
            "nominal values of the constants (the observer's and controller's model)",
            _CLASS1,
            required=True,
        ),
        *(
            ParamSpec(
                f"system.{key}",
                "str",
                "",
                f"{text}; {expr}",
                _CLASS1,
                read_only=True,
                required=True,
            )
            for key, text in (
                ("f1", "f1(x1..x4) of Eq. 1 (actuated acceleration without u)"),
                ("g", "input gain g(x1..x4) of Eq. 1 (Assumption 1: g != 0)"),
                ("f2", "f2(x1..x4) of Eq. 1 (unactuated acceleration)"),
                ("x3d", "reference x3d(t) of the unactuated coordinate"),
            )
        ),
        ParamSpec(
            "system.x1d",
            "str",
            "",
            f"reference x1d(t); empty: solved from f2; {expr}",
            _CLASS1,
            read_only=True,
        ),
        ParamSpec(
            "system.state_units",
            "str_array",
            ["", "", "", ""],
            "units of x1..x4 (figures)",
            _CLASS1,
            length=4,
            read_only=True,
        ),
        ParamSpec("system.effort_unit", "str", "", "unit of u (figures)", _CLASS1, read_only=True),
        ParamSpec(
            "true_values",
            "float_array",
            [],
            "the true plant's constants (empty: system.values)",
            _CLASS1,
            _P,
        ),
        ParamSpec(
            "d1",
            "str",
            "0",
            f"matched disturbance acceleration d1(t); {expr}",
            _CLASS1,
            _P,
            read_only=True,
        ),
        ParamSpec(
            "d2",
            "str",
            "0",
            f"unmatched disturbance acceleration d2(t); {expr}",
            _CLASS1,
            _P,
            read_only=True,
        ),
        ParamSpec(
            "joint_names",
            "str_array",
            ["actuated", "unactuated"],
            "joints of x1 and x3 on joint_states",
            _CLASS1,
            _P,
            length=2,
            read_only=True,
        ),
        ParamSpec(
            "beta",
            "float",
            3.8,
            "weight beta of s2 in S (Eq. 41); either sign: the "
            "sign of the coupling df2/dx1 (docs/systems.md)",
            _CLASS1,
            _C,
            required=True,
        ),
    ]
    return out


SCHEMA: tuple[ParamSpec, ...] = (
    ParamSpec(
        "model",
        "str",
        "fjm",
        "plant model: fjm | usv | class1 (a registered system)",
        choices=tuple(SYSTEMS),
        read_only=True,
        required=True,
    ),
    ParamSpec(
        "rate",
        "float",
        1000.0,
        "sample rate [Hz]; dt = 1/rate (docs/design.md §3)",
        minimum=1e-3,
        maximum=1e6,
        read_only=True,
        required=True,
    ),
    *_model_params(),
    ParamSpec(
        "path_velocity",
        "float_array",
        [1.0, 1.0],
        "desired straight line (x_d, y_d) = (vx t, vy t) [m/s] (Sec. 5.2)",
        _USV,
        length=2,
        read_only=True,
    ),
    # plant
    ParamSpec(
        "mode",
        "str",
        "lockstep",
        "lockstep | realtime (docs/design.md §7)",
        sections=_P,
        choices=("lockstep", "realtime"),
        read_only=True,
    ),
    ParamSpec(
        "engine",
        "str",
        "builtin",
        "FJM plant engine: builtin (our RK4 of Eq. 48) | mujoco (MuJoCo's RK4 of the shipped "
        "MJCF model share/ums_control/mjcf/fjm.xml; pip install 'ums_control[mujoco]')",
        _FJM,
        _P,
        choices=PLANT_ENGINES,
        read_only=True,
    ),
    ParamSpec(
        "duration",
        "float",
        30.0,
        "simulated duration T [s]",
        sections=_P,
        positive=True,
        maximum=1e6,
    ),
    ParamSpec(
        "disturbance",
        "str",
        "none",
        "none | nominal | uniform | replay",
        sections=_P,
        choices=DISTURBANCE_KINDS,
        read_only=True,
    ),
    ParamSpec(
        "disturbance_scale",
        "float",
        1.0,
        "multiplies every disturbance channel",
        sections=_P,
        minimum=0.0,
    ),
    ParamSpec(
        "seed", "int", 0, "seed of the uniform disturbance", sections=_P, minimum=0, read_only=True
    ),
    ParamSpec(
        "initial_state",
        "float_array",
        [0.0, 0.0, 0.0, 0.0],
        "x(0) = (q_m, dq_m, q_l, dq_l) [rad, rad/s]",
        _FJM1,
        _P,
        length=4,
        read_only=True,
    ),
    ParamSpec(
        "initial_state",
        "float_array",
        [2.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        "s(0) = (x, y, psi, u, v, r) [m, m, rad, m/s, m/s, rad/s]",
        _USV,
        _P,
        length=6,
        read_only=True,
    ),
    ParamSpec(
        "command_timeout",
        "float",
        0.05,
        "realtime: apply zero effort when no command for this long [s]",
        sections=_P,
        positive=True,
    ),
    # observer
    ParamSpec(
        "type",
        "str",
        "pbsmo",
        "observer: smo (Eq. 4) | pbsmo (Eqs. 22-24)",
        _FJM1,
        _O,
        choices=OBSERVER_KINDS,
        read_only=True,
        required=True,
    ),
    ParamSpec(
        "eta",
        "float_array",
        [0.55, 0.21, 0.44, 0.65],
        "Luenberger gains eta1..eta4",
        _FJM1,
        _O,
        positive=True,
        length=4,
        required=True,
    ),
    ParamSpec(
        "mu",
        "float_array",
        [0.2, 0.88, 0.12, 0.28],
        "sliding gains mu1..mu4",
        _FJM1,
        _O,
        positive=True,
        length=4,
        required=True,
    ),
    ParamSpec(
        "w_bar",
        "float_array",
        [0.3, 0.5],
        "bounds w_bar1, w_bar2 (Eqs. 14-15)",
        _FJM1,
        _O,
        positive=True,
        length=2,
        required=True,
    ),
    ParamSpec(
        "gamma",
        "float_array",
        [0.1, 0.1],
        "gamma1, gamma2 > 0 (Eqs. 23-24)",
        _FJM1,
        _O,
        positive=True,
        length=2,
        required=True,
    ),
    ParamSpec(
        "r_amplitude",
        "float_array",
        [0.1, 0.05],
        "amplitudes of r1 = a1 sin t, r2 = a2 sin t (Eqs. 23-24)",
        _FJM1,
        _O,
        minimum=0.0,
        length=2,
        required=True,
    ),
    ParamSpec(
        "initial_estimate",
        "float_array",
        [0.0, 0.0, 0.0, 0.0],
        "x_hat(0) [rad, rad/s]",
        _FJM1,
        _O,
        length=4,
    ),
    # controller
    ParamSpec(
        "type",
        "str",
        "pbhsmc",
        "controller: hsmc (Eqs. 29-36) | pbhsmc (Eq. 43)",
        sections=_C,
        choices=CONTROLLER_KINDS,
        read_only=True,
        required=True,
    ),
    ParamSpec(
        "sigma",
        "str",
        "tanh",
        "potential: linear | saturation | tanh (Eqs. 44-47)",
        sections=_C,
        choices=SIGMA_KINDS,
        required=True,
    ),
    ParamSpec(
        "reference",
        "str",
        "feedforward",
        "motor reference: feedforward | naive",
        _FJM1,
        _C,
        choices=("feedforward", "naive"),
        read_only=True,
    ),
    ParamSpec(
        "reference_source",
        "str",
        "paper",
        "link reference: paper (the scenario's own: x3d = 0.5 sin t + sin 0.5t, a class-(1) "
        "file's system.x3d) | setpoint (controller/setpoint through a prefilter) | trajectory "
        "(controller/joint_trajectory); docs/design.md §1.4",
        _FJM1,
        _C,
        choices=REFERENCE_SOURCES,
        read_only=True,
    ),
    ParamSpec(
        "reference_bandwidth",
        "float",
        2.0,
        "bandwidth omega of the setpoint prefilter omega^5/(s + omega)^5 [rad/s]; a step "
        "settles to 98 % in 10.58/omega s",
        _FJM,
        _C,
        positive=True,
        maximum=1e4,
        read_only=True,
    ),
    ParamSpec(
        "reference_max_velocity",
        "float",
        0.0,
        "limit on |dx3d/dt| [rad/s]: the setpoint's rate limit; a trajectory beyond it is "
        "refused; 0 disables",
        _FJM,
        _C,
        minimum=0.0,
        read_only=True,
    ),
    ParamSpec(
        "reference_max_acceleration",
        "float",
        0.0,
        "limit on |d2x3d/dt2| [rad/s^2], likewise; 0 disables",
        _FJM,
        _C,
        minimum=0.0,
        read_only=True,
    ),
    ParamSpec(
        "c",
        "float_array",
        [4.5, 5.0],
        "c1, c2 of sigma1(e1), sigma2(e3)",
        _FJM1,
        _C,
        positive=True,
        length=2,
        required=True,
    ),
    ParamSpec(
        "lambda",
        "float_array",
        [0.47, 0.15],
        "lambda1, lambda2",
        _FJM1,
        _C,
        positive=True,
        length=2,
        required=True,
    ),
    ParamSpec(
        "c",
        "float_array",
        [1.0, 1.25, 13.0],
        "c1, c2, c3 (Eqs. 54, 58)",
        _USV,
        _C,
        positive=True,
        length=3,
        required=True,
    ),
    ParamSpec(
        "lambda",
        "float_array",
        [2.0, 1.05, 1.4],
        "lambda1..lambda3",
        _USV,
        _C,
        positive=True,
        length=3,
        required=True,
    ),
    *(
        ParamSpec(name, "float", default, text, models, _C, positive=True, required=True)
        for name, default, text, models in (
            ("alpha", 7.2, "weight alpha of s1 in S (Eq. 41 / 54)", ("fjm", "usv", "class1")),
            ("beta", 3.8, "weight beta of s2 in S (Eq. 41 / 54)", ("fjm", "usv")),
            ("k1", 1.15, "switching gain k1", ("fjm", "usv", "class1")),
            ("k2", 1.0, "reaching gain k2", ("fjm", "usv", "class1")),
            ("k3", 0.001, "switching gain k3 of tau_u (Eq. 60)", _USV),
            ("k4", 100.0, "reaching gain k4 of tau_u (Eq. 60)", _USV),
            ("phi", 0.1, "boundary-layer width phi of sat(S/phi)", ("fjm", "usv", "class1")),
        )
    ),
    ParamSpec(
        "effort_limit",
        "float",
        0.0,
        "clamp |u| <= limit [N m]; 0 disables",
        _FJM1,
        _C,
        minimum=0.0,
    ),
    ParamSpec(
        "integral_gain",
        "float",
        0.0,
        "extension (not in the paper): k_i [1/s^2] of the integral surface "
        "s2 = e4 + sigma2(e3) + k_i z, dz/dt = e3 (docs/design.md §1.5); 0 disables",
        _FJM1,
        _C,
        minimum=0.0,
    ),
    ParamSpec(
        "integral_limit",
        "float",
        0.0,
        "extension (not in the paper): clamp |k_i z| <= limit [rad/s] of the integral "
        "surface (docs/design.md §1.5); 0: no clamp",
        _FJM1,
        _C,
        minimum=0.0,
    ),
    ParamSpec(
        "effort_limit",
        "float_array",
        [0.0, 0.0],
        "clamp |tau_u| <= limit[0] [N], |tau_r| <= limit[1] [N m]; 0 disables",
        _USV,
        _C,
        minimum=0.0,
        length=2,
    ),
    *_class1_params(),
    ParamSpec(
        "watchdog_timeout",
        "float",
        0.1,
        "zero effort when no fresh estimate/measurement for this long [s]",
        sections=_C,
        positive=True,
    ),
)


def specs_for(model: str, section: str) -> dict[str, ParamSpec]:
    """Parameters a node of ``section`` declares for ``model`` (common ones included).

    A row applies when the system's ``param_tag`` is in its ``models`` and its name is
    not in the system's ``param_omit``.

    Raises
    ------
    ConfigError
        ``model`` is not a registered system.
    """
    system = system_for(model)
    tag, omit = system.param_tag, set(system.param_omit)
    out: dict[str, ParamSpec] = {}
    for s in SCHEMA:
        if s.name in omit:
            continue
        if tag in s.models and ("common" in s.sections or section in s.sections):
            out[s.name] = s
    names = registered()
    if "model" in out and out["model"].choices != names:
        out["model"] = dataclasses.replace(out["model"], choices=names)
    return out


def did_you_mean(name: str, known: Iterable[str]) -> str:
    """`` (did you mean k1?)`` for the known name closest to ``name``; "" if none is close."""
    close = difflib.get_close_matches(name, sorted(known), n=1, cutoff=0.6)
    if not close and len(name) > 1:  # k_1 -> k1, Eta -> eta
        squeezed = {k.replace("_", "").lower(): k for k in known}
        hit = squeezed.get(name.replace("_", "").lower())
        close = [hit] if hit else []
    return f" (did you mean {close[0]}?)" if close else ""


def required_names(model: str, section: str) -> list[str]:
    """Parameters a node of ``section`` must be given (:attr:`ParamSpec.required`)."""
    return [name for name, spec in specs_for(model, section).items() if spec.required]


def missing_message(model: str, section: str, given: Iterable[str], where: str) -> str | None:
    """One line naming the required parameters of ``section`` not in ``given`` (None: none)."""
    have = set(given)
    missing = [k for k in required_names(model, section) if k not in have]
    if not missing:
        return None
    what = ", ".join(missing)
    return (
        f"{where}: missing required parameter{'s' if len(missing) > 1 else ''} {what} "
        f"(a {section} runs only on gains the file gives: docs/parameters.md)"
    )


def _check_value(spec: ParamSpec, value: Any, where: str) -> Any:
    """Type- and range-check one value; returns it normalised (floats, lists)."""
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
        return value
    if k == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        v = _to_float(value, where)
        _check_number(spec, v, where)
        return v
    if k == "str_array":
        if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
            raise ConfigError(f"{where}: expected a list of strings, got {value!r}")
        bad = next((i for i, item in enumerate(value) if not isinstance(item, str)), None)
        if bad is not None:
            raise ConfigError(f"{where}[{bad}]: expected a string, got {value[bad]!r}")
        if spec.length is not None and len(value) != spec.length:
            raise ConfigError(f"{where}: expected {spec.length} names, got {len(value)}")
        return [str(item) for item in value]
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
        out[key] = _check_value(specs[key], value, where)
    for key, spec in specs.items():
        if key not in out:
            out[key] = spec.default if not isinstance(spec.default, list) else list(spec.default)
    return out


# --------------------------------------------------------------------------- builders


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
            out.update({f"{name}.{kk}": vv for kk, vv in v.items()})
        else:
            out[name] = v
    return out


_BLOCKS = frozenset(s.name.split(".", 1)[0] for s in SCHEMA if "." in s.name)
"""Prefixes of dotted schema names (``system``)."""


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
        _check_value(common_specs[key], value, f"{source}: /**.{key}")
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
