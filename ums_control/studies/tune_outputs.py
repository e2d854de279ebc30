"""``ums-control tune``'s outputs: the summary, ``tune.json`` and the tuned parameter file.

:func:`render` and :func:`render_evaluation` print a search's and an evaluation's figures;
:func:`write_outputs` writes ``tune.json`` and, with ``--write``, the parameter file
(:func:`scenario_yaml`) whose header (:func:`header_lines`) says how the gains were found
and what they measured, in the file's targets and units. The search is
:mod:`ums_control.studies.tune`'s.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..config import ScenarioFile
from ..core import tuning as tn
from ..systems import TuningSpec
from .tune import Evaluation, TuneResult, _tuning_for, _tuning_of


def render_evaluation(sf: ScenarioFile, ev: Evaluation, duration: float, command: str) -> str:
    """``tune --evaluate``'s text: one line per condition, then the worst case."""
    spec = _tuning_of(sf.model)
    keys = spec.summary_keys
    ctl = sf.scenario.controller
    label = (
        " — integral surface, extension (not in the paper)"
        if getattr(ctl, "integral", False)
        else ""
    )
    lines = [f"{sf.name}{label}: its own gains, {duration:g} s per run ({command})"]
    lines.append("| condition | " + " | ".join(keys) + " | worst ratio (binding) |")
    lines.append("|---|" + "---|" * (len(keys) + 1))
    for row in ev.per_condition:
        cells = [_num(float(row[k]), k) for k in keys]
        lines.append(
            f"| {row['condition']} | " + " | ".join(cells)
            + f" | {row['score']:.4g} ({row['binding']}) |"
        )  # fmt: skip
    lines.append(
        f"worst-case target ratio {ev.targets:.4g}, binding {ev.binding} in '{ev.condition}': "
        + ("every target met" if ev.targets <= 1.0 else "NOT every target met")
    )
    return "\n".join(lines) + "\n"


def _num(v: float, key: str = "") -> str:
    if math.isfinite(v):
        return f"{v:.4g}"
    return "not settled" if key.endswith("settling_time") else "not finite"


def _pruned_by(settings: Mapping[str, Any]) -> str:
    if settings.get("prune_first_command"):
        return "the docs/design.md §5 checks and the first-command check"
    return "the docs/design.md §5 checks"


def _hard_verdict(settings: Mapping[str, Any], ev: Evaluation) -> str:
    """'(NAMES): met' or '(NAMES): NOT met (worst ratio R)', for the summary and the header."""
    verdict = "met" if ev.hard <= 1.0 else f"NOT met (worst ratio {ev.hard:.4g})"
    return f"({', '.join(settings['hard'])}): {verdict}"


def render(result: TuneResult) -> str:
    """Person-readable summary of a :class:`TuneResult`."""
    s = result.settings
    lines = [
        f"CMA-ES gain tuning of {result.scenario} ({result.model}): {len(result.history)} "
        f"generations x {s['popsize']}, seed {s['seed']}, {result.evaluated} candidates "
        f"simulated, {result.pruned} pruned by {_pruned_by(s)}, "
        f"{result.elapsed_s:.0f} s on {s['backend']}",
        f"  screening {s['screen_duration']:g} s on {len(s['screen_conditions'])} condition(s), "
        f"confirmation {s['duration']:g} s on {len(s['conditions'])}",
        f"  worst-case target ratio {result.confirmed.targets:.4g} (<= 1 meets every target; "
        f"score {result.confirmed.score:.4g}; binding: "
        f"{result.confirmed.binding} in '{result.confirmed.condition}'): "
        + ("MEETS the targets" if result.meets else "does NOT meet the targets")
        + (f"; hard targets {_hard_verdict(s, result.confirmed)}" if s.get("hard") else ""),
        "  gains: " + ", ".join(f"{k} = {v:.4g}" for k, v in result.gains.items()),
    ]
    if result.start is not None:
        lines.append(
            ("  WORSE THAN THE START: " if result.worse_than_start else "  start: ")
            + start_comparison(result)
        )
    for row in result.confirmed.per_condition:
        vals = ", ".join(
            f"{k} {_num(v, k)}" for k, v in row.items() if k not in ("condition", "runs", "score",
                                                                   "binding", "ratios")
        )  # fmt: skip
        lines.append(f"  {row['condition']:>32}: score {row['score']:.3f}; {vals}")
    return "\n".join(lines) + "\n"


def _fmt_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(tn.round_gain(v, 6)) if v != 0 else "0.0"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt_value(x) for x in v) + "]"
    if isinstance(v, str) and _reads_back(v) != v:  # "", "0", "x: y" (an expression)
        return json.dumps(v)
    return str(v)


def _reads_back(text: str) -> Any:
    """``text`` as the nodes read it (ROS 2 reads an unquoted N, y as booleans)."""
    import yaml

    from ..config import load_ros_yaml

    try:
        return load_ros_yaml(text)
    except yaml.YAMLError:
        return None


def scenario_yaml(sf: ScenarioFile, result: TuneResult, header: Sequence[str]) -> str:
    """A parameter file (docs/design.md §6, ``/**/node`` sections): ``sf`` with the tuned gains."""
    ctl = dataclasses.asdict(result.controller)
    node_values: dict[str, dict[str, Any]] = {s: dict(v) for s, v in sf.sections.items()}
    ctl_sec = node_values["controller"]
    for name, field_name in (("c", "c"), ("lambda", "lam"), ("alpha", "alpha"),
                             ("beta", "beta"), ("k1", "k1"), ("k2", "k2"), ("k3", "k3"),
                             ("k4", "k4"), ("phi", "phi")):  # fmt: skip
        if name in ctl_sec:
            v = ctl[field_name]
            ctl_sec[name] = [float(x) for x in v] if isinstance(v, tuple) else float(v)
    if result.observer is not None:
        obs = dataclasses.asdict(result.observer)
        for name in ("eta", "mu", "w_bar", "gamma", "r_amplitude"):
            node_values["observer"][name] = [float(x) for x in obs[name]]
    from ..params import specs_for

    common_keys = [k for k in specs_for(sf.model, "common") if k in node_values["plant"]]
    lines = [f"# {h}" if h else "#" for h in header]
    lines += ["/**:", "  ros__parameters:"]
    lines += [f"    {k}: {_fmt_value(node_values['plant'][k])}" for k in common_keys]
    for node in ("plant", "observer", "controller"):
        if node not in node_values:
            continue
        lines += [f"/**/{node}:", "  ros__parameters:"]
        for k, v in node_values[node].items():
            if k in common_keys:
                continue
            lines.append(f"    {k}: {_fmt_value(v)}")
    return "\n".join(lines) + "\n"


def header_lines(result: TuneResult, command: str, spec: TuningSpec | None = None) -> list[str]:
    """The file header: how the gains were found and their worst-case figures.

    ``spec`` is the file's bound spec (its effort unit); default the system's.
    """
    spec = spec or _tuning_of(result.model)
    effort = spec.effort_unit
    s = result.settings
    ev = result.confirmed
    lines = [
        f"Robust gains for {result.scenario}'s scheme, found by CMA-ES (ums-control tune):",
        f"  {command}",
        f"  {len(result.history)} generations x {s['popsize']} candidates, seed {s['seed']}, "
        f"{result.evaluated} simulated, {result.pruned} pruned by {_pruned_by(s)}; "
        f"screening {s['screen_duration']:g} s, confirmation {s['duration']:g} s; "
        f"{result.elapsed_s / 60:.0f} min on {s['backend']}.",
        "Objective: the worst case over every run of every condition of the largest target "
        "ratio (<= 1 meets every target)" + spec.objective_note,
    ]
    if s.get("hard"):
        lines.append(
            "Hard targets (met first; a candidate missing one ranks behind every one that "
            f"meets them): {', '.join(s['hard'])}."
        )
    if spec.named_conditions:
        tg = spec.targets()
        lines.append(
            f"Targets in every condition: settling (2 % band) <= {tg.settling:g} s, overshoot "
            f"<= {tg.overshoot:g} %, peak |u| <= {tg.peak_effort:g} {effort}."
        )
        lines.append(
            "Conditions: " + "; ".join(s["conditions"]) + " (plant-only: observer and "
            "controller keep the nominal model)."
        )
        lines.append(f"Worst case over the conditions ({s['duration']:g} s, dt = 1 ms):")
        for label, key, fmt, unit in (
            ("worst settling time", "settling_time", ".3f", " s"),
            ("worst overshoot", "overshoot_pct", ".4f", " %"),
            (f"worst peak {spec.effort_word}", "peak_effort", ".3f", f" {effort}"),
            ("worst e3 RMS", "e3_rms", ".3g", f" {spec.error_unit}"),
        ):
            lines.append(f"  {label} = {_worst(ev.per_condition, key, fmt, unit)}")
        c = result.constraints
        lines.append(
            f"Gain analysis: SPR margins {c['spr_margins'][0]:.3g}, {c['spr_margins'][1]:.3g} "
            f"(> 0); boundary layer rho = {c['boundary_ratio']:.3g} (< 1); sliding dynamics "
            f"a = {c['a']:.4g} > b = {c['b']:.4g}, slowest decay "
            f"{c['slowest_decay_rate']:.3g} 1/s."
        )
    else:
        n_seeds = ev.per_condition[0]["runs"] if ev.per_condition else 0
        lines.append(
            "Targets: final position error <= 0.1 m under the uniform disturbance, seeds "
            f"0-{n_seeds - 1}; peak |tau_u| <= 1000 N, peak |tau_r| <= 500 N m; rho < 1 at "
            "50 Hz odometry."
        )
        rows = ev.per_condition
        lines.append(f"Worst case over the seeds ({s['duration']:g} s, dt = 1 ms):")
        lines.append(
            f"  worst final position error = {_worst(rows, 'position_error_final', '.4f', ' m')}"
        )
        lines.append(f"  worst peak tau_u = {_worst(rows, 'peak_tau_u', '.1f', ' N')}")
        lines.append(f"  worst peak tau_r = {_worst(rows, 'peak_tau_r', '.1f', ' N m')}")
        c = result.constraints
        r1, r2 = c["boundary_ratios_at_odometry_rate"]
        lines.append(
            f"Gain analysis: rho at 50 Hz = {r1:.3g} (S1), {r2:.3g} (S2) (< 1); singular "
            f"horizon z1 = beta/alpha = {c['singular_z1']:.4g} m "
            f"(>= {c['required_singular_z1']:.4g})."
        )
    lines.append(
        f"Result: worst-case target ratio {ev.targets:.4g}, binding {ev.binding} in "
        f"'{ev.condition}': "
        + ("every target met." if result.meets else "NOT every target met.")
        + (f" Hard targets {_hard_verdict(s, ev)}." if s.get("hard") else "")
    )
    if result.interrupted:
        lines.append(
            f"Interrupted (Ctrl-C) after {len(result.history)} of {s['generations']} "
            "generations: the best screened candidates so far were confirmed as above."
        )
    if result.worse_than_start:
        lines.append(f"WORSE THAN THE START: {start_comparison(result)} (written with --force).")
    return lines


def _worst(rows: Sequence[Mapping[str, Any]], key: str, fmt: str, unit: str) -> str:
    """The worst ``key`` over the conditions' rows, as the header prints it.

    A row's value is NaN where one of its runs has none: for a settling time the run
    did not settle within T − 5 s, for another metric it diverged. Those say so, with how
    many conditions, instead of being skipped (``max`` ignores a NaN after a number).
    """
    values = [float(r[key]) for r in rows]
    bad = sum(1 for v in values if not math.isfinite(v))
    if bad:
        what = "not settled" if key.endswith("settling_time") else "not finite"
        return f"{what} (in {bad} of {len(values)} conditions)"
    return f"{max(values):{fmt}}{unit}" if values else "no runs"


def start_comparison(result: TuneResult) -> str:
    """'worst-case target ratio R (score S) against the start's R0 (score S0)'."""
    ev, st = result.confirmed, result.start
    if st is None:
        return "the start was not evaluated"
    return (
        f"worst-case target ratio {ev.targets:.4g} (score {ev.score:.4g}) against "
        f"{st.targets:.4g} (score {st.score:.4g}) for {result.scenario}'s own gains on the "
        "same conditions"
    )


def result_json(result: TuneResult) -> dict[str, Any]:
    """JSON-ready content of ``tune.json``."""
    return {
        "model": result.model,
        "scenario": result.scenario,
        "meets": result.meets,
        "gains": result.gains,
        "constraints": result.constraints,
        "screen": dataclasses.asdict(result.screen),
        "confirmed": dataclasses.asdict(result.confirmed),
        "confirmed_others": result.confirmed_others,
        "settings": result.settings,
        "elapsed_s": result.elapsed_s,
        "evaluated": result.evaluated,
        "pruned": result.pruned,
        "interrupted": result.interrupted,
        "history": result.history,
        "start": None if result.start is None else dataclasses.asdict(result.start),
        "worse_than_start": result.worse_than_start,
    }


class WorseThanStartError(Exception):
    """:func:`write_outputs` refused to write gains that rank behind the start's."""


def write_outputs(
    sf: ScenarioFile,
    result: TuneResult,
    *,
    out: str | None,
    write: str | None,
    command: str,
    force: bool = False,
) -> list[Path]:
    """``tune.json`` into ``out`` and, with ``write``, the tuned parameter file.

    Raises
    ------
    WorseThanStartError
        ``write`` given, the result ranks behind the start's gains
        (:attr:`TuneResult.worse_than_start`) and not ``force``: ``tune.json`` is
        written, the parameter file is not.
    """
    from ..analysis.run_json import dumps

    paths = []
    if out:
        d = Path(out)
        d.mkdir(parents=True, exist_ok=True)
        p = d / "tune.json"
        p.write_text(dumps(result_json(result)), encoding="utf-8")
        paths.append(p)
    if write and result.worse_than_start and not force:
        raise WorseThanStartError(
            f"not writing {write}: the tuned gains are worse than the start's "
            f"({start_comparison(result)}); --force writes them anyway"
        )
    if write:
        p = Path(write)
        p.parent.mkdir(parents=True, exist_ok=True)
        head = header_lines(result, command, _tuning_for(sf))
        p.write_text(scenario_yaml(sf, result, head), encoding="utf-8")
        paths.append(p)
    return paths
