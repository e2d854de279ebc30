"""The ROS 2 sub-commands of ``ums-control``: ``run``, ``replay``, ``reobserve``, ``demo``.

:data:`ROS_COMMANDS` lists ``(name, register)`` pairs; :mod:`ums_control.cli` calls
``register(subparsers, name)`` for each. Heavy modules (rclpy, the launcher, the
report) are imported inside the handlers, so ``ums-control --help`` and the
offline commands never load ROS.

``demo fjm --out DIR``
    The paper's FJM baseline (``fjm_smo_hsmc``) and proposed scheme
    (``fjm_pbsmo_pbhsmc``) through the ROS nodes in lock-step, 30 s each; both bags
    under ``DIR/bags/``, then :func:`ums_control.report.report` of the two bags
    into ``DIR`` (``metrics.json``, ``table.md``, figures, ``report.md``), and a
    check that each bag's metrics equal the offline simulation of its scenario.
``demo usv --out DIR``
    ``usv_pbhsmc`` and ``usv_pbhsmc_sat`` the same way, 100 s each.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

DEMOS: dict[str, tuple[tuple[str, ...], float]] = {
    "fjm": (("fjm_smo_hsmc", "fjm_pbsmo_pbhsmc"), 30.0),
    "usv": (("usv_pbhsmc", "usv_pbhsmc_sat"), 100.0),
}
"""Demo name → (scenarios, duration [s])."""


# --------------------------------------------------------------------------- run


def _register_run(sub: Any, name: str) -> None:
    from .launcher import add_run_arguments

    p = sub.add_parser(
        name,
        help="run a scenario through the ROS 2 nodes (separate processes) into a bag",
        description="Start plant, observer (FJM), controller and recorder as separate "
        "processes on a private ROS domain (localhost discovery), run for the duration, "
        "stop them in order and print the bag path.",
    )
    add_run_arguments(p)
    p.set_defaults(func=_cmd_run)


def _cmd_run(args: argparse.Namespace) -> int:
    from .launcher import cmd_run

    return cmd_run(args)


# --------------------------------------------------------------------------- replay


def _register_replay(sub: Any, name: str) -> None:
    from .replay import add_replay_arguments

    p = sub.add_parser(
        name,
        help="republish a bag with its recorded timing (like ros2 bag play)",
        description="Republish a bag's messages (raw bytes, their recorded types) with "
        "their relative timing scaled by --rate.",
    )
    add_replay_arguments(p)
    p.set_defaults(func=_cmd_replay)


def _cmd_replay(args: argparse.Namespace) -> int:
    from .replay import cmd_replay

    return cmd_replay(args)


# --------------------------------------------------------------------------- reobserve


def _register_reobserve(sub: Any, name: str) -> None:
    from .replay import add_reobserve_arguments

    p = sub.add_parser(
        name,
        help="re-run another scenario's FJM observer on a bag's measurements",
        description="Run the observer of --scenario offline on the bag's joint_states "
        "and efforts; compare with the recorded estimates and the ground truth.",
    )
    add_reobserve_arguments(p)
    p.set_defaults(func=_cmd_reobserve)


def _cmd_reobserve(args: argparse.Namespace) -> int:
    from .replay import cmd_reobserve

    return cmd_reobserve(args)


# --------------------------------------------------------------------------- demo


def _register_demo(sub: Any, name: str) -> None:
    p = sub.add_parser(
        name,
        help="FJM or USV comparison through the ROS 2 nodes: bags, figures, table",
        description="Run the demo scenarios through the ROS nodes in lock-step, record "
        "a bag each under OUT/bags/, and write the report (metrics.json, table.md, "
        "figures, report.md) into OUT.",
    )
    p.add_argument("system", choices=sorted(DEMOS), help="fjm (30 s runs) or usv (100 s runs)")
    p.add_argument("--out", default=None, help="output directory (default out/demo-<system>)")
    p.add_argument("--duration", type=float, help="override the demo duration [s]")
    p.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID (default: private, random)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=_cmd_demo)


def _is_bag(path: Path) -> bool:
    return path.is_dir() and ((path / "metadata.yaml").is_file() or any(path.glob("*.mcap")))


def _offline_check(bag: Path, metrics: dict[str, Any]) -> str:
    """One line comparing a bag's metrics with the offline simulation of its scenario."""
    import math

    from .bag_signals import signals_from_bag
    from .config import load_scenario
    from .core.simulate import simulate
    from .report import metrics_json

    res = signals_from_bag(bag)
    sf = load_scenario(res.meta["scenario"])
    off = metrics_json(
        simulate(
            sf.scenario,
            duration=res.meta["duration"],
            disturbance=res.meta["disturbance"],
            seed=res.meta["seed"],
        )
    )
    worst = 0.0

    def walk(a: Any, b: Any) -> None:
        nonlocal worst
        if isinstance(a, list) and isinstance(b, list):
            for x, y in zip(a, b):
                walk(x, y)
        elif isinstance(a, (int, float)) and isinstance(b, (int, float)):
            if not isinstance(a, bool):
                d = abs(float(a) - float(b)) / max(abs(float(a)), abs(float(b)), 1e-300)
                worst = max(worst, d if math.isfinite(d) else math.inf)
        elif a != b:
            worst = math.inf

    for k in metrics:
        walk(metrics[k], off.get(k))
    verdict = "equal" if worst <= 1e-9 else "DIFFERENT"
    return f"{verdict} to the offline simulation (max relative difference {worst:.3g})"


def _cmd_demo(args: argparse.Namespace) -> int:
    from .launcher import EXIT_OK, run_system
    from .report import report

    scenarios, duration = DEMOS[args.system]
    if args.duration is not None:
        duration = float(args.duration)
    out = Path(args.out or f"out/demo-{args.system}").resolve()
    bags_dir = out / "bags"
    bags_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    bags: list[Path] = []
    for i, name in enumerate(scenarios):
        bag = bags_dir / name
        if bag.exists():
            if not _is_bag(bag):
                print(f"error: {bag} exists and is not a bag; not overwriting", file=sys.stderr)
                return 2
            print(f"replacing the previous demo bag {bag}", file=sys.stderr)
            shutil.rmtree(bag)
        print(
            f"[{i + 1}/{len(scenarios)}] {name}: {duration:g} s in lock-step through the ROS "
            "nodes",
            file=sys.stderr,
        )
        res = run_system(
            name,
            mode="lockstep",
            duration=duration,
            bag=bag,
            domain_id=args.domain_id,
            progress=False if args.quiet else None,
        )
        if res.exit_code != EXIT_OK:
            print(f"error: demo run {name} failed: {res.message}", file=sys.stderr)
            print(f"bag: {res.bag}")
            return res.exit_code
        size = sum(f.stat().st_size for f in res.bag.rglob("*") if f.is_file())
        print(
            f"  bag {res.bag} ({size / 1e6:.1f} MB, {sum(res.counts.values())} messages, "
            f"{res.wall_time:.1f} s wall)",
            file=sys.stderr,
        )
        bags.append(res.bag)
    rep = report(bags, out, labels=list(scenarios))
    for name, bag in zip(scenarios, bags):
        try:
            line = _offline_check(bag, rep.metrics[name])
        except Exception as exc:  # noqa: BLE001 - a check, never fatal
            line = f"offline comparison failed: {exc}"
        print(f"  {name}: bag metrics {line}", file=sys.stderr)
    print(f"demo done in {time.monotonic() - t0:.1f} s wall")
    for b in bags:
        print(f"bag: {b}")
    print(f"report: {rep.report_md}")
    print(f"output: {out}")
    return 0


ROS_COMMANDS: list[tuple[str, Callable[[Any, str], None]]] = [
    ("run", _register_run),
    ("replay", _register_replay),
    ("reobserve", _register_reobserve),
    ("demo", _register_demo),
]
"""``(name, register(subparsers, name))`` of every ROS sub-command."""

__all__ = ["DEMOS", "ROS_COMMANDS"]
