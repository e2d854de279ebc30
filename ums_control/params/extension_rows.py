"""The rows of the extensions (not in the paper) in the scenario table (docs/parameters.md).

Each tuple is spliced into :data:`~ums_control.params.scenario_rows.SCENARIO_ROWS` where it
stood, so the table's order (and ``--help``, and the generated docs table) is unchanged:
the disturbance observer and its compensation (docs/design.md §1.6), ILOS guidance of the
vessel (§2.1), the integral sliding surface (§1.5).
"""

from __future__ import annotations

from ..core.usv_ilos import GUIDANCE_KINDS
from .spec import ParamSpec
from .system_rows import _C, _FJM1, _O, _USV

__all__ = ["DISTURBANCE_OBSERVER_ROWS", "ILOS_ROWS", "INTEGRAL_ROWS"]

DISTURBANCE_OBSERVER_ROWS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "disturbance_gain",
        "float_array",
        [0.0, 0.0],
        "extension (not in the paper): gains l1, l2 [1/s^3] of the disturbance observer "
        "d1_hat' = l1 (y1 - x1_hat), d2_hat' = l2 (y2 - x3_hat) (docs/design.md §1.6, "
        "§9.2); 0 disables",
        _FJM1,
        _O,
        minimum=0.0,
        length=2,
    ),
    ParamSpec(
        "disturbance_compensation",
        "bool",
        False,
        "extension (not in the paper): cancel the disturbance observer's d1_hat, d2_hat in "
        "the equivalent control and move x1d with d2_hat (docs/design.md §1.6, §9.2)",
        _FJM1,
        _C,
    ),
    ParamSpec(
        "disturbance_rate_filter",
        "float",
        30.0,
        "extension (not in the paper): bandwidth [rad/s] of the low-pass on the rate of "
        "d2_hat that moves x2d (docs/design.md §1.6, §9.2); 0: no rate term",
        _FJM1,
        _C,
        minimum=0.0,
    ),
)
"""The disturbance observer's gain and the controller's compensation, on the FJM and any
class-(1) file (docs/design.md §1.6, §9.2)."""

ILOS_ROWS: tuple[ParamSpec, ...] = (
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
)
"""ILOS guidance of the vessel's heading (docs/design.md §2.1)."""

INTEGRAL_ROWS: tuple[ParamSpec, ...] = (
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
)
"""The integral sliding surface (docs/design.md §1.5)."""
