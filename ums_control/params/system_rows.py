"""The rows of the scenario table that depend on the system (docs/parameters.md).

The scopes a row names (the models, the sections), the physical parameters of each
system (Table 1 and Sec. 5.2, from the systems' descriptions) and the ``system.*`` block
of a class-(1) file, its tuning targets included; :mod:`.scenario_rows` splices them into
:data:`~ums_control.params.scenario_rows.SCENARIO_ROWS`.
"""

from __future__ import annotations

import dataclasses

from ..core.fjm import FJMParams
from ..core.usv import USVParams
from .spec import ParamSpec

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
        *_class1_target_rows(),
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


def _class1_target_rows() -> list[ParamSpec]:
    """``system.targets.*``: what ``ums-control tune`` scores a class-(1) file against
    (docs/design.md §9 "Tuning targets"); the defaults are the FJM's."""
    from ..core.tuning_targets import FJMTargets

    d = FJMTargets()
    return [
        ParamSpec(
            f"system.targets.{key}",
            "float",
            default,
            f"tune target: {text}",
            _CLASS1,
            positive=True,
            read_only=True,
        )
        for key, default, text in (
            ("settling_time", d.settling, "settling time, 2 % band [s]"),
            ("overshoot", d.overshoot, "overshoot of x3 [%]"),
            ("peak_effort", d.peak_effort, "peak |u| [effort unit]"),
            (
                "effort_tv_rate",
                d.effort_tv_rate,
                "TV(u) over t >= 5 s per second above which tune adds its chattering "
                "preference [effort unit/s]",
            ),
        )
    ] + [
        ParamSpec(
            "system.targets.settling_band",
            "float",
            d.band,
            "tune target: half-width of the settling band [x3 unit] (a benchmark's "
            "absolute band, e.g. the ACC two-mass benchmark's 0.1 m); 0: 2 % of max|x3d|, "
            "or of |x3(0)| for a regulation",
            _CLASS1,
            minimum=0.0,
            read_only=True,
        )
    ]
