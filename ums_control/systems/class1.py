"""Any system of the paper's class (Eq. 1) from its parameter file: ``model: class1``.

The ``system.*`` block of the common section gives the constants, their nominal values
and the expressions f1, g, f2, x3d (optionally x1d) (:class:`~ums_control.core.class1.
Class1Model`); the plant's section its true values and disturbances d1, d2; the observer
and the controller take the FJM's flat keys, except that β may have either sign (the
sign of the coupling ∂f2/∂x1). Offline only so far: ``simulate`` and the studies
(``core/class1_batch.py``); the nodes and bags do not run it yet (``docs/systems.md``).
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
    from ..core.class1_sim import Class1Scenario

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
    from ..core.class1_sim import Class1Disturbance, Class1Scenario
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


def _metrics(signals: Mapping[str, Any], meta: Mapping[str, Any]) -> dict[str, Any]:
    """docs/design.md §4's FJM metrics with e3 = x3 − x3d (the same definitions, other names)."""
    renamed = {_AS_FJM.get(k, k): v for k, v in signals.items()}
    ctl = meta.get("controller", {})
    if not np.any(np.asarray(signals["x3d"])):
        raise ConfigError("class1 metrics: x3d = 0 (regulation) is not supported yet")
    return fjm_metrics(renamed, float(ctl.get("phi", 0.1)))


def _plant_constants(scenario: Any) -> dict[str, float]:
    """The true plant's constants by name (``--vary plant.NAME``)."""
    return dict(zip(scenario.model.constants, scenario.true_values))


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
    runs_on_nodes=False,
    build_scenario=build_class1_scenario,  # type: ignore[arg-type]
    controller_gains=fjm_controller_gains,
    disturbance_channels=2,
    nominal_disturbance=None,
    topics=itf.FJM_TOPICS,
    measurement_topic=itf.TOPIC_JOINT_STATES,
    effort_topic=itf.TOPIC_EFFORT_COMMANDS,
    node_topics=(),
    lockstep_waits=(),
    status_fields=itf.FJM_STATUS_FIELDS,
    metrics=_metrics,
    metric_keys=FJM_METRIC_KEYS,
    stream_keys=FJM_STREAM_KEYS,
    main_metric="e3_rms",
    figure_metrics=(),
    required_signals=SIGNALS,
    plant_constants=_plant_constants,
)
"""``model: class1``: offline simulation (``ums-control simulate``) and the studies
(batches, Monte Carlo, sweeps) so far."""
