"""Property-based robustness of the ROS message interface and the nodes (docs/design.md §7).

* Decoders (:mod:`ums_control.interface`): rclpy messages *and* rosbags typestore
  messages (the classes a bag decodes to) with NaN, ±Inf, 1e308, empty or
  wrong-length arrays, unknown / duplicated / missing / reordered joint names and
  invalid stamps either decode to finite floats (reordered names mapped by name) or
  raise :class:`MessageRejected` — never any other exception. The same CDR bytes
  decode alike through rclpy and through rosbags.
* Nodes, in-process on a private rclpy context and domain: a stream of valid
  samples interleaved with hypothesis-generated junk is fed to the subscription
  callbacks of the observer, the controller (FJM and USV) and the plant. Every junk
  message is counted as rejected, nothing published is non-finite, and the output
  and the state after the stream equal those of the same stream without junk. The
  streams also repeat the last accepted stamp (a plant's start-up re-send), with
  the same or other valid values: each repeat is counted as a duplicate and answered
  with the stored output, never taken for a new sample. The
  nodes run scenarios whose every section differs from their defaults
  (``test/support/_scenarios.py``), and without junk their estimates and commands equal the
  offline simulator's bit for bit.
* A few explicit robustness cases (far-future stamps, huge but finite inputs)
  that a fuzzer finds quickly are spelled out as their own tests.

Publishers are wrapped (``publisher.publish`` replaced by a recorder) so no DDS
traffic is needed; the nodes are never spun.
"""

from __future__ import annotations

import itertools
import math
import os
import tempfile
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import _inprocess
import numpy as np
import pytest
from _procs import domain_id
from _scenarios import assert_every_section_changed, write_changed
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_LOG_DIR"] = tempfile.mkdtemp(prefix="ums_fuzz_messages_roslog_")

rclpy = pytest.importorskip("rclpy")

from geometry_msgs.msg import WrenchStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from ums_control import interface as itf  # noqa: E402
from ums_control.bag import BagMessage  # noqa: E402
from ums_control.config import ScenarioFile, load_scenario  # noqa: E402
from ums_control.core.simulate import simulate  # noqa: E402
from ums_control.interface import JOINT_NAMES, MessageRejected  # noqa: E402

pytestmark = pytest.mark.ros

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types
NS = itf.NS_PER_S
INT32 = (-(2**31), 2**31 - 1)
UINT32 = (0, 2**32 - 1)

# derandomize: the same examples on every run (CI); raise max_examples locally to fuzz longer
FAST = settings(
    max_examples=120,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
NODE = settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)


# --------------------------------------------------------------------------- values

NASTY = (math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, -0.0, 5e-324, 1.0)
nasty_float = st.one_of(
    st.sampled_from(NASTY),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-10.0, max_value=10.0),
)
finite_float = st.floats(allow_nan=False, allow_infinity=False)
name_pool = st.sampled_from(["motor", "link", "extra", "", "Motor", "link "])
names_st = st.one_of(
    st.permutations(list(JOINT_NAMES)),
    st.lists(name_pool, max_size=4),
)
pair_st = st.lists(st.floats(-10.0, 10.0), min_size=2, max_size=2)
# about half the arrays are a valid pair, so that accepted messages are common too
array_st = st.one_of(pair_st, pair_st, st.lists(nasty_float, max_size=4))
stamp_st = st.one_of(
    st.tuples(st.integers(*INT32), st.integers(*UINT32)),
    st.tuples(st.integers(0, 10**6), st.integers(0, NS - 1)),
    st.tuples(st.integers(0, 5), st.sampled_from([0, 999_999_999, 1_000_000_000, 2**32 - 1])),
)
# rosbags messages are plain dataclasses: stamps outside the message types' ranges too
wide_stamp_st = st.one_of(
    stamp_st,
    st.tuples(st.integers(-(2**40), 2**40), st.integers(-(2**33), 2**33)),
)


def _all_finite(values: Sequence[float]) -> bool:
    return all(math.isfinite(float(v)) for v in values)


def _stamp_ok(sec: int, nsec: int) -> bool:
    return sec >= 0 and 0 <= nsec < NS


def _assert_finite_result(out: Any) -> None:
    """Every float in a decoded NamedTuple (nested tuples too) is a finite Python float."""
    for v in out:
        if isinstance(v, tuple):
            _assert_finite_result(v)
        elif v is None:
            continue
        elif isinstance(v, int) and not isinstance(v, bool):
            assert v >= 0
        else:
            assert type(v) is float, type(v)
            assert math.isfinite(v), out


# --------------------------------------------------------------------------- messages


def rclpy_joint_state(
    sec: int,
    nsec: int,
    names: Sequence[str],
    position: Sequence[float],
    velocity: Sequence[float],
    effort: Sequence[float],
) -> JointState:
    m = JointState()
    m.header.stamp.sec = sec
    m.header.stamp.nanosec = nsec
    m.name = list(names)
    m.position = [float(v) for v in position]
    m.velocity = [float(v) for v in velocity]
    m.effort = [float(v) for v in effort]
    return m


def _rb_time(sec: int, nsec: int) -> Any:
    return T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)


def _rb_header(sec: int, nsec: int, frame: str = "") -> Any:
    return T["std_msgs/msg/Header"](stamp=_rb_time(sec, nsec), frame_id=frame)


def rosbags_joint_state(
    sec: int,
    nsec: int,
    names: Sequence[str],
    position: Sequence[float],
    velocity: Sequence[float],
    effort: Sequence[float],
) -> Any:
    return T["sensor_msgs/msg/JointState"](
        header=_rb_header(sec, nsec),
        name=list(names),
        position=np.asarray(position, dtype=np.float64),
        velocity=np.asarray(velocity, dtype=np.float64),
        effort=np.asarray(effort, dtype=np.float64),
    )


def rosbags_from_rclpy(msg: Any, msgtype: str) -> Any:
    """The rclpy message serialized by rclpy, read back as a bag reads it (rosbags)."""
    return BagMessage("/fuzz", msgtype, 0, serialize_message(msg)).decode()


def _joint_indices(names: Sequence[str]) -> tuple[int, int] | None:
    """(motor, link) indices when each appears exactly once; other joints are ignored."""
    names = list(names)
    if names.count("motor") != 1 or names.count("link") != 1:
        return None
    return names.index("motor"), names.index("link")


def _expected_per_joint(names: Sequence[str], *arrays: Sequence[float]) -> tuple | None:
    """(motor, link) values of each array when the message must be accepted, else None.

    One value per joint of the message; the motor's and link's must be finite (SPEC
    §7.1: joints besides motor and link are ignored, their values too).
    """
    idx = _joint_indices(names)
    if idx is None:
        return None
    out = []
    for arr in arrays:
        if len(arr) != len(names):
            return None
        pair = (float(arr[idx[0]]), float(arr[idx[1]]))
        if not _all_finite(pair):
            return None
        out.append(pair)
    return tuple(out)


# --------------------------------------------------------------------------- decoders


def _check_measurement(msg: Any, sec: int, nsec: int, names, position, effort) -> None:
    """Positions mapped by name; the motor's effort as given (NaN too), None when empty."""
    expected = _expected_per_joint(list(names), position)
    accept = expected is not None and _stamp_ok(sec, nsec)
    accept = accept and (len(effort) == 0 or len(effort) == len(names))
    try:
        out = itf.decode_measurement(msg)
    except MessageRejected as exc:
        assert not accept, f"valid measurement rejected: {exc.reason}"
        assert exc.reason and "\n" not in exc.reason
        event("rejected")
        return
    assert accept, f"invalid measurement accepted: {out}"
    event("accepted")
    ((y1, y3),) = expected
    assert (out.stamp_ns, out.y1, out.y3) == (sec * NS + nsec, y1, y3)
    assert type(out.y1) is float and type(out.y3) is float
    if len(effort) == 0:
        assert out.effort is None
    else:
        want = float(effort[list(names).index("motor")])
        assert type(out.effort) is float
        assert out.effort == want or (math.isnan(want) and math.isnan(out.effort))


@FAST
@given(stamp_st, names_st, array_st, array_st, array_st)
def test_decode_measurement_rclpy(stamp, names, position, velocity, effort) -> None:
    """decode_measurement: positions mapped by name, or MessageRejected (velocity ignored)."""
    sec, nsec = stamp
    msg = rclpy_joint_state(sec, nsec, names, position, velocity, effort)
    _check_measurement(msg, sec, nsec, names, position, effort)
    # the same bytes decoded by rosbags (what a bag holds) decode alike
    _check_measurement(
        rosbags_from_rclpy(msg, itf.MSG_JOINT_STATE), sec, nsec, names, position, effort
    )


@FAST
@given(wide_stamp_st, names_st, array_st, array_st, array_st)
def test_decode_measurement_rosbags(stamp, names, position, velocity, effort) -> None:
    """The same on rosbags typestore messages, including negative sec / nanosec."""
    sec, nsec = stamp
    msg = rosbags_joint_state(sec, nsec, names, position, velocity, effort)
    _check_measurement(msg, sec, nsec, names, position, effort)


@FAST
@given(stamp_st, names_st, array_st, array_st, array_st, st.booleans())
def test_decode_full_state(stamp, names, position, velocity, effort, rosbags) -> None:
    """decode_estimate / decode_ground_truth: x = (q_m, dq_m, q_l, dq_l) or MessageRejected."""
    sec, nsec = stamp
    make = rosbags_joint_state if rosbags else rclpy_joint_state
    msg = make(sec, nsec, names, position, velocity, effort)
    for decode, need_effort in ((itf.decode_estimate, False), (itf.decode_ground_truth, True)):
        pv = _expected_per_joint(list(names), position, velocity)
        eff = _expected_per_joint(list(names), effort)
        accept = pv is not None and _stamp_ok(sec, nsec)
        if need_effort or len(effort):
            accept = accept and eff is not None
        try:
            out = decode(msg)
        except MessageRejected as exc:
            assert not accept, f"{decode.__name__}: valid message rejected: {exc.reason}"
            continue
        assert accept, f"{decode.__name__}: invalid message accepted: {out}"
        _assert_finite_result(out)
        (q1, q3), (v1, v3) = pv
        assert out.stamp_ns == sec * NS + nsec
        assert out.state == (q1, v1, q3, v3)
        assert out.effort == (eff[0][0] if (need_effort or len(effort)) else None)


@FAST
@given(
    st.lists(finite_float, min_size=2, max_size=2),
    st.lists(finite_float, min_size=2, max_size=2),
    st.lists(finite_float, min_size=2, max_size=2),
    st.integers(0, 10**9),
)
def test_reordered_joint_names_map_by_name(pos, vel, eff, k) -> None:
    """(link, motor) with permuted arrays decodes exactly as (motor, link)."""
    sec, nsec = itf.sample_stamp(k, 1_000_000)
    ordered = rclpy_joint_state(sec, nsec, JOINT_NAMES, pos, vel, eff)
    swapped = rclpy_joint_state(sec, nsec, JOINT_NAMES[::-1], pos[::-1], vel[::-1], eff[::-1])
    assert itf.decode_measurement(swapped) == itf.decode_measurement(ordered)
    assert itf.decode_estimate(swapped) == itf.decode_estimate(ordered)
    assert itf.decode_ground_truth(swapped) == itf.decode_ground_truth(ordered)
    rb = rosbags_from_rclpy(swapped, itf.MSG_JOINT_STATE)
    assert itf.decode_ground_truth(rb) == itf.decode_ground_truth(ordered)


quat_st = st.one_of(
    st.floats(-4.0, 4.0).map(itf.yaw_quaternion),
    st.tuples(nasty_float, nasty_float, nasty_float, nasty_float),
    st.sampled_from([(0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.1), (0.0, 0.0, 0.0, -1.0)]),
)
vec3_st = st.tuples(nasty_float, nasty_float, nasty_float)


def _odometry(sec, nsec, pos, quat, lin, ang) -> Odometry:
    m = Odometry()
    m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
    p = m.pose.pose
    p.position.x, p.position.y, p.position.z = pos
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = quat
    t = m.twist.twist
    t.linear.x, t.linear.y, t.linear.z = lin
    t.angular.x, t.angular.y, t.angular.z = ang
    return m


@FAST
@given(stamp_st, vec3_st, quat_st, vec3_st, vec3_st)
def test_decode_odometry(stamp, pos, quat, lin, ang) -> None:
    """decode_odometry: finite (x, y, ψ ∈ (−π, π], u, v, r) or MessageRejected."""
    sec, nsec = stamp
    msg = _odometry(sec, nsec, pos, quat, lin, ang)
    qx, qy, qz, qw = quat
    finite = _all_finite((*pos, *quat, *lin, *ang))
    accept = finite and _stamp_ok(sec, nsec)
    if finite:
        accept = accept and abs(qx * qx + qy * qy + qz * qz + qw * qw - 1.0) <= 2e-6
    for m in (msg, rosbags_from_rclpy(msg, itf.MSG_ODOMETRY)):
        try:
            out = itf.decode_odometry(m)
        except MessageRejected:
            assert not accept, "valid odometry rejected"
            continue
        assert accept, f"invalid odometry accepted: {out}"
        _assert_finite_result(out)
        x, y, psi, u, v, r = out.state
        assert (x, y, u, v, r) == (pos[0], pos[1], lin[0], lin[1], ang[2])
        assert -math.pi < psi <= math.pi
        if qx == 0.0 and qy == 0.0:
            back = itf.yaw_quaternion(psi)
            assert math.isclose(abs(back[2] * qz + back[3] * qw), 1.0, abs_tol=1e-5)


@FAST
@given(stamp_st, vec3_st, vec3_st, st.booleans())
def test_decode_wrench(stamp, force, torque, rosbags) -> None:
    """decode_wrench: finite (τu, τr) — every component must be finite — or MessageRejected."""
    sec, nsec = stamp
    m = WrenchStamped()
    m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
    m.wrench.force.x, m.wrench.force.y, m.wrench.force.z = force
    m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z = torque
    msg = rosbags_from_rclpy(m, itf.MSG_WRENCH_STAMPED) if rosbags else m
    accept = _all_finite((*force, *torque)) and _stamp_ok(sec, nsec)
    try:
        out = itf.decode_wrench(msg)
    except MessageRejected:
        assert not accept
        return
    assert accept, f"invalid wrench accepted: {out}"
    _assert_finite_result(out)
    assert out == itf.Wrench(sec * NS + nsec, force[0], torque[2])


@FAST
@given(st.lists(nasty_float, max_size=4), st.booleans())
def test_decode_effort_command(data, rosbags) -> None:
    """decode_effort_command: exactly one finite value, else MessageRejected."""
    m = Float64MultiArray(data=[float(v) for v in data])
    msg = rosbags_from_rclpy(m, itf.MSG_FLOAT64_MULTI_ARRAY) if rosbags else m
    try:
        u = itf.decode_effort_command(msg)
    except MessageRejected:
        assert not (len(data) == 1 and math.isfinite(data[0]))
        return
    assert len(data) == 1 and type(u) is float and u == data[0] and math.isfinite(u)


@pytest.mark.parametrize(
    ("decode", "data", "reason"),
    [
        (itf.decode_effort_command, [], "effort command has 0 values, expected 1 (motor)"),
        (itf.decode_effort_command, [1.0, 2.0], "effort command has 2 values, expected 1 (motor)"),
        (itf.decode_effort_command, [math.nan], "effort command is not finite (nan)"),
        (itf.decode_setpoint, [1.0, 2.0], "setpoint has 2 values, expected 1"),
        (itf.decode_setpoint, [-math.inf], "setpoint is not finite (-inf)"),
    ],
)
def test_one_value_decoders_reasons(decode: Any, data: list[float], reason: str) -> None:
    """The effort command and the setpoint share one decoder; each keeps its own reason."""
    with pytest.raises(MessageRejected) as info:
        decode(Float64MultiArray(data=data))
    assert info.value.reason == reason
    assert decode(Float64MultiArray(data=[0.25])) == 0.25


@pytest.mark.parametrize(
    ("sec", "nsec"),
    [(-1, 0), (0, -1), (0, NS), (-(2**31), 0), (3, 2**32 - 1), (0, -(2**40))],
)
def test_invalid_stamps_are_rejected(sec: int, nsec: int) -> None:
    """Negative time, negative or ≥1e9 nanosec: MessageRejected from every stamped decoder."""
    js = rosbags_joint_state(sec, nsec, JOINT_NAMES, [0.0, 0.0], [0.0, 0.0], [0.0, 0.0])
    for decode in (itf.decode_measurement, itf.decode_estimate, itf.decode_ground_truth):
        with pytest.raises(MessageRejected):
            decode(js)
    with pytest.raises(MessageRejected):
        itf.sample_index(js.header.stamp, 1_000_000)


# --------------------------------------------------------------------------- nodes

K = 30
"""Valid samples per node stream."""
_COUNTER = itertools.count()


@pytest.fixture(scope="module")
def ros_context() -> Iterator[Context]:
    with _inprocess.ros_context(domain_id()) as ctx:
        yield ctx


def _changed(tmp: pytest.TempPathFactory, name: str) -> ScenarioFile:
    sf = load_scenario(write_changed(tmp.mktemp(name), name))
    assert_every_section_changed(sf, name)
    return sf


@pytest.fixture(scope="module")
def fjm(tmp_path_factory: pytest.TempPathFactory) -> ScenarioFile:
    return _changed(tmp_path_factory, "fjm_changed")


@pytest.fixture(scope="module")
def usv(tmp_path_factory: pytest.TempPathFactory) -> ScenarioFile:
    return _changed(tmp_path_factory, "usv_changed")


def make_node(cls: type, ctx: Context, sf: ScenarioFile, section: str) -> Any:
    """A node on ``ctx`` with the scenario's section as parameter overrides (unique name)."""
    name = f"{section}_fz{os.getpid()}_{next(_COUNTER)}"
    return _inprocess.node_in_process(cls, ctx, name, sf.sections[section])


class Recorder:
    """Replaces ``publisher.publish`` by a recorder of a converted copy of each message."""

    def __init__(self) -> None:
        self.msgs: dict[str, list[tuple[Any, ...]]] = {}

    def wrap(self, key: str, pub: Any, convert: Callable[[Any], tuple[Any, ...]]) -> None:
        out = self.msgs.setdefault(key, [])
        pub.publish = lambda msg: out.append(convert(msg))


def _js_tuple(m: Any) -> tuple[Any, ...]:
    return (
        m.header.stamp.sec,
        m.header.stamp.nanosec,
        tuple(m.name),
        tuple(m.position),
        tuple(m.velocity),
        tuple(m.effort),
    )


def _data_tuple(m: Any) -> tuple[Any, ...]:
    return tuple(m.data)


def _wrench_tuple(m: Any) -> tuple[Any, ...]:
    f, t = m.wrench.force, m.wrench.torque
    return (m.header.stamp.sec, m.header.stamp.nanosec, f.x, f.y, f.z, t.x, t.y, t.z)


def _odom_tuple(m: Any) -> tuple[Any, ...]:
    p, t = m.pose.pose, m.twist.twist
    return (
        m.header.stamp.sec,
        m.header.stamp.nanosec,
        p.position.x,
        p.position.y,
        p.position.z,
        p.orientation.x,
        p.orientation.y,
        p.orientation.z,
        p.orientation.w,
        t.linear.x,
        t.linear.y,
        t.linear.z,
        t.angular.x,
        t.angular.y,
        t.angular.z,
    )


def _clock_tuple(m: Any) -> tuple[Any, ...]:
    return (m.clock.sec, m.clock.nanosec)


def assert_all_finite(rec: Recorder) -> None:
    for key, msgs in rec.msgs.items():
        for m in msgs:
            for v in m:
                if isinstance(v, float):
                    assert math.isfinite(v), f"non-finite value published on {key}: {m}"
                elif isinstance(v, tuple):
                    assert all(math.isfinite(x) for x in v if isinstance(x, float)), (
                        f"non-finite value published on {key}: {m}"
                    )


@pytest.fixture(scope="module")
def fjm_run(fjm: ScenarioFile) -> dict[str, Any]:
    """K samples of the offline closed loop: measurements, efforts, estimates."""
    res = simulate(fjm.scenario, duration=K * fjm.scenario.run.dt)
    s = res.signals
    u = [float(v) for v in s["u"][:K]]
    return {
        "y": [(float(s["q_m"][k]), float(s["q_l"][k])) for k in range(K)],
        "u_prev": [0.0, *u[:-1]],
        "u": u,
        "xh": [
            tuple(float(s[n][k]) for n in ("q_m_hat", "dq_m_hat", "q_l_hat", "dq_l_hat"))
            for k in range(K)
        ],
    }


@pytest.fixture(scope="module")
def usv_offline(usv: ScenarioFile) -> Any:
    """K samples of the offline USV closed loop."""
    return simulate(usv.scenario, duration=K * usv.scenario.run.dt)


@pytest.fixture(scope="module")
def usv_run(usv_offline: Any) -> list[tuple[float, ...]]:
    s = usv_offline.signals
    names = ("x", "y", "psi", "surge", "sway", "yaw_rate")
    return [tuple(float(s[n][k]) for n in names) for k in range(K)]


def measurement_msg(k: int, dt_ns: int, y: tuple[float, float], u: float, swap: bool) -> Any:
    sec, nsec = itf.sample_stamp(k, dt_ns)
    pos, eff = [y[0], y[1]], [u, 0.0]
    names = list(JOINT_NAMES)
    if swap:
        names, pos, eff = names[::-1], pos[::-1], eff[::-1]
    return rclpy_joint_state(sec, nsec, names, pos, [], eff)


def estimate_msg(k: int, dt_ns: int, xh: Sequence[float], swap: bool) -> Any:
    sec, nsec = itf.sample_stamp(k, dt_ns)
    pos, vel, names = [xh[0], xh[2]], [xh[1], xh[3]], list(JOINT_NAMES)
    if swap:
        names, pos, vel = names[::-1], pos[::-1], vel[::-1]
    return rclpy_joint_state(sec, nsec, names, pos, vel, [])


# Junk: (kind, payload) drawn by hypothesis, made into a message that must be rejected.
bad_value = st.sampled_from([math.nan, math.inf, -math.inf])
bad_names = st.sampled_from(
    [
        [],
        ["motor"],
        ["link"],
        ["motor", "motor"],
        ["link", "link"],
        ["motor", "elbow"],
        ["", "link"],
        ["Motor", "link"],
    ]
)  # (extra joints beside motor and link are valid input, design.md §7.1: test_foreign_plant.py)
joint_junk = st.one_of(
    st.tuples(st.just("nonfinite"), st.tuples(st.integers(0, 1), st.integers(0, 1), bad_value)),
    st.tuples(st.just("length"), st.tuples(st.integers(0, 1), st.sampled_from([0, 1, 3, 4]))),
    st.tuples(st.just("names"), bad_names),
    st.tuples(st.just("badstamp"), st.integers(0, 999_999)),
    st.tuples(st.just("older"), st.integers(1, 5)),
)
# (stamps off the sample grid are valid input since docs/design.md §7.1, so they are not junk)

# A repeat of the last accepted stamp, inserted before valid sample k >= 1 (so sample
# k - 1 is the last accepted): valid input, answered with the stored output and counted
# as a duplicate, never integrated as a new sample. Payload True: the repeat carries
# other (valid) values than the sample it repeats.
duplicate = st.tuples(st.just("duplicate"), st.booleans())
DUPLICATE_SHIFT = 0.125
"""Added to every value of a repeat that carries other values."""


def with_duplicates(junk: st.SearchStrategy[Any]) -> st.SearchStrategy[list[Any]]:
    """Lists of (k, junk) and (k, duplicate) to insert before valid sample k."""
    return st.lists(
        st.one_of(
            st.tuples(st.integers(0, K - 1), junk),
            st.tuples(st.integers(1, K - 1), duplicate),
        ),
        min_size=1,
        max_size=12,
    )


def counts(junk: Sequence[tuple[int, Any]]) -> tuple[int, int]:
    """(messages to be rejected, duplicates) of a junk list."""
    dups = sum(1 for _, j in junk if j[0] == "duplicate")
    return len(junk) - dups, dups


def expected_outputs(ref: Sequence[Any], junk: Sequence[tuple[int, Any]]) -> list[Any]:
    """The clean run's outputs ``ref`` (one per sample) as a stream with ``junk`` answers.

    A rejected message publishes nothing; a duplicate re-publishes the last output.
    """
    out = []
    for what, k, j in _stream(len(ref), junk):
        if what == "valid":
            out.append(ref[k])
        elif j[0] == "duplicate":
            out.append(ref[k - 1])
    return out


def _shifted(values: Sequence[float], shift: bool) -> tuple[float, ...]:
    return tuple(v + DUPLICATE_SHIFT if shift else v for v in values)


def _junk_stamp(kind: str, payload: Any, k: int, dt_ns: int) -> tuple[int, int]:
    """Stamp of a junk message inserted before valid sample k (samples < k accepted).

    ``older``: a sample before the last accepted one (for k < 2 there is none: an
    invalid stamp instead); ``badstamp``: ``nanosec`` out of [0, 1e9).
    """
    if kind == "older" and k >= 2:
        return itf.sample_stamp(max(0, k - 1 - payload), dt_ns)
    if kind in ("badstamp", "older"):
        sec, _ = itf.sample_stamp(k, dt_ns)
        return sec, NS + payload
    return itf.sample_stamp(k, dt_ns)


def junk_joint_state(
    kind: str, payload: Any, k: int, dt_ns: int, arrays: list[list[float]], empty: int
) -> Any:
    """A JointState that must be rejected, built from the valid arrays of sample k.

    ``arrays`` = [position, velocity, effort]; ``empty`` = index of the array that
    is legitimately empty (velocity of a measurement, effort of an estimate).
    """
    arrays = [list(a) for a in arrays]
    names = list(JOINT_NAMES)
    used = [i for i in range(3) if i != empty]
    sec, nsec = _junk_stamp(kind, payload, k, dt_ns)
    if kind == "nonfinite":
        which, idx, value = payload
        arrays[used[which]][idx] = value
    elif kind == "length":
        which, n = payload
        arrays[used[which]] = [0.25 * (i + 1) for i in range(n)]
    elif kind == "names":
        names = list(payload)
        for i in used:
            arrays[i] = [0.1 * (j + 1) for j in range(len(names))]
    elif kind == "extra":
        # the optional array present, but not one value per joint
        arrays[empty] = [0.5] * payload
    return rclpy_joint_state(sec, nsec, names, *arrays)


def _stream(n: int, junk: Sequence[tuple[int, Any]]) -> Iterator[tuple[str, int, Any]]:
    """("valid", k, None) for k < n with junk ("junk", k, j) inserted before sample k."""
    by_k: dict[int, list[Any]] = {}
    for k, j in junk:
        by_k.setdefault(k, []).append(j)
    for k in range(n):
        for j in by_k.get(k, []):
            yield "junk", k, j
        yield "valid", k, None


def _run_observer(ctx, sf, run, junk=(), swaps=None) -> tuple[Any, Recorder]:
    from ums_control.ros.observer_node import ObserverNode

    node = make_node(ObserverNode, ctx, sf, "observer")
    rec = Recorder()
    rec.wrap("estimate", node._pub, _js_tuple)
    try:
        for what, k, j in _stream(K, junk):
            if what == "valid":
                swap = bool(swaps[k]) if swaps is not None else False
                msg = measurement_msg(k, node.dt_ns, run["y"][k], run["u_prev"][k], swap)
            elif j[0] == "duplicate":
                y = _shifted(run["y"][k - 1], j[1])
                (u,) = _shifted([run["u_prev"][k - 1]], j[1])
                msg = measurement_msg(k - 1, node.dt_ns, (y[0], y[1]), u, False)
            else:
                kind, payload = j
                if kind == "nonfinite" and payload[:2] == (1, 1):
                    # the link's effort is not used (docs/design.md §7.1: a robot's joint_states
                    # may carry NaN there), so make the motor's effort non-finite
                    payload = (1, 0, payload[2])
                y1, y3 = run["y"][k]
                arrays = [[y1, y3], [], [run["u_prev"][k], 0.0]]
                msg = junk_joint_state(kind, payload, k, node.dt_ns, arrays, empty=1)
            node._on_sample(msg)
        state = {
            "estimate": node.observer.estimate,
            "rejected": node.health.rejected,
            "samples": node.health.samples,
            "last_index": node.last_index,
            "duplicates": node.health.extra.get("duplicates"),
        }
    finally:
        node.destroy_node()
    return state, rec


@pytest.fixture(scope="module")
def observer_reference(ros_context, fjm, fjm_run) -> tuple[Any, Recorder]:
    return _run_observer(ros_context, fjm, fjm_run)


junk_list = with_duplicates(joint_junk)
estimate_junk = st.one_of(joint_junk, st.tuples(st.just("extra"), st.sampled_from([1, 3])))
estimate_junk_list = with_duplicates(estimate_junk)
swaps_st = st.lists(st.booleans(), min_size=K, max_size=K)


@NODE
@given(junk=junk_list, swaps=swaps_st)
def test_observer_ignores_and_counts_junk(
    ros_context, fjm, fjm_run, observer_reference, junk, swaps
) -> None:
    """Observer: junk rejected and counted, estimates identical to the run without junk."""
    ref_state, ref = observer_reference
    assert ref_state["rejected"] == 0 and ref_state["samples"] == K
    # the node's estimates are the offline simulator's, bit for bit (docs/design.md §3, §7)
    got = [(m[3][0], m[4][0], m[3][1], m[4][1]) for m in ref.msgs["estimate"]]
    assert got == fjm_run["xh"]
    assert ref_state["duplicates"] == 0
    state, rec = _run_observer(ros_context, fjm, fjm_run, junk, swaps)
    assert_all_finite(rec)
    assert rec.msgs["estimate"] == expected_outputs(ref.msgs["estimate"], junk)
    assert state["estimate"] == ref_state["estimate"]
    assert (state["rejected"], state["duplicates"]) == counts(junk)
    assert state["samples"] == K and state["last_index"] == K - 1


def _run_fjm_controller(ctx, sf, run, junk=(), swaps=None) -> tuple[Any, Recorder]:
    from ums_control.ros.controller_node import ControllerNode

    node = make_node(ControllerNode, ctx, sf, "controller")
    rec = Recorder()
    rec.wrap("cmd", node._cmd_pub, _data_tuple)
    rec.wrap("status", node._status_pub, _data_tuple)
    try:
        for what, k, j in _stream(K, junk):
            xh = run["xh"][k]
            if what == "valid":
                swap = bool(swaps[k]) if swaps is not None else False
                msg = estimate_msg(k, node.dt_ns, xh, swap)
            elif j[0] == "duplicate":
                msg = estimate_msg(k - 1, node.dt_ns, _shifted(run["xh"][k - 1], j[1]), False)
            else:
                kind, payload = j
                arrays = [[xh[0], xh[2]], [xh[1], xh[3]], []]
                msg = junk_joint_state(kind, payload, k, node.dt_ns, arrays, empty=2)
            node._on_estimate(msg)
        state = {
            "rejected": node.health.rejected,
            "samples": node.health.samples,
            "last_index": node.last_index,
            "controller": node._scenario.controller,
            "duplicates": node.health.extra.get("duplicates"),
        }
    finally:
        node.destroy_node()
    return state, rec


@pytest.fixture(scope="module")
def fjm_controller_reference(ros_context, fjm, fjm_run) -> tuple[Any, Recorder]:
    return _run_fjm_controller(ros_context, fjm, fjm_run)


@NODE
@given(junk=estimate_junk_list, swaps=swaps_st)
def test_fjm_controller_ignores_and_counts_junk(
    ros_context, fjm, fjm_run, fjm_controller_reference, junk, swaps
) -> None:
    """FJM controller: junk estimates rejected and counted, commands unchanged."""
    ref_state, ref = fjm_controller_reference
    assert ref_state["rejected"] == 0 and len(ref.msgs["cmd"]) == K
    # the node's commands are the offline simulator's, bit for bit (docs/design.md §3)
    assert [c[0] for c in ref.msgs["cmd"]] == fjm_run["u"]
    assert ref_state["duplicates"] == 0
    state, rec = _run_fjm_controller(ros_context, fjm, fjm_run, junk, swaps)
    assert_all_finite(rec)
    assert rec.msgs["cmd"] == expected_outputs(ref.msgs["cmd"], junk)
    assert rec.msgs["status"] == expected_outputs(ref.msgs["status"], junk)
    assert (state["rejected"], state["duplicates"]) == counts(junk)
    assert state["samples"] == K and state["last_index"] == K - 1


odom_junk = st.one_of(
    st.tuples(st.just("nonfinite"), st.tuples(st.integers(2, 14), bad_value)),
    st.tuples(
        st.just("quaternion"),
        st.sampled_from([(0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.01), (0.5, 0.5, 0.5, 0.6)]),
    ),
    st.tuples(st.just("badstamp"), st.integers(0, 999_999)),
    st.tuples(st.just("older"), st.integers(1, 5)),
)


def _odom_from_state(k: int, dt_ns: int, s: Sequence[float]) -> Odometry:
    m = Odometry()
    itf.fill_odometry(m, k, dt_ns, s)
    return m


def _junk_odom(kind: str, payload: Any, k: int, dt_ns: int, s: Sequence[float]) -> Odometry:
    m = _odom_from_state(k, dt_ns, s)
    m.header.stamp.sec, m.header.stamp.nanosec = _junk_stamp(kind, payload, k, dt_ns)
    if kind == "nonfinite":
        idx, value = payload
        p, t = m.pose.pose, m.twist.twist
        slots = [
            (p.position, "x"), (p.position, "y"), (p.position, "z"),
            (p.orientation, "x"), (p.orientation, "y"), (p.orientation, "z"),
            (p.orientation, "w"), (t.linear, "x"), (t.linear, "y"), (t.linear, "z"),
            (t.angular, "x"), (t.angular, "y"), (t.angular, "z"),
        ]  # fmt: skip
        obj, attr = slots[idx - 2]
        setattr(obj, attr, value)
    elif kind == "quaternion":
        o = m.pose.pose.orientation
        o.x, o.y, o.z, o.w = payload
    return m


def _run_usv_controller(ctx, sf, states, junk=()) -> tuple[Any, Recorder]:
    from ums_control.ros.controller_node import ControllerNode

    node = make_node(ControllerNode, ctx, sf, "controller")
    rec = Recorder()
    rec.wrap("cmd", node._cmd_pub, _wrench_tuple)
    rec.wrap("status", node._status_pub, _data_tuple)
    try:
        for what, k, j in _stream(K, junk):
            if what == "valid":
                msg = _odom_from_state(k, node.dt_ns, states[k])
            elif j[0] == "duplicate":
                msg = _odom_from_state(k - 1, node.dt_ns, _shifted(states[k - 1], j[1]))
            else:
                msg = _junk_odom(j[0], j[1], k, node.dt_ns, states[k])
            node._on_odom(msg)
        state = {
            "rejected": node.health.rejected,
            "samples": node.health.samples,
            "psi": node._psi,
            "duplicates": node.health.extra.get("duplicates"),
        }
    finally:
        node.destroy_node()
    return state, rec


@pytest.fixture(scope="module")
def usv_controller_reference(ros_context, usv, usv_run) -> tuple[Any, Recorder]:
    return _run_usv_controller(ros_context, usv, usv_run)


@NODE
@given(junk=with_duplicates(odom_junk))
def test_usv_controller_ignores_and_counts_junk(
    ros_context, usv, usv_run, usv_offline, usv_controller_reference, junk
) -> None:
    """USV controller: junk odometry rejected and counted, wrenches unchanged."""
    ref_state, ref = usv_controller_reference
    assert ref_state["rejected"] == 0 and len(ref.msgs["cmd"]) == K
    # the node's wrenches (τu = force.x, τr = torque.z) are the offline simulator's
    assert [(c[2], c[7]) for c in ref.msgs["cmd"]] == [
        (float(usv_offline["tau_u"][k]), float(usv_offline["tau_r"][k])) for k in range(K)
    ]
    assert ref_state["duplicates"] == 0
    state, rec = _run_usv_controller(ros_context, usv, usv_run, junk)
    assert_all_finite(rec)
    assert rec.msgs["cmd"] == expected_outputs(ref.msgs["cmd"], junk)
    assert rec.msgs["status"] == expected_outputs(ref.msgs["status"], junk)
    assert (state["rejected"], state["duplicates"]) == counts(junk)
    assert state["samples"] == K and state["psi"] == ref_state["psi"]


# --------------------------------------------------------------------------- plant

effort_junk = st.one_of(
    st.lists(st.floats(-5, 5), min_size=0, max_size=0),
    st.lists(st.floats(-5, 5), min_size=2, max_size=4),
    st.lists(bad_value, min_size=1, max_size=1),
    st.tuples(st.floats(-5, 5), bad_value).map(list),
)
wrench_junk = st.tuples(st.integers(0, 5), bad_value)


def _commands(k: int) -> tuple[float, float]:
    return 0.3 * math.sin(0.7 * k), 0.2 * math.cos(0.3 * k)


def _run_plant(ctx, sf, junk=()) -> tuple[Any, Recorder]:
    from ums_control.ros.plant_node import PlantNode

    node = make_node(PlantNode, ctx, sf, "plant")
    assert node.mode == "lockstep"
    rec = Recorder()
    rec.wrap("clock", node._clock_pub, _clock_tuple)
    if node._loop is not None:
        rec.wrap("joint_states", node._meas_pub, _js_tuple)
        rec.wrap("ground_truth", node._gt_pub, _js_tuple)
    else:
        rec.wrap("odom", node._meas_pub, _odom_tuple)
    try:
        node._start()  # lock-step: publishes sample 0 and waits for its command
        for what, k, j in _stream(K, junk):
            u = _commands(k)
            if node._loop is not None:
                data = [u[0]] if what == "valid" else list(j)
                node._on_effort(Float64MultiArray(data=[float(v) for v in data]))
            else:
                m = WrenchStamped()
                itf.fill_wrench(m, node.k, node.dt_ns, u[0], u[1])
                if what == "junk":
                    idx, value = j
                    w = m.wrench
                    obj = (w.force, w.torque)[idx // 3]
                    setattr(obj, "xyz"[idx % 3], value)
                node._on_wrench(m)
        state = {
            "state": tuple(node.plant.state),
            "k": node.k,
            "rejected": node.health.rejected,
            "u_prev": node.u_prev,
            "late": node.health.extra.get("late_commands"),
        }
    finally:
        node.destroy_node()
    return state, rec


@pytest.fixture(scope="module")
def plant_references(ros_context, fjm, usv) -> dict[str, tuple[Any, Recorder]]:
    return {"fjm": _run_plant(ros_context, fjm), "usv": _run_plant(ros_context, usv)}


@NODE
@given(
    model=st.sampled_from(["fjm", "usv"]),
    data=st.data(),
)
def test_plant_rejects_and_counts_bad_commands(
    ros_context, fjm, usv, plant_references, model, data
) -> None:
    """Plant (lock-step): non-finite / wrong-size commands rejected, counted, never applied."""
    sf = fjm if model == "fjm" else usv
    bad = effort_junk if model == "fjm" else wrench_junk
    junk = data.draw(st.lists(st.tuples(st.integers(0, K - 1), bad), min_size=1, max_size=10))
    ref_state, ref = plant_references[model]
    assert ref_state["k"] == K and ref_state["rejected"] == 0
    state, rec = _run_plant(ros_context, sf, junk)
    assert_all_finite(rec)
    assert rec.msgs == ref.msgs
    assert state["state"] == ref_state["state"]
    assert all(math.isfinite(v) for v in state["state"])
    assert state["k"] == K and state["u_prev"] == ref_state["u_prev"]
    assert state["rejected"] == len(junk)


# --------------------------------------------------------------------------- explicit cases


class _RunawayError(Exception):
    pass


def test_observer_rejects_a_far_future_stamp(ros_context, fjm, fjm_run) -> None:
    """A measurement stamped ~68 years ahead is junk: rejected, and the loop goes on.

    Guards against taking it as a gap of ~2e12 samples to integrate inside the
    callback (the node would hang) after which every valid sample would be "older";
    ``advance`` is wrapped so such a runaway fails the test instead of hanging it.
    """
    from ums_control.ros.observer_node import ObserverNode

    ref_state, ref = _run_observer(ros_context, fjm, fjm_run)
    node = make_node(ObserverNode, ros_context, fjm, "observer")
    rec = Recorder()
    rec.wrap("estimate", node._pub, _js_tuple)
    calls = [0]
    advance = node.observer.advance

    def guarded(*args: Any) -> None:
        calls[0] += 1
        if calls[0] > 10 * K:
            raise _RunawayError
        advance(*args)

    node.observer.advance = guarded
    try:
        for k in range(K):
            if k == K // 2:
                far = measurement_msg(k, node.dt_ns, fjm_run["y"][k], 0.0, False)
                far.header.stamp.sec = 2**31 - 1
                try:
                    node._on_sample(far)
                except _RunawayError:
                    pytest.fail(
                        "observer_node._on_sample: a measurement stamped sec=2**31-1 is taken "
                        "as a gap and integrated sample by sample (> 300 Euler steps seen, "
                        "~2.1e12 would run): the callback never returns"
                    )
            node._on_sample(
                measurement_msg(k, node.dt_ns, fjm_run["y"][k], fjm_run["u_prev"][k], False)
            )
        assert node.health.rejected == 1
        assert rec.msgs["estimate"] == ref.msgs["estimate"]
        assert node.observer.estimate == ref_state["estimate"]
    finally:
        node.destroy_node()


def test_controller_rejects_a_far_future_stamp(ros_context, fjm, fjm_run) -> None:
    """An estimate stamped ~68 years ahead must not take over the controller.

    Accepting it would publish a command computed at t = 2.1e9 s and reject every
    later valid estimate as "older" (a dead loop): it is rejected, the commands equal
    those of the stream without it.
    """
    from ums_control.ros.controller_node import ControllerNode

    _, ref = _run_fjm_controller(ros_context, fjm, fjm_run)
    node = make_node(ControllerNode, ros_context, fjm, "controller")
    rec = Recorder()
    rec.wrap("cmd", node._cmd_pub, _data_tuple)
    rec.wrap("status", node._status_pub, _data_tuple)
    try:
        for k in range(K):
            if k == K // 2:
                far = estimate_msg(k, node.dt_ns, fjm_run["xh"][k], False)
                far.header.stamp.sec = 2**31 - 1
                node._on_estimate(far)
            node._on_estimate(estimate_msg(k, node.dt_ns, fjm_run["xh"][k], False))
        assert node.health.rejected == 1, (
            f"{node.health.rejected} rejected; last: {node.health.last_reason}"
        )
        assert rec.msgs["cmd"] == ref.msgs["cmd"]
    finally:
        node.destroy_node()


def _observe(ctx, sf, run, replace: dict[int, Any]) -> tuple[Any, list[Any], Any]:
    """Feed the K samples of ``run``, sample k replaced by ``replace[k]`` (None: dropped).

    Returns (node health, published estimates, the observer's final estimate).
    """
    from ums_control.ros.observer_node import ObserverNode

    node = make_node(ObserverNode, ctx, sf, "observer")
    rec = Recorder()
    rec.wrap("estimate", node._pub, _js_tuple)
    try:
        for k in range(K):
            if k in replace and replace[k] is None:
                continue
            y, u = replace.get(k) or (run["y"][k], run["u_prev"][k])
            msg = measurement_msg(k, node.dt_ns, y, u, False)
            try:
                node._on_sample(msg)
            except Exception as exc:  # noqa: BLE001
                pytest.fail(
                    f"ObserverNode._on_sample raised {type(exc).__name__}: {exc} at sample {k}"
                    f" after the measurement {replace}"
                )
        health = (node.health.rejected, node.health.last_reason)
        return health, rec.msgs.get("estimate", []), node.observer.estimate
    finally:
        node.destroy_node()


@pytest.mark.parametrize("field", ["position", "effort", "both"])
@pytest.mark.parametrize("value", [1e308, -1e308])
def test_observer_survives_huge_finite_measurements(
    ros_context, fjm, fjm_run, field, value
) -> None:
    """A huge but finite measurement must not crash the observer nor yield NaN estimates.

    If it is rejected (counted), the observer's state is untouched by it: every
    estimate published afterwards and the final state equal those of the same
    stream with that sample simply missing. If it is accepted, every estimate
    published is finite (a ±1e308 effort overflows the Euler step to ±inf; then
    ``math.sin(inf)`` in ``core.fjm.f2`` raised out of the callback, killing a
    spinning node).
    """
    k5 = 5
    y, u = fjm_run["y"][k5], fjm_run["u_prev"][k5]
    if field in ("position", "both"):
        y = (value, value)
    if field in ("effort", "both"):
        u = value
    (rejected, reason), published, final = _observe(ros_context, fjm, fjm_run, {k5: (y, u)})
    for m in published:
        assert all(math.isfinite(x) for x in (*m[3], *m[4])), f"non-finite estimate {m}"
    if rejected:
        assert rejected == 1, reason
        _, without, final_without = _observe(ros_context, fjm, fjm_run, {k5: None})
        assert published == without, f"rejected ({reason}), but the estimates changed"
        assert final == final_without, f"rejected ({reason}), but the state changed"
    else:
        assert len(published) == K


@pytest.mark.parametrize("model", ["fjm", "usv"])
def test_plant_survives_huge_finite_commands(ros_context, fjm, usv, model) -> None:
    """A huge but finite command (1e308) must not crash the plant nor publish NaN/Inf.

    Applied, it would overflow the RK4 state to NaN/Inf, publish a non-finite
    measurement and make the next command raise ``ValueError: math domain error``
    out of the subscription callback.
    """
    from ums_control.ros.plant_node import PlantNode

    sf = fjm if model == "fjm" else usv
    node = make_node(PlantNode, ros_context, sf, "plant")
    rec = Recorder()
    if node._loop is not None:
        rec.wrap("joint_states", node._meas_pub, _js_tuple)
        rec.wrap("ground_truth", node._gt_pub, _js_tuple)
    else:
        rec.wrap("odom", node._meas_pub, _odom_tuple)
    rec.wrap("clock", node._clock_pub, _clock_tuple)
    try:
        node._start()
        for k in range(5):
            try:
                if node._loop is not None:
                    node._on_effort(Float64MultiArray(data=[1e308]))
                else:
                    m = WrenchStamped()
                    itf.fill_wrench(m, node.k, node.dt_ns, 1e308, 1e308)
                    node._on_wrench(m)
            except Exception as exc:  # noqa: BLE001
                pytest.fail(
                    f"PlantNode command callback raised {type(exc).__name__}: {exc} "
                    f"at command {k} (all commands 1e308)"
                )
        assert_all_finite(rec)
        assert all(math.isfinite(v) for v in node.plant.state), node.plant.state
    finally:
        node.destroy_node()
