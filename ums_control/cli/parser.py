"""The argparse parser of ``ums-control``: every sub-command, its options and handler.

A bad option exits 2 with one line (:class:`_Parser`); the ROS 2 commands are registered
by :mod:`.ros` when it imports (:func:`_ros_commands`).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

from ..core.gain_model_error import MODEL_ERROR
from . import args as num
from .check_gains import cmd_check_gains
from .common import EXIT_USAGE
from .offline import (
    cmd_benchmark,
    cmd_compare_engines,
    cmd_params_table,
    cmd_report,
    cmd_reproduce,
    cmd_scenarios,
    cmd_systems_table,
)
from .simulate import cmd_simulate
from .studies import (
    cmd_leaderboard,
    cmd_montecarlo,
    cmd_region,
    cmd_robustness,
    cmd_sweep,
    cmd_torque_bound,
    cmd_tune,
)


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
        "leaderboard",
        help="robustness score of every scheme under the perturbation set (docs/robustness.md)",
    )
    p.add_argument(
        "rows",
        nargs="*",
        metavar="SCENARIO",
        help="score these rows only (scenario names of the systems' leaderboard; default all)",
    )
    p.add_argument(
        "--readme",
        metavar="FILE",
        help="rewrite the generated leaderboard section of FILE (docs/robustness.md)",
    )
    p.add_argument(
        "--quick", action="store_true", help="the first run of each kind: a check, not a score"
    )
    p.add_argument("--details", action="store_true", help="also list every failed run")
    _add_backend_options(p, chunk=False)
    p.add_argument("-q", "--quiet", action="store_true")
    p.set_defaults(func=cmd_leaderboard)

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
