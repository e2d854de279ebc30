"""The other offline commands: ``compare-engines``, ``systems-table``, ``params-table``,
``report``, ``reproduce``, ``benchmark``, ``scenarios``.

Each handler imports what it uses inside it, so ``ums-control --help`` loads neither
matplotlib nor the bag readers; ``--readme FILE`` rewrites the generated section of a
docs page.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..config import ConfigError, available_scenarios, load_scenario
from .common import EXIT_OK, one_sample, write_json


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
