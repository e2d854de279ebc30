"""``ums-control torque-bound``: the least peak torque that meets the FJM targets, per condition.

For each of the tuner's conditions (:func:`ums_control.core.tuning.fjm_conditions`: no
disturbance, the nominal disturbance, the plant's K, m, J at ×0.8 and ×1.2) one task
runs :func:`ums_control.core.open_loop.least_peak_input` on that condition's *true*
plant. The table says, per condition, the least peak found, whether the input meets the
settling and overshoot targets on the horizon, and how it compares with the 25 N·m
target: below it, physics does not forbid the targets on that plant (see
``docs/studies.md``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from ..config import ConfigError
from ..core.disturbances import make_disturbance
from ..core.open_loop import LeastPeakInput, least_peak_input
from ..core.scenario import FJMScenario
from ..core.tuning import Condition, FJMTargets, condition_params, fjm_conditions
from .engine import Backend, MapResult


@dataclass(frozen=True)
class BoundTask:
    """One condition's search (picklable for a Dask worker)."""

    condition: Condition
    scenario: FJMScenario
    horizon: float
    hold: float


def run_bound(task: BoundTask) -> LeastPeakInput:
    """:func:`least_peak_input` on the condition's true plant and disturbance."""
    params = condition_params(task.scenario.params, task.condition)
    disturbance = make_disturbance(task.condition.disturbance, "fjm")
    return least_peak_input(
        params, disturbance, dt=task.scenario.run.dt, horizon=task.horizon, hold=task.hold
    )


def render(
    names: list[str],
    results: list[LeastPeakInput | None],
    target: float = FJMTargets().peak_effort,
) -> str:
    """The markdown table of the bounds."""
    lines = [
        "| condition | least peak [N·m] | settling [s] | overshoot [%] | band excess [rad] "
        f"| against {target:g} N·m |",
        "|---|---:|---:|---:|---:|---|",
    ]
    for name, r in zip(names, results):
        if r is None:
            lines.append(f"| {name} | (not finished) | | | | |")
            continue
        verdict = (
            ("under" if r.peak <= target else "over") if r.meets_targets else "targets missed"
        )
        lines.append(
            f"| {name} | {r.peak:.2f} | {r.settling_time:.3f} | {r.overshoot_pct:.2f} "
            f"| {r.excess:+.1e} | {verdict} |"
        )
    return "\n".join(lines)


def jsonable(names: list[str], results: list[LeastPeakInput | None]) -> dict[str, Any]:
    """``{condition: the result's fields, inputs as a list}`` (``None``: not finished)."""
    return {
        n: None if r is None else {**dataclasses.asdict(r), "inputs": r.inputs.tolist()}
        for n, r in zip(names, results)
    }


def torque_bounds(
    scenario: FJMScenario, horizon: float, hold: float, backend: Backend, progress: bool = False
) -> tuple[list[str], MapResult[LeastPeakInput]]:
    """Names of the conditions and their bounds, one task each, on ``backend``.

    Raises
    ------
    ConfigError
        ``hold`` not positive or ``horizon`` not after the 1.5 s settling target.
    """
    settle = FJMTargets().settling
    if not hold > 0 or not horizon > settle:
        raise ConfigError(f"torque-bound: --hold must be > 0 and --horizon > {settle:g} s")
    conditions = fjm_conditions()
    tasks = [BoundTask(c, scenario, horizon, hold) for c in conditions]
    res = backend.map(run_bound, tasks, progress=progress, desc="conditions")
    return [c.name for c in conditions], res


def heading(scenario_name: str, horizon: float, hold: float) -> str:
    """The line above the table: what was searched, and the command."""
    tg = FJMTargets()
    return (
        f"Least peak |u| of an input that meets settling <= {tg.settling:g} s and overshoot "
        f"<= {tg.overshoot:g} % on "
        f"[0, {horizon:g} s], held {hold * 1000:g} ms (`ums-control torque-bound "
        f"{scenario_name} --horizon {horizon:g} --hold {hold:g}`):"
    )
