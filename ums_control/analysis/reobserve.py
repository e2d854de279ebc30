"""``ums-control reobserve``: another scenario's observer re-run on a recorded run.

:func:`reobserve` re-runs an observer offline (the one the scenario's
:class:`~ums_control.core.joint_loop.JointLoop` builds, stepped by
:func:`~ums_control.core.observer_replay.step_observer`: the discrete scheme of docs/design.md §3;
the FJM's or a class-(1) file's) on
a bag's recorded measurements (``joint_states`` position) and efforts (the effort
field of sample k+1 is u_k), with the observer of another scenario, and compares
the new estimates with the bag's estimates and, when recorded, with the ground
truth (RMS per state). With the bag's own scenario the new estimates equal the
recorded ones exactly.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..bag.errors import BagSignalsError
from ..bag.measurements import measurements_from_bag
from ..config import load_scenario
from ..core.observer_replay import step_observer
from ..systems import system_for
from .run_json import jsonable

__all__ = ["STATE_LABELS", "ReobserveResult", "reobserve"]


STATE_LABELS = ("q_m", "dq_m", "q_l", "dq_l")


@dataclass
class ReobserveResult:
    """Estimates of a re-run observer and their comparisons (RMS per state)."""

    t: np.ndarray[Any, Any]
    estimate: np.ndarray[Any, Any]
    recorded: np.ndarray[Any, Any] | None
    truth: np.ndarray[Any, Any] | None
    rms_vs_recorded: list[float] | None
    rms_new_error: list[float] | None
    rms_recorded_error: list[float] | None
    bag_scenario: str
    observer_scenario: str
    observer: dict[str, Any]
    samples: int
    incomplete: list[str] = field(default_factory=list)
    """Why the bag's run, or the part of it the observer ran on, is incomplete."""
    states: tuple[str, ...] = STATE_LABELS
    """Names of x1..x4 (the bag's system's ``state_names``)."""

    def table(self) -> str:
        """A small text table of the RMS values."""
        head = f"{'state':<7} {'new - recorded':>15} {'truth - new':>13} {'truth - recorded':>17}"
        lines = [head, "-" * len(head)]

        def cell(v: list[float] | None, i: int, w: int) -> str:
            return f"{v[i]:>{w}.4g}" if v is not None else f"{'—':>{w}}"

        for i, name in enumerate(self.states):
            lines.append(
                f"{name:<7} {cell(self.rms_vs_recorded, i, 15)} {cell(self.rms_new_error, i, 13)}"
                f" {cell(self.rms_recorded_error, i, 17)}"
            )
        return "\n".join(lines)

    def as_json(self) -> dict[str, Any]:
        """JSON-ready summary."""
        out: dict[str, Any] = jsonable(
            {
                "bag_scenario": self.bag_scenario,
                "observer_scenario": self.observer_scenario,
                "observer": self.observer,
                "samples": self.samples,
                "incomplete": self.incomplete,
                "states": list(self.states),
                "rms_new_minus_recorded": self.rms_vs_recorded,
                "rms_truth_minus_new": self.rms_new_error,
                "rms_truth_minus_recorded": self.rms_recorded_error,
            }
        )
        return out


def _rms(a: np.ndarray[Any, Any]) -> list[float]:
    return [float(x) for x in np.sqrt(np.nanmean(a * a, axis=0))]


def reobserve(bag: str | Path, scenario: str | Path) -> ReobserveResult:
    """Re-run ``scenario``'s observer on a bag's measurements (module docstring).

    Raises
    ------
    BagSignalsError, ConfigError
        Not an FJM bag / scenario, or nothing usable recorded.
    """
    meas = measurements_from_bag(bag)
    sf = load_scenario(scenario)
    scn = sf.scenario
    make_loop = system_for(sf.model).joint_loop
    if make_loop is None:
        raise BagSignalsError(
            f"{sf.path}: reobserve needs a scenario with an observer "
            f"(this one is {sf.model.upper()})"
        )
    n = len(meas.t)
    incomplete = list(meas.incomplete)
    # usable prefix: y finite for k < n and u finite for k < n - 1
    bad = ~(np.isfinite(meas.y1) & np.isfinite(meas.y3))
    bad[:-1] |= ~np.isfinite(meas.u[:-1])
    if bad.any():
        n = int(np.argmax(bad))
        incomplete.append(
            f"observer run on the first {n} of {len(meas.t)} samples (sample {n} lacks "
            "a measurement or an effort)"
        )
    if n < 2:
        raise BagSignalsError(f"{bag}: fewer than two usable samples")
    u = np.nan_to_num(meas.u[:n]).tolist()
    y1, y3 = meas.y1[:n].tolist(), meas.y3[:n].tolist()
    dt = float(meas.scenario.scenario.run.dt)  # the bag's sampling
    est = step_observer(make_loop(scn).observer(dt), y1, y3, u, dt)
    rec = meas.estimate[:n] if meas.estimate is not None else None
    truth = meas.truth[:n] if meas.truth is not None else None
    return ReobserveResult(
        t=meas.t[:n],
        estimate=est,
        recorded=rec,
        truth=truth,
        rms_vs_recorded=_rms(est - rec) if rec is not None else None,
        rms_new_error=_rms(truth - est) if truth is not None else None,
        rms_recorded_error=_rms(truth - rec) if truth is not None and rec is not None else None,
        bag_scenario=meas.scenario.name,
        observer_scenario=sf.name,
        observer=dataclasses.asdict(scn.observer),  # type: ignore[union-attr]
        samples=n,
        incomplete=incomplete,
        states=system_for(meas.scenario.model).state_names,
    )
