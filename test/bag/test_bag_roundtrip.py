"""Bags of lock-step runs: both readers, exact counts, embedded parameters, and the same
signals, metrics and report as the offline simulator, bit for bit (docs/design.md §3, §8).

The runs (``ums-control run`` through the launcher) use scenario files whose every
section differs from the nodes' defaults (``test/support/_scenarios.py``: ``fjm_changed`` at
500 Hz, ``usv_changed``), so a value of the file that did not reach a node, or the
recorder's embedded parameters, would show."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _scenarios import assert_every_section_changed, write_changed
from _shared import shared_directory

from ums_control.analysis.report import report
from ums_control.analysis.run_json import metrics_json
from ums_control.bag import read_messages, read_parameters, topic_counts
from ums_control.config import load_scenario, scenario_parameters
from ums_control.core.metrics import fjm_metrics, usv_metrics
from ums_control.core.simulate import simulate
from ums_control.system.nodes import apply_overrides

pytestmark = [
    pytest.mark.ros,
    pytest.mark.skipif(importlib.util.find_spec("rclpy") is None, reason="rclpy not installed"),
]

FJM = "fjm_changed"
FJM_T = 6.0  # > the 5 s steady window of the FJM metrics (docs/design.md §4)
FJM_RATE = 500  # fjm_changed's rate [Hz]
USV = "usv_changed"
USV_T = 3.0
USV_RATE = 500


@pytest.fixture(scope="module")
def files() -> dict[str, Path]:
    """The two scenario files, every section changed from the defaults."""

    def write(directory: Path) -> None:
        for name in (FJM, USV):
            write_changed(directory, name)

    tmp = shared_directory("roundtrip_scenarios", write)  # once per session, not per worker
    out = {name: tmp / f"{name}.yaml" for name in (FJM, USV)}
    for name, path in out.items():
        assert_every_section_changed(load_scenario(path), name)
    assert int(load_scenario(out[FJM]).sections["plant"]["rate"]) == FJM_RATE
    assert int(load_scenario(out[USV]).sections["plant"]["rate"]) == USV_RATE
    return out


def _run(tmp: Path, scenario: Path, duration: float, **kw: Any) -> Path:
    from ums_control.system.launcher import run_system

    bag = tmp / scenario.stem
    res = run_system(  # on this test process's domain (test/conftest.py)
        scenario,
        mode="lockstep",
        duration=duration,
        bag=bag,
        progress=False,
        work_parent=tmp,
        **kw,
    )
    assert res.exit_code == 0, res.message
    return res.bag


@pytest.fixture(scope="module")
def fjm_bag(files: dict[str, Path]) -> Path:
    tmp = shared_directory(  # once per session, not per xdist worker
        "roundtrip_fjm_bag", lambda d: _run(d, files[FJM], FJM_T, disturbance="nominal")
    )
    return tmp / files[FJM].stem


@pytest.fixture(scope="module")
def usv_bag(files: dict[str, Path]) -> Path:
    tmp = shared_directory(
        "roundtrip_usv_bag",
        lambda d: _run(d, files[USV], USV_T, disturbance="uniform", seed=7),
    )
    return tmp / files[USV].stem


@pytest.fixture(scope="module")
def fjm_offline(files: dict[str, Path]) -> Any:
    return simulate(load_scenario(files[FJM]).scenario, duration=FJM_T, disturbance="nominal")


def _same(a: Any, b: Any) -> bool:
    """Equal metrics: exactly (NaN equal to NaN), lists element by element."""
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b)


# --------------------------------------------------------------------------- readers


def test_counts_are_exact_in_both_readers(fjm_bag: Path) -> None:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader

    n = int(round(FJM_T * FJM_RATE)) + 1  # N + 1 samples
    loop = [
        "/joint_states",
        "/joint_states/ground_truth",
        "/joint_states/estimate",
        "/effort_controller/commands",
        "/controller/status",
        "/clock",
    ]
    with AnyReader([fjm_bag]) as reader:
        counts = {t: i.msgcount for t, i in reader.topics.items()}
        types = {c.topic: c.msgtype for c in reader.connections}
        seen: dict[str, int] = {}
        for conn, _, raw in reader.messages():
            seen[conn.topic] = seen.get(conn.topic, 0) + 1
            if seen[conn.topic] == 1:
                reader.deserialize(raw, conn.msgtype)
    for t in loop:
        assert counts[t] == n, (t, counts)
        assert seen[t] == n
    assert counts["/diagnostics"] >= 1
    assert types["/joint_states"] == "sensor_msgs/msg/JointState"
    assert types["/effort_controller/commands"] == "std_msgs/msg/Float64MultiArray"
    assert types["/clock"] == "rosgraph_msgs/msg/Clock"

    mcap = next(fjm_bag.glob("*.mcap"))
    with mcap.open("rb") as fh:
        r = make_reader(fh, decoder_factories=[DecoderFactory()])
        header = r.get_header()
        assert header.profile == "ros2"
        summary = r.get_summary()
        assert summary is not None
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        mc: dict[str, int] = {}
        first: dict[str, Any] = {}
        for _, channel, _, decoded in r.iter_decoded_messages():
            mc[channel.topic] = mc.get(channel.topic, 0) + 1
            first.setdefault(channel.topic, decoded)
    assert {t: mc.get(t, 0) for t in counts} == counts
    assert list(first["/joint_states"].name) == ["motor", "link"]
    assert topic_counts(fjm_bag) == counts


def test_log_times_are_sample_times(fjm_bag: Path) -> None:
    dt_ns = 1_000_000_000 // FJM_RATE
    for topic in ("/joint_states", "/joint_states/estimate", "/controller/status", "/clock"):
        times = [m.timestamp_ns for m in read_messages(fjm_bag, [topic])]
        assert times == [k * dt_ns for k in range(len(times))], topic
    # commands are logged at the stamp of the estimate they answer: u_k at t_k
    times = [m.timestamp_ns for m in read_messages(fjm_bag, ["/effort_controller/commands"])]
    assert times == [k * dt_ns for k in range(len(times))]


def test_embedded_parameters_equal_the_scenario(
    fjm_bag: Path, usv_bag: Path, files: dict[str, Path]
) -> None:
    for bag, name, over, rate in (
        (fjm_bag, FJM, {"duration": FJM_T, "disturbance": "nominal"}, FJM_RATE),
        (usv_bag, USV, {"duration": USV_T, "disturbance": "uniform", "seed": 7}, USV_RATE),
    ):
        sf = load_scenario(files[name])
        from ums_control.config import build_scenario

        expected = scenario_parameters(
            build_scenario(
                apply_overrides(sf.raw, {"plant": {**over, "mode": "lockstep"}}),
                str(sf.path),
                sf.path,
            )
        )
        params = read_parameters(bag)
        run = params.pop("run")
        assert params == json.loads(json.dumps(expected))
        assert (
            run["mode"] == "lockstep"
            and run["samples_expected"] == round(over["duration"] * rate) + 1
        )
        assert "sample time" in run["recorder"]["log_time"]


# --------------------------------------------------------------------------- signals


def test_fjm_bag_equals_offline_simulation(fjm_bag: Path, fjm_offline: Any) -> None:
    from ums_control.bag.signals import signals_from_bag

    res = signals_from_bag(fjm_bag)
    off = fjm_offline
    assert res.model == "fjm"
    assert set(off.signals) <= set(res.signals)
    for k, v in off.signals.items():
        np.testing.assert_array_equal(res.signals[k], v, err_msg=k)  # bit-identical
    for k in ("scenario", "dt", "duration", "disturbance", "seed", "observer", "controller"):
        assert res.meta[k] == off.meta[k], k
    assert res.meta["missing"] == {} and res.meta["command_status_mismatch"] == 0
    assert res.meta["incomplete"] == []
    m_bag, m_off = metrics_json(res), metrics_json(off)
    assert m_bag.keys() == m_off.keys()
    for k in m_off:
        assert _same(m_bag[k], m_off[k]), (k, m_bag[k], m_off[k])
    # and the metrics are the ones of docs/design.md §4 (sanity: a real tracking run)
    assert m_bag["e3_rms"] is not None and m_bag["e3_rms"] < 1.0


def test_usv_bag_equals_offline_simulation(usv_bag: Path, files: dict[str, Path]) -> None:
    from ums_control.bag.signals import signals_from_bag

    res = signals_from_bag(usv_bag)
    off = simulate(
        load_scenario(files[USV]).scenario, duration=USV_T, disturbance="uniform", seed=7
    )
    assert res.model == "usv"
    for k, v in off.signals.items():
        # odom's quaternion decodes to ψ bit for bit (interface.yaw_quaternion)
        np.testing.assert_array_equal(res.signals[k], v, err_msg=k)
    assert res.meta["psi_d"] == off.meta["psi_d"]
    assert res.meta["controller"] == off.meta["controller"]
    psi_d = float(off.meta["psi_d"])
    m_bag = usv_metrics(res.signals, psi_d, window_start=1.0)
    m_off = usv_metrics(off.signals, psi_d, window_start=1.0)
    for k in m_off:
        assert _same(m_bag[k], m_off[k]), (k, m_bag[k], m_off[k])


def test_fjm_metrics_helper_windowed_equal(fjm_bag: Path, fjm_offline: Any) -> None:
    from ums_control.bag.signals import signals_from_bag

    res = signals_from_bag(fjm_bag)
    a = fjm_metrics(res.signals, 0.1, window_start=1.0)
    b = fjm_metrics(fjm_offline.signals, 0.1, window_start=1.0)
    for k in b:
        assert _same(a[k], b[k]), k


def test_report_on_bag_equals_report_on_offline(
    fjm_bag: Path, fjm_offline: Any, tmp_path: Path
) -> None:
    off = fjm_offline
    npz = tmp_path / "offline.npz"
    off.save_npz(npz)
    r_bag = report([fjm_bag], tmp_path / "bag", labels=["run"])
    r_off = report([npz], tmp_path / "off", labels=["run"])
    mb = json.loads(r_bag.metrics_json.read_text())["run"]
    mo = json.loads(r_off.metrics_json.read_text())["run"]
    assert mb.keys() == mo.keys()
    for k in mo:
        assert _same(mb[k], mo[k]), k
    assert [p.name for p in r_bag.figures] == [p.name for p in r_off.figures]
    assert r_bag.report_md.is_file()


def test_truncated_run_is_nan_free_up_to_its_end(
    fjm_bag: Path, fjm_offline: Any, tmp_path: Path
) -> None:
    """A bag salvaged from a killed recorder still decodes (the first samples only)."""
    from ums_control.bag import recover_mcap
    from ums_control.bag.signals import signals_from_bag

    mcap = next(fjm_bag.glob("*.mcap"))
    torn = tmp_path / "torn"
    torn.mkdir()
    data = mcap.read_bytes()
    (torn / "torn.mcap").write_bytes(data[: len(data) // 2])
    dst = tmp_path / "salvaged"
    n = recover_mcap(torn, dst)
    assert n > 0
    res = signals_from_bag(dst)
    k = len(res["t"])
    assert 0 < k < int(FJM_T * FJM_RATE) + 1
    for name in ("q_l", "q_l_hat", "u", "S"):
        assert np.isfinite(res[name]).all(), name
    np.testing.assert_array_equal(res["q_l"], fjm_offline["q_l"][:k])
    assert any("salvaged by recover_mcap" in r for r in res.meta["incomplete"])
    assert any(f"{k} of {int(FJM_T * FJM_RATE) + 1} planned" in r for r in res.meta["incomplete"])


def test_command_stamper_pairs_commands_with_their_status_rows() -> None:
    from ums_control.ros.recorder_stamps import CommandStamper

    st = CommandStamper(timeout=0.5)
    # in order: command then row
    assert st.command(1.5, b"c0", 0.0) == []
    assert st.status(0, 1.5, 0.0) == [(0, b"c0")]
    # reordered: the row first, and the loop ran ahead (row 2 before command 1)
    assert st.status(1_000_000, 2.5, 0.1) == []
    assert st.status(2_000_000, 3.5, 0.1) == []
    assert st.command(2.5, b"c1", 0.1) == [(1_000_000, b"c1")]
    assert st.command(3.5, b"c2", 0.1) == [(2_000_000, b"c2")]
    # a watchdog zero without a row goes to the last paired sample, then pairing resumes
    assert st.status(3_000_000, 4.5, 0.2) == []
    assert st.command(0.0, b"zero", 0.2) == [(2_000_000, b"zero")]
    assert st.command(4.5, b"c3", 0.2) == [(3_000_000, b"c3")]
    # a non-finite effort is published as 0.0 with a NaN row
    assert st.command(0.0, b"c4", 0.3) == []
    assert st.status(4_000_000, float("nan"), 0.3) == [(4_000_000, b"c4")]
    # a command whose row never comes is written after the timeout
    assert st.command(9.0, b"late", 0.4) == []
    assert st.expire(0.5) == []
    assert st.expire(1.0) == [(4_000_000, b"late")]
    assert st.pending == 0


def test_command_stamper_waits_for_rows_repaired_after_a_stall() -> None:
    """After a stall the writers repair commands and rows independently (Fast DDS repeats
    lost samples on its 3 s heartbeat): rows that come 3.2 s after their commands still
    give every command its own sample time (a 0.5 s wait logged 412 commands of a 2 s
    stall at one sample)."""
    from ums_control.ros.recorder_stamps import PAIR_TIMEOUT, CommandStamper

    assert PAIR_TIMEOUT > 3.0
    st = CommandStamper()
    out = []
    for k in range(5):
        out += st.command(float(k), b"c%d" % k, 10.0)
    out += st.expire(13.2)
    for k in range(5):
        out += st.status(k * 1_000_000, float(k), 13.2)
    assert out == [(k * 1_000_000, b"c%d" % k) for k in range(5)]
    assert st.strays == 0 and st.pending == 0


def test_recorder_standalone_with_a_parameters_file(tmp_path: Path) -> None:
    """``ros2 run ums_control recorder_node -p parameters_file:=... -p overrides:=...``."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from ums_control.ros.recorder_node import RecorderNode

    ctx = Context()
    rclpy.init(context=ctx)
    bag = tmp_path / "standalone"
    try:
        node = RecorderNode(
            context=ctx,
            namespace="/robot3",
            parameter_overrides=[
                Parameter("parameters_file", value="usv_pbhsmc_sat"),
                Parameter("overrides", value="{plant: {duration: 7.0, seed: 3}}"),
                Parameter("bag", value=str(bag)),
            ],
        )
        assert node.state == "waiting"
        node.request_stop()
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    params = read_parameters(bag)
    assert params["scenario"] == "usv_pbhsmc_sat" and params["model"] == "usv"
    assert params["plant"]["duration"] == 7.0 and params["plant"]["seed"] == 3
    assert params["controller"] == load_scenario("usv_pbhsmc_sat").sections["controller"]
    assert params["run"]["namespace"] == "/robot3"
    assert set(topic_counts(bag)) == {
        "/robot3/odom",
        "/robot3/cmd_wrench",
        "/robot3/controller/status",
        "/robot3/visualization/markers",
        "/robot3/controller/path",
        "/diagnostics",
        "/clock",
    }


@pytest.mark.parametrize("take", ["drain", "executor"])
def test_recorder_takes_every_message_in_order(tmp_path: Path, take: str) -> None:
    """Both ways of taking messages (timer drain, one executor callback each) record a
    burst of 2,000 measurements, every one, in sample order."""
    import time

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from ums_control.interface import fill_measurement
    from ums_control.ros.recorder_node import RecorderNode
    from ums_control.ros.runner import loop_qos

    n = 2000
    ctx = Context()
    rclpy.init(context=ctx)
    bag = tmp_path / take
    try:
        node = RecorderNode(
            context=ctx,
            parameter_overrides=[
                Parameter("parameters_file", value="fjm_pbsmo_pbhsmc"),
                Parameter("bag", value=str(bag)),
                Parameter("take", value=take),
            ],
        )
        feeder = rclpy.create_node("feeder", context=ctx)
        pub = feeder.create_publisher(JointState, "joint_states", loop_qos(n))
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(feeder)
        deadline = time.monotonic() + 20.0
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        msg = JointState()
        for k in range(n):
            fill_measurement(msg, k, 1_000_000, 0.001 * k, -0.001 * k, 0.5)
            pub.publish(msg)
        while node.counts["/joint_states"] < n and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        assert node.counts["/joint_states"] == n
        node.close()
        ex.shutdown()
        feeder.destroy_node()
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    stamps = [m.timestamp_ns for m in read_messages(bag, topics=["/joint_states"])]
    assert stamps == [k * 1_000_000 for k in range(n)]


def test_cdr_helpers_read_stamps_and_rows() -> None:
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    from ums_control import interface as itf
    from ums_control.ros.recorder_stamps import cdr_float64_data, cdr_stamp_ns

    js = JointState()
    itf.fill_measurement(js, 12345, 1_000_000, 0.1, 0.2, 0.3)
    assert cdr_stamp_ns(serialize_message(js)) == 12_345_000_000
    st = Float64MultiArray()
    itf.fill_status(st, itf.FJM_STATUS_FIELDS, range(14), MultiArrayDimension)
    assert cdr_float64_data(serialize_message(st)) == tuple(float(v) for v in range(14))
    assert cdr_float64_data(serialize_message(Float64MultiArray())) == ()
    assert cdr_stamp_ns(b"\x00\x07garbage") is None
