"""The ROS 2 sub-commands of ``ums-control``: ``run``, ``replay``, ``reobserve``, ``demo``.

:data:`ROS_COMMANDS` lists ``(name, register)`` pairs; :mod:`.main` calls
``register(subparsers, name)`` for each. Heavy modules (rclpy, the launcher, the
report) are imported inside the handlers, so ``ums-control --help`` and the
offline commands never load ROS.

The commands' work is done below the command line: ``run`` by
:func:`ums_control.system.launcher.run_system`, ``demo`` by
:func:`ums_control.system.demo.run_demo`, ``replay`` by
:func:`ums_control.ros.replay.replay_bag`, ``reobserve`` by
:func:`ums_control.analysis.reobserve.reobserve`; here are their arguments and what
they print.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from . import args as num

# --------------------------------------------------------------------------- run


def _register_run(sub: Any, name: str) -> None:
    p = sub.add_parser(
        name,
        help="run a scenario through the ROS 2 nodes (separate processes) into a bag",
        description="Start plant, observer (FJM), controller and recorder as separate "
        "processes on a private ROS domain (localhost discovery), run for the duration, "
        "stop them in order and print the bag path.",
    )
    add_run_arguments(p)
    p.set_defaults(func=cmd_run)


def add_run_arguments(p: Any) -> None:
    """Arguments of ``ums-control run``."""
    p.add_argument("scenario", help="scenario name in config/ or a path to a YAML file")
    from ..system.nodes import MODES

    p.add_argument("--mode", choices=MODES, help="default: the scenario's plant.mode")
    p.add_argument("--duration", type=num.duration, help="simulated time T [s]")
    p.add_argument("--bag", help="bag directory to create (default bags/<scenario>_<time>)")
    p.add_argument("--json", help="write the metrics of the recorded run to FILE (- = stdout)")
    p.add_argument("--disturbance", choices=("none", "nominal", "uniform"))
    p.add_argument("--seed", type=num.seed, help="seed of the uniform disturbance")
    p.add_argument("--namespace", default="", help="namespace of every node (e.g. robot1)")
    p.add_argument(
        "--domain-id",
        type=num.domain_id,
        help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else random in 100..232)",
    )
    p.add_argument(
        "--executor",
        choices=("events", "single"),
        default="events",
        help="executor of every node (default events)",
    )
    p.add_argument(
        "--realtime-priority",
        type=num.priority_or_off,
        metavar="N",
        help="SCHED_FIFO priority 1-99 of plant, observer and controller (realtime mode; 0 off; "
        "needs CAP_SYS_NICE or an rtprio limit)",
    )
    p.add_argument(
        "--compose",
        action="store_true",
        help="plant, observer and controller in one process (the recorder in its own; same "
        "bag); default: one process per node",
    )
    p.add_argument(
        "--fuse",
        action="store_true",
        help="observer and controller in one process, the estimate handed to the controller "
        "by a function call (still published; same bag): two hops per sample instead of three",
    )
    p.add_argument(
        "--cpus",
        type=num.cpu_list,
        default=(),
        metavar="LIST",
        help="CPU affinity of plant, observer and controller, e.g. 1 or 0,1 (default: all)",
    )
    p.add_argument(
        "--recorder-cpus",
        type=num.cpu_list,
        default=(),
        metavar="LIST",
        help="CPU affinity of the recorder (default: all)",
    )
    p.add_argument(
        "--nice",
        type=num.niceness,
        default=0,
        metavar="N",
        help="niceness -20..19 of plant, observer and controller (default scheduler; below 0 "
        "needs CAP_SYS_NICE or a nice limit; default 0)",
    )
    p.add_argument(
        "--recorder-nice",
        type=num.niceness,
        default=0,
        metavar="N",
        help="niceness -20..19 of the recorder (10: the loop first; default 0)",
    )
    p.add_argument("--keep-logs", action="store_true", help="keep the node logs of a clean run")
    p.add_argument("--timeout", type=num.duration, help="wall-time limit [s]")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")


def cmd_run(args: Any) -> int:
    """``ums-control run``."""
    from ..config import load_scenario
    from ..system.launcher import run_system

    if args.duration is not None:  # refused before any node starts (exit 2)
        sf = load_scenario(args.scenario)
        num.at_least_one_sample(
            str(sf.path), "--duration", args.duration, None, sf.scenario.run.dt
        )
    res = run_system(
        args.scenario,
        mode=args.mode,
        duration=args.duration,
        bag=args.bag,
        json_path=args.json,
        disturbance=args.disturbance,
        seed=args.seed,
        namespace=args.namespace,
        domain_id=args.domain_id,
        progress=False if args.quiet else None,
        keep_logs=args.keep_logs,
        wall_timeout=args.timeout,
        executor=args.executor,
        realtime_priority=args.realtime_priority,
        compose=args.compose,
        fuse=args.fuse,
        cpus=args.cpus,
        recorder_cpus=args.recorder_cpus,
        loop_nice=args.nice,
        recorder_nice=args.recorder_nice,
    )
    out = sys.stderr if args.json == "-" else sys.stdout  # keep stdout pure JSON then
    print(f"bag: {res.bag}", file=out)
    if res.json_path is not None:
        print(f"metrics: {res.json_path}", file=out)
    return res.exit_code


# --------------------------------------------------------------------------- replay


def _register_replay(sub: Any, name: str) -> None:
    p = sub.add_parser(
        name,
        help="republish a bag with its recorded timing (like ros2 bag play)",
        description="Republish a bag's messages (raw bytes, their recorded types) with "
        "their relative timing scaled by --rate.",
    )
    add_replay_arguments(p)
    p.set_defaults(func=cmd_replay)


# --------------------------------------------------------------------------- reobserve


def _register_reobserve(sub: Any, name: str) -> None:
    p = sub.add_parser(
        name,
        help="re-run another scenario's FJM observer on a bag's measurements",
        description="Run the observer of --scenario offline on the bag's joint_states "
        "and efforts; compare with the recorded estimates and the ground truth.",
    )
    add_reobserve_arguments(p)
    p.set_defaults(func=cmd_reobserve)


def add_replay_arguments(p: Any) -> None:
    """Arguments of ``ums-control replay``."""
    p.add_argument("bag", help="bag directory")
    p.add_argument("--rate", type=num.speed, default=1.0, help="playback speed (default 1)")
    p.add_argument("--loop", action="store_true", help="start over at the end")
    p.add_argument("--topics", nargs="+", help="only these topics")
    p.add_argument("--clock", action="store_true", help="publish /clock from the bag time")
    p.add_argument("--clock-rate", type=num.rate, default=100.0, help="/clock rate [Hz]")
    p.add_argument("--namespace", help="replace the recorded namespace")
    p.add_argument("--delay", type=num.wait, default=0.5, help="seconds before the first message")
    p.add_argument("--wait-for", nargs="*", default=[], help="topics that need a subscriber")
    p.add_argument(
        "--domain-id", type=num.domain_id, help="ROS_DOMAIN_ID (default: the environment's)"
    )


def cmd_replay(args: Any) -> int:
    """``ums-control replay``."""
    from ..bag import BagError
    from ..ros.replay import ACK_TIMEOUT, replay_bag

    if args.domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    try:
        res = replay_bag(
            args.bag,
            rate=args.rate,
            loop=args.loop,
            topics=args.topics,
            clock=args.clock,
            clock_rate=args.clock_rate,
            namespace=args.namespace,
            delay=args.delay,
            wait_for=args.wait_for,
        )
    except (BagError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for reason in res.incomplete:
        print(f"incomplete: {args.bag}: {reason}", file=sys.stderr)
    if res.unacknowledged:
        print(
            f"warning: not every reader acknowledged {', '.join(res.unacknowledged)} "
            f"within {ACK_TIMEOUT:g} s of the last message (a slow reader may have lost "
            "the end)",
            file=sys.stderr,
        )
    counts = ", ".join(f"{k}: {v}" for k, v in sorted(res.counts.items()))
    print(
        f"replayed {res.messages} messages ({counts}) in {res.wall_time:.2f} s, "
        f"{res.loops} pass(es), max lag {res.max_lag * 1e3:.1f} ms, "
        f"paused {sum(s for _, s in res.shifts):.2f} s"
    )
    return 130 if res.interrupted else 0


def add_reobserve_arguments(p: Any) -> None:
    """Arguments of ``ums-control reobserve``."""
    p.add_argument("bag", help="FJM bag directory")
    p.add_argument("--scenario", required=True, help="scenario whose observer to run")
    p.add_argument("--out", help="write t, the new and recorded estimates, the truth to FILE.npz")
    p.add_argument("--json", help="write the RMS comparison to FILE (- for stdout)")


def cmd_reobserve(args: Any) -> int:
    """``ums-control reobserve``."""
    import json

    import numpy as np

    from ..analysis.reobserve import STATE_LABELS, reobserve
    from ..bag import BagError
    from ..bag.errors import BagSignalsError

    try:
        res = reobserve(args.bag, args.scenario)
    except (BagSignalsError, BagError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for reason in res.incomplete:
        print(f"incomplete: {args.bag}: {reason}", file=sys.stderr)
    print(
        f"observer of {res.observer_scenario} ({res.observer['kind']}) on {res.samples} samples "
        f"of {args.bag} (recorded with {res.bag_scenario}); RMS per state:"
    )
    print(res.table())
    if args.out:
        arrays: dict[str, Any] = {"t": res.t}
        for i, name in enumerate(STATE_LABELS):
            arrays[f"{name}_hat"] = res.estimate[:, i]
            if res.recorded is not None:
                arrays[f"{name}_hat_recorded"] = res.recorded[:, i]
            if res.truth is not None:
                arrays[name] = res.truth[:, i]
        arrays["meta"] = np.array(json.dumps(res.as_json()))
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(args.out, **arrays)
        print(f"estimates: {args.out}")
    if args.json:
        text = json.dumps(res.as_json(), indent=2, allow_nan=False)
        if args.json == "-":
            print(text)
        else:
            Path(args.json).parent.mkdir(parents=True, exist_ok=True)
            Path(args.json).write_text(text + "\n", encoding="utf-8")
    return 0


# --------------------------------------------------------------------------- demo


def _register_demo(sub: Any, name: str) -> None:
    from ..system.demo import DEMOS

    p = sub.add_parser(
        name,
        help="FJM or USV comparison through the ROS 2 nodes: bags, figures, table",
        description="Run the demo scenarios through the ROS nodes in lock-step, record "
        "a bag each under OUT/bags/, and write the report (metrics.json, table.md, "
        "figures, report.md) into OUT.",
    )
    p.add_argument("system", choices=sorted(DEMOS), help="fjm (30 s runs) or usv (100 s runs)")
    p.add_argument("--out", default=None, help="output directory (default out/demo-<system>)")
    p.add_argument("--duration", type=num.duration, help="override the demo duration [s]")
    p.add_argument(
        "--domain-id", type=num.domain_id, help="ROS_DOMAIN_ID (default: private, random)"
    )
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bars")
    p.add_argument(
        "--compose",
        action="store_true",
        help="the three nodes in one process (as run --compose): the same bags, faster",
    )
    p.set_defaults(func=_cmd_demo)


def _cmd_demo(args: argparse.Namespace) -> int:
    from ..system.demo import run_demo

    return run_demo(
        args.system,
        args.out,
        duration=args.duration,
        domain_id=args.domain_id,
        quiet=args.quiet,
        compose=args.compose,
    )


ROS_COMMANDS: list[tuple[str, Callable[[Any, str], None]]] = [
    ("run", _register_run),
    ("replay", _register_replay),
    ("reobserve", _register_reobserve),
    ("demo", _register_demo),
]
"""``(name, register(subparsers, name))`` of every ROS sub-command."""

__all__ = [
    "ROS_COMMANDS",
    "add_reobserve_arguments",
    "add_replay_arguments",
    "add_run_arguments",
    "cmd_reobserve",
    "cmd_replay",
    "cmd_run",
]
