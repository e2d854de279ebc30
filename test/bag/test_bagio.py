"""Tests of ums_control.bag: rosbag2/MCAP bags written and read without rclpy.

Every bag written here is read back by two independent stacks (rosbags AnyReader and
mcap's reader with the mcap_ros2 decoder) and compared value by value and byte by byte.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import math
import os
import random
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import zlib
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from _repo import REPO
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.records import Header, Metadata
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from ums_control.bag import (
    BagError,
    BagMessage,
    BagWriter,
    check_bag,
    read_messages,
    read_parameters,
    recover_mcap,
    ros_timestamp_ns,
    topic_counts,
)

REPO_ROOT = REPO
STORE = get_typestore(Stores.ROS2_JAZZY)
T = STORE.types

JS = "sensor_msgs/msg/JointState"
FA = "std_msgs/msg/Float64MultiArray"
ODOM = "nav_msgs/msg/Odometry"
WRENCH = "geometry_msgs/msg/WrenchStamped"

T0 = 1_700_000_000 * 10**9  # an epoch-like start, ns
DT = 1_000_000  # 1 kHz

PARAMS: dict[str, Any] = {
    "plant": {"J_m": 0.0032, "J_l": 0.0105, "k": 12.5, "b": [0.01, 0.002], "name": "fjm"},
    "observer": {"kind": "pbsmo", "gains": {"l1": 40.0, "l2": 1 / 3}, "eps": 1e-300},
    "controller": {"kind": "pbhsmc", "c": [2.0, 3.5, 0.1], "saturation": None},
    "run": {"mode": "lockstep", "rate_hz": 1000, "dt": 0.1 + 0.2, "seed": 7, "ok": True},
    "note": "Ünïcode ✓",
}

QOS_YAML = """\
- history: 1
  depth: 10
  reliability: 1
  durability: 1
  deadline: {sec: 2147483647, nsec: 4294967295}
  lifespan: {sec: 2147483647, nsec: 4294967295}
  liveliness: 1
  liveliness_lease_duration: {sec: 2147483647, nsec: 4294967295}
  avoid_ros_namespace_conventions: false
"""


# --------------------------------------------------------------------------- messages


def _time(ns: int) -> Any:
    return T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)


def _header(ns: int, frame: str) -> Any:
    return T["std_msgs/msg/Header"](stamp=_time(ns), frame_id=frame)


def _vec(x: float, y: float, z: float) -> Any:
    return T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)


def joint_state(ns: int, k: int) -> Any:
    return T[JS](
        header=_header(ns, ""),
        name=["motor", "link"],
        position=np.array([0.01 * k, -0.02 * k]),
        velocity=np.array([], dtype=np.float64),
        effort=np.array([0.5 * k, 1.0 / (k + 3)]),
    )


def command(values: Any) -> Any:
    layout = T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
    return T[FA](layout=layout, data=np.asarray(values, dtype=np.float64))


def odometry(ns: int, k: int) -> Any:
    psi = 0.1 * k
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=1.5 * k, y=-0.5 * k, z=0.0),
        orientation=T["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=math.sin(psi / 2), w=math.cos(psi / 2)
        ),
    )
    twist = T["geometry_msgs/msg/Twist"](
        linear=_vec(1.0 + k, 0.1 * k, 0.0), angular=_vec(0, 0, -0.2)
    )
    return T[ODOM](
        header=_header(ns, "odom"),
        child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.arange(36.0)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
    )


def wrench(ns: int, k: int) -> Any:
    return T[WRENCH](
        header=_header(ns, "base_link"),
        wrench=T["geometry_msgs/msg/Wrench"](force=_vec(10.0 * k, 0, 0), torque=_vec(0, 0, -k)),
    )


def _floats(values: Any) -> list[float]:
    return [float(x) for x in values]


def fields(msgtype: str, msg: Any) -> tuple[Any, ...]:
    """Comparable field values; works for rosbags objects and mcap_ros2 namespaces."""
    if msgtype == JS:
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        arrays = (_floats(msg.position), _floats(msg.velocity), _floats(msg.effort))
        return (stamp, list(msg.name), *arrays)
    if msgtype == FA:
        return (list(msg.layout.dim), msg.layout.data_offset, _floats(msg.data))
    if msgtype == ODOM:
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        tw = msg.twist.twist
        return (
            (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id),
            msg.child_frame_id,
            (p.x, p.y, p.z, q.x, q.y, q.z, q.w),
            (tw.linear.x, tw.linear.y, tw.angular.z),
            _floats(msg.pose.covariance),
            _floats(msg.twist.covariance),
        )
    if msgtype == WRENCH:
        w = msg.wrench
        head = (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id)
        return (head, (w.force.x, w.force.y, w.force.z), (w.torque.x, w.torque.y, w.torque.z))
    raise AssertionError(msgtype)


@dataclasses.dataclass(frozen=True)
class Expected:
    topic: str
    msgtype: str
    timestamp_ns: int
    raw: bytes
    fields: tuple[Any, ...]


@dataclasses.dataclass
class WrittenBag:
    path: Path
    messages: list[Expected]
    types: dict[str, str]

    def counts(self) -> dict[str, int]:
        counts = dict.fromkeys(self.types, 0)
        counts.update(Counter(m.topic for m in self.messages))
        return counts


def write_reference_bag(path: Path) -> WrittenBag:
    """All four message kinds; raw bytes via write() and objects via write_message()."""
    types = {
        "joint_states": JS,
        "effort_controller/commands": FA,
        "odom": ODOM,
        "cmd_wrench": WRENCH,
        "joint_states/estimate": JS,  # registered, never written
    }
    expected: list[Expected] = []

    def raw_of(msgtype: str, msg: Any) -> bytes:
        return bytes(STORE.serialize_cdr(msg, msgtype))

    with BagWriter(path, PARAMS, description="reference bag") as bag:
        ids = {
            topic: bag.add_topic(topic, msgtype, QOS_YAML if topic == "odom" else "")
            for topic, msgtype in types.items()
        }
        for k in range(40):
            ns = T0 + k * DT
            msg = joint_state(ns, k)
            raw = raw_of(JS, msg)
            bag.write(ids["joint_states"], ns, raw)
            expected.append(Expected("joint_states", JS, ns, raw, fields(JS, msg)))
            cmd = command([0.25 * k, -k])
            raw = raw_of(FA, cmd)
            bag.write(ids["effort_controller/commands"], ns + 100_000, raw)
            expected.append(
                Expected("effort_controller/commands", FA, ns + 100_000, raw, fields(FA, cmd))
            )
        # written after all of the above although interleaved in time: readers must sort
        for k in range(15):
            ns = T0 + k * 2_500_000 + 1
            odom = odometry(ns, k)
            bag.write_message(ids["odom"], ns, odom)
            expected.append(Expected("odom", ODOM, ns, raw_of(ODOM, odom), fields(ODOM, odom)))
            wr = wrench(ns + 7, k)
            bag.write_message(ids["cmd_wrench"], ns + 7, wr)
            expected.append(
                Expected("cmd_wrench", WRENCH, ns + 7, raw_of(WRENCH, wr), fields(WRENCH, wr))
            )
        assert bag.message_count == len(expected)
    return WrittenBag(path, expected, types)


@pytest.fixture(scope="module")
def ref_bag(tmp_path_factory: pytest.TempPathFactory) -> WrittenBag:
    return write_reference_bag(tmp_path_factory.mktemp("ref") / "run1")


@pytest.fixture
def bag_copy(ref_bag: WrittenBag, tmp_path: Path) -> Path:
    dst = tmp_path / "copy"
    shutil.copytree(ref_bag.path, dst)
    return dst


def mcap_file(bag: Path) -> Path:
    (file,) = bag.glob("*.mcap")
    return file


def by_key(items: list[Expected]) -> dict[tuple[str, int], Expected]:
    out = {(m.topic, m.timestamp_ns): m for m in items}
    assert len(out) == len(items)
    return out


# --------------------------------------------------------------------------- round trip


def test_module_does_not_import_rclpy() -> None:
    code = (
        "import sys, ums_control.bag, ums_control.bag.signals, ums_control.bag.measurements\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in {'rclpy', 'rpyutils'})\n"
        "print(bad)\n"
        "sys.exit(1 if bad else 0)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO_ROOT, capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_anyreader_roundtrip(ref_bag: WrittenBag) -> None:
    want = by_key(ref_bag.messages)
    seen: list[tuple[str, int]] = []
    with AnyReader([ref_bag.path], default_typestore=STORE) as reader:
        assert {t: i.msgcount for t, i in reader.topics.items()} == ref_bag.counts()
        assert {t: i.msgtype for t, i in reader.topics.items()} == ref_bag.types
        assert reader.message_count == len(ref_bag.messages)
        for conn, stamp, raw in reader.messages():
            exp = want[(conn.topic, stamp)]
            assert conn.msgtype == exp.msgtype
            assert getattr(conn.ext, "serialization_format", None) == "cdr"
            assert bytes(raw) == exp.raw
            assert fields(conn.msgtype, reader.deserialize(raw, conn.msgtype)) == exp.fields
            seen.append((conn.topic, stamp))
    assert sorted(seen) == sorted(want)
    stamps = [s for _, s in seen]
    assert stamps == sorted(stamps)
    assert min(stamps) == T0 and max(stamps) == max(m.timestamp_ns for m in ref_bag.messages)


def test_mcap_reader_roundtrip(ref_bag: WrittenBag) -> None:
    want = by_key(ref_bag.messages)
    seen = []
    with mcap_file(ref_bag.path).open("rb") as fh:
        reader = make_reader(fh, validate_crcs=True, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        schema_of = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
        assert {t: s.name for t, s in schema_of.items()} == ref_bag.types
        for topic, schema in schema_of.items():
            msgdef, _ = STORE.generate_msgdef(ref_bag.types[topic], ros_version=2)
            assert schema.data.decode() == msgdef
        counts = {
            summary.channels[cid].topic: n
            for cid, n in summary.statistics.channel_message_counts.items()
        }
        assert {t: counts.get(t, 0) for t in ref_bag.types} == ref_bag.counts()
        assert summary.statistics.message_count == len(ref_bag.messages)
        qos = summary.channels[next(i for i, c in summary.channels.items() if c.topic == "odom")]
        assert "transient_local" in qos.metadata["offered_qos_profiles"]
        for msg_schema, channel, message, decoded in reader.iter_decoded_messages():
            exp = want[(channel.topic, message.log_time)]
            assert msg_schema is not None and msg_schema.name == exp.msgtype
            assert message.publish_time == message.log_time
            assert bytes(message.data) == exp.raw
            assert fields(exp.msgtype, decoded) == exp.fields
            seen.append((channel.topic, message.log_time))
    assert sorted(seen) == sorted(want)
    assert [s for _, s in seen] == sorted(s for _, s in seen)


def test_bagio_read_messages_roundtrip(ref_bag: WrittenBag) -> None:
    got = list(read_messages(ref_bag.path))
    assert all(isinstance(m, BagMessage) for m in got)
    assert [m.timestamp_ns for m in got] == sorted(m.timestamp_ns for m in got)
    want = sorted(ref_bag.messages, key=lambda m: (m.timestamp_ns, m.topic))
    got_sorted = sorted(got, key=lambda m: (m.timestamp_ns, m.topic))
    assert [(m.topic, m.msgtype, m.timestamp_ns, m.rawdata) for m in got_sorted] == [
        (m.topic, m.msgtype, m.timestamp_ns, m.raw) for m in want
    ]
    for msg, exp in zip(got_sorted, want):
        assert fields(msg.msgtype, msg.decode()) == exp.fields
        assert msg.decode() is msg.decode()  # cached
    with pytest.raises(dataclasses.FrozenInstanceError):
        got[0].topic = "x"  # type: ignore[misc]


def test_read_messages_topic_filter(ref_bag: WrittenBag) -> None:
    odom = list(read_messages(ref_bag.path, topics=["odom"]))
    assert len(odom) == 15 and {m.topic for m in odom} == {"odom"}
    assert len(list(read_messages(ref_bag.path, topics="odom"))) == 15
    both = list(read_messages(ref_bag.path, ["odom", "cmd_wrench"]))
    assert Counter(m.topic for m in both) == {"odom": 15, "cmd_wrench": 15}
    assert list(read_messages(ref_bag.path, topics=["no/such/topic"])) == []
    assert list(read_messages(ref_bag.path, topics=["joint_states/estimate"])) == []


def test_topic_counts_and_parameters(ref_bag: WrittenBag) -> None:
    assert topic_counts(ref_bag.path) == ref_bag.counts()
    assert topic_counts(str(ref_bag.path))["joint_states"] == 40
    params = read_parameters(ref_bag.path)
    assert params == PARAMS
    assert params["observer"]["eps"] == 1e-300  # floats exact through YAML
    assert params["run"]["dt"] == 0.30000000000000004


def test_metadata_record(ref_bag: WrittenBag) -> None:
    file = mcap_file(ref_bag.path)
    with file.open("rb") as fh:
        reader = make_reader(fh)
        records = {m.name: m.metadata for m in reader.iter_metadata()}
        summary = reader.get_summary()
    assert set(records) == {"ums_control", "rosbag2"}
    rec = records["ums_control"]
    assert yaml.safe_load(rec["parameters_yaml"]) == PARAMS
    assert rec["parameters_sha256"] == hashlib.sha256(rec["parameters_yaml"].encode()).hexdigest()
    assert rec["description"] == "reference bag"
    assert rec["format_version"] == "1"
    assert rec["sections"] == "plant,observer,controller,run,note"
    assert "serialized_metadata" in records["rosbag2"]
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.metadata_count == 2
    assert sorted(i.name for i in summary.metadata_indexes) == ["rosbag2", "ums_control"]
    # streaming (no summary): the parameter record comes right after the header
    with file.open("rb") as fh:
        stream = StreamReader(fh, validate_crcs=True).records
        first, second = next(stream), next(stream)
        assert isinstance(first, Header) and first.profile == "ros2"
        assert isinstance(second, Metadata) and second.name == "ums_control"
        assert second.metadata == rec
        assert sum(1 for r in stream if isinstance(r, Metadata) and r.name == "ums_control") == 0


def test_summary_crc_and_footer(ref_bag: WrittenBag) -> None:
    """The summary carries a correct CRC (computed here independently)."""
    data = mcap_file(ref_bag.path).read_bytes()
    assert data[:8] == data[-8:] == b"\x89MCAP0\r\n"
    footer = data[-8 - 29 : -8]
    opcode, length, summary_start, offset_start, crc = struct.unpack("<BQQQI", footer)
    assert (opcode, length) == (0x02, 20)
    assert 0 < summary_start < offset_start < len(data) - 37
    assert data[summary_start - 13] == 0x0F  # DataEnd right before the summary
    assert crc == zlib.crc32(data[summary_start : len(data) - 8 - 4])


def test_metadata_yaml(ref_bag: WrittenBag) -> None:
    doc = yaml.safe_load((ref_bag.path / "metadata.yaml").read_text())
    info = doc["rosbag2_bagfile_information"]
    assert info["version"] == 9
    assert info["storage_identifier"] == "mcap"
    assert info["message_count"] == len(ref_bag.messages)
    topics = {
        t["topic_metadata"]["name"]: (t["topic_metadata"], t["message_count"])
        for t in info["topics_with_message_count"]
    }
    assert {n: v[1] for n, v in topics.items()} == ref_bag.counts()
    for name, (meta, _) in topics.items():
        assert meta["type"] == ref_bag.types[name]
        assert meta["serialization_format"] == "cdr"
        assert meta["type_description_hash"] == STORE.hash_rihs01(ref_bag.types[name])
    assert topics["odom"][0]["offered_qos_profiles"][0]["durability"] == "transient_local"
    custom = info["custom_data"]
    assert yaml.safe_load(custom["ums_control.parameters_yaml"]) == PARAMS
    assert custom["ums_control.description"] == "reference bag"


def test_parameters_fall_back_to_custom_data(tmp_path: Path) -> None:
    """A bag from plain rosbags with only custom_data still yields its parameters."""
    path = tmp_path / "plain"
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_custom_data("ums_control.parameters_yaml", yaml.safe_dump(PARAMS))
    with writer:
        conn = writer.add_connection("odom", ODOM, typestore=STORE)
        writer.write(conn, 5, bytes(STORE.serialize_cdr(odometry(5, 1), ODOM)))
    assert read_parameters(path) == PARAMS
    tampered = tmp_path / "tampered"
    writer = Writer(tampered, version=9, storage_plugin=StoragePlugin.MCAP)
    text = yaml.safe_dump(PARAMS)
    writer.set_custom_data("ums_control.parameters_yaml", text.replace("lockstep", "realtime"))
    writer.set_custom_data(
        "ums_control.parameters_sha256", hashlib.sha256(text.encode()).hexdigest()
    )
    with writer:
        writer.add_connection("odom", ODOM, typestore=STORE)
    with pytest.raises(BagError, match="do not match their SHA-256") as err:
        read_parameters(tampered)
    assert str(tampered) in str(err.value)
    bare = tmp_path / "bare"
    with Writer(bare, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        writer.add_connection("odom", ODOM, typestore=STORE)
    with pytest.raises(BagError, match="no ums_control parameters") as err:
        read_parameters(bare)
    assert str(bare) in str(err.value)


def test_empty_bag(tmp_path: Path) -> None:
    path = tmp_path / "empty"
    with BagWriter(path) as bag:
        bag.add_topic("odom", ODOM)
    assert topic_counts(path) == {"odom": 0}
    assert list(read_messages(path)) == []
    assert read_parameters(path) == {}


# --------------------------------------------------------------------------- rclpy raw path


@pytest.mark.ros
def test_rclpy_serialized_bytes_written_raw(tmp_path: Path) -> None:
    pytest.importorskip("rclpy")
    serialization = pytest.importorskip("rclpy.serialization")
    sensor_msgs = pytest.importorskip("sensor_msgs.msg")
    std_msgs = pytest.importorskip("std_msgs.msg")
    builtin = pytest.importorskip("builtin_interfaces.msg")

    js = sensor_msgs.JointState()
    js.header.stamp = builtin.Time(sec=1_700_000_123, nanosec=456_789)
    js.name = ["motor", "link"]
    js.position = [0.125, -2.5]
    js.effort = [0.75, 0.0]
    cmd = std_msgs.Float64MultiArray(data=[1.5, -3.25, 1e-9])
    raw_js = serialization.serialize_message(js)
    raw_cmd = serialization.serialize_message(cmd)
    assert isinstance(raw_js, bytes)
    stamp = ros_timestamp_ns(js.header.stamp.sec, js.header.stamp.nanosec)

    path = tmp_path / "rclpy"
    with BagWriter(path, PARAMS) as bag:
        cid = bag.add_topic("joint_states", JS)
        bag.write(cid, stamp, raw_js)
        cid2 = bag.add_topic("effort_controller/commands", FA)
        bag.write(cid2, stamp + 1, raw_cmd)

    got = {m.topic: m for m in read_messages(path)}
    assert got["joint_states"].rawdata == raw_js  # written unchanged
    assert got["effort_controller/commands"].rawdata == raw_cmd
    dec = got["joint_states"].decode()
    assert (dec.header.stamp.sec, dec.header.stamp.nanosec) == (1_700_000_123, 456_789)
    assert list(dec.name) == ["motor", "link"]
    assert _floats(dec.position) == [0.125, -2.5]
    assert _floats(dec.velocity) == []
    assert _floats(dec.effort) == [0.75, 0.0]
    assert _floats(got["effort_controller/commands"].decode().data) == [1.5, -3.25, 1e-9]
    # the bytes read back are what ROS itself deserializes
    back = serialization.deserialize_message(got["joint_states"].rawdata, sensor_msgs.JointState)
    assert back == js
    with mcap_file(path).open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        decoded = {c.topic: d for _, c, _, d in reader.iter_decoded_messages()}
    assert _floats(decoded["joint_states"].position) == [0.125, -2.5]
    assert _floats(decoded["effort_controller/commands"].data) == [1.5, -3.25, 1e-9]


# --------------------------------------------------------------------------- broken bags

READERS: list[Callable[[Path], object]] = [
    lambda p: list(read_messages(p)),
    topic_counts,
    read_parameters,
]
READER_IDS = ["read_messages", "topic_counts", "read_parameters"]


def assert_bag_error(func: Callable[[Path], object], path: Path, *, expect: str) -> None:
    with pytest.raises(BagError) as info:
        func(path)
    text = str(info.value)
    assert type(info.value) is BagError
    assert str(path) in text, text
    assert "\n" not in text, text
    assert expect in text.replace(str(path), "<path>"), text  # tmp paths hold test names


@pytest.mark.parametrize("func", READERS, ids=READER_IDS)
def test_missing_dir(func: Callable[[Path], object], tmp_path: Path) -> None:
    assert_bag_error(func, tmp_path / "nope", expect="no such bag directory")


@pytest.mark.parametrize("func", READERS, ids=READER_IDS)
def test_missing_metadata(func: Callable[[Path], object], bag_copy: Path) -> None:
    (bag_copy / "metadata.yaml").unlink()
    assert_bag_error(func, bag_copy, expect="metadata.yaml is missing")


@pytest.mark.parametrize("func", READERS, ids=READER_IDS)
@pytest.mark.parametrize(
    ("text", "expect"),
    [
        ("rosbag2_bagfile_information: [unclosed\n  - :", "cannot parse metadata.yaml"),
        ("just a string\n", "invalid metadata.yaml"),
        ("rosbag2_bagfile_information:\n  storage_identifier: sqlite3\n", "expected 'mcap'"),
    ],
    ids=["yaml-syntax", "not-a-mapping", "wrong-storage"],
)
def test_invalid_metadata(
    func: Callable[[Path], object], text: str, expect: str, bag_copy: Path
) -> None:
    (bag_copy / "metadata.yaml").write_text(text)
    assert_bag_error(func, bag_copy, expect=expect)


@pytest.mark.parametrize("func", READERS, ids=READER_IDS)
def test_metadata_missing_keys(func: Callable[[Path], object], bag_copy: Path) -> None:
    """Valid rosbag2 header but truncated metadata: rosbags' own KeyError is wrapped."""
    meta = bag_copy / "metadata.yaml"
    doc = yaml.safe_load(meta.read_text())
    del doc["rosbag2_bagfile_information"]["topics_with_message_count"]
    meta.write_text(yaml.safe_dump(doc))
    with pytest.raises(BagError) as info:
        func(bag_copy)
    assert str(bag_copy) in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("func", READERS, ids=READER_IDS)
def test_garbage_mcap(func: Callable[[Path], object], bag_copy: Path) -> None:
    file = mcap_file(bag_copy)
    file.write_bytes(random.Random(0).randbytes(file.stat().st_size))
    assert_bag_error(func, bag_copy, expect="not an MCAP file")


@pytest.mark.parametrize("func", READERS, ids=READER_IDS)
def test_truncated_mcap(func: Callable[[Path], object], bag_copy: Path) -> None:
    file = mcap_file(bag_copy)
    data = file.read_bytes()
    file.write_bytes(data[: len(data) // 2])
    assert_bag_error(func, bag_copy, expect="truncated")


@pytest.mark.parametrize("func", READERS, ids=READER_IDS)
def test_empty_or_missing_mcap(func: Callable[[Path], object], bag_copy: Path) -> None:
    file = mcap_file(bag_copy)
    file.write_bytes(b"")
    assert_bag_error(func, bag_copy, expect="empty")
    file.unlink()
    assert_bag_error(func, bag_copy, expect="cannot open MCAP file")


def test_corrupt_chunk_detected_while_reading(bag_copy: Path) -> None:
    file = mcap_file(bag_copy)
    with file.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None
    chunk = summary.chunk_indexes[0]
    data = bytearray(file.read_bytes())
    middle = chunk.chunk_start_offset + chunk.chunk_length // 2
    data[middle : middle + 64] = b"\xa5" * 64
    file.write_bytes(bytes(data))
    with pytest.raises(BagError) as info:
        list(read_messages(bag_copy))
    assert str(bag_copy) in str(info.value) and "\n" not in str(info.value)


def _chunks(data: bytes) -> list[tuple[int, int, bytes]]:
    """(offset, stored CRC, records) of every uncompressed chunk, by parsing the bytes."""
    summary = make_reader(io.BytesIO(data)).get_summary()
    assert summary is not None
    out = []
    for index in summary.chunk_indexes:
        off = index.chunk_start_offset
        opcode, _, _, _, size, crc, name_len = struct.unpack_from("<BQQQQII", data, off)
        assert (opcode, name_len) == (0x06, 0)
        (length,) = struct.unpack_from("<Q", data, off + 41)
        assert length == size
        out.append((off, crc, data[off + 49 : off + 49 + size]))
    return out


def test_writer_stores_every_crc(ref_bag: WrittenBag) -> None:
    """Chunk, data-section and summary CRCs are written (the mcap writer) and right.

    Computed here independently with zlib over the byte ranges of the MCAP spec.
    """
    data = mcap_file(ref_bag.path).read_bytes()
    chunks = _chunks(data)
    assert chunks
    for _off, crc, records in chunks:
        assert crc != 0 and crc == zlib.crc32(records)
    summary_start = struct.unpack_from("<Q", data, len(data) - 8 - 29 + 9)[0]
    opcode, length, data_crc = struct.unpack_from("<BQI", data, summary_start - 13)
    assert (opcode, length) == (0x0F, 4)
    assert data_crc != 0 and data_crc == zlib.crc32(data[: summary_start - 13])
    check = check_bag(ref_bag.path)
    assert check.crcs == ("data section", "chunks", "summary")
    assert check.counts == ref_bag.counts()
    assert check.incomplete == ()


def _flip(file: Path, offset: int) -> None:
    data = bytearray(file.read_bytes())
    data[offset] ^= 0x10
    file.write_bytes(bytes(data))


@pytest.mark.parametrize("where", ["chunk", "data section", "summary"])
def test_a_flipped_bit_is_a_crc_error(bag_copy: Path, where: str) -> None:
    """One bit changed in a message, in the parameter record, in the summary statistics.

    Each leaves the file structurally valid (the old reader loaded the first with a
    changed value); check_bag and every reader refuse it, naming the region.
    """
    file = mcap_file(bag_copy)
    data = file.read_bytes()
    if where == "chunk":
        off, _, records = _chunks(data)[0]
        offset = off + 49 + len(records) - 3  # inside the last message's payload
    elif where == "data section":
        offset = data.index(b"parameters_sha256") + 2  # a key of the ums_control record
    else:
        offset = data.rindex(b"ums_control") + 3  # the summary's metadata index
    _flip(file, offset)
    for func in (*READERS, check_bag):
        assert_bag_error(func, bag_copy, expect=f"CRC mismatch in the {where}")


def test_counts_of_metadata_yaml_and_mcap_must_agree(bag_copy: Path) -> None:
    """metadata.yaml counting other messages than the MCAP file: a one-line error."""
    meta = bag_copy / "metadata.yaml"
    text = meta.read_text(encoding="utf-8")
    doc = yaml.safe_load(text)
    info = doc["rosbag2_bagfile_information"]
    info["topics_with_message_count"][0]["message_count"] += 1
    info["message_count"] += 1
    meta.write_text(yaml.safe_dump(doc), encoding="utf-8")
    topic = info["topics_with_message_count"][0]["topic_metadata"]["name"]
    for func in (*READERS, check_bag):
        assert_bag_error(func, bag_copy, expect=f"{topic}: metadata.yaml counts")
    info["message_count"] += 1  # and a total that is not the sum
    meta.write_text(yaml.safe_dump(doc), encoding="utf-8")
    assert_bag_error(check_bag, bag_copy, expect="is not the sum")


def test_what_is_read_is_checked_against_the_counts(ref_bag: WrittenBag) -> None:
    """read_messages compares the messages read per topic with the verified counts."""
    check = check_bag(ref_bag.path)
    assert len(list(read_messages(ref_bag.path, checked=check))) == len(ref_bag.messages)
    wrong = dataclasses.replace(check, counts={**check.counts, "odom": check.counts["odom"] + 1})
    with pytest.raises(BagError, match=r"read 15 messages on odom, the bag counts 16"):
        list(read_messages(ref_bag.path, ["odom"], checked=wrong))
    # a topic not selected is not compared
    assert len(list(read_messages(ref_bag.path, ["cmd_wrench"], checked=wrong))) == 15


def test_bag_without_crcs_still_reads(tmp_path: Path) -> None:
    """A plain rosbags bag stores no CRC (all 0, "not computed"): read, crcs empty."""
    path = tmp_path / "plain"
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_custom_data("ums_control.parameters_yaml", yaml.safe_dump(PARAMS))
    with writer:
        conn = writer.add_connection("odom", ODOM, typestore=STORE)
        writer.write(conn, 5, bytes(STORE.serialize_cdr(odometry(5, 1), ODOM)))
    check = check_bag(path)
    assert check.crcs == ()
    assert check.counts == {"odom": 1}
    assert len(list(read_messages(path))) == 1


# --------------------------------------------------------------------------- recovery


def write_big_bag(path: Path) -> list[Expected]:
    """~4 MiB so the file has several 1 MiB chunks."""
    out = []
    with BagWriter(path, PARAMS, description="big") as bag:
        cid = bag.add_topic("effort_controller/commands", FA)
        jid = bag.add_topic("joint_states", JS)
        for k in range(480):
            ns = T0 + k * DT
            cmd = command(np.linspace(k, k + 1, 1024))
            raw = bytes(STORE.serialize_cdr(cmd, FA))
            bag.write(cid, ns, raw)
            out.append(Expected("effort_controller/commands", FA, ns, raw, fields(FA, cmd)))
            js = joint_state(ns, k)
            raw = bytes(STORE.serialize_cdr(js, JS))
            bag.write(jid, ns, raw)
            out.append(Expected("joint_states", JS, ns, raw, fields(JS, js)))
    return out


def test_recover_truncated(tmp_path: Path) -> None:
    original = tmp_path / "big"
    written = write_big_bag(original)
    file = mcap_file(original)
    data = file.read_bytes()
    assert len(data) > 3 * 2**20
    file.write_bytes(data[: len(data) // 2])
    with pytest.raises(BagError, match="no footer"):
        list(read_messages(original))

    dst = tmp_path / "recovered"
    n = recover_mcap(original, dst)
    assert 0 < n < len(written)
    got = list(read_messages(dst))
    assert len(got) == n == sum(topic_counts(dst).values())
    # the recovered messages are exactly the first n written, up to the tear
    key = lambda m: (m.timestamp_ns, m.topic)  # noqa: E731
    assert [(m.topic, m.timestamp_ns, m.rawdata) for m in sorted(got, key=key)] == [
        (m.topic, m.timestamp_ns, m.raw) for m in sorted(written[:n], key=key)
    ]
    want = by_key(written)
    for msg in got[:: max(1, n // 20)]:
        assert fields(msg.msgtype, msg.decode()) == want[(msg.topic, msg.timestamp_ns)].fields
    assert read_parameters(dst) == PARAMS  # the metadata record survived the tear
    with mcap_file(dst).open("rb") as fh:
        rec = next(m for m in make_reader(fh).iter_metadata() if m.name == "ums_control")
    assert rec.metadata["parameters_recovered"] == "true"
    assert rec.metadata["recovered_from"] == str(original)
    assert rec.metadata["description"] == "big"
    # a recovered bag is an ordinary bag: recovering it again keeps everything
    assert recover_mcap(mcap_file(dst), tmp_path / "again") == n


def test_recover_complete_bag_keeps_all(ref_bag: WrittenBag, tmp_path: Path) -> None:
    n = recover_mcap(ref_bag.path, tmp_path / "copy")
    assert n == len(ref_bag.messages)
    assert topic_counts(tmp_path / "copy") == ref_bag.counts()
    assert read_parameters(tmp_path / "copy") == PARAMS


KILLED_WRITER = """
import os, signal, sys
import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from ums_control.bag import BagWriter

store = get_typestore(Stores.ROS2_JAZZY)
T = store.types
layout = T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
bag = BagWriter(sys.argv[1], {"run": {"seed": 7}, "plant": {"J": [1.0, 2.0]}}, "killed")
bag.open()
cid = bag.add_topic("effort_controller/commands", "std_msgs/msg/Float64MultiArray")
def put(k):
    msg = T["std_msgs/msg/Float64MultiArray"](layout=layout, data=np.array([k, -k], float))
    bag.write_message(cid, 1000 + k, msg)
for k in range(30):
    put(k)
bag.flush()
for k in range(30, 50):
    put(k)
bag.flush(fsync=True)
for k in range(50, 60):  # never flushed: lost with the process
    put(k)
os.kill(os.getpid(), signal.SIGKILL)
"""


def test_recover_after_sigkill(tmp_path: Path) -> None:
    path = tmp_path / "killed"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO_ROOT), *sys.path])}
    proc = subprocess.run(
        [sys.executable, "-c", KILLED_WRITER, str(path)],
        cwd=REPO_ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert not (path / "metadata.yaml").exists()
    assert_bag_error(lambda p: list(read_messages(p)), path, expect="metadata.yaml is missing")

    dst = tmp_path / "salvaged"
    assert recover_mcap(path, dst) == 50
    got = list(read_messages(dst))
    assert [m.timestamp_ns for m in got] == list(range(1000, 1050))
    assert [_floats(m.decode().data) for m in got[:2]] == [[0.0, -0.0], [1.0, -1.0]]
    assert read_parameters(dst) == {"run": {"seed": 7}, "plant": {"J": [1.0, 2.0]}}


def test_recover_errors(ref_bag: WrittenBag, tmp_path: Path) -> None:
    with pytest.raises(BagError, match="no such MCAP file"):
        recover_mcap(tmp_path / "nope", tmp_path / "out")
    (tmp_path / "empty_dir").mkdir()
    with pytest.raises(BagError, match="no MCAP file to recover"):
        recover_mcap(tmp_path / "empty_dir", tmp_path / "out")
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"definitely not mcap" * 10)
    with pytest.raises(BagError, match="not an MCAP file") as info:
        recover_mcap(garbage, tmp_path / "out")
    assert str(garbage) in str(info.value)
    with pytest.raises(BagError, match="already exists"):
        recover_mcap(ref_bag.path, ref_bag.path)
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- writer API


def test_writer_lifecycle_and_errors(tmp_path: Path) -> None:
    path = tmp_path / "api"
    bag = BagWriter(path, {"run": {"n": np.int64(3), "x": np.float64(0.5), "v": np.arange(3)}})
    with pytest.raises(BagError, match="not open"):
        bag.add_topic("odom", ODOM)
    bag.open()
    assert bag.is_open and bag.path == path
    with pytest.raises(BagError, match="opens only once"):
        bag.open()
    cid = bag.add_topic("odom", ODOM)
    with pytest.raises(BagError, match="unknown message type"):
        bag.add_topic("x", "ums_msgs/msg/Nope")
    with pytest.raises(BagError, match="invalid offered QoS"):
        bag.add_topic("y", ODOM, "- {history: 1}")
    with pytest.raises(BagError, match="cannot add topic"):
        bag.add_topic("odom", ODOM)
    with pytest.raises(BagError, match="unknown connection id"):
        bag.write(cid + 100, 1, b"\x00\x01\x00\x00")
    with pytest.raises(BagError, match="invalid timestamp"):
        bag.write(cid, -1, b"\x00\x01\x00\x00")
    with pytest.raises(BagError, match="invalid timestamp"):
        bag.write(cid, 2**63, b"\x00\x01\x00\x00")
    with pytest.raises(BagError, match="must be bytes"):
        bag.write(cid, 1, "text")  # type: ignore[arg-type]
    with pytest.raises(BagError, match="got 'geometry_msgs/msg/WrenchStamped'"):
        bag.write_message(cid, 1, wrench(1, 1))
    bag.write(cid, np.int64(42), bytearray(STORE.serialize_cdr(odometry(42, 1), ODOM)))  # type: ignore[arg-type]
    bag.close()
    bag.close()  # idempotent
    bag.flush()  # no-op once closed
    assert not bag.is_open
    with pytest.raises(BagError, match="closed"):
        bag.write(cid, 1, b"")
    with pytest.raises(BagError, match="already exists"):
        BagWriter(path).open()
    assert read_parameters(path) == {"run": {"n": 3, "x": 0.5, "v": [0, 1, 2]}}
    (msg,) = read_messages(path)
    assert msg.timestamp_ns == 42 and fields(ODOM, msg.decode()) == fields(ODOM, odometry(42, 1))
    BagWriter(tmp_path / "never").close()  # never opened: nothing created
    assert not (tmp_path / "never").exists()


STATUS = "ums_control_msgs/msg/Status"
STATUS_DEF = "std_msgs/Header header\nfloat64 s1\nfloat64 s2\nfloat64[] errors\nstring mode\n"


def test_custom_message_type_roundtrip_and_recovery(tmp_path: Path) -> None:
    """A project-specific type (not in Jazzy) via the typestore argument; recovery keeps it."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(STATUS_DEF, STATUS))
    cls = store.types[STATUS]
    path = tmp_path / "status"
    with BagWriter(path, PARAMS, typestore=store) as bag:
        sid = bag.add_topic("controller/status", STATUS)
        for k in range(5):
            msg = cls(_header(k, ""), 0.5 * k, -k, np.array([k, 2.0 * k]), f"k{k}")
            bag.write_message(sid, 100 + k, msg)
    assert STATUS not in STORE.fielddefs
    got = list(read_messages(path))  # decoded from the bag's embedded definition
    assert [(m.decode().s1, m.decode().mode) for m in got] == [
        (0.5 * k, f"k{k}") for k in range(5)
    ]
    assert recover_mcap(path, tmp_path / "again") == 5
    again = list(read_messages(tmp_path / "again"))
    assert [m.rawdata for m in again] == [m.rawdata for m in got]
    assert _floats(again[4].decode().errors) == [4.0, 8.0]


def test_unstorable_parameters(tmp_path: Path) -> None:
    with pytest.raises(BagError, match=r"parameters\.run\.f: cannot store a object"):
        BagWriter(tmp_path / "x", {"run": {"f": object()}})
    with pytest.raises(BagError, match="keys must be str"):
        BagWriter(tmp_path / "x", {"run": {1: 2}})


def test_exception_in_with_still_finalizes(tmp_path: Path) -> None:
    path = tmp_path / "interrupted"
    with pytest.raises(RuntimeError, match="boom"), BagWriter(path, PARAMS) as bag:
        cid = bag.add_topic("odom", ODOM)
        bag.write_message(cid, 10, odometry(10, 1))
        raise RuntimeError("boom")
    assert topic_counts(path) == {"odom": 1}
    assert read_parameters(path) == PARAMS


def test_decode_errors_are_bag_errors() -> None:
    msg = BagMessage("odom", ODOM, 5, b"\x00\x01\x00\x00\x01")
    with pytest.raises(BagError, match="cannot decode nav_msgs/msg/Odometry on 'odom' at t=5"):
        msg.decode()
    padded = bytes(STORE.serialize_cdr(command([1.0, 2.0]), FA)) + b"\x00" * 8
    lenient = BagMessage("c", FA, 1, padded)
    assert _floats(lenient.decode().data) == [1.0, 2.0]
    with pytest.raises(BagError, match="size mismatch"):
        BagMessage("c", FA, 1, padded).decode(strict=True)


# --------------------------------------------------------------------------- properties


def test_ros_timestamp_ns() -> None:
    assert ros_timestamp_ns(0, 0) == 0
    assert ros_timestamp_ns(1, 5) == 1_000_000_005
    assert ros_timestamp_ns(1_700_000_000, 999_999_999) == 1_700_000_000_999_999_999
    with pytest.raises(ValueError, match="nanosec"):
        ros_timestamp_ns(1, 1_000_000_000)
    with pytest.raises(ValueError, match="nanosec"):
        ros_timestamp_ns(1, -1)


@given(st.integers(0, 2**62), st.integers(0, 999_999_999))
def test_ros_timestamp_ns_inverts_divmod(sec: int, nanosec: int) -> None:
    assert divmod(ros_timestamp_ns(sec, nanosec), 10**9) == (sec, nanosec)


finite_or_not = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=25, deadline=None)
@given(
    st.lists(
        st.tuples(st.integers(0, 2**63 - 1), st.lists(finite_or_not, max_size=6)),
        max_size=12,
    )
)
def test_roundtrip_property(items: list[tuple[int, list[float]]]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "prop"
        raws = []
        with BagWriter(path, {"run": {"n": len(items)}}) as bag:
            cid = bag.add_topic("effort_controller/commands", FA)
            for stamp, values in items:
                raw = bytes(STORE.serialize_cdr(command(values), FA))
                bag.write(cid, stamp, raw)
                raws.append((stamp, raw, values))
        got = list(read_messages(path))
        assert topic_counts(path) == {"effort_controller/commands": len(items)}
        assert [m.timestamp_ns for m in got] == sorted(s for s, _ in items)
        assert sorted((m.timestamp_ns, m.rawdata) for m in got) == sorted(
            (s, r) for s, r, _ in raws
        )
        for m in got:
            candidates = [v for s, r, v in raws if s == m.timestamp_ns and r == m.rawdata]
            assert candidates
            assert np.array_equal(m.decode().data, np.array(candidates[0]), equal_nan=True)
        assert read_parameters(path) == {"run": {"n": len(items)}}


def test_the_documented_bagio_path_still_works() -> None:
    """``ums_control.bagio`` (the README's path before ``bag/``) re-exports ``bag``."""
    import ums_control.bag
    import ums_control.bagio

    assert ums_control.bagio.__all__ == ums_control.bag.__all__
    for name in ("read_parameters", "recover_mcap", "BagWriter", "check_bag", "BagError"):
        assert getattr(ums_control.bagio, name) is getattr(ums_control.bag, name)
