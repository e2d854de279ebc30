"""``ums-control replay``: a recorded run republished, like ``ros2 bag play``.

:func:`replay_bag` republishes a bag's messages: the raw CDR bytes as recorded
(rclpy publishers accept serialized ``bytes``, so a subscriber receives them byte for
byte), each on a publisher of its recorded type, with the bag's relative timing (log
times, i.e. sample times for bags of our recorder) scaled by ``rate``. ``--clock``
publishes ``/clock`` from the bag time (at ``clock_rate`` Hz, in place of a recorded
``/clock``); ``--namespace`` moves the system's relative topics (``/diagnostics`` and
``/clock`` stay absolute). The bag is read and verified by :mod:`ums_control.bag`;
rclpy is imported when the publishing starts.
"""

# mypy: disable-error-code="no-untyped-call"
from __future__ import annotations

import contextlib
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import interface as itf
from ..bag.check import BagCheck, check_bag
from ..bag.errors import BagError
from ..bag.reader import read_messages
from ..systems import registered, system_for
from .replay_pacing import Pacer

__all__ = ["PRELOAD_MAX", "ReplayResult", "map_topic", "replay_bag"]


@dataclass
class ReplayResult:
    """What :func:`replay_bag` published."""

    messages: int = 0
    loops: int = 0
    wall_time: float = 0.0
    counts: dict[str, int] = field(default_factory=dict)
    max_lag: float = 0.0
    """Largest delay of a publication behind its scheduled time [s]."""
    shifts: list[tuple[int, float]] = field(default_factory=list)
    """(message number, seconds): where a publication came later than
    :data:`.replay_pacing.CATCH_UP` and the schedule moved on by its lateness instead of
    sending what fell due meanwhile in a burst (:class:`.replay_pacing.Pacer`)."""
    interrupted: bool = False
    incomplete: tuple[str, ...] = ()
    """Why the bag holds less than its run (:attr:`.BagCheck.incomplete`)."""
    unacknowledged: tuple[str, ...] = ()
    """Topics whose readers had not acknowledged every message within
    :data:`ACK_TIMEOUT` when the replay ended (they may have lost the tail)."""


ACK_TIMEOUT = 10.0
"""Longest wait [s], after the last message, for every reliable reader to acknowledge
what was published (a reader that lagged would lose the tail with the writer's process)."""
DEPTH_MAX = 100_000
"""Largest keep-last depth of a replay publisher (see ``qos_depth``)."""


def _namespace_of_bag(params: Mapping[str, Any]) -> str:
    run = params.get("run")
    ns = str(run.get("namespace", "/")) if isinstance(run, Mapping) else "/"
    return ns.rstrip("/")


def _await_acks(publishers: Sequence[Any], timeout: float) -> tuple[str, ...]:
    """Wait up to ``timeout`` s in all for every reader to acknowledge every publication.

    Returns the topics still unacknowledged then. Fast DDS repeats what a reader missed
    on its heartbeat (every 3 s by default), so a reader that was stalled near the end
    is served only if the writer outlives that repetition.
    """
    from rclpy.duration import Duration

    deadline = time.monotonic() + timeout
    late: list[str] = []
    for pub in publishers:
        if pub.topic_name in ("/parameter_events", "/rosout"):
            continue
        left = max(0.0, deadline - time.monotonic())
        try:
            acked = pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
        except Exception:  # a context torn down by a signal: nothing more to wait for
            acked = False
        if not acked:
            late.append(str(pub.topic_name))
    return tuple(late)


class _ClockTicks:
    """The ``/clock`` of a replay pass: ``tick(now)`` of :meth:`.Pacer.wait`.

    Publishes the schedule's bag time (never past the next message's, :attr:`stamp`)
    when a tick is due; ticks missed while the process was held up are not sent.
    """

    def __init__(self, pub: Any, msg: Any, period: float, pacer: Pacer) -> None:
        self.pub, self.msg, self.period, self.pacer = pub, msg, period, pacer
        self.stamp = 0
        self.due = 0.0

    def __call__(self, now: float) -> float:
        if now >= self.due:
            ns = min(self.pacer.bag_ns(now), self.stamp)
            self.msg.clock.sec, self.msg.clock.nanosec = divmod(ns, itf.NS_PER_S)
            self.pub.publish(self.msg)
            nxt = self.due + self.period
            self.due = nxt if nxt > now else now + self.period
        return self.due


def map_topic(topic: str, recorded_ns: str, namespace: str | None, model: str | None) -> str:
    """The replay name of a recorded topic (``namespace`` replaces the recorded one).

    Only the system's relative topics move (``joint_states`` …); absolute ones
    (``/clock``, ``/diagnostics``) and unknown topics keep their names.
    """
    if namespace is None:
        return topic
    rels = [t for t in system_for(model).topics if not t.startswith("/")] if model else []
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
        Least reliable keep-last depth of the publishers; a topic with more messages
        in one pass gets a depth of its count (at most :data:`DEPTH_MAX`), so a reader
        that falls behind (a stalled process) loses nothing that a reliable reader can
        still be sent.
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
    model = params.get("model") if params.get("model") in registered() else None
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

    from .recorder_node import message_class

    own = context is None
    if own:
        context = Context()
        rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("ums_replay", context=context, start_parameter_services=False)
    result = ReplayResult(incomplete=check.incomplete)
    t_begin = time.monotonic()
    try:

        def qos(count: int) -> Any:
            return QoSProfile(
                reliability=ReliabilityPolicy.RELIABLE,
                history=HistoryPolicy.KEEP_LAST,
                depth=min(max(int(qos_depth), count), DEPTH_MAX),
                durability=DurabilityPolicy.VOLATILE,
            )

        pubs: dict[str, Any] = {}
        for t in chosen:
            name = map_topic(t, rec_ns, namespace, model)
            pubs[t] = node.create_publisher(message_class(types[t]), name, qos(counts[t]))
            result.counts[name] = 0
        clock_pub = None
        clock_msg: Any = None
        if clock:
            from rosgraph_msgs.msg import Clock as ClockMsg

            clock_pub = node.create_publisher(ClockMsg, clock_topic, qos(0))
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
            pacer = Pacer(rate, first_index=result.messages)
            ticks = _ClockTicks(clock_pub, clock_msg, clock_period, pacer)
            for topic, stamp, raw in _messages(check, chosen, preload):
                ticks.stamp = stamp
                pacer.wait(stamp, ticks if clock_pub is not None else None)
                pacer.release(stamp)
                pubs[topic].publish(raw)
                result.counts[names[topic]] += 1
                result.messages += 1
            result.max_lag = max(result.max_lag, pacer.max_lag)
            result.shifts += pacer.shifts
            result.loops += 1
            if not loop or (max_loops is not None and result.loops >= max_loops):
                break
    except KeyboardInterrupt:
        result.interrupted = True
    finally:
        result.wall_time = time.monotonic() - t_begin
        if not result.interrupted:
            result.unacknowledged = _await_acks(list(node.publishers), ACK_TIMEOUT)
        node.destroy_node()
        if own:
            with contextlib.suppress(Exception):
                rclpy.shutdown(context=context)
    return result
