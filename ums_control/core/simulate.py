"""Offline closed-loop simulation, exactly the discrete-time scheme of docs/design.md §3.

At sample k (t_k = k·dt):

1. the plant's measurement y_k of x_k is taken;
2. the controller computes u_k from the estimate x̂_k and the reference at t_k;
3. the observer advances by explicit Euler, x̂_{k+1} = x̂_k + dt·F(x̂_k, y_k, u_k, t_k);
4. the plant advances by classical RK4 over [t_k, t_{k+1}] with u_k held.

Samples k = 0..N are recorded (N = T/dt), so every signal has N + 1 rows. The same
plant and observer classes run inside the ROS nodes, which is why a lock-step ROS
run equals the offline run.

A *batch* runs B closed loops at once: every component is an array of shape (B,)
and every recorded signal has shape (N + 1, B). Batch over seeds (disturbance) or
over gain sets (stacked dataclasses).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy.typing as npt

from .commanded import Command
from .controllers import FJMControllerGains
from .disturbance_observer import DISTURBANCE_LABEL
from .fjm_run import run_fjm
from .observers import ObserverGains
from .plants import FJMPlant as FJMPlant  # re-exported: core.simulate.FJMPlant
from .run_helpers import _meta
from .scenario import FJMScenario, RunSettings, Scenario, USVScenario
from .sim_result import Signal, _json_default, stack_dataclasses
from .sim_result import SimResult as SimResult  # re-exported: what simulate returns
from .steppers import make_fjm_plant as make_fjm_plant  # re-exported: core.simulate.make_fjm_plant
from .usv import USVControllerGains
from .usv_path import PathCommand
from .usv_run import run_usv

if TYPE_CHECKING:
    from .class1_sim import Class1Scenario


def _run_settings(
    base: RunSettings,
    duration: float | None,
    dt: float | None,
    disturbance: str | None,
    disturbance_scale: float | None,
    seed: int | None,
) -> RunSettings:
    return dataclasses.replace(
        base,
        duration=base.duration if duration is None else float(duration),
        dt=base.dt if dt is None else float(dt),
        disturbance=base.disturbance if disturbance is None else disturbance,
        disturbance_scale=(
            base.disturbance_scale if disturbance_scale is None else float(disturbance_scale)
        ),
        seed=base.seed if seed is None else int(seed),
    )


CLASS1_OFFLINE_ONLY = (
    "this system runs in `ums-control simulate` only: its description does not run in "
    "batches and studies (runs_in_studies; docs/systems.md)"
)
"""The one line every part that does not run a class-(1) system yet answers."""

NOT_ON_NODES = "does not run on the ROS nodes (docs/systems.md)"
"""What the nodes and ``ums-control run`` answer a system whose description has
``runs_on_nodes`` False (a plug-in's, say)."""


def _simulate_class1(
    scenario: Class1Scenario, run: RunSettings, commands: Sequence[Command] = ()
) -> SimResult:
    """A class-(1) run as a :class:`SimResult` (signals: ``CLASS1_SIGNALS``)."""
    from .class1_sim import class1_labels, run_class1

    sig: dict[str, Signal] = dict(run_class1(scenario, run, commands))
    meta = _meta(scenario, run, None)
    meta.update(class1_labels(scenario))
    if scenario.reference.commanded:  # the paper's runs keep their meta as before
        meta["reference_source"] = scenario.reference.source
    meta["observer"] = dataclasses.asdict(scenario.observer)
    meta["controller"] = dataclasses.asdict(scenario.controller)
    if scenario.targets.band > 0.0:  # system.targets.settling_band, for the metrics
        meta["settling_band"] = scenario.targets.band
    if scenario.observer.disturbance or scenario.controller.disturbance_compensation:
        meta["extension"] = DISTURBANCE_LABEL  # docs/design.md §9.2
    return SimResult(scenario.system, sig, json.loads(json.dumps(meta, default=_json_default)))


def simulate(
    scenario: Scenario | Class1Scenario,
    *,
    duration: float | None = None,
    dt: float | None = None,
    disturbance: str | None = None,
    disturbance_scale: float | None = None,
    seed: int | None = None,
    disturbance_sequence: npt.ArrayLike | None = None,
    commands: Sequence[Command | PathCommand] = (),
    progress: bool = False,
) -> SimResult:
    """One closed-loop run of ``scenario`` (docs/design.md §3).

    Keyword arguments override the scenario's run settings; ``commands`` are the
    trajectories or setpoints a commanded reference receives (FJM), or the paths the
    vessel's controller receives (USV; docs/design.md §1.4). Returns signals of shape (N+1,).
    """
    run = _run_settings(scenario.run, duration, dt, disturbance, disturbance_scale, seed)
    if not isinstance(scenario, (FJMScenario, USVScenario)):  # class (1): SymPy, loaded lazily
        return _simulate_class1(scenario, run, commands)  # type: ignore[arg-type]
    if isinstance(scenario, FJMScenario):
        return run_fjm(
            scenario,
            run,
            disturbance_sequence=disturbance_sequence,
            commands=commands,  # type: ignore[arg-type]
            progress=progress,
        )
    return run_usv(
        scenario,
        run,
        disturbance_sequence=disturbance_sequence,
        progress=progress,
        commands=commands,  # type: ignore[arg-type]
    )


def _class1_batch(
    scenario: Class1Scenario,
    run: RunSettings,
    seeds: list[int],
    controllers: Sequence[Any] | None,
    observers: Sequence[ObserverGains] | None,
) -> SimResult:
    """:func:`simulate_batch` of a class-(1) scenario (:mod:`.class1_batch`)."""
    from .class1_batch import class1_batch

    _, sig = class1_batch(
        scenario,
        run,
        scenario.true_values,
        stack_dataclasses(list(observers)) if observers else scenario.observer,
        stack_dataclasses(list(controllers)) if controllers else scenario.controller,
        seeds=seeds,
        scale=run.disturbance_scale,
        record=True,
    )
    meta = _meta(scenario, run, seeds)
    meta["system"] = scenario.model.name
    return SimResult(
        scenario.system, dict(sig), json.loads(json.dumps(meta, default=_json_default))
    )


def simulate_batch(
    scenario: Scenario | Class1Scenario,
    *,
    seeds: Sequence[int] | None = None,
    controllers: Sequence[FJMControllerGains] | Sequence[USVControllerGains] | None = None,
    observers: Sequence[ObserverGains] | None = None,
    duration: float | None = None,
    dt: float | None = None,
    disturbance: str | None = None,
    disturbance_scale: float | None = None,
    record: Sequence[str] | None = None,
    progress: bool = False,
) -> SimResult:
    """B closed loops at once, vectorised over the batch (docs/design.md §3).

    Give ``seeds`` (one run per seed of the ``uniform`` disturbance), and/or
    ``controllers`` / ``observers`` (one gain set per run); all given sequences must
    have the same length B. Signals have shape (N+1, B); run i equals
    ``simulate`` of the same settings (tested).
    """
    sizes = {len(s) for s in (seeds, controllers, observers) if s is not None}
    if len(sizes) != 1:
        raise ValueError("give seeds, controllers or observers, all of one length B >= 1")
    b = sizes.pop()
    if b < 1:
        raise ValueError("a batch needs at least one run")
    run = _run_settings(scenario.run, duration, dt, disturbance, disturbance_scale, None)
    seed_list = list(seeds) if seeds is not None else [run.seed] * b
    if not isinstance(scenario, (FJMScenario, USVScenario)):  # class (1): SymPy, lazily
        return _class1_batch(scenario, run, seed_list, controllers, observers)
    if isinstance(scenario, FJMScenario):
        ctl = stack_dataclasses(list(controllers)) if controllers else None
        obs = stack_dataclasses(list(observers)) if observers else None
        return run_fjm(
            scenario,
            run,
            observer=obs,
            controller=ctl,  # type: ignore[arg-type]
            seeds=seed_list,
            batch=b,
            progress=progress,
        )
    uctl = stack_dataclasses(list(controllers)) if controllers else None
    return run_usv(
        scenario,
        run,
        controller=uctl,  # type: ignore[arg-type]
        seeds=seed_list,
        batch=b,
        record=record,
        progress=progress,
    )
