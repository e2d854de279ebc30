"""The recorder's log times (docs/design.md §8): a sample time for every message.

Read straight from the serialized CDR bytes, never deserialized: ``header.stamp`` /
``clock`` (:func:`cdr_stamp_ns`), the first marker's stamp of a MarkerArray
(:func:`cdr_marker_array_stamp_ns`), the ``t`` of a ``controller/status`` row
(:func:`cdr_float64_data`); the stamp-less FJM effort commands get the ``t`` of the
status row published with them (:class:`CommandStamper`). :func:`log_time_kind` says
which of these a topic gets. Plain Python: no rclpy.

Log time
    Every message's bag timestamp is a **sample time** (t_k = k·dt in integer
    nanoseconds), so the bag has one time base and maps back to sample indices:

    * messages with a sample stamp — ``JointState`` (measurement, ground truth,
      estimate), ``Odometry``, ``WrenchStamped`` (``header.stamp``) and
      ``/clock`` (``clock``) — are logged at that stamp, read straight from the
      CDR bytes (offsets 4..12);
    * ``controller/status`` at its ``t`` field (the first value of the row), read
      from the CDR bytes;
    * ``visualization/markers`` (MarkerArray) at its first marker's ``header.stamp``
      (the plant stamps every marker of a frame with the sample time);
    * the FJM ``effort_controller/commands`` (Float64MultiArray, no stamp) at the
      ``t`` of the status row the controller published with it: commands and rows
      are paired in order and checked by value (:class:`CommandStamper`), since the
      two writers' deliveries may be reordered and the loop may run ahead of a
      delayed one;
    * anything else (``/diagnostics``, whose stamps may be wall time in realtime
      mode) at the latest sample time received on any topic.

    So a lock-step bag replays at sample time (1 s of simulated time per second at
    rate 1), and a realtime bag at the rate the plant ran.
"""

from __future__ import annotations

import math
import struct
from collections import deque

from .. import interface as itf

KIND_STAMPED = 0  # header.stamp / clock at bytes 4..12
KIND_STATUS = 1  # Float64MultiArray whose first value is t
KIND_COMMAND = 2  # stamp-less command: paired with its status row (CommandStamper)
KIND_OTHER = 3  # the latest sample time seen
KIND_MARKERS = 4  # MarkerArray: the first marker's header.stamp (bytes 8..16)

_STAMPED_TYPES = frozenset(
    {
        itf.MSG_JOINT_STATE,
        itf.MSG_ODOMETRY,
        itf.MSG_WRENCH_STAMPED,
        itf.MSG_CLOCK,
    }
)
LOG_TIME_POLICY = (
    "sample time: header.stamp (JointState, Odometry, WrenchStamped), clock (/clock), "
    "t (controller/status), t of the status row paired with it (effort commands), first "
    "marker's header.stamp (MarkerArray), latest sample time (others)"
)


def log_time_kind(topic: str, msgtype: str) -> int:
    """Where the log time of a message on ``topic`` (of type ``msgtype``) comes from.

    Returns
    -------
    int
        :data:`KIND_STAMPED` (a JointState, Odometry, WrenchStamped or Clock),
        :data:`KIND_STATUS` (``controller/status``), :data:`KIND_COMMAND` (the
        stamp-less ``effort_controller/commands``), :data:`KIND_MARKERS` (a
        MarkerArray), else :data:`KIND_OTHER` (the latest sample time seen).
    """
    if msgtype in _STAMPED_TYPES:
        return KIND_STAMPED
    if topic == itf.TOPIC_STATUS:
        return KIND_STATUS
    if topic == itf.TOPIC_EFFORT_COMMANDS:
        return KIND_COMMAND
    if msgtype == itf.MSG_MARKER_ARRAY:
        return KIND_MARKERS
    return KIND_OTHER


def cdr_stamp_ns(data: bytes) -> int | None:
    """Nanoseconds of the ``builtin_interfaces/Time`` at the start of a CDR message.

    That is ``header.stamp`` of a message beginning with a ``std_msgs/Header`` and
    ``clock`` of ``rosgraph_msgs/Clock``. ``None`` for an unknown encapsulation.
    """
    if len(data) < 12 or data[0] != 0 or data[1] not in (0, 1):
        return None
    sec, nsec = struct.unpack_from("<iI" if data[1] else ">iI", data, 4)
    if sec < 0 or nsec >= itf.NS_PER_S:
        return None
    return int(sec) * itf.NS_PER_S + int(nsec)


def cdr_marker_array_stamp_ns(data: bytes) -> int | None:
    """Nanoseconds of the first marker's ``header.stamp`` in a CDR MarkerArray.

    The sequence length follows the encapsulation header (bytes 4..8), the first
    marker's header the length (bytes 8..16). ``None`` for an empty array or an
    unknown encapsulation.
    """
    if len(data) < 16 or data[0] != 0 or data[1] not in (0, 1):
        return None
    (count,) = struct.unpack_from("<I" if data[1] else ">I", data, 4)
    if count == 0:
        return None
    return cdr_stamp_ns(data[:4] + data[8:16])


def cdr_float64_data(data: bytes) -> tuple[float, ...] | None:
    """``data`` of a CDR ``std_msgs/Float64MultiArray`` (``None`` for an unknown encoding)."""
    if len(data) < 16 or data[0] != 0 or data[1] not in (0, 1):
        return None
    e = "<" if data[1] else ">"
    try:
        pos = 4
        (ndim,) = struct.unpack_from(e + "I", data, pos)
        pos += 4
        for _ in range(ndim):
            pos = 4 + (((pos - 4) + 3) & ~3)
            (slen,) = struct.unpack_from(e + "I", data, pos)
            pos += 4 + slen
            pos = 4 + (((pos - 4) + 3) & ~3)
            pos += 8  # size, stride
        pos = 4 + (((pos - 4) + 3) & ~3)
        pos += 4  # data_offset
        (n,) = struct.unpack_from(e + "I", data, pos)
        pos += 4
        if n == 0:
            return ()
        pos = 4 + (((pos - 4) + 7) & ~7)
        return tuple(float(v) for v in struct.unpack_from(f"{e}{n}d", data, pos))
    except struct.error:
        return None


def cdr_first_float64(data: bytes) -> float | None:
    """``data[0]`` of a CDR ``std_msgs/Float64MultiArray`` (``None`` if empty or unknown)."""
    values = cdr_float64_data(data)
    return values[0] if values else None


def _same_effort(command: float | None, status_u: float) -> bool:
    if command is None:
        return True
    if command == status_u:
        return True
    return not math.isfinite(status_u) and command == 0.0  # the node's non-finite fallback


PAIR_TIMEOUT = 30.0
"""How long a stamp-less command waits for its status row [s]. Much longer than Fast DDS'
3 s heartbeat period: after a stall of the recorder, the commands and the rows are
repaired by their writers independently, and a row can come seconds after its command
(with 0.5 s, 412 commands of a 2 s stall were logged at the last paired sample; with 5 s,
on a machine at load 15, 1,725 commands of a 1,800-sample stall, and 2,707 of a 25 s
stall at 100 Hz). The commands wait in memory (about 100 bytes each)."""


class CommandStamper:
    """Sample times of the stamp-less FJM effort commands (``Float64MultiArray``).

    The controller publishes, for every sample k it computes, the command u_k and
    then its ``controller/status`` row (stamped by ``t``, with ``u`` = u_k last).
    Commands and rows come from two writers, so the recorder may receive them in
    either order, and the loop may even run ahead of a delayed delivery; pairing
    them *in order*, checked by value (the command's u equals the row's ``u``), gives
    every command the exact k of its row. A command with no matching row (the
    watchdog's zero effort) is logged at the sample of the last paired command; one
    whose row does not come within ``timeout`` s likewise.

    Methods return the ``(log_time_ns, data)`` pairs ready to be written.
    """

    def __init__(self, timeout: float = PAIR_TIMEOUT) -> None:
        self.timeout = timeout
        self._cmds: deque[tuple[float | None, bytes, float]] = deque()
        self._rows: deque[tuple[int, float, float]] = deque()
        self.last_ns = 0
        self.strays = 0

    def command(self, value: float | None, data: bytes, now: float) -> list[tuple[int, bytes]]:
        """A command arrived."""
        self._cmds.append((value, data, now))
        return self._pair()

    def status(self, ns: int, u: float, now: float) -> list[tuple[int, bytes]]:
        """A status row of sample time ``ns`` with effort ``u`` arrived."""
        self._rows.append((ns, u, now))
        return self._pair()

    def _pair(self) -> list[tuple[int, bytes]]:
        out: list[tuple[int, bytes]] = []
        while self._cmds and self._rows:
            value, data, _ = self._cmds[0]
            j = next((i for i, r in enumerate(self._rows) if _same_effort(value, r[1])), None)
            self._cmds.popleft()
            if j is None:  # no row for it: a stray command
                self.strays += 1
                out.append((self.last_ns, data))
                continue
            for _ in range(j):  # rows whose command never came
                self._rows.popleft()
            ns, _, _ = self._rows.popleft()
            self.last_ns = ns
            out.append((ns, data))
        return out

    def expire(self, now: float, force: bool = False) -> list[tuple[int, bytes]]:
        """Commands waiting longer than ``timeout`` (all with ``force``); drop stale rows."""
        out: list[tuple[int, bytes]] = []
        while self._cmds and (force or now - self._cmds[0][2] > self.timeout):
            _, data, _ = self._cmds.popleft()
            self.strays += 1
            out.append((self.last_ns, data))
        while self._rows and (force or now - self._rows[0][2] > self.timeout):
            self._rows.popleft()
        return out

    @property
    def pending(self) -> int:
        """Commands not yet written."""
        return len(self._cmds)
