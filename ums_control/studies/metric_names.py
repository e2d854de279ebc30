"""What a study calls its metrics: name and unit per metric key, from the system description.

:data:`METRIC_AXES` are the FJM's and the vessel's names and units. A system whose units
come with its file (a class-(1) file's ``system.state_units`` and ``system.effort_unit``,
its description's ``run_labels``) gets its own from :func:`metric_axes`: e3 in the unit
of x3, the effort in the unit of u, "overshoot of x3" — never the FJM's rad and N·m.
A study's ``summary.json`` holds them (``metric_axes``); its figures and the printed
summary use them.
"""

from __future__ import annotations

from typing import Any

from ..systems import system_for

__all__ = ["METRIC_AXES", "metric_axes", "metric_label"]

METRIC_AXES: dict[str, tuple[str, str]] = {
    "e3_rms": ("e3 RMS", "rad"), "e3_max": ("max |e3|", "rad"), "iae": ("IAE of e3", "rad·s"),
    "settling_time": ("settling time", "s"), "overshoot_pct": ("overshoot of q_l", "%"),
    "peak_effort": ("peak |u|", "N·m"), "effort_tv": ("TV(u)", "N·m"),
    "effort_tv_ss": ("TV(u), t ≥ 5 s", "N·m"), "reaching_time": ("reaching time", "s"),
    "observer_rms_q_m": ("x̃1 RMS (q_m)", "rad"), "observer_rms_dq_m": ("x̃2 RMS (dq_m)", "rad/s"),
    "observer_rms_q_l": ("x̃3 RMS (q_l)", "rad"), "observer_rms_dq_l": ("x̃4 RMS (dq_l)", "rad/s"),
    "position_error_final": ("final |p − p_d|", "m"), "z1e_rms": ("z1e RMS", "m"),
    "z2e_rms": ("z2e RMS", "m"), "z3e_rms": ("z3e RMS", "rad"),
    "heading_settling_time": ("heading settling time", "s"),
    "along_track_settling_time": ("along-track settling time", "s"),
    "tau_u_initial": ("τu(0)", "N"), "tau_r_initial": ("τr(0)", "N·m"),
    "peak_tau_u": ("peak |τu|", "N"), "peak_tau_r": ("peak |τr|", "N·m"),
    "tau_u_tv": ("TV(τu)", "N"), "tau_r_tv": ("TV(τr)", "N·m"),
}  # fmt: skip
"""Metric key → (name, unit) on the figures' axes (runs.csv keeps the keys)."""

_STATE_METRICS = {"e3_rms": 2, "e3_max": 2, "observer_rms_q_m": 0, "observer_rms_dq_m": 1,
                  "observer_rms_q_l": 2, "observer_rms_dq_l": 3}  # fmt: skip
"""Metric key → the state coordinate whose unit it has (x1..x4 by index)."""
_EFFORT_METRICS = ("peak_effort", "effort_tv", "effort_tv_ss")


def metric_axes(model: str, scenario: Any) -> dict[str, tuple[str, str]]:
    """Metric key → (name, unit) for a study of ``scenario`` (a ``model`` system).

    :data:`METRIC_AXES`, except for a system with ``run_labels`` (a class-(1) file): its
    state and effort units and state names (``""``: dimensionless, no unit shown).
    """
    system = system_for(model)
    axes = dict(METRIC_AXES)
    if system.run_labels is None:
        return axes
    labels = system.run_labels(scenario)
    units = [str(u) for u in labels.get("state_units") or ("", "", "", "")]
    effort = str(labels.get("effort_unit") or "")
    names = system.state_names
    for key, i in _STATE_METRICS.items():
        name = axes[key][0]
        if key.startswith("observer_rms_"):
            name = f"x̃{i + 1} RMS"
        axes[key] = (name, units[i])
    axes["iae"] = (axes["iae"][0], f"{units[2]}·s" if units[2] else "s")
    axes["overshoot_pct"] = (f"overshoot of {names[2]}", "%")
    for key in _EFFORT_METRICS:
        axes[key] = (axes[key][0], effort)
    return axes


def metric_label(key: str, axes: dict[str, tuple[str, str]] | None) -> str:
    """``"e3_rms [m]"``: a metric's key and, where it has one, its unit (printed summaries)."""
    unit = (axes or METRIC_AXES).get(key, ("", ""))[1]
    return f"{key} [{unit}]" if unit else key
