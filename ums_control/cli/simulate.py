"""``ums-control simulate``: one offline closed-loop run (docs/design.md §3).

With ``--reference`` the run follows a trajectory, setpoint or path file's commands,
stamped as the controller node stamps them, so a lock-step run receiving them equals
this run bit for bit (docs/design.md §1.4). ``check-gains --reference`` reads the same
file through :func:`_with_reference`.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from ..config import ConfigError, load_scenario
from . import args as num
from .common import EXIT_OK, fmt, warn, write_json


def cmd_simulate(args: argparse.Namespace) -> int:
    """``ums-control simulate``: one offline closed-loop run (docs/design.md §3)."""
    from ..analysis.run_json import metrics_json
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
