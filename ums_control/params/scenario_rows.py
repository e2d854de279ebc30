"""The scenario rows of the parameter table (docs/design.md §6, docs/parameters.md).

The parameters a scenario file may carry (:attr:`ParamSpec.scenario`): the model, the
sample rate, the physical parameters of Table 1 and Sec. 5.2, the run settings of the
plant, the observer's and the controller's gains, and the ``system.*`` block of a
class-(1) file. A row's ``nodes`` is the section it belongs to (``common``: the
``/**`` section, every node).
"""

from __future__ import annotations

import dataclasses

from ..core.commanded import REFERENCE_SOURCES
from ..core.controllers import CONTROLLER_KINDS
from ..core.disturbances import DISTURBANCE_KINDS
from ..core.fjm import FJMParams
from ..core.observers import OBSERVER_KINDS
from ..core.potentials import SIGMA_KINDS
from ..core.scenario import PLANT_ENGINES
from ..core.usv import USVParams
from ..core.usv_ilos import GUIDANCE_KINDS
from ..core.usv_path import PATH_SOURCES
from ..systems import SYSTEMS
from .spec import ParamSpec

__all__ = ["SCENARIO_ROWS"]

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
    ]


SCENARIO_ROWS: tuple[ParamSpec, ...] = (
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
        nodes=_P,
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
        nodes=_P,
        positive=True,
        maximum=1e6,
    ),
    ParamSpec(
        "disturbance",
        "str",
        "none",
        "none | nominal | uniform | replay",
        nodes=_P,
        choices=DISTURBANCE_KINDS,
        read_only=True,
    ),
    ParamSpec(
        "disturbance_scale",
        "float",
        1.0,
        "multiplies every disturbance channel",
        nodes=_P,
        minimum=0.0,
    ),
    ParamSpec(
        "seed", "int", 0, "seed of the uniform disturbance", nodes=_P, minimum=0, read_only=True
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
        nodes=_P,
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
        "disturbance_gain",
        "float_array",
        [0.0, 0.0],
        "extension (not in the paper): gains l1, l2 [1/s^3] of the disturbance observer "
        "d1_hat' = l1 (y1 - x1_hat), d2_hat' = l2 (y2 - x3_hat) (docs/design.md §1.6); "
        "0 disables",
        _FJM,
        _O,
        minimum=0.0,
        length=2,
    ),
    ParamSpec(
        "disturbance_compensation",
        "bool",
        False,
        "extension (not in the paper): cancel the disturbance observer's d1_hat, d2_hat in "
        "the equivalent control and move x1d with d2_hat (docs/design.md §1.6)",
        _FJM,
        _C,
    ),
    ParamSpec(
        "disturbance_rate_filter",
        "float",
        30.0,
        "extension (not in the paper): bandwidth [rad/s] of the low-pass on the rate of "
        "d2_hat that moves x2d (docs/design.md §1.6); 0: no rate term",
        _FJM,
        _C,
        minimum=0.0,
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
        nodes=_C,
        choices=CONTROLLER_KINDS,
        read_only=True,
        required=True,
    ),
    ParamSpec(
        "sigma",
        "str",
        "tanh",
        "potential: linear | saturation | tanh (Eqs. 44-47)",
        nodes=_C,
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
        _FJM1,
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
        _FJM1,
        _C,
        minimum=0.0,
        read_only=True,
    ),
    ParamSpec(
        "reference_max_acceleration",
        "float",
        0.0,
        "limit on |d2x3d/dt2| [rad/s^2], likewise; 0 disables",
        _FJM1,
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
        "reference_source",
        "str",
        "paper",
        "vessel's path: paper (the line x_d = vx t, y_d = vy t of path_velocity) | path "
        "(the waypoints of controller/path, nav_msgs/Path in odom); docs/design.md §1.4",
        _USV,
        _C,
        choices=PATH_SOURCES,
        read_only=True,
    ),
    ParamSpec(
        "path_speed",
        "float",
        1.0,
        "speed V of the desired point along each segment of controller/path [m/s]",
        _USV,
        _C,
        positive=True,
        maximum=1e3,
        read_only=True,
    ),
    ParamSpec(
        "path_acceptance_radius",
        "float",
        3.0,
        "radius R of the circle of acceptance around each waypoint of controller/path [m]",
        _USV,
        _C,
        positive=True,
        maximum=1e6,
        read_only=True,
    ),
    # ---- ILOS guidance of the vessel (extension, not in the paper; docs/design.md §2.1)
    ParamSpec(
        "guidance",
        "str",
        "none",
        "extension (not in the paper): the vessel's desired heading: none (the paper's "
        "constant psi_d = atan2(vy, vx)) | ilos (integral line-of-sight guidance, "
        "Borhaug et al. 2008; docs/design.md §2.1), on the paper's line and on every "
        "segment of controller/path",
        _USV,
        _C,
        choices=GUIDANCE_KINDS,
        read_only=True,
    ),
    ParamSpec(
        "ilos_lookahead",
        "float",
        10.0,
        "extension (not in the paper): lookahead distance Delta of ILOS guidance [m] "
        "(psi_d = path angle - atan((y_e + kappa y_int)/Delta))",
        _USV,
        _C,
        positive=True,
        maximum=1e6,
        read_only=True,
    ),
    ParamSpec(
        "ilos_kappa",
        "float",
        0.5,
        "extension (not in the paper): integral gain kappa of ILOS guidance [-] "
        "(dy_int/dt = Delta y_e / (Delta^2 + (y_e + kappa y_int)^2)); 0: plain LOS",
        _USV,
        _C,
        minimum=0.0,
        maximum=1e6,
        read_only=True,
    ),
    ParamSpec(
        "ilos_bandwidth",
        "float",
        1.0,
        "extension (not in the paper): bandwidth omega of the filter giving psi_d and its "
        "rates from the ILOS heading [rad/s]",
        _USV,
        _C,
        positive=True,
        maximum=1e4,
        read_only=True,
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
        nodes=_C,
        positive=True,
    ),
)
"""Every scenario parameter, in the order of docs/parameters.md."""
