"""The study commands of ``ums-control``: ``tune``, ``montecarlo``, ``sweep``, ``robustness``,
``leaderboard``, ``torque-bound``, ``region`` (tasks on dask.distributed or in process).

Their arguments are declared in :mod:`.main`; here is what each runs and prints.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from ..config import ConfigError, load_scenario
from .common import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_OK,
    fmt,
    one_sample,
    warn,
    write_json,
)

# --------------------------------------------------------------------------- tune


def cmd_tune(args: argparse.Namespace) -> int:
    """``ums-control tune``: CMA-ES over controller and observer gains, worst case."""
    from ..studies.tune import tune
    from ..studies.tune_outputs import WorseThanStartError, render, write_outputs

    sf = load_scenario(args.scenario)
    one_sample(sf, args, "--screen-duration", "--duration")
    warn(sf.warnings)
    if args.evaluate:
        from ..studies.tune import evaluate
        from ..studies.tune_outputs import render_evaluation

        with _backend(args) as backend:
            ev, duration = evaluate(
                sf, backend=backend, duration=args.duration, conditions=args.condition,
                seeds=args.seeds, chunk=args.chunk,
            )  # fmt: skip
        print(render_evaluation(sf, ev, duration, _command_line()), end="")
        return EXIT_OK
    with _backend(args) as backend:
        result = tune(
            sf,
            backend=backend,
            generations=args.generations,
            popsize=args.popsize,
            seed=args.seed,
            sigma0=args.sigma0,
            screen_duration=args.screen_duration,
            duration=args.duration,
            screen_seeds=args.screen_seeds,
            seeds=args.seeds,
            confirm=args.confirm,
            chunk=args.chunk,
            progress=not args.quiet,
            prune_first_command=args.prune_first_command,
            hard=args.hard,
            conditions=args.condition,
        )
    stop = EXIT_INTERRUPTED if result.interrupted else EXIT_OK
    try:
        paths = write_outputs(
            sf, result, out=args.out, write=args.write, command=_command_line(), force=args.force
        )
    except WorseThanStartError as exc:  # tune.json is written, the parameter file is not
        print(render(result), end="")
        if args.out:
            print(f"written: {Path(args.out) / 'tune.json'}")
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_INTERRUPTED if result.interrupted else EXIT_FAILED
    print(render(result), end="")
    for p in paths:
        print(f"written: {p}")
    if result.worse_than_start:
        what = f"written with --force to {args.write}" if args.write else "not written"
        print(f"warning: the tuned gains are worse than the start's ({what})", file=sys.stderr)
    return stop


# --------------------------------------------------------------------------- studies


def _backend(args: argparse.Namespace) -> Any:
    from ..studies import Backend

    return Backend(workers=args.workers, scheduler=args.scheduler)


def _command_line() -> str:
    import shlex

    return "ums-control " + " ".join(shlex.quote(a) for a in sys.argv[1:])


def _finish_study(args: argparse.Namespace, result: Any) -> int:
    from ..studies.metric_names import metric_label
    from ..studies.outputs import write_study
    from ..studies.study import main_metric

    paths = write_study(
        result,
        args.out,
        command=_command_line(),
        figures=not args.no_figures,
        metrics=tuple(args.metric or ()),
    )
    summary = result.summary()
    if not args.quiet:
        n, done = result.finished.size, int(result.finished.sum())
        print(
            f"{result.kind} {result.scenario}: {done}/{n} runs in {result.meta['elapsed_s']:.1f} s"
            f" on {result.meta['backend']} ({result.meta['seed_samples_per_s']:,.0f} samples/s)"
        )
        keys = list(dict.fromkeys([main_metric(result.model), *(args.metric or ())]))
        for key in keys:
            s = summary[key]
            label = metric_label(key, result.meta.get("metric_axes"))
            print(
                f"  {label}: p50 {fmt(s['p50'])}, p95 {fmt(s['p95'])}, worst {fmt(s['worst'])}"
                f" ({s['not_finite']} not finite)"
            )
        print(
            f"written: {', '.join(str(p) for p in paths[:4])}" + (" ..." if len(paths) > 4 else "")
        )
    if result.interrupted:
        print(
            f"interrupted: wrote the {int(result.finished.sum())} finished runs", file=sys.stderr
        )
        return 130
    return 0


def cmd_montecarlo(args: argparse.Namespace) -> int:
    """``ums-control montecarlo``: one run per seed, drawn model errors, streamed metrics."""
    from ..studies import montecarlo, parse_variations

    sf = load_scenario(args.scenario)
    one_sample(sf, args, "--duration")
    warn(sf.warnings)
    variations = parse_variations(sf, args.vary or [])
    with _backend(args) as backend:
        result = montecarlo(
            sf,
            range(args.seed_start, args.seed_start + args.seeds),
            variations=variations,
            design_seed=args.design_seed,
            duration=args.duration,
            disturbance=args.disturbance,
            backend=backend,
            chunk=args.chunk,
            progress=not args.quiet,
            keep_runs=args.keep_runs,
            worst_by=args.worst_by,
        )
    return _finish_study(args, result)


def cmd_sweep(args: argparse.Namespace) -> int:
    """``ums-control sweep``: a grid, random or Latin-hypercube design over --vary keys."""
    from ..studies import parse_variations, sweep

    sf = load_scenario(args.scenario)
    one_sample(sf, args, "--duration")
    warn(sf.warnings)
    variations = parse_variations(sf, args.vary or [])
    with _backend(args) as backend:
        result = sweep(
            sf,
            variations,
            kind=args.design,
            points=args.points,
            samples=args.samples,
            seeds=range(args.seed_start, args.seed_start + args.seeds),
            design_seed=args.design_seed,
            duration=args.duration,
            disturbance=args.disturbance,
            backend=backend,
            chunk=args.chunk,
            progress=not args.quiet,
            keep_runs=args.keep_runs,
            worst_by=args.worst_by,
        )
    return _finish_study(args, result)


def cmd_robustness(args: argparse.Namespace) -> int:
    """``ums-control robustness``: the robustness table of ``docs/studies.md``, measured."""
    from ..studies.robustness import main

    return main(args)


def cmd_leaderboard(args: argparse.Namespace) -> int:
    """``ums-control leaderboard``: the robustness score table of ``docs/robustness.md``."""
    from ..studies import leaderboard as lb
    from ..studies.engine import Backend

    rows = lb.select(args.rows)
    if args.readme:  # refused before the run, which takes minutes
        if args.quick or args.rows:
            raise ValueError("leaderboard --readme writes the full table: no --quick, no rows")
        from ..analysis.sections import check_section

        check_section(args.readme, lb.BEGIN, lb.END)
    with Backend(workers=args.workers, scheduler=args.scheduler) as be:
        where = be.describe()
        if not args.quiet:
            print(f"leaderboard: {len(rows)} rows on {where}", file=sys.stderr)
        before = os.getloadavg()[0]
        scores, wall = lb.run(be, rows, progress=not args.quiet, quick=args.quick)
        load = f", 1-min load average {before:.1f} before and {os.getloadavg()[0]:.1f} after"
    text = lb.render(scores, lb.inputs_digest(rows), wall, where, load)
    print(text)
    if args.details:
        print(lb.details(scores))
    if args.readme:
        from ..analysis.sections import update_section

        update_section(args.readme, text, lb.BEGIN, lb.END)
        print(f"updated {args.readme}", file=sys.stderr)
    return EXIT_OK


def cmd_torque_bound(args: argparse.Namespace) -> int:
    """``ums-control torque-bound``: least peak torque meeting the FJM targets, per condition."""
    from ..core.scenario import FJMScenario
    from ..studies import torque_bound as tb
    from ..studies.engine import Backend

    sf = load_scenario(args.scenario)
    if not isinstance(sf.scenario, FJMScenario):
        raise ConfigError(f"{sf.path}: torque-bound needs an FJM scenario")
    if args.readme:  # checked before the run, which takes minutes
        from ..analysis.sections import check_section

        check_section(args.readme, tb.BEGIN, tb.END)
    with Backend(workers=args.workers, scheduler=args.scheduler) as be:
        if not args.quiet:
            print(f"least-peak inputs on {be.describe()}", file=sys.stderr)
        names, res = tb.torque_bounds(sf.scenario, args.horizon, args.hold, be, not args.quiet)
    print(tb.heading(args.scenario, args.horizon, args.hold) + "\n")
    print(tb.render(names, res.results))
    if args.json:
        write_json(args.json, tb.jsonable(names, res.results))
    if args.readme and not res.interrupted:
        from ..analysis.sections import update_section

        text = tb.section(args.scenario, args.horizon, args.hold, names, res.results)
        update_section(args.readme, text, tb.BEGIN, tb.END)
        print(f"updated {args.readme}", file=sys.stderr)
    return 130 if res.interrupted else 0


def cmd_region(args: argparse.Namespace) -> int:
    """``ums-control region``: every gain set of the model-error region, run in the loop."""
    from ..core.scenario import FJMScenario
    from ..studies import region as rg
    from ..studies.engine import Backend

    sf = load_scenario(args.scenario)
    if not isinstance(sf.scenario, FJMScenario):
        raise ConfigError(f"{sf.path}: region needs an FJM scenario")
    one_sample(sf, args, "--duration")
    with Backend(workers=args.workers, scheduler=args.scheduler) as be:
        if not args.quiet:
            print(f"model-error region in the loop on {be.describe()}", file=sys.stderr)
        out = rg.region_in_loop(
            sf,
            args.peak,
            points=args.points,
            duration=args.duration,
            backend=be,
            chunk=args.chunk,
            progress=not args.quiet and sys.stderr.isatty(),
        )
    if args.json:
        write_json(args.json, out)
    if args.json != "-":
        print(rg.render_region_in_loop(out), end="")
    return 130 if out["interrupted"] else 0
