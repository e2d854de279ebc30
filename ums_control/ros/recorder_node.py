"""The recorder node: every topic of a ums_control system into a rosbag2/MCAP bag (design.md §8).

It subscribes *raw* (``raw=True``: serialized CDR bytes, never deserialized on the
hot path) to every topic of the system — :attr:`ums_control.systems.SystemDescription.topics`,
relative names so a namespace moves it, plus the absolute ``/clock`` and
``/diagnostics`` — with a reliable QoS of deep history (``qos_depth``, default
10000 samples per topic) so nothing is dropped, and writes the bytes unchanged
through :class:`ums_control.bag.writer.BagWriter`. Topics are recorded under their
fully-qualified names (``/joint_states``, ``/robot1/joint_states``).

Log time: every message's bag timestamp is a sample time (t_k = k·dt in integer
nanoseconds), read from its CDR bytes; the rule per topic is in :mod:`.recorder_stamps`.

Parameters (rows of the parameter table, docs/parameters.md, declared with
descriptors: ``ros2 param describe /recorder bag``; besides ``executor``):
``parameters_file`` (scenario YAML) and
``overrides`` (YAML mapping ``{section: {key: value}}`` applied on top, e.g. the
plant's duration), or ``parameters_yaml`` (the full parameter set as YAML; wins);
``run_info`` (YAML mapping, stored under ``run``); ``bag`` (output directory,
default ``ums_<scenario>_<date-time>``); ``status_file`` (a JSON file with the
per-topic counts, rewritten every ``status_period`` s — the launcher's progress);
``qos_depth``; ``take`` (``drain``, the default: the subscriptions are not
handed to the executor; a steady timer every ``take_period`` s, default 0.005,
takes every waiting message of every subscription and writes the batch sorted by
log time, which lets the recorder keep up at 1 kHz in real time; ``executor``:
one executor callback per message, which fell behind there); ``flush_period``
(the bag's pending chunk is flushed to disk that often, so a SIGKILL loses at
most that much; :func:`ums_control.bag.salvage.recover_mcap` salvages the rest);
``drain_quiet`` / ``drain_timeout`` (see below);
``ready_when`` (``topic:min_publishers`` entries; default: every publisher of the
node table :func:`ums_control.system.nodes.expected_publishers`).

Readiness: once every subscription is matched with its expected publishers, the
node advertises ``recorder/ready`` (std_msgs/Empty, no message sent); the plant's
``wait_for`` (set by the launcher) holds sample 0 until it appears.

Shutdown: on SIGINT / SIGTERM the node keeps spinning until no message has
arrived for ``drain_quiet`` seconds (at most ``drain_timeout``), then closes the
bag (MCAP summary, ``metadata.yaml``) and exits 0; a second signal closes at
once. A stop by the runner (context shut down) also closes the bag.
"""

# mypy: disable-error-code="no-untyped-call"
from __future__ import annotations

import contextlib
import datetime as _dt
import importlib
import json
import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import try_shutdown

from .. import interface as itf
from ..bag import BagError, BagWriter
from ..config import ConfigError
from ..params import recorder_specs
from ..params.render import help_text
from ..system.nodes import READY_TOPIC, expected_publishers
from ..systems import system_for
from .recorder_params import read_parameters, ready_counts, run_parameters, yaml_mapping
from .recorder_stamps import (
    KIND_COMMAND,
    KIND_MARKERS,
    KIND_STAMPED,
    KIND_STATUS,
    LOG_TIME_POLICY,
    CommandStamper,
    cdr_first_float64,
    cdr_float64_data,
    cdr_marker_array_stamp_ns,
    cdr_stamp_ns,
    log_time_kind,
)
from .runner import run_node, wants_help

STATE_WAITING = "waiting"
STATE_RECORDING = "recording"
STATE_DRAINING = "draining"
STATE_CLOSED = "closed"


def message_class(msgtype: str) -> Any:
    """The rclpy message class of ``pkg/msg/Name``."""
    pkg, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


class RecorderNode(Node):
    """Records every topic of a system into a bag (see the module docstring).

    Parameters
    ----------
    node_name : str
        Default ``recorder``.
    **kwargs
        :class:`rclpy.node.Node` keyword arguments (``context``, ``namespace``,
        ``cli_args``, ``parameter_overrides``).

    Attributes
    ----------
    bag_path : Path
    counts : dict
        Messages recorded per (fully-qualified) topic.
    state : str
        ``waiting`` (not yet matched), ``recording``, ``draining``, ``closed``.
    exit_requested : bool
        Set once the bag is closed after a stop request (the runner then exits).
    """

    def __init__(self, node_name: str = "recorder", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.exit_requested = False
        self.state = STATE_WAITING
        self._bag: BagWriter | None = None
        self._status_file = ""
        self.bag_path = Path()
        self.model = ""
        self.dt_ns = 1
        self.counts: dict[str, int] = {}
        self._now_ns = 0
        self._clock_ns = -1
        self._last_msg = time.monotonic()
        self._stamper: CommandStamper | None = None
        self._cmd_conn: int | None = None
        self._cmd_name = ""
        try:
            self._setup()
        except BaseException:
            self._close_bag()
            self.destroy_node()
            raise

    # ------------------------------------------------------------------ set-up

    def _setup(self) -> None:
        p = read_parameters(self)
        parameters_file = str(p["parameters_file"])
        overrides = yaml_mapping(str(p["overrides"]), "overrides")
        parameters_yaml = str(p["parameters_yaml"])
        run_info = yaml_mapping(str(p["run_info"]), "run_info")
        bag = str(p["bag"])
        self._status_file = str(p["status_file"])
        depth = int(p["qos_depth"])
        flush_period = float(p["flush_period"])
        status_period = float(p["status_period"])
        self._drain_quiet = float(p["drain_quiet"])
        self._drain_timeout = float(p["drain_timeout"])
        ready_when = [str(x) for x in p["ready_when"] if str(x).strip()]
        take = str(p["take"])
        take_period = float(p["take_period"])

        params = run_parameters(parameters_file, overrides, parameters_yaml)
        model = str(params["model"])
        topics = system_for(model).topics
        plant = params.get("plant", {})
        rate = float(plant.get("rate", 1000.0)) if isinstance(plant, Mapping) else 1000.0
        self.model = model
        self.dt_ns = itf.period_ns(rate)
        scenario = str(params.get("scenario", model))

        if not bag:
            stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
            bag = f"ums_{scenario}_{stamp}"
        self.bag_path = Path(bag).resolve()

        qos = QoSProfile(
            reliability=ReliabilityPolicy.RELIABLE,
            history=HistoryPolicy.KEEP_LAST,
            depth=depth,
            durability=DurabilityPolicy.VOLATILE,
        )
        run = dict(params.get("run") or {}) if isinstance(params.get("run"), Mapping) else {}
        run.update(run_info)
        run.setdefault("namespace", self.get_namespace())
        run["recorder"] = {
            "node": self.get_fully_qualified_name(),
            "log_time": LOG_TIME_POLICY,
            "qos": f"reliable, keep-last {depth}, volatile",
            "ros_domain_id": os.environ.get("ROS_DOMAIN_ID", "0"),
            "started": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        }
        params["run"] = run
        self.parameters_recorded = params

        try:
            self._bag = BagWriter(
                self.bag_path,
                parameters=params,
                description=f"ums_control {model} run of scenario {scenario}",
            )
            self._bag.open()
        except BagError as exc:
            raise ConfigError(f"recorder: {exc}") from None

        self._subs: list[Any] = []
        # drain mode: (subscription handle, message type, handler) taken by _drain
        self._drained: list[tuple[Any, Any, Callable[[bytes], None]]] = []
        self._batch: list[tuple[int, int, bytes]] | None = None
        self._stamper = CommandStamper() if itf.TOPIC_EFFORT_COMMANDS in topics else None
        fields = system_for(model).status_fields
        self._status_u = fields.index("u") if "u" in fields else len(fields)
        self._expect: list[tuple[Any, int]] = []
        want = ready_counts(expected_publishers(model), ready_when)
        for topic, msgtype in topics.items():
            handler = self._callback(topic, msgtype, log_time_kind(topic, msgtype))
            sub = self.create_subscription(message_class(msgtype), topic, handler, qos, raw=True)
            if take == "drain" and sub in self._subscriptions:
                # Hidden from the executor (it spins only Node.subscriptions); _drain
                # takes from the DDS history directly. destroy_node() destroys it.
                self._subscriptions.remove(sub)
                self._drained.append((sub.handle, sub.msg_type, handler))
            self._subs.append(sub)
            self._expect.append((sub, int(want.get(topic, 0))))
        self._ready_pub: Any = None
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._ready_timer = self.create_timer(0.02, self._check_ready, clock=self._steady)
        self._flush_timer = (
            self.create_timer(flush_period, self._flush, clock=self._steady)
            if flush_period > 0
            else None
        )
        self._status_timer = (
            self.create_timer(status_period, self.write_status, clock=self._steady)
            if self._status_file and status_period > 0
            else None
        )
        self._take_timer = (
            self.create_timer(take_period, self._drain, clock=self._steady)
            if self._drained
            else None
        )
        self._stop_requested = 0
        self._stop_since = 0.0
        self._stop_timer = self.create_timer(0.02, self._check_stop, clock=self._steady)
        self.write_status()
        self.get_logger().info(
            f"recording {len(topics)} topics of a {model} system into {self.bag_path}"
        )

    def _callback(self, topic: str, msgtype: str, kind: int) -> Callable[[bytes], None]:
        bag = self._bag
        assert bag is not None
        name = self._resolved(topic)
        conn = bag.add_topic(name, msgtype)
        self.counts[name] = 0
        counts = self.counts
        dt_ns = self.dt_ns
        is_clock = topic == itf.TOPIC_CLOCK
        stamper = self._stamper
        if kind == KIND_COMMAND:
            self._cmd_conn, self._cmd_name = conn, name
        u_index = self._status_u

        def on_message(data: bytes) -> None:
            if self.state == STATE_CLOSED:
                return
            now = time.monotonic()
            self._last_msg = now
            if kind == KIND_STAMPED:
                ns = cdr_stamp_ns(data)
                if ns is None:
                    ns = self._now_ns
                elif ns > self._now_ns:
                    self._now_ns = ns
                if is_clock:
                    self._clock_ns = ns
            elif kind == KIND_STATUS:
                values = cdr_float64_data(data)
                t = values[0] if values else math.nan
                if not (0.0 <= t < 9.2e9):
                    ns = self._now_ns
                else:
                    ns = round(t * itf.NS_PER_S / dt_ns) * dt_ns
                self._emit(conn, ns, data)
                counts[name] += 1
                if stamper is not None and values and u_index < len(values):
                    self._write_commands(stamper.status(ns, values[u_index], now))
                return
            elif kind == KIND_MARKERS:
                ns = cdr_marker_array_stamp_ns(data)
                if ns is None:
                    ns = self._now_ns
            elif kind == KIND_COMMAND:
                if stamper is not None:
                    self._write_commands(stamper.command(cdr_first_float64(data), data, now))
                    return
                ns = self._now_ns
            else:
                ns = self._now_ns
            self._emit(conn, ns, data)
            counts[name] += 1

        return on_message

    def _emit(self, conn: int, ns: int, data: bytes) -> None:
        """Write one message now, or into the batch of the running :meth:`_drain`."""
        if self._batch is not None:
            self._batch.append((ns, conn, data))
        elif self._bag is not None:
            self._bag.write(conn, ns, data)

    def _drain(self, limit: int = 100_000) -> int:
        """Take every waiting message of the drained subscriptions; write them by log time.

        Returns the number of messages taken (at most about ``limit`` per call, so
        the timers keep running under any load).
        """
        if self.state == STATE_CLOSED or self._bag is None:
            return 0
        taken = 0
        batch: list[tuple[int, int, bytes]] = []
        self._batch = batch
        try:
            for handle, msg_type, handler in self._drained:
                while taken < limit:
                    got = handle.take_message(msg_type, True)
                    if got is None:
                        break
                    handler(got[0])
                    taken += 1
        finally:
            self._batch = None
            batch.sort(key=lambda item: item[0])
            bag = self._bag
            for ns, conn, data in batch:
                bag.write(conn, ns, data)
        return taken

    def _write_commands(self, items: list[tuple[int, bytes]]) -> None:
        bag = self._bag
        if bag is None or not items or self._cmd_conn is None:
            return
        for ns, data in items:
            self._emit(self._cmd_conn, ns, data)
        self.counts[self._cmd_name] += len(items)

    def _resolved(self, topic: str) -> str:
        """The fully-qualified name of a topic (namespace and remappings applied)."""
        return str(self.resolve_topic_name(topic))

    # ------------------------------------------------------------------ timers

    def _check_ready(self) -> None:
        if self.state != STATE_WAITING:
            return
        if all(sub.get_publisher_count() >= n for sub, n in self._expect):
            from std_msgs.msg import Empty

            self._ready_pub = self.create_publisher(Empty, READY_TOPIC, 1)
            self.state = STATE_RECORDING
            self._ready_timer.cancel()
            self.get_logger().info("all publishers matched: recording")
            self.write_status()

    def _flush(self) -> None:
        if self._bag is not None and self._bag.is_open:
            try:
                self._bag.flush()
            except BagError as exc:  # pragma: no cover - disk errors
                self.get_logger().error(f"flush failed: {exc}")

    def matched(self) -> dict[str, int]:
        """Matched publishers per recorded topic."""
        return {sub.topic_name: int(sub.get_publisher_count()) for sub, _ in self._expect}

    def write_status(self) -> None:
        """Rewrite the JSON status file (atomically), if one is configured."""
        if not self._status_file:
            return
        status = {
            "pid": os.getpid(),
            "bag": str(self.bag_path),
            "state": self.state,
            "counts": dict(self.counts),
            "total": sum(self.counts.values()),
            "last_stamp_ns": self._now_ns,
            "clock_ns": self._clock_ns,
            "dt_ns": self.dt_ns,
            "model": self.model,
            "wall_time": time.time(),
        }
        with contextlib.suppress(Exception):
            status["matched"] = self.matched()
        path = Path(self._status_file)
        tmp = path.with_name(path.name + ".tmp")
        try:
            tmp.write_text(json.dumps(status), encoding="utf-8")
            os.replace(tmp, path)
        except OSError as exc:  # pragma: no cover
            self.get_logger().warning(f"cannot write {path}: {exc}", throttle_duration_sec=5.0)

    # ------------------------------------------------------------------ stop

    def request_stop(self, immediate: bool = False) -> None:
        """Drain pending messages, close the bag, then set ``exit_requested``.

        The runner calls it on SIGINT / SIGTERM, ``immediate`` from the second one.
        """
        self._stop_requested = 2 if immediate else max(self._stop_requested, 1)

    def _check_stop(self) -> None:
        if self._stamper is not None and self._stamper.pending and self.state != STATE_CLOSED:
            self._write_commands(self._stamper.expire(time.monotonic()))
        if not self._stop_requested or self.state == STATE_CLOSED:
            return
        now = time.monotonic()
        if self.state != STATE_DRAINING:
            self.state = STATE_DRAINING
            self._stop_since = now
            self.get_logger().info("stop requested: draining")
            self.write_status()
        quiet = now - self._last_msg >= self._drain_quiet
        if self._stop_requested > 1 or quiet or now - self._stop_since >= self._drain_timeout:
            self.close()
            self.exit_requested = True

    def _close_bag(self) -> None:
        bag, self._bag = self._bag, None
        if bag is not None:
            bag.close()

    def close(self) -> None:
        """Close the bag (idempotent) and report the counts."""
        if self.state == STATE_CLOSED:
            return
        with contextlib.suppress(Exception):
            self._drain()
        if self._stamper is not None and self._bag is not None:
            with contextlib.suppress(BagError):
                self._write_commands(self._stamper.expire(time.monotonic(), force=True))
        self.state = STATE_CLOSED
        total = sum(self.counts.values())
        try:
            self._close_bag()
        except BagError as exc:
            self.get_logger().error(f"closing the bag failed: {exc}")
        else:
            self.get_logger().info(f"bag closed: {self.bag_path} ({total} messages)")
        self.write_status()

    def destroy_node(self) -> None:
        """Close the bag, then destroy the node."""
        with contextlib.suppress(Exception):
            self.close()
        for sub in getattr(self, "_subs", ()):
            if sub not in self._subscriptions:  # drained: give it back to be destroyed
                self._subscriptions.append(sub)
        super().destroy_node()


SUMMARY = """\
usage: recorder_node [--ros-args --params-file SCENARIO.yaml -p parameters_file:=SCENARIO.yaml
                      -p bag:=DIR ...]

Records every topic of a ums_control system (raw CDR) into a rosbag2/MCAP bag with
the run's parameters embedded (docs/design.md §8). SIGINT/SIGTERM drain and close the bag.

parameters: parameters_file, overrides, parameters_yaml, run_info, bag, status_file,
qos_depth (10000), take (drain | executor), take_period (0.005 s), flush_period
(1.0 s), status_period (0.2 s), drain_quiet (0.3 s), drain_timeout (5 s), ready_when,
executor."""


def main(args: Sequence[str] | None = None) -> int:
    """``ros2 run ums_control recorder_node --ros-args -p parameters_file:=SCENARIO.yaml``."""
    argv = list(sys.argv if args is None else args)
    if wants_help(argv):
        print(SUMMARY)
        print("\nparameters:")
        print(help_text(recorder_specs().values()))
        return 0

    # SIGINT / SIGTERM reach the node as request_stop (the runner's quiet stop)
    code = run_node(RecorderNode, argv, prog="recorder_node")
    with contextlib.suppress(Exception):
        try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
