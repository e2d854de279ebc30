"""The flexible-joint manipulator (Sec. 5.1, Eq. 48, Table 1) as a registered system."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from .. import interface as itf
from ..core.disturbances import NominalFJM
from ..core.fjm_loop import FJMLoop
from ..core.metrics import FJM_METRIC_KEYS, SETTLING_MARGIN, fjm_metrics
from ..core.perturbation import PerturbationScales
from ..core.scenario import FJMScenario, RunSettings, Scenario
from ..core.streaming import FJM_STREAM_KEYS
from .base import ConfigError, SystemDescription, TuningSpec
from .builders import (
    fjm_controller_gains,
    fjm_params,
    observer_gains,
    reference_settings,
    spr_warnings,
)

__all__ = ["FJM"]


def _state(values: Any) -> tuple[float, ...]:
    return tuple(float(x) for x in values)


def build_fjm_scenario(
    sections: Mapping[str, Mapping[str, Any]], run: RunSettings, name: str, source: str
) -> tuple[Scenario, list[str]]:
    """FJMScenario from validated sections; warns when the observer gains are not SPR."""
    plant, ctl, obs_sec = sections["plant"], sections["controller"], sections["observer"]
    if run.disturbance == "replay":
        raise ConfigError(f"{source}: plant.disturbance: 'replay' needs a recorded sequence")
    og = observer_gains(obs_sec)
    params = fjm_params(plant)
    engine = str(plant["engine"])
    if engine == "mujoco" and params.I < params.m * params.L**2 * (1.0 - 1e-12):
        raise ConfigError(
            f"{source}: plant.I: engine 'mujoco' needs I >= m L^2 = "
            f"{params.m * params.L**2:g} kg m^2 (a link of mass m with its centre of "
            f"mass at L), got {params.I:g}"
        )
    # controller.disturbance_compensation without observer.disturbance_gain is refused where
    # both meet (core.disturbance_observer.check_compensation; the controller node refuses an
    # estimate without effort): a node's other sections hold defaults.
    cg = fjm_controller_gains(ctl, f"{source}: controller")
    scn = FJMScenario(
        name=name,
        params=params,
        observer=og,
        controller=cg,
        initial_state=_state(plant["initial_state"]),
        initial_estimate=_state(obs_sec["initial_estimate"]),
        run=run,
        engine="mujoco" if engine == "mujoco" else "builtin",
        reference=reference_settings(ctl),
    )
    return scn, spr_warnings(og)


def _metrics(signals: Mapping[str, Any], meta: Mapping[str, Any]) -> dict[str, Any]:
    ctl = meta.get("controller", {})
    return fjm_metrics(signals, float(ctl.get("phi", 0.1)))


def _perturbation_scales(scenario: Any) -> PerturbationScales:
    """The FJM's perturbation set (docs/robustness.md): L and g enter only through m g L
    (Eq. 48), so m stands for them; push at the settling target, T = 2 t_s + 5 s."""
    from ..core.tuning_targets import FJMTargets

    ts = FJMTargets().settling
    return PerturbationScales(
        constants=("I", "m", "K", "B_m", "J"),
        measurement_noise=(0.005, 0.005),  # [rad] q_m, q_l: 0.2 of the 2 % band
        effort_noise=(2.5,),  # [N m]: 10 % of the 25 N m target
        push=0.5,  # [rad/s] on the link rate x4
        push_time=ts,
        duration=2.0 * ts + SETTLING_MARGIN,
        disturbance="nominal",
    )


def fjm_tuning() -> TuningSpec:
    """The FJM's tuning: its space, targets, conditions and ratios (``ums-control tune``)."""
    from ..core import tuning as tn
    from ..core import tuning_targets as tt

    return TuningSpec(
        target_names=tt.FJM_TARGET_NAMES,
        screen_duration=11.0,
        duration=30.0,
        named_conditions=True,
        summary_keys=("settling_time", "overshoot_pct", "peak_effort", "e3_rms", "effort_tv_ss"),
        chatter=True,
        objective_note=", plus 0.1 per 40 N m/s of torque TV above 40 N m/s (a preference).",
        targets=tt.FJMTargets,
        ratios=tt.fjm_ratios,
        space=lambda: tn.FJM_SPACE,
        conditions=lambda seeds: tn.fjm_conditions(),
    )


FJM = SystemDescription(
    name="fjm",
    title="Flexible-joint manipulator",
    state_names=("q_m", "dq_m", "q_l", "dq_l"),
    state_units=("rad", "rad/s", "rad", "rad/s"),
    measured=("q_m", "q_l"),
    effort_names=("u",),
    effort_units=("N·m",),
    node_roles=("plant", "observer", "controller"),
    param_tag="fjm",
    build_scenario=build_fjm_scenario,
    controller_gains=fjm_controller_gains,
    disturbance_channels=2,
    nominal_disturbance=NominalFJM,
    topics=itf.FJM_TOPICS,
    measurement_topic=itf.TOPIC_JOINT_STATES,
    effort_topic=itf.TOPIC_EFFORT_COMMANDS,
    node_topics=(
        (
            "plant",
            (
                itf.TOPIC_CLOCK,
                itf.TOPIC_GROUND_TRUTH,
                itf.TOPIC_JOINT_STATES,
                itf.TOPIC_MARKERS,
                itf.TOPIC_RUN_DONE,
                itf.TOPIC_DIAGNOSTICS,
            ),
            (itf.TOPIC_EFFORT_COMMANDS,),
        ),
        ("observer", (itf.TOPIC_ESTIMATE, itf.TOPIC_DIAGNOSTICS), (itf.TOPIC_JOINT_STATES,)),
        (
            "controller",
            (itf.TOPIC_EFFORT_COMMANDS, itf.TOPIC_STATUS, itf.TOPIC_DIAGNOSTICS),
            (
                itf.TOPIC_ESTIMATE,
                itf.TOPIC_RUN_DONE,
                itf.TOPIC_SETPOINT,
                itf.TOPIC_JOINT_TRAJECTORY,
            ),
        ),
    ),
    lockstep_waits=(
        (itf.TOPIC_JOINT_STATES, 1, 0),
        (itf.TOPIC_ESTIMATE, 1, 1),
        (itf.TOPIC_EFFORT_COMMANDS, 0, 1),
    ),
    status_fields=itf.FJM_STATUS_FIELDS,
    metrics=_metrics,
    metric_keys=FJM_METRIC_KEYS,
    stream_keys=FJM_STREAM_KEYS,
    main_metric="e3_rms",
    figure_metrics=(
        "e3_rms",
        "settling_time",
        "overshoot_pct",
        "peak_effort",
        "effort_tv_ss",
        "iae",
    ),
    required_signals=(
        "t",
        "q_m",
        "dq_m",
        "q_l",
        "dq_l",
        "q_m_hat",
        "dq_m_hat",
        "q_l_hat",
        "dq_l_hat",
        "q_l_ref",
        "u",
        "S",
    ),  # fmt: skip
    report_rows=(
        ("e3_rms", "e3 RMS over [5 s, T]", "rad", "num"),
        ("e3_max", "max \\|e3\\| over [5 s, T]", "rad", "num"),
        ("iae", "IAE = Σ\\|e3\\|·dt over [0, T]", "rad·s", "num"),
        ("settling_time", "settling time (band 2 % of max\\|x3d\\|)", "s", "settle"),
        ("overshoot_pct", "overshoot of q_l", "%", "pct"),
        ("peak_effort", "peak \\|u\\|", "N·m", "num"),
        ("effort_tv", "TV(u) over [0, T] (chattering)", "N·m", "num"),
        ("effort_tv_ss", "TV(u) over [5 s, T]", "N·m", "num"),
        ("observer_rms.0", "observer RMS x̃1 (q_m) over [5 s, T]", "rad", "num"),
        ("observer_rms.1", "observer RMS x̃2 (dq_m) over [5 s, T]", "rad/s", "num"),
        ("observer_rms.2", "observer RMS x̃3 (q_l) over [5 s, T]", "rad", "num"),
        ("observer_rms.3", "observer RMS x̃4 (dq_l) over [5 s, T]", "rad/s", "num"),
        ("reaching_time", "reaching time (first \\|S\\| ≤ φ)", "s", "reach"),
    ),
    paper_table2=True,
    paper_figures=True,
    figures="ums_control.analysis.figures:fjm_figures",
    demo=(("fjm_smo_hsmc", "fjm_pbsmo_pbhsmc"), 30.0),
    robustness=(("paper's gains", "fjm_pbsmo_pbhsmc"), ("tuned", "fjm_tuned")),
    robustness_conditions=(
        ("nominal disturbance × U(0, 2)", "nominal", ("disturbance.scale=0:2",)),
        ("plant K ±20 %", "none", ("plant.K=±20%",)),
        ("plant m ±20 %", "none", ("plant.m=±20%",)),
        ("plant J ±20 %", "none", ("plant.J=±20%",)),
        (
            "K, m, J ±20 % and nominal disturbance × U(0, 2)",
            "nominal",
            ("plant.K=±20%", "plant.m=±20%", "plant.J=±20%", "disturbance.scale=0:2"),
        ),
    ),
    robustness_rows=(
        ("e3_rms", "e3 RMS [rad]", "{:.3g}"),
        ("settling_time", "settling [s]", "{:.2f}"),
        ("peak_effort", "peak abs(u) [N·m]", "{:.1f}"),
    ),
    robustness_seeded=False,
    leaderboard=(
        ("SMO + HSMC (paper)", "fjm_smo_hsmc"),
        ("PBSMO + PBHSMC (paper)", "fjm_pbsmo_pbhsmc"),
        ("PBSMO + PBHSMC, tuned gains", "fjm_tuned"),
        ("integral surface, extension (not in the paper)", "fjm_integral"),
        ("disturbance observer, extension (not in the paper)", "fjm_robust"),
    ),
    perturbation_scales=_perturbation_scales,
    tuning=fjm_tuning,
    marker_frame=itf.FJM_MARKER_FRAME,
    joint_loop=FJMLoop,
)
"""The paper's case study 1 (Eq. 48): observer, controller and plant nodes."""
