"""``ums-control``: the parser, the offline and benchmark commands (studies: :mod:`.studies`).

Sub-commands: ``simulate``, ``check-gains``, ``compare-engines``, ``report``, ``reproduce``,
``scenarios``, ``systems-table``, ``params-table`` (pure numpy, no ROS needed); the studies
``montecarlo``, ``sweep``, ``tune``, ``robustness`` (tasks on dask.distributed or in
process); and the ROS 2 ones ``run``, ``replay``, ``demo``, ``benchmark``, ``reobserve``.
Exit statuses (docs/offline.md, "Exit codes"): 0 done or a passing verdict, 1 a failing verdict
(``check-gains``) or a refused ``tune --write``, 2 a bad argument or configuration (one line
on stderr, nothing started), 130 interrupted, 141 stdout closed.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ..config import ConfigError, available_scenarios, load_scenario
from ..core.gain_model_error import MODEL_ERROR
from . import args as num
from .common import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_USAGE,
    fmt,
    one_sample,
    warn,
    write_json,
)
from .studies import (
    cmd_montecarlo,
    cmd_region,
    cmd_robustness,
    cmd_sweep,
    cmd_torque_bound,
    cmd_tune,
)

# --------------------------------------------------------------------------- simulate


def cmd_simulate(args: argparse.Namespace) -> int:
    """``ums-control simulate``: one offline closed-loop run (docs/design.md §3)."""
    from ..analysis.report import metrics_json
    from ..core.simulate import simulate

    sf = load_scenario(args.scenario)
    duration = sf.scenario.run.duration if args.duration is None else args.duration
    num.at_least_one_sample(str(sf.path), "--duration", duration, args.dt, sf.scenario.run.dt)
    scenario, commands = _with_reference(sf, args.reference, args.dt or sf.scenario.run.dt)
    warn(sf.warnings)
    t0 = time.perf_counter()
    try:
        result = simulate(
            scenario,
            commands=commands,
            duration=args.duration,
            dt=args.dt,
            disturbance=args.disturbance,
            disturbance_scale=args.disturbance_scale,
            seed=args.seed,
            progress=not args.quiet and sys.stderr.isatty(),
        )
    except ValueError as exc:
        if not commands:
            raise
        raise ConfigError(f"{args.reference}: {exc}") from None  # a command refused
    elapsed = time.perf_counter() - t0
    metrics = metrics_json(result)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        result.save_npz(args.out)
    if args.json:
        write_json(args.json, metrics)
    if not args.quiet:
        out = sys.stderr if args.json == "-" else sys.stdout  # --json -: stdout is the JSON
        n = len(result.signals["t"])
        ext = result.meta.get("extension")
        print(
            f"{sf.name}{f' ({ext})' if ext else ''}: {n} samples, dt = {result.meta['dt']:g} s, "
            f"{result.meta['duration']:g} s simulated in {elapsed:.2f} s wall",
            file=out,
        )
        for key, value in metrics.items():
            print(f"  {key:28s} {fmt(value)}", file=out)
        if args.out:
            print(f"time series: {args.out}", file=out)
    return EXIT_OK


def _with_reference(sf: Any, path: str | None, dt: float) -> tuple[Any, tuple[Any, ...]]:
    """The scenario following the ``--reference`` file's commands (its source set to the
    file's kind), or the scenario as it is without one (docs/design.md §1.4).

    A trajectory's stamp becomes the time the controller node computes from a message stamp
    (whole nanoseconds; k·dt on the sample grid), so a lock-step run receiving it equals
    this run bit for bit."""
    if path is None:
        return sf.scenario, ()
    import dataclasses

    from ..core.commanded import TrajectoryCommand
    from ..systems import system_for
    from .reference_file import load_reference

    dt_ns = round(dt * 1e9)
    if getattr(sf.scenario, "path_reference", None) is not None:
        return _with_path(sf, path, dt, dt_ns)
    settings = getattr(sf.scenario, "reference", None)
    make_loop = system_for(sf.model).joint_loop
    if settings is None or make_loop is None:
        raise ConfigError(
            f"{sf.path}: --reference: model {sf.model!r} follows its own reference only "
            "(docs/design.md §1.4)"
        )
    ref = load_reference(path, make_loop(sf.scenario).joint_names[1])
    if settings.source not in ("paper", ref.kind):
        raise ConfigError(
            f"{ref.path}: {ref.kind} commands, but {sf.path} has reference_source "
            f"{settings.source!r}"
        )
    scenario = dataclasses.replace(
        sf.scenario, reference=dataclasses.replace(settings, source=ref.kind)
    )

    def stamped(cmd: Any) -> Any:
        if not isinstance(cmd, TrajectoryCommand) or cmd.time is None:
            return cmd
        ns = round(cmd.time * 1e9)
        k, rem = divmod(ns, dt_ns)
        return TrajectoryCommand(k * dt if rem == 0 else ns / 1e9, cmd.points)

    return scenario, tuple(stamped(c) for c in ref.commands)


def _on_grid(time: float | None, dt: float, dt_ns: int) -> float | None:
    """A stamp [s] as the controller node turns it into a time (k·dt on the grid)."""
    if time is None:
        return None
    ns = round(time * 1e9)
    k, rem = divmod(ns, dt_ns)
    return k * dt if rem == 0 else ns / 1e9


def _with_path(sf: Any, path: str, dt: float, dt_ns: int) -> tuple[Any, tuple[Any, ...]]:
    """The vessel following the ``--reference`` file's paths (reference_source set to
    ``path``; docs/design.md §1.4)."""
    import dataclasses

    from ..core.usv_path import PathCommand
    from .reference_file import load_path_reference

    settings = sf.scenario.path_reference
    ref = load_path_reference(path)
    scenario = dataclasses.replace(
        sf.scenario, path_reference=dataclasses.replace(settings, source="path")
    )
    cmds = tuple(PathCommand(_on_grid(c.time, dt, dt_ns), c.waypoints) for c in ref.commands)
    return scenario, cmds


# --------------------------------------------------------------------------- check-gains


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


# --------------------------------------------------------------------------- compare-engines


def cmd_compare_engines(args: argparse.Namespace) -> int:
    """``ums-control compare-engines``: MuJoCo's FJM against ours, open and closed loop."""
    from ..analysis.engines import BEGIN, END, engine_agreement, render_engine_agreement
    from ..analysis.sections import update_section
    from ..core.scenario import FJMScenario

    sf = load_scenario(args.scenario)
    if not isinstance(sf.scenario, FJMScenario):
        raise ConfigError(f"{sf.path}: compare-engines needs an FJM scenario")
    one_sample(sf, args, "--duration")
    report = engine_agreement(sf.scenario, closed_loop_s=args.duration)
    text = render_engine_agreement(report)
    if args.json:
        write_json(args.json, report)
    if args.readme:
        update_section(args.readme, "\n".join([BEGIN, "", text, "", END]), BEGIN, END)
        print(f"updated {args.readme}")
    elif args.json != "-":
        print(text)
    return 0


# --------------------------------------------------------------------------- systems-table


def cmd_systems_table(args: argparse.Namespace) -> int:
    """``ums-control systems-table``: the shipped systems' metrics (docs/systems.md)."""
    from ..analysis import systems_table as st
    from ..analysis.sections import check_section, update_section

    if args.readme:  # the markers before the runs
        check_section(args.readme, st.BEGIN, st.END)
    text = st.render(st.systems_table(st.FILES))
    if args.readme:
        update_section(args.readme, text, st.BEGIN, st.END)
        print(f"updated {args.readme}")
    else:
        print(text)
    return EXIT_OK


# --------------------------------------------------------------------------- params-table


def cmd_params_table(args: argparse.Namespace) -> int:
    """``ums-control params-table``: the parameter table (docs/parameters.md)."""
    from ..analysis.sections import check_section, update_section
    from ..params import render

    text = render.render_table()
    if args.readme:
        check_section(args.readme, render.BEGIN, render.END)
        update_section(args.readme, text, render.BEGIN, render.END)
        print(f"updated {args.readme}")
    else:
        print(text)
    return EXIT_OK


# --------------------------------------------------------------------------- report


def cmd_report(args: argparse.Namespace) -> int:
    """``ums-control report``: metrics JSON, Table 2-style markdown and the paper's figures."""
    from ..analysis.report import report

    labels = args.labels.split(",") if args.labels else None
    res = report([Path(r) for r in args.runs], Path(args.out), labels=labels)
    for label, reasons in res.incomplete.items():
        print(f"incomplete: {label}: {'; '.join(reasons)}", file=sys.stderr)
    for p in res.paths:
        print(f"  {p}")
    print(f"report written to {Path(args.out).resolve()}")
    return 0


# --------------------------------------------------------------------------- reproduce


def cmd_reproduce(args: argparse.Namespace) -> int:
    """``ums-control reproduce``: the tables of ``docs/reproduction.md``, measured."""
    from ..analysis.reproduce import BEGIN, END, reproduction_markdown
    from ..analysis.sections import update_section

    text = reproduction_markdown(progress=not args.quiet)
    if args.readme:
        update_section(args.readme, text, BEGIN, END)
        print(f"updated {args.readme}")
    else:
        print(text)
    return 0


def cmd_benchmark(args: argparse.Namespace) -> int:
    """``ums-control benchmark``: speed and memory figures (docs/benchmarks.md, docs/load.md)."""
    from ..bench.harness import render_readme, run, run_load, run_montecarlo

    if args.montecarlo:
        return run_montecarlo(quick=args.quick, json_path=args.json, readme=args.readme)
    if args.from_json:
        return render_readme(args.from_json, args.readme)
    if args.load:
        return run_load(
            quick=args.quick,
            json_path=args.json,
            readme=args.readme,
            soak_s=args.soak_duration,
            figure=args.figure,
            priority=args.realtime_priority,
            parts=tuple(args.parts.split(",")) if args.parts else None,
        )
    return run(
        quick=args.quick, json_path=args.json, ros=not args.offline_only, readme=args.readme
    )


def cmd_scenarios(args: argparse.Namespace) -> int:
    """``ums-control scenarios``: list the scenario names found."""
    for name in available_scenarios():
        try:
            sf = load_scenario(name)
            print(f"{name:28s} {sf.model}  {sf.path}")
        except ConfigError as exc:
            print(f"{name:28s} INVALID: {exc}")
    return 0


# --------------------------------------------------------------------------- parser


def _add_run_overrides(p: argparse.ArgumentParser) -> None:
    p.add_argument("--duration", type=num.duration, help="simulated time T [s]")
    p.add_argument(
        "--disturbance",
        choices=("none", "nominal", "uniform"),
        help="disturbance (design.md §1, §2)",
    )
    p.add_argument("--disturbance-scale", type=num.factor, help="multiplies every channel")
    p.add_argument("--seed", type=num.seed, help="seed of the uniform disturbance")


def _add_study_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario name in config/ or a path to a YAML file")
    p.add_argument(
        "--duration", type=num.duration, help="simulated time T [s] (default the file's)"
    )
    p.add_argument(
        "--disturbance", choices=("none", "nominal", "uniform"), help="default the file's"
    )
    p.add_argument(
        "--vary",
        action="append",
        metavar="KEY=SPEC",
        help="vary a parameter per run: plant.K=±20%%, plant.m=uniform(1.6,2.4), "
        "disturbance.scale=0:2, controller.k1=[1,2,4] (repeatable; plant.* is a model error: "
        "observer and controller keep the nominal model)",
    )
    p.add_argument("--design-seed", type=num.seed, default=0, help="seed of the drawn values")
    p.add_argument("--seed-start", type=num.seed, default=0, help="first disturbance seed")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument(
        "--keep-runs",
        type=num.size,
        default=0,
        metavar="K",
        help="save the time series of the K worst",
    )
    p.add_argument("--worst-by", metavar="METRIC", help="metric that ranks the worst runs")
    p.add_argument(
        "--metric", action="append", help="metric of the heat map / printed summary (repeatable)"
    )
    p.add_argument("--no-figures", action="store_true")
    _add_backend_options(p)
    p.add_argument("-q", "--quiet", action="store_true")


def _add_backend_options(p: argparse.ArgumentParser, chunk: bool = True) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--workers",
        type=num.workers,
        help="Dask LocalCluster of N worker processes (default: one per core); 0: in process",
    )
    g.add_argument(
        "--scheduler", metavar="ADDRESS", help="a running Dask scheduler, tcp://host:port"
    )
    if chunk:
        p.add_argument(
            "--chunk",
            type=num.count,
            help="runs per task (default: spread over the workers, <= 500)",
        )


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line usage error (exit 2): what is wrong and where to look."""

    def error(self, message: str) -> Any:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of ``ums-control`` (sub-commands are :class:`_Parser` too)."""
    ap = _Parser(
        prog="ums-control",
        description="Observer-based sliding mode control of underactuated mechanical systems.",
    )
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("simulate", help="offline closed-loop run of a scenario")
    p.add_argument("scenario", help="scenario name in config/ or a path to a YAML file")
    _add_run_overrides(p)
    p.add_argument("--dt", type=num.interval, help="sample period [s] (default from the rate)")
    p.add_argument(
        "--reference",
        metavar="REF.yaml",
        help="follow these trajectories or setpoints (FJM), or paths (vessel; docs/robots.md, "
        "'Commanding the controller')",
    )
    p.add_argument("--out", help="write the full time series to FILE.npz")
    p.add_argument("--json", help="write the metrics to FILE (- for stdout)")
    p.add_argument("-q", "--quiet", action="store_true")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("check-gains", help="SPR, sliding-dynamics and boundary-layer checks")
    p.add_argument("scenario")
    p.add_argument("--json", help="write the analysis to FILE (- for stdout)")
    p.add_argument(
        "--rate",
        type=num.rate,
        help="sample rate the controller receives [Hz] (a robot's joint_states, a vessel's "
        "odometry); default the scenario's rate",
    )
    p.add_argument(
        "--model-error",
        type=num.error_fraction,
        default=MODEL_ERROR,
        metavar="REL",
        help="FJM: relative error in m and in K that the model-error estimates assume "
        "(default %(default)s; information, not counted in the verdict)",
    )
    p.add_argument(
        "--model-error-region",
        type=num.peak,
        metavar="PEAK",
        help="FJM: also search the linear-sigma gains whose first command is within PEAK N·m "
        "for the fastest sliding dynamics that still hold the m and K errors, with S held at 0 "
        "and in boundary layers of rate 0.1 to 1e4 1/s (1-2 min)",
    )
    p.add_argument(
        "--reference",
        metavar="REF.yaml",
        help="FJM: also the peak feed-forward effort (and velocity, acceleration) of this "
        "trajectory or setpoint file over the scenario's duration, before it is sent",
    )
    p.set_defaults(func=cmd_check_gains)

    p = sub.add_parser("compare-engines", help="MuJoCo's FJM plant against ours (docs/ros.md)")
    p.add_argument("scenario", nargs="?", default="fjm_pbsmo_pbhsmc_mujoco")
    p.add_argument(
        "--duration", type=num.duration, help="closed-loop time [s] (default: scenario's)"
    )
    p.add_argument("--json", help="write the figures to FILE (- for stdout)")
    p.add_argument(
        "--readme",
        metavar="FILE",
        help="rewrite the generated engine section of FILE (docs/ros.md)",
    )
    p.set_defaults(func=cmd_compare_engines)

    p = sub.add_parser(
        "systems-table", help="the shipped systems' metrics, one run each (docs/systems.md)"
    )
    p.add_argument(
        "--readme", metavar="FILE", help="rewrite the generated section of FILE (docs/systems.md)"
    )
    p.set_defaults(func=cmd_systems_table)

    p = sub.add_parser(
        "params-table", help="every parameter, one row each, as Markdown (docs/parameters.md)"
    )
    p.add_argument(
        "--readme", metavar="FILE", help="rewrite the generated table of FILE (docs/parameters.md)"
    )
    p.set_defaults(func=cmd_params_table)

    p = sub.add_parser("tune", help="robust gains by CMA-ES, worst case over conditions (Dask)")
    p.add_argument("scenario", nargs="?", default="fjm_pbsmo_pbhsmc", help="start point")
    p.add_argument("--generations", type=num.count, default=60)
    p.add_argument(
        "--popsize", type=num.popsize, help="candidates per generation (CMA-ES default)"
    )
    p.add_argument("--seed", type=num.cma_seed, default=1, help="seed of CMA-ES (>= 1)")
    p.add_argument("--sigma0", type=num.sigma, default=1.0, help="initial step, log coordinates")
    p.add_argument("--screen-duration", type=num.duration, help="[s] (FJM 11, USV 40)")
    p.add_argument("--duration", type=num.duration, help="confirmation [s] (FJM 30, USV 100)")
    p.add_argument("--screen-seeds", type=num.count, default=8, help="USV: seeds while screening")
    p.add_argument("--seeds", type=num.count, default=100, help="USV: seeds of the confirmation")
    p.add_argument("--confirm", type=num.count, default=4, help="best candidates confirmed")
    p.add_argument(
        "--prune-first-command",
        action="store_true",
        help="also prune candidates whose first command exceeds a peak-effort target",
    )
    p.add_argument(
        "--hard",
        action="append",
        default=[],
        metavar="TARGET",
        help="a target met first (FJM: settling, overshoot, peak_effort; USV: position, "
        "tau_u, tau_r); repeatable",
    )
    p.add_argument(
        "--condition",
        action="append",
        default=[],
        metavar="NAME",
        help="FJM: only this condition (e.g. 'no disturbance', 'plant K x1.2'); repeatable",
    )
    p.add_argument(
        "--evaluate",
        action="store_true",
        help="no search: the file's own gains on the conditions (--duration, --condition), "
        "its figures per condition",
    )
    p.add_argument("--out", help="write tune.json (history, best, per-condition figures) here")
    p.add_argument(
        "--write",
        metavar="FILE",
        help="write the tuned parameter file (refused, exit 1, if the result is worse than the "
        "start's gains on the same conditions)",
    )
    p.add_argument(
        "--force", action="store_true", help="--write even a result worse than the start"
    )
    _add_backend_options(p)
    p.add_argument("-q", "--quiet", action="store_true")
    p.set_defaults(func=cmd_tune)

    p = sub.add_parser("montecarlo", help="Monte Carlo over seeds and model errors (Dask)")
    _add_study_options(p)
    p.add_argument("--seeds", type=num.count, required=True, metavar="N", help="number of runs")
    p.set_defaults(func=cmd_montecarlo)

    p = sub.add_parser("sweep", help="parameter sweep: grid, random or Latin hypercube (Dask)")
    _add_study_options(p)
    p.add_argument("--design", choices=("grid", "random", "lhs"), default="grid")
    p.add_argument("--points", type=num.count, default=5, help="grid levels per key (default 5)")
    p.add_argument("--samples", type=num.count, default=64, help="points of a random/lhs design")
    p.add_argument(
        "--seeds", type=num.count, default=1, metavar="S", help="runs per point (seeds)"
    )
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("robustness", help="paper's vs tuned gains under model error (docs)")
    p.add_argument(
        "scenarios",
        nargs="*",
        metavar="FILE",
        help="scenario files of one system to compare (e.g. a class-(1) file); "
        "default: the paper's vs the tuned gains of the FJM and the USV",
    )
    p.add_argument("--runs", type=num.count, default=200, help="Monte Carlo runs per row")
    p.add_argument(
        "--readme",
        metavar="FILE",
        help="rewrite the generated robustness section of FILE (docs/studies.md)",
    )
    _add_backend_options(p)
    p.add_argument("-q", "--quiet", action="store_true")
    p.set_defaults(func=cmd_robustness)

    p = sub.add_parser(
        "torque-bound", help="least peak torque of any input meeting the FJM targets (docs)"
    )
    p.add_argument("scenario", nargs="?", default="fjm_pbsmo_pbhsmc")
    p.add_argument("--horizon", type=num.duration, default=12.57, help="end of the run [s] (4π)")
    p.add_argument("--hold", type=num.interval, default=0.05, help="input hold interval [s]")
    p.add_argument("--json", help="write the bounds and their inputs to FILE (- for stdout)")
    p.add_argument(
        "--readme",
        metavar="FILE",
        help="replace the torque-bound section of FILE (docs/studies.md) by the table",
    )
    _add_backend_options(p, chunk=False)
    p.add_argument("-q", "--quiet", action="store_true")
    p.set_defaults(func=cmd_torque_bound)

    p = sub.add_parser(
        "region",
        help="run every gain set check-gains' model-error region keeps on every tuner "
        "condition (FJM, docs/studies.md)",
    )
    p.add_argument(
        "scenario", nargs="?", default="fjm_tuned", help="an FJM scenario (default fjm_tuned)"
    )
    p.add_argument(
        "--peak",
        type=num.peak,
        default=25.0,
        help="first-command budget of the region and peak-|u| target [N·m] (default 25)",
    )
    p.add_argument(
        "--points", type=num.count, default=160, help="region grid size per axis (default 160)"
    )
    p.add_argument(
        "--duration",
        type=num.duration,
        default=8.0,
        help="T [s] of each run (settling up to T - 5 s; default 8)",
    )
    p.add_argument("--json", help="write the counts and the best point to FILE (- for stdout)")
    _add_backend_options(p, chunk=False)
    p.add_argument(
        "--chunk",
        type=num.count,
        help="runs per task (default: the points spread over the workers, at most 4000)",
    )
    p.add_argument("-q", "--quiet", action="store_true")
    p.set_defaults(func=cmd_region)

    p = sub.add_parser("report", help="metrics, Table 2 and figures from bags or .npz runs")
    p.add_argument("runs", nargs="+", help="rosbag2 directories or .npz files")
    p.add_argument("--out", default="out/report", help="output directory")
    p.add_argument("--labels", help="comma-separated labels, one per run")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("reproduce", help="measure the paper's claims (docs/reproduction.md)")
    p.add_argument(
        "--readme",
        metavar="FILE",
        help="rewrite the generated section of FILE (docs/reproduction.md)",
    )
    p.add_argument("-q", "--quiet", action="store_true")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("benchmark", help="speed and memory figures (offline and ROS)")
    p.add_argument(
        "--quick",
        action="store_true",
        help="every part at a tiny size (seconds; figures not comparable): the CI smoke test",
    )
    p.add_argument("--offline-only", action="store_true", help="skip the ROS benchmarks")
    p.add_argument("--json", help="also write the figures to FILE")
    p.add_argument(
        "--readme",
        metavar="FILE",
        help="rewrite the generated section of FILE (docs/benchmarks.md; --load: docs/load.md)",
    )
    p.add_argument(
        "--from-json",
        metavar="JSON",
        help="only re-render the sections from an earlier --json file (into --readme FILE, "
        "default docs/benchmarks.md and docs/load.md)",
    )
    p.add_argument(
        "--load",
        action="store_true",
        help="only the load benchmarks: 2 kHz, two namespaced systems, 1 kHz soak (~15 min)",
    )
    p.add_argument(
        "--montecarlo",
        action="store_true",
        help="only the Monte Carlo comparison (legacy pool vs Dask engine, ~3 min)",
    )
    p.add_argument(
        "--soak-duration", type=num.duration, default=600.0, help="soak length [s] (default 600)"
    )
    p.add_argument("--figure", help="--load: write the soak figure (PNG) here")
    p.add_argument(
        "--parts",
        help="--load: comma-separated subset of 2k,two,soak,stall (default all; with an existing "
        "--json FILE the other parts' figures are kept)",
    )
    p.add_argument(
        "--realtime-priority",
        type=num.priority_or_off,
        metavar="N",
        help="--load: SCHED_FIFO priority of the loop nodes and the probe (default 50; 0 off)",
    )
    p.set_defaults(func=cmd_benchmark)

    p = sub.add_parser("scenarios", help="list the scenario files found")
    p.set_defaults(func=cmd_scenarios)

    for name, register in _ros_commands():
        register(sub, name)
    return ap


def _ros_commands() -> list[tuple[str, Callable[[Any, str], None]]]:
    """ROS sub-commands, registered by their modules (imported lazily at run time)."""
    try:
        from .ros import ROS_COMMANDS
    except ImportError:
        return []
    return list(ROS_COMMANDS)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ums-control`` console script."""
    args = build_parser().parse_args(argv)
    try:
        code = int(args.func(args))
        sys.stdout.flush()  # a reader gone (| head) fails here, not at interpreter exit
        return code
    except BrokenPipeError:  # exit 128 + SIGPIPE, quietly (standard library only)
        from ..ros.stop import stdout_closed

        return stdout_closed()
    except (ConfigError, ValueError, *BAD_PATH) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:  # on the way, not a path given: a full disk, a lost device
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


BAD_PATH = (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError)
"""What a wrong path given on the command line raises: exit 2 (a usage error)."""


if __name__ == "__main__":
    sys.exit(main())
