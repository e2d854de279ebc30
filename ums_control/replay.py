"""``ums-control replay`` and ``ums-control reobserve``: a recorded run, played or re-estimated.

:func:`replay_bag` republishes a bag's messages like ``ros2 bag play``: the raw CDR
bytes as recorded (rclpy publishers accept serialized ``bytes``, so a subscriber
receives them byte for byte), each on a publisher of its recorded type, with the
bag's relative timing (log times, i.e. sample times for bags of our recorder)
scaled by ``rate``. ``--clock`` publishes ``/clock`` from the bag time (at
``clock_rate`` Hz, in place of a recorded ``/clock``); ``--namespace`` moves the
system's relative topics (``/diagnostics`` and ``/clock`` stay absolute).

:func:`reobserve` re-runs an FJM observer offline (the core's
:func:`~ums_control.core.simulate.run_observer`, the discrete scheme of SPEC §3) on
a bag's recorded measurements (``joint_states`` position) and efforts (the effort
field of sample k+1 is u_k), with the observer of another scenario, and compares
the new estimates with the bag's estimates and, when recorded, with the ground
truth (RMS per state). With the bag's own scenario the new estimates equal the
recorded ones exactly.
"""

# mypy: disable-error-code="no-untyped-call"
from __future__ import annotations

import contextlib
import json
import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import interface as itf
from .bagio import BagCheck, BagError, check_bag, read_messages
from .config import load_scenario

__all__ = [
    "ReobserveResult",
    "ReplayResult",
    "add_reobserve_arguments",
    "add_replay_arguments",
    "cmd_reobserve",
    "cmd_replay",
    "map_topic",
    "reobserve",
    "replay_bag",
]


# --------------------------------------------------------------------------- replay


@dataclass
class ReplayResult:
    """What :func:`replay_bag` published."""

    messages: int = 0
    loops: int = 0
    wall_time: float = 0.0
    counts: dict[str, int] = field(default_factory=dict)
    max_lag: float = 0.0
    """Largest delay of a publication behind its scheduled time [s]."""
    interrupted: bool = False
    incomplete: tuple[str, ...] = ()
    """Why the bag holds less than its run (:attr:`~ums_control.bagio.BagCheck.incomplete`)."""


def _namespace_of_bag(params: Mapping[str, Any]) -> str:
    run = params.get("run")
    ns = str(run.get("namespace", "/")) if isinstance(run, Mapping) else "/"
    return ns.rstrip("/")


def map_topic(topic: str, recorded_ns: str, namespace: str | None, model: str | None) -> str:
    """The replay name of a recorded topic (``namespace`` replaces the recorded one).

    Only the system's relative topics move (``joint_states`` …); absolute ones
    (``/clock``, ``/diagnostics``) and unknown topics keep their names.
    """
    if namespace is None:
        return topic
    rels = [t for t in itf.topics_for(model) if not t.startswith("/")] if model else []
    prefix = recorded_ns.rstrip("/")
    if prefix:  # a namespaced system records its own clock, /<ns>/clock
        rels.append(itf.TOPIC_CLOCK.lstrip("/"))
    for rel in rels:
        if topic == f"{prefix}/{rel}":
            ns = namespace.strip().strip("/")
            return f"/{ns}/{rel}" if ns else f"/{rel}"
    return topic


def _wanted(topic: str, selected: Sequence[str] | None, recorded_ns: str) -> bool:
    if not selected:
        return True
    for s in selected:
        if s == topic:
            return True
        if not s.startswith("/") and topic == f"{recorded_ns}/{s}":
            return True
    return False


PRELOAD_MAX = 2_000_000
"""Bags with up to this many (selected) messages are read into memory before playing."""


def _messages(
    check: BagCheck, topics: Sequence[str], preload: list[tuple[str, int, bytes]] | None
) -> Any:
    """(topic, log time, raw bytes) in log-time order, from memory or streamed."""
    if preload is not None:
        return iter(preload)
    messages = read_messages(check.path, topics, checked=check)
    return ((m.topic, m.timestamp_ns, m.rawdata) for m in messages)


def replay_bag(
    bag: str | Path,
    *,
    rate: float = 1.0,
    loop: bool = False,
    topics: Sequence[str] | None = None,
    clock: bool = False,
    clock_rate: float = 100.0,
    namespace: str | None = None,
    delay: float = 0.5,
    wait_for: Sequence[str] = (),
    wait_timeout: float = 10.0,
    qos_depth: int = 1000,
    max_loops: int | None = None,
    context: Any = None,
    on_start: Callable[[], None] | None = None,
) -> ReplayResult:
    """Publish a bag's messages with their recorded relative timing.

    Parameters
    ----------
    bag : path
        Bag directory.
    rate : float
        Playback speed (2 = twice as fast).
    loop : bool
        Start over at the end (until interrupted, or ``max_loops``).
    topics : sequence of str, optional
        Only these topics (recorded names, or names relative to the recorded
        namespace).
    clock : bool
        Publish ``/clock`` with the bag time at ``clock_rate`` Hz (a recorded
        ``/clock`` is then not replayed); for a namespaced system ``/<ns>/clock``.
    namespace : str, optional
        Replace the recorded namespace of the system's relative topics (and of its
        ``/<ns>/clock``).
    delay : float
        Seconds between creating the publishers and the first message (discovery).
    wait_for : sequence of str
        Topics (replay names) that must have a matched subscriber before starting
        (up to ``wait_timeout`` s).
    qos_depth : int
        Reliable keep-last depth of the publishers.
    context : rclpy Context, optional
        An initialised context to use (default: init/shutdown the default one).
    on_start : callable, optional
        Called right before the first message.

    Raises
    ------
    BagError
        Unreadable bag.
    ValueError
        Non-positive rate.
    """
    if not (rate > 0.0 and math.isfinite(rate)):
        raise ValueError(f"rate must be positive, got {rate}")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    path = Path(bag)
    check = check_bag(path)  # CRCs and counts verified once, for every pass
    counts = check.counts
    try:
        params = check.parameters()
    except BagError:
        params = {}
    model = params.get("model") if params.get("model") in ("fjm", "usv") else None
    rec_ns = _namespace_of_bag(params)
    types: dict[str, str] = {}
    with contextlib.suppress(Exception):
        from rosbags.highlevel import AnyReader

        with AnyReader([path]) as reader:
            for c in reader.connections:
                types[c.topic] = c.msgtype
    chosen = [t for t in counts if _wanted(t, topics, rec_ns) and counts[t] > 0]
    recorded_clocks = {itf.TOPIC_CLOCK, f"{rec_ns}{itf.TOPIC_CLOCK}"}
    if clock:
        chosen = [t for t in chosen if t not in recorded_clocks]
    # /clock of the replayed system: under a namespace its own (as the launcher remaps it)
    eff_ns = namespace.strip().strip("/") if namespace is not None else rec_ns.strip("/")
    clock_topic = f"/{eff_ns}{itf.TOPIC_CLOCK}" if eff_ns else itf.TOPIC_CLOCK
    if topics and not chosen:
        raise ValueError(f"{path}: none of the topics {list(topics)} is in the bag")

    import rclpy
    from rclpy.context import Context
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions

    from .ros.recorder_node import message_class

    own = context is None
    if own:
        context = Context()
        rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("ums_replay", context=context, start_parameter_services=False)
    result = ReplayResult(incomplete=check.incomplete)
    t_begin = time.monotonic()
    try:
        qos = QoSProfile(
            reliability=ReliabilityPolicy.RELIABLE,
            history=HistoryPolicy.KEEP_LAST,
            depth=int(qos_depth),
            durability=DurabilityPolicy.VOLATILE,
        )
        pubs: dict[str, Any] = {}
        for t in chosen:
            name = map_topic(t, rec_ns, namespace, model)
            pubs[t] = node.create_publisher(message_class(types[t]), name, qos)
            result.counts[name] = 0
        clock_pub = None
        clock_msg: Any = None
        if clock:
            from rosgraph_msgs.msg import Clock as ClockMsg

            clock_pub = node.create_publisher(ClockMsg, clock_topic, qos)
            clock_msg = ClockMsg()
        names = {t: map_topic(t, rec_ns, namespace, model) for t in chosen}
        by_name = {names[t]: pubs[t] for t in chosen}
        if clock_pub is not None:
            by_name[clock_topic] = clock_pub
        deadline = time.monotonic() + wait_timeout
        for w in wait_for:
            pub = by_name.get(w) or by_name.get(f"{rec_ns}/{w}")
            if pub is None:
                continue
            while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
                time.sleep(0.01)
        if delay > 0:
            time.sleep(delay)
        if on_start is not None:
            on_start()
        clock_period = 1.0 / clock_rate if clock_rate > 0 else 0.0
        total = sum(counts[t] for t in chosen)
        preload: list[tuple[str, int, bytes]] | None = None
        if total <= PRELOAD_MAX:  # read before playing: no file I/O between messages
            preload = sorted(_messages(check, chosen, None), key=lambda x: x[1])
        while True:
            t0_wall = time.monotonic()
            t0_bag: int | None = None
            next_clock = t0_wall
            for topic, stamp, raw in _messages(check, chosen, preload):
                if t0_bag is None:  # the clock starts at the first message, not at the open
                    t0_bag = stamp
                    t0_wall = next_clock = time.monotonic()
                target = t0_wall + (stamp - t0_bag) * 1e-9 / rate
                while True:
                    now = time.monotonic()
                    if clock_pub is not None and now >= next_clock:
                        bag_ns = t0_bag + int((now - t0_wall) * rate * 1e9)
                        clock_msg.clock.sec, clock_msg.clock.nanosec = divmod(
                            min(bag_ns, stamp), itf.NS_PER_S
                        )
                        clock_pub.publish(clock_msg)
                        next_clock += clock_period
                    wait = target - now
                    if wait <= 0:
                        break
                    if clock_pub is not None:
                        wait = min(wait, max(0.0, next_clock - now))
                    if wait > 0.002:
                        time.sleep(wait - 0.001)
                    elif wait > 0:
                        time.sleep(0)
                lag = time.monotonic() - target
                if lag > result.max_lag:
                    result.max_lag = lag
                pubs[topic].publish(raw)
                result.counts[names[topic]] += 1
                result.messages += 1
            result.loops += 1
            if not loop or (max_loops is not None and result.loops >= max_loops):
                break
    except KeyboardInterrupt:
        result.interrupted = True
    finally:
        result.wall_time = time.monotonic() - t_begin
        # give reliable writers a moment to deliver the last samples
        with contextlib.suppress(Exception):
            time.sleep(0.2)
        node.destroy_node()
        if own:
            with contextlib.suppress(Exception):
                rclpy.shutdown(context=context)
    return result


def add_replay_arguments(p: Any) -> None:
    """Arguments of ``ums-control replay``."""
    p.add_argument("bag", help="bag directory")
    p.add_argument("--rate", type=float, default=1.0, help="playback speed (default 1)")
    p.add_argument("--loop", action="store_true", help="start over at the end")
    p.add_argument("--topics", nargs="+", help="only these topics")
    p.add_argument("--clock", action="store_true", help="publish /clock from the bag time")
    p.add_argument("--clock-rate", type=float, default=100.0, help="/clock rate [Hz]")
    p.add_argument("--namespace", help="replace the recorded namespace")
    p.add_argument("--delay", type=float, default=0.5, help="seconds before the first message")
    p.add_argument("--wait-for", nargs="*", default=[], help="topics that need a subscriber")
    p.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID (default: the environment's)")


def cmd_replay(args: Any) -> int:
    """``ums-control replay``."""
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
    counts = ", ".join(f"{k}: {v}" for k, v in sorted(res.counts.items()))
    print(
        f"replayed {res.messages} messages ({counts}) in {res.wall_time:.2f} s, "
        f"{res.loops} pass(es), max lag {res.max_lag * 1e3:.1f} ms"
    )
    return 130 if res.interrupted else 0


# --------------------------------------------------------------------------- reobserve

STATE_LABELS = ("q_m", "dq_m", "q_l", "dq_l")


@dataclass
class ReobserveResult:
    """Estimates of a re-run observer and their comparisons (RMS per state)."""

    t: np.ndarray[Any, Any]
    estimate: np.ndarray[Any, Any]
    recorded: np.ndarray[Any, Any] | None
    truth: np.ndarray[Any, Any] | None
    rms_vs_recorded: list[float] | None
    rms_new_error: list[float] | None
    rms_recorded_error: list[float] | None
    bag_scenario: str
    observer_scenario: str
    observer: dict[str, Any]
    samples: int
    incomplete: list[str] = field(default_factory=list)
    """Why the bag's run, or the part of it the observer ran on, is incomplete."""

    def table(self) -> str:
        """A small text table of the RMS values."""
        head = f"{'state':<7} {'new - recorded':>15} {'truth - new':>13} {'truth - recorded':>17}"
        lines = [head, "-" * len(head)]

        def cell(v: list[float] | None, i: int, w: int) -> str:
            return f"{v[i]:>{w}.4g}" if v is not None else f"{'—':>{w}}"

        for i, name in enumerate(STATE_LABELS):
            lines.append(
                f"{name:<7} {cell(self.rms_vs_recorded, i, 15)} {cell(self.rms_new_error, i, 13)}"
                f" {cell(self.rms_recorded_error, i, 17)}"
            )
        return "\n".join(lines)

    def as_json(self) -> dict[str, Any]:
        """JSON-ready summary."""
        from .report import jsonable

        out: dict[str, Any] = jsonable(
            {
                "bag_scenario": self.bag_scenario,
                "observer_scenario": self.observer_scenario,
                "observer": self.observer,
                "samples": self.samples,
                "incomplete": self.incomplete,
                "states": list(STATE_LABELS),
                "rms_new_minus_recorded": self.rms_vs_recorded,
                "rms_truth_minus_new": self.rms_new_error,
                "rms_truth_minus_recorded": self.rms_recorded_error,
            }
        )
        return out


def _rms(a: np.ndarray[Any, Any]) -> list[float]:
    return [float(x) for x in np.sqrt(np.nanmean(a * a, axis=0))]


def reobserve(bag: str | Path, scenario: str | Path) -> ReobserveResult:
    """Re-run ``scenario``'s observer on a bag's measurements (module docstring).

    Raises
    ------
    BagSignalsError, ConfigError
        Not an FJM bag / scenario, or nothing usable recorded.
    """
    import dataclasses

    from .bag_signals import BagSignalsError, measurements_from_bag
    from .core.scenario import FJMScenario
    from .core.simulate import run_observer

    meas = measurements_from_bag(bag)
    sf = load_scenario(scenario)
    scn = sf.scenario
    if not isinstance(scn, FJMScenario):
        raise BagSignalsError(f"{sf.path}: reobserve needs an FJM scenario (this one is USV)")
    n = len(meas.t)
    incomplete = list(meas.incomplete)
    # usable prefix: y finite for k < n and u finite for k < n - 1
    bad = ~(np.isfinite(meas.y1) & np.isfinite(meas.y3))
    bad[:-1] |= ~np.isfinite(meas.u[:-1])
    if bad.any():
        n = int(np.argmax(bad))
        incomplete.append(
            f"observer run on the first {n} of {len(meas.t)} samples (sample {n} lacks "
            "a measurement or an effort)"
        )
    if n < 2:
        raise BagSignalsError(f"{bag}: fewer than two usable samples")
    u = np.nan_to_num(meas.u[:n]).tolist()
    y1, y3 = meas.y1[:n].tolist(), meas.y3[:n].tolist()
    dt = float(meas.scenario.scenario.run.dt)  # the bag's sampling
    est = run_observer(
        y1, y3, u, dt, scn.observer, scn.params, [float(v) for v in scn.initial_estimate]
    )
    rec = meas.estimate[:n] if meas.estimate is not None else None
    truth = meas.truth[:n] if meas.truth is not None else None
    return ReobserveResult(
        t=meas.t[:n],
        estimate=est,
        recorded=rec,
        truth=truth,
        rms_vs_recorded=_rms(est - rec) if rec is not None else None,
        rms_new_error=_rms(truth - est) if truth is not None else None,
        rms_recorded_error=_rms(truth - rec) if truth is not None and rec is not None else None,
        bag_scenario=meas.scenario.name,
        observer_scenario=sf.name,
        observer=dataclasses.asdict(scn.observer),
        samples=n,
        incomplete=incomplete,
    )


def add_reobserve_arguments(p: Any) -> None:
    """Arguments of ``ums-control reobserve``."""
    p.add_argument("bag", help="FJM bag directory")
    p.add_argument("--scenario", required=True, help="scenario whose observer to run")
    p.add_argument("--out", help="write t, the new and recorded estimates, the truth to FILE.npz")
    p.add_argument("--json", help="write the RMS comparison to FILE (- for stdout)")


def cmd_reobserve(args: Any) -> int:
    """``ums-control reobserve``."""
    from .bag_signals import BagSignalsError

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
