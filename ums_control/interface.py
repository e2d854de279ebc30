"""The ROS interface of ums_control in one place, without rclpy (docs/design.md §7).

Everything that names or shapes a message lives here: relative topic names, joint
names, message type names, the controller status layout, and the conversions
between messages and numbers. The nodes (:mod:`ums_control.ros`), the recorder and
the bag analysis all use this module, so a bag written by the nodes decodes exactly
as the nodes decoded it.

Conversions are *duck-typed*: they read and write the same field names on rclpy
messages (``sensor_msgs.msg.JointState()``) and on rosbags-decoded messages
(dataclasses of the Jazzy typestore), so this module imports neither.

* ``decode_*`` validate a message and return plain Python floats, or raise
  :class:`MessageRejected` with a one-line reason (NaN/Inf, wrong array length,
  missing/unknown/duplicated joint names, a stamp off the sample grid). Joint names
  in another order are mapped by name.
* ``fill_*`` write values into a message instance the caller owns (so the caller
  chooses the class: rclpy or rosbags).

Stamps: our plant stamps *sample times* (docs/design.md §7): sample k is stamped t_k = k·dt
with the stamp computed from integer nanoseconds, ``k * dt_ns``, never by
accumulating floats, so a bag maps back to sample indices exactly
(:func:`sample_index`). The float time the numerics use is ``k * dt`` with
``dt = 1 / rate``, exactly what the offline simulator uses (:func:`sample_time`).
A plant we did not write stamps with its own clock (docs/design.md §7.1): jittered, off the
grid, at another rate. :class:`StampTracker` classifies any stamp stream and maps a
stamp to the time the numerics use (:meth:`StampTracker.time_of`), which is
``k * dt`` again whenever the stamp lies on the grid of the time origin, so our
plant's runs stay bit-identical to the offline simulator.

Imports: no other layer; never ``rclpy``, ``rosbags``.
"""

from __future__ import annotations

import array
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Final, NamedTuple

# --------------------------------------------------------------------------- names

TOPIC_JOINT_STATES: Final = "joint_states"
"""FJM measurement y_k = (q_m, q_l), effort u_{k-1} (sensor_msgs/JointState)."""
TOPIC_GROUND_TRUTH: Final = "joint_states/ground_truth"
"""FJM full simulated state x_k (simulator only)."""
TOPIC_ESTIMATE: Final = "joint_states/estimate"
"""FJM observer output x̂_k: positions (x̂1, x̂3), velocities (x̂2, x̂4)."""
TOPIC_EFFORT_COMMANDS: Final = "effort_controller/commands"
"""FJM motor torque command u_k [N·m] (ros2_control forward-command convention)."""
TOPIC_ODOM: Final = "odom"
"""USV state (pose in ``odom``, twist u, v, r in ``base_link``); also the ground truth."""
TOPIC_CMD_WRENCH: Final = "cmd_wrench"
"""USV command: force.x = τu [N], torque.z = τr [N·m], stamped t_k."""
TOPIC_STATUS: Final = "controller/status"
"""Controller internals (sliding variables, errors, reference) for analysis."""
TOPIC_DIAGNOSTICS: Final = "/diagnostics"
"""Node health (absolute: shared by every system, as REP-107 tools expect)."""
TOPIC_CLOCK: Final = "/clock"
"""Simulated time published by the plant (absolute, as rclpy's time source expects)."""
TOPIC_MARKERS: Final = "visualization/markers"
"""What the plant looks like (visualization_msgs/MarkerArray) at a display rate, for
RViz and Foxglove (:mod:`ums_control.markers`)."""
TOPIC_SETPOINT: Final = "controller/setpoint"
"""A setpoint of the unactuated coordinate (std_msgs/Float64MultiArray, one value), through
the reference model from the next sample on (``reference_source: setpoint``)."""
TOPIC_JOINT_TRAJECTORY: Final = "controller/joint_trajectory"
"""A trajectory of the unactuated joint (trajectory_msgs/JointTrajectory), replacing the rest
of the current one (``reference_source: trajectory``; docs/design.md §1.4)."""
TOPIC_PATH: Final = "controller/path"
"""The vessel's waypoints (nav_msgs/Path in the ``odom`` frame), replacing the current path
(``reference_source: path``; docs/design.md §1.4)."""
TOPIC_RUN_DONE: Final = "plant/done"
"""Our plant's end of run: the stamp t_N of its last sample (builtin_interfaces/Time,
reliable, transient local); the controller's watchdog then knows that the inputs
stopped because the run ended, not because the plant failed."""

JOINT_MOTOR: Final = "motor"
JOINT_LINK: Final = "link"
JOINT_NAMES: Final = (JOINT_MOTOR, JOINT_LINK)
"""Joint order of every FJM JointState the nodes publish."""

ODOM_FRAME: Final = "odom"
BASE_FRAME: Final = "base_link"
FJM_MARKER_FRAME: Final = BASE_FRAME
"""Frame of the FJM markers: the manipulator's fixed base (REP-105 ``base_link``)."""
USV_MARKER_FRAME: Final = ODOM_FRAME
"""Frame of the USV markers: the world-fixed ``odom`` frame the odometry pose is in."""

MSG_JOINT_STATE: Final = "sensor_msgs/msg/JointState"
MSG_FLOAT64_MULTI_ARRAY: Final = "std_msgs/msg/Float64MultiArray"
MSG_ODOMETRY: Final = "nav_msgs/msg/Odometry"
MSG_WRENCH_STAMPED: Final = "geometry_msgs/msg/WrenchStamped"
MSG_DIAGNOSTIC_ARRAY: Final = "diagnostic_msgs/msg/DiagnosticArray"
MSG_CLOCK: Final = "rosgraph_msgs/msg/Clock"
MSG_MARKER_ARRAY: Final = "visualization_msgs/msg/MarkerArray"
MSG_TIME: Final = "builtin_interfaces/msg/Time"
MSG_JOINT_TRAJECTORY: Final = "trajectory_msgs/msg/JointTrajectory"
MSG_PATH: Final = "nav_msgs/msg/Path"

FJM_TOPICS: Final[Mapping[str, str]] = {
    TOPIC_JOINT_STATES: MSG_JOINT_STATE,
    TOPIC_GROUND_TRUTH: MSG_JOINT_STATE,
    TOPIC_ESTIMATE: MSG_JOINT_STATE,
    TOPIC_EFFORT_COMMANDS: MSG_FLOAT64_MULTI_ARRAY,
    TOPIC_STATUS: MSG_FLOAT64_MULTI_ARRAY,
    TOPIC_DIAGNOSTICS: MSG_DIAGNOSTIC_ARRAY,
    TOPIC_CLOCK: MSG_CLOCK,
    TOPIC_MARKERS: MSG_MARKER_ARRAY,
    TOPIC_SETPOINT: MSG_FLOAT64_MULTI_ARRAY,
    TOPIC_JOINT_TRAJECTORY: MSG_JOINT_TRAJECTORY,
}
"""Every recorded topic of an FJM system and its message type (not :data:`TOPIC_RUN_DONE`)."""
USV_TOPICS: Final[Mapping[str, str]] = {
    TOPIC_ODOM: MSG_ODOMETRY,
    TOPIC_CMD_WRENCH: MSG_WRENCH_STAMPED,
    TOPIC_STATUS: MSG_FLOAT64_MULTI_ARRAY,
    TOPIC_DIAGNOSTICS: MSG_DIAGNOSTIC_ARRAY,
    TOPIC_CLOCK: MSG_CLOCK,
    TOPIC_MARKERS: MSG_MARKER_ARRAY,
    TOPIC_PATH: MSG_PATH,
}
"""Every recorded topic of a USV system and its message type (not :data:`TOPIC_RUN_DONE`)."""


# --------------------------------------------------------------------------- status layout

FJM_STATUS_FIELDS: Final = (
    "t", "S", "s1", "s2", "e1", "e2", "e3", "e4",
    "x1d", "x2d", "x3d", "x4d", "u_raw", "u",
)  # fmt: skip
"""Fields of the FJM ``controller/status`` row (docs/design.md §1.3 symbols)."""
USV_STATUS_FIELDS: Final = (
    "t", "S1", "S2", "z1e", "z2e", "z3e", "z1", "z2", "z3",
    "tau_u_raw", "tau_r_raw", "tau_u", "tau_r",
)  # fmt: skip
"""Fields of the USV ``controller/status`` row (docs/design.md §2 symbols)."""


def status_label(fields: Sequence[str]) -> str:
    """``layout.dim[0].label`` of a status message: the comma-joined field names."""
    return ",".join(fields)


def fjm_status_values(t: float, out: Any) -> tuple[float, ...]:
    """A status row (in :data:`FJM_STATUS_FIELDS` order) from a core FJMControlOutput."""
    e1, e2, e3, e4 = out.e
    r1, r2, r3, r4 = out.ref
    return (t, out.S, out.s1, out.s2, e1, e2, e3, e4, r1, r2, r3, r4, out.u_raw, out.u)


def usv_status_values(t: float, out: Any) -> tuple[float, ...]:
    """A status row (in :data:`USV_STATUS_FIELDS` order) from a core USVControlOutput."""
    z1e, z2e, z3e = out.ze
    z1, z2, z3 = out.z
    tu_raw, tr_raw = out.tau_raw
    return (t, out.S1, out.S2, z1e, z2e, z3e, z1, z2, z3, tu_raw, tr_raw, out.tau_u, out.tau_r)


# --------------------------------------------------------------------------- errors


class MessageRejected(ValueError):  # noqa: N818 - the name of the ROS interface spec
    """A message failed validation; ``reason`` is a one-line explanation.

    The nodes count such messages and drop them before they reach any state
    (docs/design.md §7: a rejected message never enters the observer or controller).
    """

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


# --------------------------------------------------------------------------- time

NS_PER_S: Final = 1_000_000_000


def period_ns(rate: float) -> int:
    """Sample period [ns] of a sample rate [Hz], rounded to the nearest nanosecond.

    Raises
    ------
    ValueError
        Non-positive, non-finite rate or a period below 1 ns.
    """
    if not (math.isfinite(rate) and rate > 0.0):
        raise ValueError(f"rate must be positive and finite, got {rate!r}")
    dt_ns = round(NS_PER_S / rate)
    if dt_ns < 1:
        raise ValueError(f"rate {rate:g} Hz gives a period below 1 ns")
    return int(dt_ns)


def sample_stamp(k: int, dt_ns: int) -> tuple[int, int]:
    """(sec, nanosec) of sample ``k``: exactly ``k * dt_ns`` nanoseconds."""
    return divmod(int(k) * int(dt_ns), NS_PER_S)


def sample_time(k: int, dt: float) -> float:
    """Float time t_k = k·dt [s], as the offline simulator computes it (docs/design.md §3)."""
    return k * dt


def stamp_to_ns(stamp: Any) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/Time``-like object.

    Raises
    ------
    MessageRejected
        Negative time or ``nanosec`` out of [0, 1e9).
    """
    sec = int(stamp.sec)
    nsec = int(stamp.nanosec)
    if sec < 0 or not 0 <= nsec < NS_PER_S:
        raise MessageRejected(f"invalid stamp {sec}.{nsec:09d}")
    return sec * NS_PER_S + nsec


def sample_index(stamp: Any, dt_ns: int) -> int:
    """Sample index k of a stamp on the grid t_k = k·dt.

    Raises
    ------
    MessageRejected
        The stamp is not an exact multiple of the sample period.
    """
    return index_from_ns(stamp_to_ns(stamp), dt_ns)


def index_from_ns(ns: int, dt_ns: int) -> int:
    """Sample index k of a time ``ns`` [ns] on the grid t_k = k·dt.

    Raises
    ------
    MessageRejected
        ``ns`` is not an exact multiple of the sample period.
    """
    k, rem = divmod(int(ns), int(dt_ns))
    if rem:
        raise MessageRejected(
            f"stamp {ns / NS_PER_S:.9f} s is not on the sample grid of period {dt_ns} ns"
        )
    return k


def fill_stamp(stamp: Any, k: int, dt_ns: int) -> None:
    """Write the stamp of sample ``k`` into a ``builtin_interfaces/Time``-like object."""
    stamp.sec, stamp.nanosec = sample_stamp(k, dt_ns)


def fill_clock(msg: Any, k: int, dt_ns: int) -> None:
    """``rosgraph_msgs/Clock`` of sample ``k``."""
    fill_stamp(msg.clock, k, dt_ns)


def fill_stamp_ns(stamp: Any, ns: int) -> None:
    """Write ``ns`` nanoseconds into a ``builtin_interfaces/Time``-like object."""
    stamp.sec, stamp.nanosec = divmod(int(ns), NS_PER_S)


RESYNC_AFTER: Final = 10
"""Consecutive older stamps (increasing among themselves) that mean the source restarted."""


class StampVerdict(NamedTuple):
    """What :meth:`StampTracker.check` says of a stamp (docs/design.md §7, §7.1).

    Attributes
    ----------
    kind : {"first", "next", "duplicate", "gap", "resume", "restart"}
        ``first``: the first accepted stamp (or the first after :meth:`StampTracker.reset`);
        ``next``: 0 < Δ ≤ ``max_gap``; ``duplicate``: Δ = 0 (answer with the stored
        output); ``gap``: Δ > ``max_gap`` (the observer re-initialises); ``resume``: the
        same after a pause asked for (:meth:`StampTracker.resume`: a lifecycle node
        activated again), not a fault; ``restart``:
        :data:`RESYNC_AFTER` consecutive older stamps in order among themselves (the
        source started a new run; the time origin follows it).
    stamp_ns : int
        The stamp [ns].
    interval_ns : int
        Δ = stamp − previous accepted stamp [ns] (0 for ``first`` and ``restart``).
    """

    kind: str
    stamp_ns: int
    interval_ns: int


class StampTracker:
    """Order and timing of an input's stamps, for any clock (docs/design.md §7.1).

    Stamps may come from our plant (t_k = k·dt exactly), from a robot's wall clock
    (jittered, off the grid, at another rate, with samples lost) or from a
    simulator's ``/clock``. The tracker keeps the last accepted stamp and the time
    origin t0 (the first accepted stamp unless fixed), classifies each new stamp
    (:class:`StampVerdict`) and maps stamps to the float time of the numerics
    (:meth:`time_of`).

    Parameters
    ----------
    dt_ns : int
        Nominal sample period [ns] (``1/rate``).
    dt : float
        The same period as the float the offline simulator uses [s].
    max_gap_ns : int
        Longest interval between accepted stamps that is integrated through [ns];
        a longer one is a ``gap``.
    time_origin_ns : int or None
        Fixed t0 [ns]; None: the first accepted stamp.
    max_lead_ns : int
        A ``first`` or ``gap`` stamp more than this ahead of the node's clock is
        rejected (a far-future stamp must not take the stream over) [ns]; 0 disables.
    """

    def __init__(
        self,
        dt_ns: int,
        dt: float,
        max_gap_ns: int,
        time_origin_ns: int | None = None,
        max_lead_ns: int = 0,
    ) -> None:
        self.dt_ns = int(dt_ns)
        self.dt = float(dt)
        self.max_gap_ns = int(max_gap_ns)
        self.fixed_origin_ns = time_origin_ns
        self.max_lead_ns = int(max_lead_ns)
        self.origin_ns: int | None = time_origin_ns
        self.last_ns: int | None = None
        self._streak_start: int | None = None
        self._streak_last: int | None = None
        self._streak = 0
        self._resuming = False

    def reset(self) -> None:
        """Forget the stream: the next stamp is ``first`` (t0 re-taken unless fixed)."""
        self.origin_ns = self.fixed_origin_ns
        self.last_ns = None
        self._streak_start = self._streak_last = None
        self._streak = 0
        self._resuming = False

    def resume(self) -> None:
        """The input was paused on purpose (a lifecycle node deactivated, then activated).

        Until the next :meth:`accept`, a stamp more than ``max_gap`` after the last
        accepted one is a ``resume`` instead of a ``gap``; the time origin is kept.
        """
        self._resuming = True

    def _check_lead(self, stamp_ns: int, clock: Callable[[], int] | None) -> None:
        if self.max_lead_ns <= 0 or clock is None:
            return
        now_ns = clock()
        if now_ns > 0 and stamp_ns - now_ns > self.max_lead_ns:
            raise MessageRejected(
                f"stamp {stamp_ns / NS_PER_S:.9f} s is {(stamp_ns - now_ns) / NS_PER_S:.3f} s "
                f"ahead of this node's clock (more than max_stamp_lead = "
                f"{self.max_lead_ns / NS_PER_S:g} s)"
            )

    def check(self, stamp_ns: int, clock: Callable[[], int] | None = None) -> StampVerdict:
        """Classify ``stamp_ns``; call :meth:`accept` once the sample was used.

        Parameters
        ----------
        stamp_ns : int
            The message's stamp [ns].
        clock : callable, optional
            The node's clock [ns], read only for a ``first`` or ``gap`` stamp (a
            reading of 0, sim time before any ``/clock``, skips the lead check).

        Raises
        ------
        MessageRejected
            Older than the last accepted stamp (and not a restart), or a ``first`` /
            ``gap`` / ``resume`` stamp too far ahead of the node's clock.
        """
        last = self.last_ns
        if last is None:
            self._check_lead(stamp_ns, clock)
            return StampVerdict("first", stamp_ns, 0)
        delta = stamp_ns - last
        if delta == 0:
            return StampVerdict("duplicate", stamp_ns, 0)
        if delta > 0:
            self._streak = 0
            if delta <= self.max_gap_ns:
                return StampVerdict("next", stamp_ns, delta)
            self._check_lead(stamp_ns, clock)
            return StampVerdict("resume" if self._resuming else "gap", stamp_ns, delta)
        prev = self._streak_last
        if prev is not None and 0 < stamp_ns - prev <= self.max_gap_ns:
            self._streak += 1
        else:
            self._streak, self._streak_start = 1, stamp_ns
        self._streak_last = stamp_ns
        if self._streak >= RESYNC_AFTER:
            start = self._streak_start
            self._streak, self._streak_start, self._streak_last = 0, None, None
            if self.fixed_origin_ns is None:
                self.origin_ns = start
            return StampVerdict("restart", stamp_ns, 0)
        raise MessageRejected(
            f"stamp {stamp_ns / NS_PER_S:.9f} s is older than the last accepted "
            f"{last / NS_PER_S:.9f} s"
        )

    def accept(self, stamp_ns: int) -> None:
        """Record ``stamp_ns`` as the last accepted stamp (the first one sets t0)."""
        if self.origin_ns is None:
            self.origin_ns = stamp_ns
        self.last_ns = stamp_ns
        self._resuming = False

    def time_of(self, stamp_ns: int) -> float:
        """Time of a stamp relative to t0 [s], as the numerics use it.

        On the grid of t0 (``(stamp − t0) = k·dt_ns``) this is ``k * dt``, the float
        the offline simulator computes (docs/design.md §3); off the grid ``(stamp − t0)/1e9``.
        """
        origin = stamp_ns if self.origin_ns is None else self.origin_ns
        k, rem = divmod(stamp_ns - origin, self.dt_ns)
        if rem == 0:
            return k * self.dt
        return (stamp_ns - origin) / NS_PER_S

    def grid_index(self, stamp_ns: int) -> int | None:
        """Sample index k of a stamp on the grid of t0, or None when off the grid."""
        origin = stamp_ns if self.origin_ns is None else self.origin_ns
        k, rem = divmod(stamp_ns - origin, self.dt_ns)
        return None if rem else k


# --------------------------------------------------------------------------- helpers


def _finite(values: Sequence[float], what: str) -> tuple[float, ...]:
    out = tuple(float(v) for v in values)
    for i, v in enumerate(out):
        if not math.isfinite(v):
            raise MessageRejected(f"{what}[{i}] is not finite ({v})")
    return out


def _finite_scalar(value: float, what: str) -> float:
    v = float(value)
    if not math.isfinite(v):
        raise MessageRejected(f"{what} is not finite ({v})")
    return v


def _float_array(current: Any, values: Sequence[float]) -> Any:
    """A float64 sequence of the kind the message already holds.

    rclpy messages hold ``array.array('d')`` (assigned without per-element
    checks); rosbags messages hold numpy arrays (their serialiser needs them).
    """
    if type(current).__module__ == "numpy":
        import numpy as np

        return np.asarray(values, dtype=np.float64)
    return array.array("d", values)


_NAME_ORDER_CACHE: dict[tuple[tuple[str, ...], tuple[str, ...]], tuple[int, ...]] = {}


def joint_order(names: Sequence[str], expected: Sequence[str] = JOINT_NAMES) -> tuple[int, ...]:
    """Index in ``names`` of each of ``expected`` (any order; other joints are ignored).

    A robot's ``joint_states`` may carry more joints than the FJM's two (a gripper,
    a passive wheel): they are ignored (docs/design.md §7.1).

    Raises
    ------
    MessageRejected
        An expected name is missing or appears more than once.
    """
    key = tuple(str(n) for n in names)
    want = tuple(expected)
    if key == want:
        return tuple(range(len(key)))
    cache_key = (key, want)
    cached = _NAME_ORDER_CACHE.get(cache_key)
    if cached is not None:
        return cached
    missing = [n for n in want if n not in key]
    if missing:
        raise MessageRejected(f"missing joint names {missing} (got {list(key)})")
    duplicated = [n for n in want if key.count(n) > 1]
    if duplicated:
        raise MessageRejected(f"duplicated joint names {duplicated} in {list(key)}")
    order = tuple(key.index(n) for n in want)
    if len(_NAME_ORDER_CACHE) < 64:
        _NAME_ORDER_CACHE[cache_key] = order
    return order


def _per_joint(
    values: Sequence[float], order: tuple[int, ...], n_names: int, what: str
) -> tuple[float, ...]:
    """The values of the joints in ``order`` (one value per name required, finite)."""
    if len(values) != n_names:
        raise MessageRejected(f"{what} has {len(values)} values for {n_names} joints")
    out = tuple(float(values[i]) for i in order)
    for i, v in zip(order, out, strict=True):
        if not math.isfinite(v):
            raise MessageRejected(f"{what}[{i}] is not finite ({v})")
    return out


# --------------------------------------------------------------------------- FJM


class Measurement(NamedTuple):
    """A decoded ``joint_states`` sample (docs/design.md §7, §7.1).

    Attributes
    ----------
    stamp_ns : int
        Stamp [ns]: the sample time t_k from our plant, the source's clock otherwise.
    y1, y3 : float
        Measured motor and link angles q_m, q_l [rad].
    effort : float or None
        The motor joint's effort field: the torque applied over the last interval,
        u_{k-1} [N·m], from our plant; a measured torque from a robot; NaN where the
        robot has no effort interface (ros2_control's joint_state_broadcaster fills
        missing interfaces with NaN); None when the message has no effort field.
    """

    stamp_ns: int
    y1: float
    y3: float
    effort: float | None


class JointSample(NamedTuple):
    """A decoded full-state JointState (``ground_truth`` or ``estimate``).

    Attributes
    ----------
    stamp_ns : int
    state : tuple of 4 floats
        (q_m, dq_m, q_l, dq_l) [rad, rad/s] (x or x̂).
    effort : float or None
        Motor torque u_{k-1} [N·m] where the message carries one.
    """

    stamp_ns: int
    state: tuple[float, float, float, float]
    effort: float | None


def decode_measurement(msg: Any, names: Sequence[str] = JOINT_NAMES) -> Measurement:
    """``joint_states`` → (stamp, y1, y3, motor effort).

    ``names`` = (motor joint, link joint). ``position`` holds one finite value per
    joint of the message (joints not in ``names`` are ignored, any order);
    ``velocity`` is ignored (the FJM has no velocity sensor, docs/design.md §1) and may be
    empty; ``effort`` is empty or one value per joint: the motor's is returned as
    is (NaN included: the caller decides, docs/design.md §7.1), the link's is ignored.

    Raises
    ------
    MessageRejected
    """
    n = len(msg.name)
    order = joint_order(msg.name, names)
    y1, y3 = _per_joint(msg.position, order, n, "position")
    efforts = msg.effort
    effort: float | None = None
    if len(efforts):
        if len(efforts) != n:
            raise MessageRejected(f"effort has {len(efforts)} values for {n} joints")
        effort = float(efforts[order[0]])
    return Measurement(stamp_to_ns(msg.header.stamp), y1, y3, effort)


def decode_joint_sample(
    msg: Any, *, need_effort: bool = False, names: Sequence[str] = JOINT_NAMES
) -> JointSample:
    """A full-state JointState (``ground_truth`` / ``estimate``) → (stamp, x, effort).

    Raises
    ------
    MessageRejected
    """
    n = len(msg.name)
    order = joint_order(msg.name, names)
    q1, q3 = _per_joint(msg.position, order, n, "position")
    v1, v3 = _per_joint(msg.velocity, order, n, "velocity")
    effort: float | None = None
    if need_effort or len(msg.effort):
        effort = _per_joint(msg.effort, order, n, "effort")[0]
    return JointSample(stamp_to_ns(msg.header.stamp), (q1, v1, q3, v3), effort)


def decode_estimate(msg: Any, names: Sequence[str] = JOINT_NAMES) -> JointSample:
    """``joint_states/estimate`` → (stamp, x̂ = (x̂1, x̂2, x̂3, x̂4), None)."""
    return decode_joint_sample(msg, names=names)


def decode_ground_truth(msg: Any, names: Sequence[str] = JOINT_NAMES) -> JointSample:
    """``joint_states/ground_truth`` → (stamp, x = (x1, x2, x3, x4), u_{k-1})."""
    return decode_joint_sample(msg, need_effort=True, names=names)


def _fill_joint_state(
    msg: Any,
    stamp_ns: int,
    position: Sequence[float],
    velocity: Sequence[float],
    effort: Sequence[float],
    names: Sequence[str] = JOINT_NAMES,
) -> None:
    fill_stamp_ns(msg.header.stamp, stamp_ns)
    if list(msg.name) != list(names):
        msg.name = list(names)
    msg.position = _float_array(msg.position, position)
    msg.velocity = _float_array(msg.velocity, velocity)
    msg.effort = _float_array(msg.effort, effort)


def fill_measurement(
    msg: Any,
    k: int,
    dt_ns: int,
    y1: float,
    y3: float,
    effort: float,
    names: Sequence[str] = JOINT_NAMES,
) -> None:
    """``joint_states`` of sample ``k``: position (q_m, q_l), effort (u_{k-1}, 0), no velocity.

    ``effort`` holds one value per joint as JointState requires: the motor's torque
    applied over [t_{k-1}, t_k) and 0 for the unactuated link (docs/design.md §7).
    ``names``: the (actuated, unactuated) joints (a class-(1) file's ``joint_names``).
    """
    _fill_joint_state(msg, k * dt_ns, (y1, y3), (), (effort, 0.0), names)


def fill_ground_truth(
    msg: Any,
    k: int,
    dt_ns: int,
    state: Sequence[float],
    effort: float,
    names: Sequence[str] = JOINT_NAMES,
) -> None:
    """``joint_states/ground_truth`` of sample ``k``: the full state and u_{k-1}."""
    x1, x2, x3, x4 = state
    _fill_joint_state(msg, k * dt_ns, (x1, x3), (x2, x4), (effort, 0.0), names)


def fill_estimate(msg: Any, k: int, dt_ns: int, xh: Sequence[float]) -> None:
    """``joint_states/estimate`` of sample ``k``: positions (x̂1, x̂3), velocities (x̂2, x̂4)."""
    fill_estimate_ns(msg, k * dt_ns, xh)


def fill_estimate_ns(
    msg: Any, stamp_ns: int, xh: Sequence[float], names: Sequence[str] = JOINT_NAMES
) -> None:
    """``joint_states/estimate`` stamped ``stamp_ns`` (the measurement's stamp, design.md §7.1)."""
    x1, x2, x3, x4 = xh
    _fill_joint_state(msg, stamp_ns, (x1, x3), (x2, x4), (), names)


def decode_effort_command(msg: Any) -> float:
    """``effort_controller/commands`` (Float64MultiArray, one value) → u [N·m].

    Raises
    ------
    MessageRejected
        Not exactly one value, or not finite.
    """
    data = msg.data
    if len(data) != 1:
        raise MessageRejected(f"effort command has {len(data)} values, expected 1 (motor)")
    return _finite_scalar(data[0], "effort command")


def fill_effort_command(msg: Any, u: float) -> None:
    """``effort_controller/commands`` holding the single motor torque ``u``."""
    msg.data = _float_array(msg.data, (u,))


# --------------------------------------------------------------------------- references


class TrajectoryPointValues(NamedTuple):
    """One point of a decoded trajectory, for the unactuated joint.

    ``time_from_start`` [s] (nanoseconds / 1e9), ``position`` [rad], ``velocity`` and
    ``acceleration`` [rad/s, rad/s²] or None when the point carries none.
    """

    time_from_start: float
    position: float
    velocity: float | None
    acceleration: float | None


def decode_setpoint(msg: Any) -> float:
    """``controller/setpoint`` (Float64MultiArray, one value) → the setpoint [rad].

    Raises
    ------
    MessageRejected
        Not exactly one value, or not finite.
    """
    data = msg.data
    if len(data) != 1:
        raise MessageRejected(f"setpoint has {len(data)} values, expected 1")
    return _finite_scalar(data[0], "setpoint")


def decode_joint_trajectory(
    msg: Any, joint: str
) -> tuple[int | None, tuple[TrajectoryPointValues, ...]]:
    """``controller/joint_trajectory`` → (header.stamp [ns] or None when 0, the points of
    ``joint``).

    Raises
    ------
    MessageRejected
        ``joint`` not in ``joint_names`` (or named twice), no points, a point whose
        positions, velocities or accelerations do not have one value per joint, a value or
        a time not finite or negative.
    """
    names = list(msg.joint_names)
    if names.count(joint) != 1:
        raise MessageRejected(f"joint_names {names} must name the unactuated joint {joint!r} once")
    i, n = names.index(joint), len(names)
    if len(msg.points) == 0:
        raise MessageRejected("trajectory has no points (to stop, send one point to hold)")
    out = []
    for j, pt in enumerate(msg.points):
        if len(pt.positions) != n:
            raise MessageRejected(f"point {j}: {len(pt.positions)} positions for {n} joints")
        opt = []
        for key in ("velocities", "accelerations"):
            vals = getattr(pt, key)
            if len(vals) not in (0, n):
                raise MessageRejected(f"point {j}: {len(vals)} {key} for {n} joints")
            opt.append(_finite_scalar(vals[i], f"point {j} {key}") if len(vals) else None)
        d = pt.time_from_start
        ns = int(d.sec) * NS_PER_S + int(d.nanosec)
        if ns < 0:
            raise MessageRejected(f"point {j}: time_from_start is negative")
        pos = _finite_scalar(pt.positions[i], f"point {j} position")
        out.append(TrajectoryPointValues(ns / NS_PER_S, pos, opt[0], opt[1]))
    stamp = stamp_to_ns(msg.header.stamp)
    return (None if stamp == 0 else stamp), tuple(out)


# --------------------------------------------------------------------------- USV


class USVSample(NamedTuple):
    """A decoded ``odom`` sample.

    Attributes
    ----------
    stamp_ns : int
    state : tuple of 6 floats
        (x, y, ψ, u, v, r); ψ is the principal value in (−π, π] (see
        :func:`unwrap_angle`).
    """

    stamp_ns: int
    state: tuple[float, float, float, float, float, float]


class Wrench(NamedTuple):
    """A decoded ``cmd_wrench``: stamp [ns], τu [N], τr [N·m]."""

    stamp_ns: int
    tau_u: float
    tau_r: float


def _nudged(v: float, steps: int) -> float:
    for _ in range(abs(steps)):
        v = math.nextafter(v, math.inf if steps > 0 else -math.inf)
    return v


_NUDGES: Final = tuple(
    sorted(
        ((dz, dw) for dz in range(-2, 3) for dw in range(-2, 3) if (dz, dw) != (0, 0)),
        key=lambda d: (abs(d[0]) + abs(d[1]), d),
    )
)


def yaw_quaternion(psi: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``psi`` about z (REP-103) that decodes to ``psi`` exactly.

    (sin(ψ/2), cos(ψ/2)) decodes back to ψ to within an ulp; for ψ in (−π, π] the
    encoder moves z or w by an ulp or two (the quaternion stays unit to 1e-16) until
    :func:`quaternion_yaw` returns ψ bit for bit, so odometry carries the heading
    losslessly and a lock-step USV run equals the offline one exactly.
    """
    half = 0.5 * psi
    z, w = math.sin(half), math.cos(half)
    if not (-math.pi < psi <= math.pi) or quaternion_yaw(0.0, 0.0, z, w) == psi:
        return (0.0, 0.0, z, w)
    for dz, dw in _NUDGES:
        zz, ww = _nudged(z, dz), _nudged(w, dw)
        if quaternion_yaw(0.0, 0.0, zz, ww) == psi:
            return (0.0, 0.0, zz, ww)
    return (0.0, 0.0, z, w)


def quaternion_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw of a quaternion; for a pure yaw ``2·atan2(z, w)`` (the tighter round trip)."""
    if x == 0.0 and y == 0.0:
        psi = 2.0 * math.atan2(z, w)
        if psi > math.pi:
            psi -= 2.0 * math.pi
        elif psi <= -math.pi:
            psi += 2.0 * math.pi
        return psi
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def unwrap_angle(psi: float, previous: float | None) -> float:
    """``psi`` plus the multiple of 2π closest to ``previous`` (continuity of ψ).

    Odometry carries the heading as a quaternion, i.e. modulo 2π; the USV
    controller needs the continuous ψ (z3 = ψ, Eq. 51).
    """
    if previous is None:
        return psi
    turns = round((previous - psi) / (2.0 * math.pi))
    return psi + turns * 2.0 * math.pi if turns else psi


def decode_odometry(msg: Any) -> USVSample:
    """``odom`` (nav_msgs/Odometry) → (stamp, (x, y, ψ, u, v, r)).

    Pose in the ``odom`` frame, twist in ``base_link`` (REP-105): u = linear.x,
    v = linear.y, r = angular.z.

    Raises
    ------
    MessageRejected
        Non-finite values or a quaternion whose norm is not 1 (±1e-6).
    """
    pose = msg.pose.pose
    tw = msg.twist.twist
    px, py, _ = _finite((pose.position.x, pose.position.y, pose.position.z), "position")
    qx, qy, qz, qw = _finite(
        (pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w),
        "orientation",
    )
    norm2 = qx * qx + qy * qy + qz * qz + qw * qw
    if abs(norm2 - 1.0) > 2e-6:
        raise MessageRejected(f"orientation quaternion has norm {math.sqrt(norm2):.6g}, not 1")
    u, v, _ = _finite((tw.linear.x, tw.linear.y, tw.linear.z), "twist.linear")
    _, _, r = _finite((tw.angular.x, tw.angular.y, tw.angular.z), "twist.angular")
    psi = quaternion_yaw(qx, qy, qz, qw)
    return USVSample(stamp_to_ns(msg.header.stamp), (px, py, psi, u, v, r))


def fill_odometry(msg: Any, k: int, dt_ns: int, state: Sequence[float]) -> None:
    """``odom`` of sample ``k`` from the USV state (x, y, ψ, u, v, r)."""
    x, y, psi, u, v, r = state
    fill_stamp(msg.header.stamp, k, dt_ns)
    msg.header.frame_id = ODOM_FRAME
    msg.child_frame_id = BASE_FRAME
    p = msg.pose.pose
    p.position.x, p.position.y, p.position.z = float(x), float(y), 0.0
    o = p.orientation
    o.x, o.y, o.z, o.w = yaw_quaternion(float(psi))
    t = msg.twist.twist
    t.linear.x, t.linear.y, t.linear.z = float(u), float(v), 0.0
    t.angular.x, t.angular.y, t.angular.z = 0.0, 0.0, float(r)


def decode_wrench(msg: Any) -> Wrench:
    """``cmd_wrench`` (WrenchStamped) → (stamp, τu = force.x, τr = torque.z).

    The unactuated components (force.y, force.z, torque.x, torque.y) are ignored
    but must be finite.

    Raises
    ------
    MessageRejected
    """
    f = msg.wrench.force
    tq = msg.wrench.torque
    fx, _, _ = _finite((f.x, f.y, f.z), "force")
    _, _, tz = _finite((tq.x, tq.y, tq.z), "torque")
    return Wrench(stamp_to_ns(msg.header.stamp), fx, tz)


def fill_wrench(msg: Any, k: int, dt_ns: int, tau_u: float, tau_r: float) -> None:
    """``cmd_wrench`` for sample ``k`` (frame ``base_link``)."""
    fill_wrench_ns(msg, k * dt_ns, tau_u, tau_r)


def fill_wrench_ns(msg: Any, stamp_ns: int, tau_u: float, tau_r: float) -> None:
    """``cmd_wrench`` stamped ``stamp_ns`` (the odometry's stamp; frame ``base_link``)."""
    fill_stamp_ns(msg.header.stamp, stamp_ns)
    msg.header.frame_id = BASE_FRAME
    f = msg.wrench.force
    f.x, f.y, f.z = float(tau_u), 0.0, 0.0
    tq = msg.wrench.torque
    tq.x, tq.y, tq.z = 0.0, 0.0, float(tau_r)


# --------------------------------------------------------------------------- status


def fill_status_layout(
    msg: Any, fields: Sequence[str], dim_factory: Callable[[], Any] | None = None
) -> None:
    """Write the status layout (label = comma-joined ``fields``) into a Float64MultiArray.

    Parameters
    ----------
    msg : Float64MultiArray-like
    fields : sequence of str
    dim_factory : callable, optional
        Makes a ``std_msgs/MultiArrayDimension`` (the rclpy or rosbags class);
        needed when ``msg.layout.dim`` is empty.
    """
    dims = list(msg.layout.dim)
    if not dims:
        if dim_factory is None:
            raise ValueError("msg.layout.dim is empty: pass dim_factory")
        dims = [dim_factory()]
    d = dims[0]
    d.label = status_label(fields)
    d.size = len(fields)
    d.stride = len(fields)
    msg.layout.dim = dims[:1]
    msg.layout.data_offset = 0


def fill_status(
    msg: Any,
    fields: Sequence[str],
    values: Sequence[float],
    dim_factory: Callable[[], Any] | None = None,
) -> None:
    """A ``controller/status`` message: layout (when not already set) and one row."""
    if len(values) != len(fields):
        raise ValueError(f"{len(values)} status values for {len(fields)} fields")
    label = status_label(fields)
    if not msg.layout.dim or msg.layout.dim[0].label != label:
        fill_status_layout(msg, fields, dim_factory)
    msg.data = _float_array(msg.data, [float(v) for v in values])


def decode_status(msg: Any, fields: Sequence[str] | None = None) -> dict[str, float]:
    """``controller/status`` → {field: value}.

    Parameters
    ----------
    fields : sequence of str, optional
        When given, the message's label must list exactly these fields.

    Raises
    ------
    MessageRejected
        No layout, label/data length mismatch, or unexpected fields. Values are
        not required to be finite (the status reports what the controller computed).
    """
    if not len(msg.layout.dim):
        raise MessageRejected("status message has no layout (expected dim[0].label)")
    names = tuple(str(msg.layout.dim[0].label).split(","))
    if fields is not None and names != tuple(fields):
        raise MessageRejected(f"status fields {list(names)} != expected {list(fields)}")
    data = msg.data
    if len(data) != len(names):
        raise MessageRejected(f"status has {len(data)} values for {len(names)} fields")
    return {n: float(v) for n, v in zip(names, data)}


__all__ = [
    "BASE_FRAME",
    "FJM_STATUS_FIELDS",
    "FJM_MARKER_FRAME",
    "FJM_TOPICS",
    "JOINT_LINK",
    "JOINT_MOTOR",
    "JOINT_NAMES",
    "JointSample",
    "MSG_CLOCK",
    "MSG_DIAGNOSTIC_ARRAY",
    "MSG_FLOAT64_MULTI_ARRAY",
    "MSG_JOINT_STATE",
    "MSG_JOINT_TRAJECTORY",
    "MSG_PATH",
    "MSG_MARKER_ARRAY",
    "MSG_ODOMETRY",
    "MSG_TIME",
    "MSG_WRENCH_STAMPED",
    "Measurement",
    "MessageRejected",
    "NS_PER_S",
    "ODOM_FRAME",
    "RESYNC_AFTER",
    "StampTracker",
    "StampVerdict",
    "TrajectoryPointValues",
    "TOPIC_CLOCK",
    "TOPIC_CMD_WRENCH",
    "TOPIC_DIAGNOSTICS",
    "TOPIC_EFFORT_COMMANDS",
    "TOPIC_ESTIMATE",
    "TOPIC_GROUND_TRUTH",
    "TOPIC_JOINT_STATES",
    "TOPIC_JOINT_TRAJECTORY",
    "TOPIC_PATH",
    "TOPIC_MARKERS",
    "TOPIC_ODOM",
    "TOPIC_RUN_DONE",
    "TOPIC_SETPOINT",
    "TOPIC_STATUS",
    "USVSample",
    "USV_MARKER_FRAME",
    "USV_STATUS_FIELDS",
    "USV_TOPICS",
    "Wrench",
    "decode_effort_command",
    "decode_estimate",
    "decode_ground_truth",
    "decode_joint_sample",
    "decode_joint_trajectory",
    "decode_measurement",
    "decode_odometry",
    "decode_setpoint",
    "decode_status",
    "decode_wrench",
    "fill_clock",
    "fill_effort_command",
    "fill_estimate",
    "fill_estimate_ns",
    "fill_ground_truth",
    "fill_measurement",
    "fill_odometry",
    "fill_stamp",
    "fill_stamp_ns",
    "fill_status",
    "fill_status_layout",
    "fill_wrench",
    "fill_wrench_ns",
    "fjm_status_values",
    "index_from_ns",
    "joint_order",
    "period_ns",
    "quaternion_yaw",
    "sample_index",
    "sample_stamp",
    "sample_time",
    "stamp_to_ns",
    "status_label",
    "unwrap_angle",
    "usv_status_values",
    "yaw_quaternion",
]
