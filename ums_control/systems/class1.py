"""Any system of the paper's class (Eq. 1) from its parameter file: ``model: class1``.

The ``system.*`` block of the common section gives the constants, their nominal values
and the expressions f1, g, f2, x3d (optionally x1d) (:class:`~ums_control.core.class1.
Class1Model`); the plant's section its true values and disturbances d1, d2; the observer
and the controller take the FJM's flat keys, except that β may have either sign (the
sign of the coupling ∂f2/∂x1). It runs offline and on the plant, observer and
controller nodes (:class:`~ums_control.core.class1_sim.Class1Loop`, the FJM's topics
with the file's ``joint_names``); studies do not run it yet (``docs/systems.md``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import interface as itf
from ..core.metrics import FJM_METRIC_KEYS, fjm_metrics
from ..core.scenario import RunSettings
from ..core.streaming import FJM_STREAM_KEYS
from .base import ConfigError, SystemDescription
from .builders import fjm_controller_gains, observer_gains

if TYPE_CHECKING:
    from ..core.class1_sim import Class1Loop, Class1Scenario

__all__ = ["CLASS1", "build_class1_scenario"]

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
    from ..core.class1 import Class1Error, Class1Model
    from ..core.class1_sim import CLASS1_PAPER_ONLY, Class1Disturbance, Class1Scenario
    from ..core.expressions import ExpressionError

    plant, obs, ctl = sections["plant"], sections["observer"], sections["controller"]
    system = {k: plant[f"system.{k}"] for k in _KEYS}
    n = len(system["constants"])
    if len(system["values"]) != n:
        raise ConfigError(
            f"{source}: /**.system.values: {len(system['values'])} values for {n} constants"
        )
    true_values = tuple(float(v) for v in (plant["true_values"] or system["values"]))
    if len(true_values) != n:
        raise ConfigError(
            f"{source}: plant.true_values: {len(true_values)} values for {n} constants"
        )
    if run.disturbance == "replay":
        raise ConfigError(f"{source}: plant.disturbance: 'replay' needs a recorded sequence")
    if ctl["reference_source"] != "paper":
        raise ConfigError(
            f"{source}: controller.reference_source: {ctl['reference_source']!r}: "
            f"{CLASS1_PAPER_ONLY}"
        )
    try:
        model = Class1Model.build(**system)
        model.check_reference(run.duration, run.dt)
    except (Class1Error, ExpressionError) as exc:
        raise ConfigError(f"{source}: /**.system.{exc}") from None
    scn = Class1Scenario(
        name=name,
        model=model,
        true_values=true_values,
        d1=str(plant["d1"]),
        d2=str(plant["d2"]),
        observer=observer_gains(obs),
        controller=fjm_controller_gains(ctl, f"{source}: controller"),
        initial_state=tuple(float(x) for x in plant["initial_state"]),
        initial_estimate=tuple(float(x) for x in obs["initial_estimate"]),
        run=run,
        joint_names=tuple(plant["joint_names"]),
    )
    try:  # the disturbance expressions, parsed at load (whatever the run's disturbance)
        Class1Disturbance(scn.d1, scn.d2, scn.plant_model)
    except ExpressionError as exc:
        raise ConfigError(f"{source}: plant.{exc}") from None
    return scn, []


def _joint_loop(scenario: Class1Scenario) -> Class1Loop:
    """What the nodes run (imported here: ``core.class1_sim`` loads SymPy)."""
    from ..core.class1_sim import Class1Loop

    return Class1Loop(scenario)


TOPICS = {k: v for k, v in itf.FJM_TOPICS.items() if k != itf.TOPIC_MARKERS}
"""The FJM's recorded topics but the markers (a file-defined system has no geometry)."""


def _node_topics() -> tuple[tuple[str, tuple[str, ...], tuple[str, ...]], ...]:
    """The FJM's node table without ``visualization/markers``."""
    from .fjm import FJM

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


def _metrics(signals: Mapping[str, Any], meta: Mapping[str, Any]) -> dict[str, Any]:
    """docs/design.md §4's FJM metrics with e3 = x3 − x3d (the same definitions, other names)."""
    renamed = {_AS_FJM.get(k, k): v for k, v in signals.items()}
    ctl = meta.get("controller", {})
    if not np.any(np.asarray(signals["x3d"])):
        raise ConfigError("class1 metrics: x3d = 0 (regulation) is not supported yet")
    return fjm_metrics(renamed, float(ctl.get("phi", 0.1)))


CLASS1 = SystemDescription(
    name="class1",
    title="System of class (1)",
    state_names=("x1", "x2", "x3", "x4"),
    state_units=("", "", "", ""),
    measured=("x1", "x3"),
    effort_names=("u",),
    effort_units=("",),
    node_roles=("plant", "observer", "controller"),
    param_tag="class1",
    runs_on_nodes=True,
    runs_in_studies=False,
    build_scenario=build_class1_scenario,  # type: ignore[arg-type]
    controller_gains=fjm_controller_gains,
    disturbance_channels=2,
    nominal_disturbance=None,
    topics=TOPICS,
    measurement_topic=itf.TOPIC_JOINT_STATES,
    effort_topic=itf.TOPIC_EFFORT_COMMANDS,
    node_topics=_node_topics(),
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
    figure_metrics=(),
    required_signals=SIGNALS,
    figures="ums_control.analysis.class1_figures:class1_figures",
    joint_loop=_joint_loop,
    signal_names=_FROM_FJM,
    run_labels=_run_labels,
)
"""``model: class1``: offline simulation and the plant, observer and controller nodes."""
