"""What a system is: :class:`SystemDescription`, the contract every layer asks.

A description is plain data and functions (no rclpy, no YAML): the layers above
(config, bags, analysis, studies, nodes, CLI) read the answers they need from it
instead of comparing the model's name. Adding a system is writing one description
and registering it (:mod:`ums_control.systems.registry`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..core.disturbances import Disturbance
from ..core.joint_loop import JointLoop
from ..core.perturbation import PerturbationScales
from ..core.scenario import RunSettings, Scenario

__all__ = ["ConfigError", "SystemDescription", "TuningSpec"]


class ConfigError(ValueError):
    """A scenario file or parameter value is invalid (message names file and key)."""


ScenarioBuilder = Callable[
    [Mapping[str, Mapping[str, Any]], RunSettings, str, str], tuple[Scenario, list[str]]
]
"""``(sections, run, name, source) -> (scenario, warnings)``: the validated node sections
(one dict per node role), the run settings, the scenario's name and the file named in
errors; raises :class:`ConfigError`."""


@dataclass(frozen=True)
class TuningSpec:
    """How ``ums-control tune`` searches a system's gains (:mod:`ums_control.core.tuning`).

    Attributes
    ----------
    target_names : tuple of str
        The target ratios (``--hard`` accepts these).
    screen_duration, duration : float
        Default screening and confirmation durations [s].
    named_conditions : bool
        The conditions have names a user may pick (``--condition``).
    summary_keys : tuple of str
        Metrics shown per condition (their worst over the runs).
    chatter : bool
        The objective adds the torque-TV preference
        (:func:`~ums_control.core.tuning_targets.chatter_penalty`).
    objective_note : str
        The sentence ending "Objective: ..." in the written summary.
    """

    target_names: tuple[str, ...]
    screen_duration: float
    duration: float
    named_conditions: bool
    summary_keys: tuple[str, ...]
    chatter: bool
    objective_note: str
    targets: Callable[[], Any]
    ratios: Callable[[Mapping[str, Any], float, float], Mapping[str, Any]]
    space: Callable[[], Any]
    conditions: Callable[[range], tuple[Any, ...]]
    bind: Callable[[Any], TuningSpec] | None = None
    """``scenario -> TuningSpec``: the spec of one file, for a system whose conditions,
    band or constraints depend on it (a class-(1) file's constants); None: this one."""
    constraints: Callable[..., dict[str, Any]] | None = None
    """``(scenario, ctl, obs, first_command) -> dict`` of the pre-simulation checks;
    None: ``core.tuning``'s FJM or USV ones."""
    condition_runs: Callable[..., list[Any]] | None = None
    """``(scenario, condition, **gains) -> [RunSpec]``; None: ``core.tuning.condition_runs``."""
    effort_unit: str = "N m"
    """Unit of the peak-effort target in a written file's header."""
    effort_word: str = "torque"
    """What the header calls the effort ("worst peak torque"; a class-(1) file: "|u|")."""
    error_unit: str = "rad"
    """Unit of e3 in a written file's header (a class-(1) file: its x3's)."""


@dataclass(frozen=True, kw_only=True)
class SystemDescription:
    """One system of the package: everything a layer needs to know about it.

    Attributes
    ----------
    name : str
        The ``model`` parameter's value (``fjm``, ``usv``, a plug-in's name).
    title : str
        Human name, for reports ("Flexible-joint manipulator").
    state_names, state_units : tuple of str
        The plant's state coordinates and their units (figures, ``--out``).
    measured : tuple of str
        The measured coordinates (of :attr:`state_names`).
    effort_names, effort_units : tuple of str
        The input channels and their units.
    node_roles : tuple of str
        Node sections the system has, in start order (the USV has no observer).
    runs_on_nodes : bool
        The ROS nodes run it (otherwise the nodes refuse it with one line).
    runs_in_studies : bool
        Monte Carlo, sweeps, tuning and robustness run it (all three systems do now).
    param_tag : str
        Which rows of ``params.SCHEMA`` apply: a row applies when this tag is in its
        ``models``.
    param_omit : tuple of str
        Rows of :attr:`param_tag` that do not apply all the same (a class-(1) plug-in's
        ``system.*``: its code gives them).
    build_scenario : ScenarioBuilder
        Validated sections → the core scenario dataclass and its warnings.
    controller_gains : callable
        ``(controller_section, where) -> gains`` (the core gains dataclass).
    disturbance_channels : int
        Channels of its disturbance vector (d1, d2 for the FJM; surge, sway, yaw).
    nominal_disturbance : callable or None
        ``scale -> Disturbance``: the ``nominal`` disturbance, or None when it has none.
    topics : mapping of str to str
        Every recorded topic and its message type (not the run-done latch).
    measurement_topic, effort_topic : str
        The plant's measurement and the effort it takes.
    node_topics : tuple of (role, publishes, subscribes)
        The topics each node role publishes and subscribes (relative, or absolute
        ``/clock`` / ``/diagnostics``), one entry per :attr:`node_roles`.
    lockstep_waits : tuple of (topic, subscribers, publishers)
        What the plant waits for before a lock-step run (``wait_for: [auto]``).
    status_fields : tuple of str
        Fields of the ``controller/status`` row.
    metrics : callable
        ``(signals, meta) -> dict``: :mod:`ums_control.core.metrics` of one run.
    metric_keys : tuple of str
        Keys :attr:`metrics` returns, in report order.
    stream_keys : tuple of str
        Scalar metrics a batch study reports (:mod:`ums_control.core.streaming`).
    main_metric : str
        The metric that ranks runs of a study (worst first).
    figure_metrics : tuple of str
        Metrics a study's figures show.
    required_signals : tuple of str
        Signals a run needs for its metrics and figures.
    report_rows : tuple of (key, label, unit, kind)
        Rows of the report's table.
    report_notes : tuple of str
        Notes under the report's table.
    paper_table2 : bool
        Its runs are judged against the paper's Table 2 claims (the FJM).
    paper_figures : bool
        The paper's FJM figures (Figs. 3–8) apply to its runs.
    figures : str
        ``module:function`` drawing its figures for a report (``(runs, out_dir) ->
        paths``); "" when it has none.
    demo : (tuple of str, float)
        ``ums-control demo NAME``: the scenarios and their duration [s].
    robustness : tuple of (label, scenario)
        The scenarios ``ums-control robustness`` compares.
    robustness_conditions : tuple of (label, disturbance, vary keys)
        The rows of ``ums-control robustness``: a Monte Carlo each.
    robustness_conditions_for : callable or None
        ``scenario -> robustness_conditions`` for a system whose rows depend on the file
        (a class-(1) file's constants); ``ums-control robustness FILE ...`` uses it.
    robustness_rows : tuple of (metric, label, format)
    robustness_seeded : bool
        Its robustness runs differ by disturbance seed.
    leaderboard : tuple of (label, scenario)
        The rows of ``ums-control leaderboard`` (docs/robustness.md): each scheme scored
        under the perturbation set; adding a file to the table is adding a pair here.
    perturbation_scales : callable or None
        ``scenario -> PerturbationScales`` (:mod:`ums_control.core.perturbation`): the
        largest perturbation of each kind, the run length and the push time.
    tuning : callable or None
        ``() -> TuningSpec`` (lazy: the tuner imports CMA-ES), None when it cannot be tuned.
    plant_constants : callable or None
        ``scenario -> {name: value}``: the true plant's model constants that are not
        parameters of the schema (a class-(1) file's ``system.constants`` at
        ``plant.true_values``, in that order). ``--vary plant.NAME`` draws them per run,
        and a run's ``RunSpec.plant`` is then the tuple of their values. None when the
        schema names every model parameter (the FJM's K, the USV's m11 …).
    marker_frame : str
        Frame of its marker geometry (``visualization/markers``); "" when it has none
        (its plant publishes no markers).
    joint_loop : callable or None
        ``scenario -> JointLoop`` (:mod:`ums_control.core.joint_loop`): the plant,
        observer and control law the ``joint_states`` nodes run for a scenario of this
        system; None for a system of another topology (the USV).
    """

    name: str
    title: str
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    measured: tuple[str, ...]
    effort_names: tuple[str, ...]
    effort_units: tuple[str, ...]
    node_roles: tuple[str, ...]
    param_tag: str
    param_omit: tuple[str, ...] = ()
    runs_on_nodes: bool = True
    runs_in_studies: bool = True
    build_scenario: ScenarioBuilder
    controller_gains: Callable[[Mapping[str, Any], str], Any]
    disturbance_channels: int
    nominal_disturbance: Callable[[float], Disturbance] | None
    topics: Mapping[str, str]
    measurement_topic: str
    effort_topic: str
    node_topics: tuple[tuple[str, tuple[str, ...], tuple[str, ...]], ...]
    lockstep_waits: tuple[tuple[str, int, int], ...]
    status_fields: tuple[str, ...]
    metrics: Callable[[Mapping[str, Any], Mapping[str, Any]], dict[str, Any]]
    metric_keys: tuple[str, ...]
    stream_keys: tuple[str, ...]
    main_metric: str
    figure_metrics: tuple[str, ...]
    required_signals: tuple[str, ...]
    report_rows: tuple[tuple[str, str, str, str], ...] = ()
    report_notes: tuple[str, ...] = ()
    paper_table2: bool = False
    paper_figures: bool = False
    figures: str = ""
    demo: tuple[tuple[str, ...], float] | None = None
    robustness: tuple[tuple[str, str], ...] = ()
    robustness_conditions: tuple[tuple[str, str, tuple[str, ...]], ...] = ()
    robustness_conditions_for: (
        Callable[[Any], tuple[tuple[str, str, tuple[str, ...]], ...]] | None
    ) = None
    robustness_rows: tuple[tuple[str, str, str], ...] = ()
    robustness_seeded: bool = False
    leaderboard: tuple[tuple[str, str], ...] = ()
    perturbation_scales: Callable[[Any], PerturbationScales] | None = None
    tuning: Callable[[], TuningSpec] | None = None
    plant_constants: Callable[[Any], Mapping[str, float]] | None = None
    marker_frame: str = ""
    joint_loop: Callable[[Any], JointLoop] | None = None
    signal_names: Mapping[str, str] = field(default_factory=dict)
    run_labels: Callable[[Any], Mapping[str, Any]] | None = None

    @property
    def has_observer(self) -> bool:
        """The system has an observer node (the USV's controller uses the measured state)."""
        return "observer" in self.node_roles

    def make_disturbance(
        self,
        kind: str,
        *,
        scale: float = 1.0,
        seed: int | Any = 0,
        sequence: Any = None,
    ) -> Disturbance:
        """A disturbance of this system by name (``none``, ``nominal``, ``uniform``, ``replay``).

        Raises
        ------
        ValueError
            Unknown kind, ``nominal`` for a system without one, ``replay`` without a
            sequence.
        """
        from ..core.disturbances import make_disturbance

        return make_disturbance(
            kind,
            self.disturbance_channels,
            nominal=self.nominal_disturbance,
            scale=scale,
            seed=seed,
            sequence=sequence,
            system=self.title,
        )


def scenario_name(path: Path | None, model: str) -> str:
    """A scenario's name: its file's stem, else the model's name."""
    return path.stem if path is not None else model
