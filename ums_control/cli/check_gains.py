"""``ums-control check-gains``: the gain analysis of design.md §5; exit 1 on a FAIL verdict.

With ``--reference`` it also reports the peak feed-forward effort, velocity and
acceleration of a trajectory or setpoint file (information, not in the verdict).
"""

from __future__ import annotations

import argparse
from typing import Any

from ..config import ConfigError, load_scenario
from .common import EXIT_FAILED, EXIT_OK, write_json
from .simulate import _with_reference


def cmd_check_gains(args: argparse.Namespace) -> int:
    """``ums-control check-gains``: design.md §5 gain analysis; exit 1 when its verdict is FAIL."""
    from ..analysis.gains_text import render_check_gains
    from ..core.gain_analysis import check_gains

    sf = load_scenario(args.scenario)
    try:
        report = check_gains(
            sf.scenario,
            rate=args.rate,
            model_rel=args.model_error,
            region_peak=args.model_error_region,
        )
    except ValueError as exc:  # e.g. the integral extension: no closed form (one line)
        raise ConfigError(f"{sf.path}: {exc}") from None
    ref_line = None
    if args.reference is not None:
        ref_line = _reference_peaks(sf, args.reference, report)
    if args.json:
        write_json(args.json, report)
    if args.json != "-":
        print(f"scenario {sf.name} ({sf.path})")
        print(render_check_gains(report))
        if ref_line is not None:
            print(ref_line)
    return EXIT_OK if report["ok"] else EXIT_FAILED


def _reference_peaks(sf: Any, path: str, report: dict[str, Any]) -> str:
    """``check-gains --reference``: the feed-forward effort and the reference's peaks over
    the scenario's duration, held at x̂3(0) until the first command (as the controller);
    added to ``report`` under ``reference`` (information, not in the verdict)."""
    from ..core.commanded import commanded_peaks

    scenario, commands = _with_reference(sf, path, sf.scenario.run.dt)
    if getattr(scenario, "reference", None) is None:
        raise ConfigError(
            f"{sf.path}: check-gains --reference: the peaks are of a link's reference; a "
            "vessel's path has none to report (docs/design.md §1.4)"
        )
    run = scenario.run
    unit, x3_unit = "N·m", "rad"
    try:
        if hasattr(scenario, "params"):  # the FJM's hand-written model
            peaks = commanded_peaks(
                scenario.reference,
                commands,
                scenario.params,
                float(scenario.initial_estimate[2]),
                run.duration,
                run.dt,
            )
        else:  # a system of class (1): its expressions (design §1.4, §9)
            from ..core.class1_commanded import class1_commanded_peaks

            m = scenario.model
            unit, x3_unit = m.effort_unit or "(effort unit)", m.state_units[2] or "(x3 unit)"
            peaks = class1_commanded_peaks(
                m,
                scenario.reference,
                commands,
                float(scenario.initial_estimate[2]),
                run.duration,
                run.dt,
            )
    except ValueError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    limit = float(scenario.controller.effort_limit)
    report["reference"] = {
        "file": str(path),
        "peak_feedforward_effort": peaks.effort,
        "peak_feedforward_effort_time": peaks.effort_time,
        "peak_velocity": peaks.velocity,
        "peak_acceleration": peaks.acceleration,
        "within_effort_limit": None if limit <= 0.0 else peaks.effort <= limit,
    }
    verdict = (
        ""
        if limit <= 0.0
        else (f" (effort_limit {limit:g}: {'within' if peaks.effort <= limit else 'EXCEEDED'})")
    )
    return (
        f"reference {path} over {run.duration:g} s: peak feed-forward effort "
        f"{peaks.effort:.4g} {unit} at t = {peaks.effort_time:g} s{verdict}; peak |dx3d/dt| "
        f"{peaks.velocity:.4g} {x3_unit}/s, |d2x3d/dt2| {peaks.acceleration:.4g} {x3_unit}/s^2 "
        "(information, not in the verdict)"
    )
