"""The underactuated surface vessel (Sec. 5.2, Eqs. 49–60) as a registered system."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from .. import interface as itf
from ..core.metrics import SETTLING_MARGIN, USV_METRIC_KEYS, USV_WINDOW_START, usv_metrics
from ..core.perturbation import PerturbationScales
from ..core.scenario import RunSettings, Scenario, USVScenario
from ..core.streaming import USV_STREAM_KEYS
from ..core.usv import LinePath
from ..core.usv_ilos import ILOSSettings
from ..core.usv_path import PathSettings
from .base import ConfigError, SystemDescription, TuningSpec
from .builders import usv_controller_gains, usv_params

__all__ = ["USV"]


def build_usv_scenario(
    sections: Mapping[str, Mapping[str, Any]], run: RunSettings, name: str, source: str
) -> tuple[Scenario, list[str]]:
    """USVScenario from validated sections (no warnings)."""
    plant, ctl = sections["plant"], sections["controller"]
    if run.disturbance == "nominal":
        raise ConfigError(f"{source}: plant.disturbance: 'nominal' is defined for the FJM only")
    vx, vy = plant["path_velocity"]
    scn = USVScenario(
        name=name,
        params=usv_params(plant),
        controller=usv_controller_gains(ctl, f"{source}: controller"),
        initial_state=tuple(float(x) for x in plant["initial_state"]),
        path=LinePath(vx, vy),
        run=run,
        path_reference=PathSettings(
            source=ctl["reference_source"],
            speed=float(ctl["path_speed"]),
            acceptance_radius=float(ctl["path_acceptance_radius"]),
            guidance=_guidance(ctl, f"{source}: controller"),
        ),
    )
    return scn, []


def _guidance(ctl: Mapping[str, Any], where: str) -> ILOSSettings | None:
    """ILOS settings when ``guidance: ilos`` (extension, not in the paper), else None."""
    if ctl["guidance"] == "none":
        return None
    try:
        return ILOSSettings(
            lookahead=float(ctl["ilos_lookahead"]),
            kappa=float(ctl["ilos_kappa"]),
            bandwidth=float(ctl["ilos_bandwidth"]),
        )
    except ValueError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def _metrics(signals: Mapping[str, Any], meta: Mapping[str, Any]) -> dict[str, Any]:
    return usv_metrics(signals, float(meta.get("psi_d", np.pi / 4)))


USV_DURATION = 100.0
"""Run length of the vessel's robustness runs [s] (docs/robustness.md: the final error
is still falling at 60 s for the tuned gains)."""


def _perturbation_scales(scenario: Any) -> PerturbationScales:
    """The vessel's perturbation set (docs/robustness.md): the push halfway."""
    return PerturbationScales(
        constants=("m11", "m22", "m33", "d11", "d22", "d33"),
        # x, y [m], psi [rad], u, v [m/s], r [rad/s]
        measurement_noise=(0.05, 0.05, 0.01, 0.02, 0.02, 0.005),
        effort_noise=(100.0, 50.0),  # [N, N m]: 10 % of the 1 kN / 500 N m targets
        push=0.5,  # [m/s] on the sway rate v
        push_time=0.5 * USV_DURATION,
        duration=USV_DURATION,
        disturbance="uniform",
    )


def _tuning() -> TuningSpec:
    from ..core import tuning as tn
    from ..core import tuning_targets as tt

    return TuningSpec(
        target_names=tt.USV_TARGET_NAMES,
        screen_duration=40.0,
        duration=100.0,
        named_conditions=False,
        summary_keys=("position_error_final", "peak_tau_u", "peak_tau_r", "z2e_rms"),
        chatter=False,
        objective_note=".",
        targets=tt.USVTargets,
        ratios=lambda m, duration, dt: tt.usv_ratios(m),
        space=lambda: tn.USV_SPACE,
        conditions=tn.usv_conditions,
    )


USV = SystemDescription(
    name="usv",
    title="Surface vessel",
    state_names=("x", "y", "psi", "surge", "sway", "yaw_rate"),
    state_units=("m", "m", "rad", "m/s", "m/s", "rad/s"),
    measured=("x", "y", "psi", "surge", "sway", "yaw_rate"),
    effort_names=("tau_u", "tau_r"),
    effort_units=("N", "N·m"),
    node_roles=("plant", "controller"),
    param_tag="usv",
    build_scenario=build_usv_scenario,
    controller_gains=usv_controller_gains,
    disturbance_channels=3,
    nominal_disturbance=None,
    topics=itf.USV_TOPICS,
    measurement_topic=itf.TOPIC_ODOM,
    effort_topic=itf.TOPIC_CMD_WRENCH,
    node_topics=(
        (
            "plant",
            (
                itf.TOPIC_CLOCK,
                itf.TOPIC_ODOM,
                itf.TOPIC_MARKERS,
                itf.TOPIC_RUN_DONE,
                itf.TOPIC_DIAGNOSTICS,
            ),
            (itf.TOPIC_CMD_WRENCH,),
        ),
        (
            "controller",
            (itf.TOPIC_CMD_WRENCH, itf.TOPIC_STATUS, itf.TOPIC_DIAGNOSTICS),
            (itf.TOPIC_ODOM, itf.TOPIC_RUN_DONE, itf.TOPIC_PATH),
        ),
    ),
    lockstep_waits=((itf.TOPIC_ODOM, 1, 0), (itf.TOPIC_CMD_WRENCH, 0, 1)),
    status_fields=itf.USV_STATUS_FIELDS,
    metrics=_metrics,
    metric_keys=USV_METRIC_KEYS,
    stream_keys=USV_STREAM_KEYS,
    main_metric="position_error_final",
    figure_metrics=(
        "position_error_final",
        "z2e_rms",
        "heading_settling_time",
        "along_track_settling_time",
        "peak_tau_u",
        "peak_tau_r",
    ),
    required_signals=(
        "t",
        "x",
        "y",
        "psi",
        "surge",
        "sway",
        "yaw_rate",
        "tau_u",
        "tau_r",
        "z1e",
        "z2e",
        "z3e",
        "x_d",
        "y_d",
    ),  # fmt: skip
    report_rows=(
        ("position_error_final", "final \\|p − p_d\\|", "m", "num"),
        ("z1e_rms", "z1e RMS over [20 s, T]", "m", "num"),
        ("z2e_rms", "z2e RMS over [20 s, T]", "m", "num"),
        ("z3e_rms", "z3e RMS over [20 s, T]", "rad", "num"),
        (
            "heading_settling_time",
            "heading settling (band 2 % of \\|ψ_d − ψ(0)\\|)",
            "s",
            "settle",
        ),
        (
            "along_track_settling_time",
            "along-track settling (band 2 % of \\|z1e(0)\\|)",
            "s",
            "settle",
        ),
        ("tau_u_initial", "τu(0)", "N", "num"),
        ("tau_r_initial", "τr(0)", "N·m", "num"),
        ("peak_tau_u", "peak \\|τu\\|", "N", "num"),
        ("peak_tau_r", "peak \\|τr\\|", "N·m", "num"),
        ("tau_u_tv", "TV(τu)", "N", "num"),
        ("tau_r_tv", "TV(τr)", "N·m", "num"),
    ),
    report_notes=(
        f"Metrics: steady window [{USV_WINDOW_START:g} s, T]; p = (x, y), "
        "p_d = (x_d, y_d); a settling time later than T − "
        f"{SETTLING_MARGIN:g} s counts as not settled.",
    ),
    figures="ums_control.analysis.figures:usv_figures",
    demo=(("usv_pbhsmc", "usv_pbhsmc_sat"), 100.0),
    robustness=(("paper's gains", "usv_pbhsmc"), ("tuned", "usv_tuned")),
    robustness_conditions=(
        ("uniform disturbance", "uniform", ()),
        (
            "m11, m22, m33, d11, d22, d33 ±20 %, uniform disturbance",
            "uniform",
            tuple(f"plant.{k}=±20%" for k in ("m11", "m22", "m33", "d11", "d22", "d33")),
        ),
    ),
    robustness_rows=(
        ("position_error_final", "final position error [m]", "{:.3g}"),
        ("heading_settling_time", "heading settling [s]", "{:.2f}"),
        ("peak_tau_u", "peak abs(τu) [N]", "{:.4g}"),
        ("peak_tau_r", "peak abs(τr) [N·m]", "{:.4g}"),
    ),
    robustness_seeded=True,
    leaderboard=(
        ("PBHSMC (paper)", "usv_pbhsmc"),
        ("PBHSMC, tuned gains", "usv_tuned"),
        ("ILOS guidance, extension (not in the paper)", "usv_robust"),
    ),
    perturbation_scales=_perturbation_scales,
    tuning=_tuning,
    marker_frame=itf.USV_MARKER_FRAME,
)
"""The paper's case study 2 (Sec. 5.2): plant and controller nodes, no observer."""
