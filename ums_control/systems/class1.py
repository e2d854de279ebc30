"""Any system of the paper's class (Eq. 1) from its parameter file: ``model: class1``.

The ``system.*`` block of the common section gives the constants, their nominal values
and the expressions f1, g, f2, x3d (optionally x1d) (:class:`~ums_control.core.class1.
Class1Model`); the plant's section its true values and disturbances d1, d2; the observer
and the controller take the FJM's flat keys, except that β may have either sign (the
sign of the coupling ∂f2/∂x1). It runs offline, in batches and studies
(``core/class1_batch.py``) and on the plant, observer and controller nodes
(:class:`~ums_control.core.class1_sim.Class1Loop`, the FJM's topics with the file's
``joint_names``) (``docs/systems.md``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import interface as itf
from ..core.metrics import (
    SETTLING_BAND,
    SETTLING_MARGIN,
    fjm_metrics,
    regulation_overshoot_pct,
    settling_time,
)
from ..core.perturbation import PerturbationScales
from ..core.scenario import RunSettings
from .base import ConfigError, SystemDescription, TuningSpec
from .builders import class1_controller_gains, observer_gains, reference_settings
from .fjm import FJM, fjm_tuning

if TYPE_CHECKING:
    from ..core.class1_sim import Class1Loop, Class1Scenario

__all__ = [
    "CLASS1",
    "build_class1_scenario",
    "check_commanded_reference",
    "class1_scenario",
    "plant_true_values",
]

SIGNALS = (
    "t", "x1", "x2", "x3", "x4", "x1_hat", "x2_hat", "x3_hat", "x4_hat", "u", "S", "x1d",
    "x3d",
)  # fmt: skip
"""The signals of a run (``core.class1_sim.CLASS1_SIGNALS``; that module imports SymPy,
which only a class-(1) file loads)."""

_KEYS = (
    "name", "constants", "values", "f1", "g", "f2", "x3d", "x1d", "state_units", "effort_unit",
)  # fmt: skip

_AS_FJM = {
    "x1": "q_m", "x2": "dq_m", "x3": "q_l", "x4": "dq_l",
    "x1_hat": "q_m_hat", "x2_hat": "dq_m_hat", "x3_hat": "q_l_hat", "x4_hat": "dq_l_hat",
    "x3d": "q_l_ref",
}  # fmt: skip
"""A class-(1) signal → the FJM signal of the same role (x3 the unactuated coordinate)."""


def build_class1_scenario(
    sections: Mapping[str, Mapping[str, Any]], run: RunSettings, name: str, source: str
) -> tuple[Class1Scenario, list[str]]:
    """Class1Scenario from validated sections; expressions checked over the run.

    Raises
    ------
    ConfigError
        A bad expression, a constant count that does not match, a reference that leaves
        its domain during the run or g = 0 along it: one line naming the file and key.
    """
    from ..core.class1 import Class1Model
    from ..core.class1_base import Class1Error
    from ..core.expressions import ExpressionError

    plant, ctl = sections["plant"], sections["controller"]
    system = {k: plant[f"system.{k}"] for k in _KEYS}
    n = len(system["constants"])
    if len(system["values"]) != n:
        raise ConfigError(
            f"{source}: /**.system.values: {len(system['values'])} values for {n} constants"
        )
    true_values = plant_true_values(plant, system["values"], n, run, source)
    try:
        model = Class1Model.build(**system)
        model.check_reference(run.duration, run.dt)
    except (Class1Error, ExpressionError) as exc:
        raise ConfigError(f"{source}: /**.system.{exc}") from None
    check_commanded_reference(ctl, model, source)
    return class1_scenario(model, true_values, sections, run, name, source), []


def check_commanded_reference(ctl: Mapping[str, Any], model: Any, source: str) -> None:
    """Refuse a commanded reference where x1d is not solved from f2 (docs/design.md §1.4).

    ``trajectory`` and ``setpoint`` take x1d from the commanded x3d by docs/design.md §9's
    rule (:class:`~ums_control.core.class1_commanded.Class1Feedforward`); a file that gives
    ``system.x1d`` in t, or a plug-in, has no such rule.

    Raises
    ------
    ConfigError
        ``controller.reference_source`` other than ``paper`` for such a model: one line.
    """
    from ..core.class1_base import Class1Error
    from ..core.class1_commanded import Class1Feedforward

    if ctl["reference_source"] == "paper":
        return
    try:
        Class1Feedforward(model)
    except Class1Error as exc:
        raise ConfigError(
            f"{source}: controller.reference_source: {ctl['reference_source']!r}: {exc.reason}"
        ) from None


def plant_true_values(
    plant: Mapping[str, Any], values: Any, n: int, run: RunSettings, source: str, names: str = ""
) -> tuple[float, ...]:
    """``plant.true_values`` (default: the nominal ``values``) of ``n`` constants.

    Raises
    ------
    ConfigError
        Another count than ``n`` (``names``, if given, listed after it), or the
        ``replay`` disturbance (it needs a recorded sequence).
    """
    true_values = tuple(float(v) for v in (plant["true_values"] or values))
    if len(true_values) != n:
        raise ConfigError(
            f"{source}: plant.true_values: {len(true_values)} values for {n} constants{names}"
        )
    if run.disturbance == "replay":
        raise ConfigError(f"{source}: plant.disturbance: 'replay' needs a recorded sequence")
    return true_values


def class1_scenario(
    model: Any,
    true_values: tuple[float, ...],
    sections: Mapping[str, Mapping[str, Any]],
    run: RunSettings,
    name: str,
    source: str,
    system: str = "class1",
) -> Class1Scenario:
    """The Class1Scenario of ``model`` (expressions or a plug-in's code) and a file's
    plant, observer and controller sections; the disturbance expressions d1, d2 parsed
    here, whatever the run's disturbance.

    Raises
    ------
    ConfigError
        A bad d1 or d2 (one line naming the key).
    """
    from ..core.class1_sim import Class1Disturbance, Class1Scenario
    from ..core.expressions import ExpressionError

    plant, obs, ctl = sections["plant"], sections["observer"], sections["controller"]
    scn = Class1Scenario(
        name=name,
        model=model,
        true_values=true_values,
        d1=str(plant["d1"]),
        d2=str(plant["d2"]),
        observer=observer_gains(obs),
        controller=class1_controller_gains(ctl, f"{source}: controller"),
        initial_state=tuple(float(x) for x in plant["initial_state"]),
        initial_estimate=tuple(float(x) for x in obs["initial_estimate"]),
        run=run,
        joint_names=tuple(plant["joint_names"]),
        system=system,
        reference=reference_settings(ctl),
        targets=class1_targets(plant),
    )
    try:
        Class1Disturbance(scn.d1, scn.d2, scn.plant_model)
    except ExpressionError as exc:
        raise ConfigError(f"{source}: plant.{exc}") from None
    if scn.controller.disturbance_compensation:  # extension (docs/design.md §9.2)
        from ..core.class1_base import Class1Error
        from ..core.class1_dob import Class1DobFeedforward

        try:
            Class1DobFeedforward(model)
        except Class1Error as exc:
            raise ConfigError(f"{source}: {exc}") from None
    return scn


def class1_targets(plant: Mapping[str, Any]) -> Any:
    """The ``system.targets.*`` of a file's section (docs/design.md §9 "Tuning targets"):
    an :class:`~ums_control.core.tuning_targets.FJMTargets`, the FJM's where not given."""
    from ..core.tuning_targets import FJMTargets

    d = FJMTargets()
    return FJMTargets(
        **{
            field: float(plant.get(f"system.targets.{key}", getattr(d, field)))
            for field, key in (
                ("settling", "settling_time"),
                ("overshoot", "overshoot"),
                ("peak_effort", "peak_effort"),
                ("effort_tv_rate", "effort_tv_rate"),
                ("band", "settling_band"),
            )
        }
    )


def _joint_loop(scenario: Class1Scenario) -> Class1Loop:
    """What the nodes run (imported here: ``core.class1_sim`` loads SymPy)."""
    from ..core.class1_sim import Class1Loop

    return Class1Loop(scenario)


TOPICS = {k: v for k, v in itf.FJM_TOPICS.items() if k != itf.TOPIC_MARKERS}
"""The FJM's recorded topics but the markers (a file-defined system has no geometry)."""


def _node_topics() -> tuple[tuple[str, tuple[str, ...], tuple[str, ...]], ...]:
    """The FJM's node table without ``visualization/markers``."""
    return tuple(
        (role, tuple(t for t in pubs if t != itf.TOPIC_MARKERS), subs)
        for role, pubs, subs in FJM.node_topics
    )


def _run_labels(scenario: Class1Scenario) -> dict[str, Any]:
    from ..core.class1_sim import class1_labels

    return class1_labels(scenario)


_FROM_FJM = {
    **{v: k for k, v in _AS_FJM.items()},
    "q_m_ref": "x1d", "dq_m_ref": "x2d", "dq_l_ref": "x4d", "d_m": "d1", "d_l": "d2",
}  # fmt: skip
"""An FJM signal → the class-(1) signal of the same role (the bags' names, SIGNALS)."""


def _settle_band(x3d: Any, x3: Any) -> float:
    """Half-width of the settling band (docs/design.md §9): 2 % of max|x3d|, or of |x3(0)|.

    The second when x3d ≡ 0 (regulation); 0 when x3(0) is 0 as well (nothing to settle).
    """
    ref = np.asarray(x3d, dtype=float)
    scale = float(np.max(np.abs(ref))) if np.any(ref) else abs(float(np.asarray(x3)[0]))
    return SETTLING_BAND * scale


def _metrics(signals: Mapping[str, Any], meta: Mapping[str, Any]) -> dict[str, Any]:
    """docs/design.md §4's FJM metrics with e3 = x3 − x3d (the same definitions, other names).

    Regulation (x3d ≡ 0, docs/design.md §9): the settling band is 2 % of |x3(0)| and the
    overshoot the largest excursion past 0 on the side away from x3(0), in % of |x3(0)|.
    """
    renamed = {_AS_FJM.get(k, k): v for k, v in signals.items()}
    ctl = meta.get("controller", {})
    band = float(meta.get("settling_band", 0.0))
    if np.any(np.asarray(signals["x3d"])):
        out = fjm_metrics(renamed, float(ctl.get("phi", 0.1)))
    elif band == 0.0 and float(np.asarray(signals["x3"], dtype=float)[0]) == 0.0:
        raise ConfigError("class1 metrics: x3d = 0 and x3(0) = 0: nothing to regulate")
    else:
        out = _regulation_metrics(renamed, float(ctl.get("phi", 0.1)))
    if band > 0.0:  # the file's system.targets.settling_band (docs/design.md §9)
        t = np.asarray(renamed["t"], dtype=float)
        e3 = np.asarray(renamed["q_l"], dtype=float) - np.asarray(renamed["q_l_ref"], dtype=float)
        out["settling_time"] = settling_time(t, e3, band)
    return out


def _regulation_metrics(renamed: Mapping[str, Any], phi: float) -> dict[str, Any]:
    """The metrics of a regulation x3d ≡ 0 (docs/design.md §9): the FJM's, with the
    settling band 2 % of |x3(0)| and the overshoot past 0 relative to |x3(0)|
    (:func:`~ums_control.core.metrics.regulation_overshoot_pct`)."""
    with np.errstate(divide="ignore", invalid="ignore"):  # the band of max|x3d| = 0
        out = fjm_metrics(renamed, phi)
    t = np.asarray(renamed["t"], dtype=float)
    x3 = np.asarray(renamed["q_l"], dtype=float)
    e3 = x3 - np.asarray(renamed["q_l_ref"], dtype=float)
    out["settling_time"] = settling_time(t, e3, SETTLING_BAND * np.abs(x3[0]))
    out["overshoot_pct"] = regulation_overshoot_pct(x3.max(axis=0), x3.min(axis=0), x3[0])
    return out


def _tuning() -> TuningSpec:
    """The FJM's space; targets (``system.targets``, default the FJM's), conditions, band
    and checks from the file (:mod:`ums_control.core.class1_tuning`)."""
    from ..core import tuning_targets as tt

    def bind(scenario: Any) -> TuningSpec:
        from ..core import class1_tuning as c1

        targets = scenario.targets
        unit = scenario.model.effort_unit or "(effort unit)"

        def ratios(m: Mapping[str, Any], duration: float, dt: float) -> Mapping[str, Any]:
            band = c1.class1_band(scenario, float(duration))
            out = dict(tt.fjm_ratios(m, duration, dt, targets, band=band))
            if c1.impulse_regulation(scenario):  # overshoot undefined from x3(0) = 0
                out.pop("overshoot")
            return out

        return replace(
            spec,
            targets=lambda: targets,
            ratios=ratios,
            conditions=lambda seeds: c1.class1_conditions(scenario),
            constraints=lambda scn, ctl, obs, first: c1.class1_constraints(
                scn, ctl, obs, targets, first_command=first
            ),
            condition_runs=c1.class1_runs,
            objective_note=(
                f", plus 0.1 per {targets.effort_tv_rate:g} {unit}/s of effort TV above "
                f"{targets.effort_tv_rate:g} {unit}/s (a preference)."
            ),
            effort_unit=unit,
            effort_word="|u|",
            error_unit=scenario.model.state_units[2] or "(x3 unit)",
            bind=None,
        )

    def unbound(*_: Any) -> Any:
        raise ValueError("a class-(1) tuning needs its file: TuningSpec.bind(scenario)")

    spec = replace(
        fjm_tuning(),
        objective_note=", plus 0.1 per 40 (effort unit)/s of effort TV above 40 (a preference).",
        ratios=unbound,
        conditions=unbound,
        bind=bind,
    )
    return spec


def _robustness_conditions(scenario: Any) -> tuple[tuple[str, str, tuple[str, ...]], ...]:
    """The rows of ``ums-control robustness FILE``: the file's disturbance × U(0, 2), each
    constant of the true plant ±20 %, and all of them with the disturbance."""
    names = scenario.model.constants
    each = tuple((f"plant {n} ±20 %", "none", (f"plant.{n}=±20%",)) for n in names)
    every = tuple(f"plant.{n}=±20%" for n in names)
    return (
        ("nominal disturbance × U(0, 2)", "nominal", ("disturbance.scale=0:2",)),
        *each,
        (
            "every constant ±20 % and nominal disturbance × U(0, 2)",
            "nominal",
            (*every, "disturbance.scale=0:2"),
        ),
    )


def _perturbation_scales(scenario: Any) -> PerturbationScales:
    """A class-(1) file's perturbation set (docs/robustness.md), from its targets and its
    amplitude A = max|x3d| (|x3(0)| for a regulation): noise on x1 and x3 up to 0.2 of
    the 2 % band (in each output's unit), effort noise up to 10 % of the peak-effort
    target, a push on x4 up to A·(1/s) at the settling target; T = 2 t_s + 5 s."""
    from ..core.class1_tuning import class1_band

    ts = float(scenario.targets.settling)
    band = class1_band(scenario, 2.0 * ts + SETTLING_MARGIN)
    return PerturbationScales(
        constants=tuple(scenario.model.constants),
        measurement_noise=(0.2 * band, 0.2 * band),
        effort_noise=(0.1 * float(scenario.targets.peak_effort),),
        push=band / SETTLING_BAND,
        push_time=ts,
        duration=2.0 * ts + SETTLING_MARGIN,
        disturbance="nominal",
    )


def _plant_constants(scenario: Any) -> dict[str, float]:
    """The true plant's constants by name (``--vary plant.NAME``)."""
    return dict(zip(scenario.model.constants, scenario.true_values))


SHARED_WITH_FJM = (
    "effort_names", "node_roles", "disturbance_channels",
    "measurement_topic", "effort_topic", "lockstep_waits", "status_fields", "metric_keys",
    "stream_keys", "main_metric",
)  # fmt: skip
"""The fields of :data:`CLASS1` that are the FJM's: one effort on the joint-state nodes
and topics (docs/design.md §7), the FJM's flat controller gains and its metrics."""

CLASS1 = SystemDescription(
    **{k: getattr(FJM, k) for k in SHARED_WITH_FJM},
    name="class1",
    title="System of class (1)",
    state_names=("x1", "x2", "x3", "x4"),
    state_units=("", "", "", ""),
    measured=("x1", "x3"),
    effort_units=("",),
    param_tag="class1",
    runs_on_nodes=True,
    build_scenario=build_class1_scenario,  # type: ignore[arg-type]
    controller_gains=class1_controller_gains,
    nominal_disturbance=None,
    topics=TOPICS,
    node_topics=_node_topics(),
    metrics=_metrics,
    figure_metrics=(),
    required_signals=SIGNALS,
    figures="ums_control.analysis.class1_figures:class1_figures",
    joint_loop=_joint_loop,
    signal_names=_FROM_FJM,
    run_labels=_run_labels,
    report_rows=(
        ("e3_rms", "e3 = x3 − x3d, RMS over [5 s, T]", "{x3}", "num"),
        ("e3_max", "max \\|e3\\| over [5 s, T]", "{x3}", "num"),
        ("iae", "IAE = Σ\\|e3\\|·dt over [0, T]", "{x3}·s", "num"),
        (
            "settling_time",
            "settling time (band 2 % of max\\|x3d\\|, or of \\|x3(0)\\| for a regulation)",
            "s",
            "settle",
        ),
        ("overshoot_pct", "overshoot of x3", "%", "pct"),
        ("peak_effort", "peak \\|u\\|", "{u}", "num"),
        ("effort_tv", "TV(u) over [0, T] (chattering)", "{u}", "num"),
        ("effort_tv_ss", "TV(u) over [5 s, T]", "{u}", "num"),
        ("observer_rms.0", "observer RMS x̃1 over [5 s, T]", "{x1}", "num"),
        ("observer_rms.1", "observer RMS x̃2 over [5 s, T]", "{x2}", "num"),
        ("observer_rms.2", "observer RMS x̃3 over [5 s, T]", "{x3}", "num"),
        ("observer_rms.3", "observer RMS x̃4 over [5 s, T]", "{x4}", "num"),
        ("reaching_time", "reaching time (first \\|S\\| ≤ φ)", "s", "reach"),
    ),
    plant_constants=_plant_constants,
    tuning=_tuning,
    robustness_conditions_for=_robustness_conditions,
    leaderboard=(
        ("two-mass (ACC benchmark), PBSMO + PBHSMC", "twomass_pbsmo_pbhsmc"),
        (
            "two-mass (ACC benchmark), disturbance observer, extension (not in the paper)",
            "twomass_robust",
        ),
        ("ball and beam, PBSMO + PBHSMC", "ballbeam_pbsmo_pbhsmc"),
        ("TORA, PBSMO + PBHSMC", "tora_pbsmo_pbhsmc"),
    ),
    perturbation_scales=_perturbation_scales,
    robustness_rows=(
        ("e3_rms", "e3 RMS", "{:.3g}"),
        ("settling_time", "settling [s]", "{:.2f}"),
        ("peak_effort", "peak abs(u)", "{:.1f}"),
    ),
)
"""``model: class1``: offline, in batches and studies, and on the plant, observer and
controller nodes."""
