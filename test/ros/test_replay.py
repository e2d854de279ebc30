"""``ums-control replay`` (timing and bytes at a live subscriber) and ``reobserve``."""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _demo_bags import demo_bag, duration
from _repo import REPO

from ums_control.bag import read_messages

pytestmark = [
    pytest.mark.ros,
    pytest.mark.skipif(importlib.util.find_spec("rclpy") is None, reason="rclpy not installed"),
]

ROOT = REPO
SCENARIO = "fjm_pbsmo_pbhsmc"
T = duration(SCENARIO)
"""The bag's length [s]: 2 s, 2,001 samples (test/support/_demo_bags.py)."""

PROBE = r"""
import json, sys, time
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

out, topic, n_expected, timeout = sys.argv[1], sys.argv[2], int(sys.argv[3]), float(sys.argv[4])
clock_topic = sys.argv[5]
rclpy.init()
node = Node("replay_probe")
qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                 depth=10000, durability=DurabilityPolicy.VOLATILE)
got, clocks = [], []
node.create_subscription(JointState, topic,
                         lambda m, info: got.append(
                             (info["received_timestamp"], info["source_timestamp"], m.hex())),
                         qos, raw=True)
node.create_subscription(
    Clock, clock_topic, lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec), qos
)
ex = SingleThreadedExecutor()
ex.add_node(node)
print("ready", flush=True)
t0 = time.monotonic()
last = t0
while time.monotonic() - t0 < timeout and len(got) < n_expected:
    ex.spin_once(timeout_sec=0.05)
end = time.monotonic() + 0.3
while time.monotonic() < end:
    ex.spin_once(timeout_sec=0.05)
with open(out, "w") as fh:
    json.dump({"got": got, "clocks": clocks}, fh)
# the record is complete: leave without the DDS teardown (destroy_node, rclpy.shutdown),
# which is not under test and once kept a probe from exiting within 60 s on a fresh clone
import os
sys.stdout.flush()
os._exit(0)
"""


@pytest.fixture(scope="module")
def bag() -> Path:
    """The session's demo bag of SCENARIO (``ums-control run --mode lockstep``, made once
    for this module, test_markers.py, test_report.py and test_foxglove_layout.py); read only."""
    return demo_bag(SCENARIO)


@pytest.fixture
def domain() -> int:
    """This test process's ROS domain (test/conftest.py), shared by replay and probe."""
    return int(os.environ["ROS_DOMAIN_ID"])


def _probe(
    tmp: Path, topic: str, n: int, timeout: float = 30.0, clock: str = "/clock"
) -> tuple[Any, Path]:
    out = tmp / f"probe_{topic.strip('/').replace('/', '_')}.json"
    env = dict(os.environ)
    # stderr to a file, not a pipe: nobody reads a pipe while the replay runs, and a probe
    # whose log fills it (64 KiB) blocks on the write and never exits (a fresh-clone CI
    # run timed out in _finish that way, or so it seems: its stderr was never seen)
    err = (tmp / (out.stem + ".stderr")).open("wb")
    proc = subprocess.Popen(
        [sys.executable, "-c", PROBE, str(out), topic, str(n), str(timeout), clock],
        stdout=subprocess.PIPE,
        stderr=err,
        env=env,
    )
    err.close()
    proc.stderr_path = Path(err.name)  # type: ignore[attr-defined]
    assert proc.stdout is not None
    line = proc.stdout.readline().decode().strip()
    assert line == "ready", _stderr(proc) or line
    return proc, out


def _stderr(proc: Any) -> str:
    """The probe's stderr so far (its file)."""
    return Path(proc.stderr_path).read_text(errors="replace")[-4000:]


def _finish(proc: Any, out: Path) -> dict[str, Any]:
    try:
        proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        raise AssertionError(
            f"the probe did not exit within 60 s; its stderr: {_stderr(proc)}"
        ) from None
    assert proc.returncode == 0, _stderr(proc)
    return json.loads(out.read_text())  # type: ignore[no-any-return]


def test_map_topic() -> None:
    from ums_control.ros.replay import map_topic

    assert map_topic("/joint_states", "", "robot2", "fjm") == "/robot2/joint_states"
    assert map_topic("/a/joint_states/estimate", "/a", "b", "fjm") == "/b/joint_states/estimate"
    assert map_topic("/a/joint_states", "/a", "", "fjm") == "/joint_states"
    assert map_topic("/clock", "/a", "b", "fjm") == "/clock"
    assert map_topic("/diagnostics", "", "b", "fjm") == "/diagnostics"
    assert map_topic("/joint_states", "", None, "fjm") == "/joint_states"


@pytest.mark.realtime
def test_replay_reproduces_bytes_and_timing(bag: Path, domain: int, tmp_path: Path) -> None:
    from ums_control.ros.replay import replay_bag

    recorded = list(read_messages(bag, ["/joint_states"]))
    n = len(recorded)
    # every sample 0..N once; a start-up re-send of sample 0 (plant lockstep_resend) may add one
    assert len({m.timestamp_ns for m in recorded}) == int(T * 1000) + 1
    proc, out = _probe(tmp_path, "/joint_states", n)
    res = replay_bag(bag, rate=1.0, topics=["joint_states"], wait_for=["/joint_states"], delay=0.3)
    data = _finish(proc, out)
    assert res.messages == n and res.counts == {"/joint_states": n}
    got = data["got"]
    assert len(got) == n
    # content: the very bytes of the bag, in order
    assert [h for _, _, h in got] == [m.rawdata.hex() for m in recorded]
    # timing: relative receive times follow the relative log times (rate 1), on the
    # replay's schedule: moved on where a publication came more than CATCH_UP late
    recv = np.array([r for r, _, _ in got], dtype=np.int64)
    logt = np.array([m.timestamp_ns for m in recorded], dtype=np.int64)
    err = np.abs(((recv - recv[0]) - (logt - logt[0])) * 1e-9 - _paused_before(res.shifts, n))
    # within 20 ms (99 % of the messages; the worst one may meet a scheduling hiccup of
    # a loaded 2-core machine, still bounded), and no drift: the same time scale
    p99, worst = np.percentile(err, 99), np.max(err)
    assert p99 < 0.020, f"99th percentile timing error {p99 * 1e3:.1f} ms"
    assert worst < 0.100, f"max timing error {worst * 1e3:.1f} ms"
    slope = np.polyfit(
        (logt - logt[0]) * 1e-9, (recv - recv[0]) * 1e-9 - _paused_before(res.shifts, n), 1
    )[0]
    assert slope == pytest.approx(1.0, abs=0.01)


def _paused_before(shifts: list[tuple[int, float]], n: int) -> Any:
    """Seconds the replay's schedule had moved on by each of its n messages."""
    paused = np.zeros(n)
    for i, s in shifts:
        paused[i:] += s
    return paused


def _compression(t: Any, due: Any) -> float:
    """Most any run of publications came earlier than their spacing on the schedule
    allows [s] (a burst): max over i < j of (due_j - due_i) - (t_j - t_i)."""
    lead = due - (t - t[0])
    return float(np.max(lead - np.minimum.accumulate(lead)))


def test_replay_rate_namespace_and_clock(bag: Path, domain: int, tmp_path: Path) -> None:
    from ums_control.ros.replay import replay_bag
    from ums_control.ros.replay_pacing import CATCH_UP

    n = len(list(read_messages(bag, ["/joint_states"])))  # N + 1 (+ a start-up re-send)
    proc, out = _probe(tmp_path, "/other/joint_states", n, clock="/other/clock")
    res = replay_bag(
        bag,
        rate=4.0,
        topics=["/joint_states", "/clock"],
        namespace="other",
        clock=True,
        clock_rate=50.0,
        wait_for=["/other/joint_states", "/other/clock"],
        delay=0.3,
    )
    data = _finish(proc, out)
    assert res.counts.get("/other/joint_states") == n
    # the recorded /clock is replaced by the bag time, on the namespace's own clock
    assert "/clock" not in res.counts and "/other/clock" not in res.counts
    got = data["got"]
    assert len(got) == n
    # pacing, read from the writer's source timestamps (when the replay published; the
    # probe's receive times add its own scheduling, which on a loaded machine is not
    # the replay's): a quarter of the bag's spacing, never a burst beyond CATCH_UP, and
    # the whole pass the bag's 2 s / 4 plus what the replay says it paused. Before, a
    # receive-time slope: 0.093 for 0.25 once in CI (the replay held up after its first
    # message, then everything due sent at once), and 12 of 25 runs at load 15-23
    # failed it the other way (0.26-0.31: a starved replay or probe)
    src = np.array([s for _, s, _ in got], dtype=np.int64) * 1e-9
    logt = np.array([m.timestamp_ns for m in read_messages(bag, ["/joint_states"])])
    due = (logt - logt[0]) * 1e-9 / 4.0 + _paused_before(res.shifts, n)
    slack = CATCH_UP + 0.01  # + the moment between the schedule's check and the write
    assert _compression(src, due) <= slack, (_compression(src, due), res.shifts)
    assert abs((src[-1] - src[0]) - due[-1]) <= slack, (src[-1] - src[0], due[-1])
    clocks = data["clocks"]
    assert len(clocks) >= 10  # ~0.5 s at 50 Hz
    assert clocks == sorted(clocks)
    assert 0 <= clocks[0] and clocks[-1] <= int(T * 1e9)


def test_a_reader_stalled_through_the_replay_loses_nothing(
    bag: Path, domain: int, tmp_path: Path
) -> None:
    """A reader stopped (SIGSTOP) as the first message goes out and continued 1.5 s later,
    after a 4x replay of 2,001 samples (0.5 s) has published everything, still gets every
    message, in order: the writers keep a pass's messages and outlive the readers'
    acknowledgements (before, a keep-last depth of 1000 and a fixed 0.2 s at the end lost
    the rest; a loaded CI machine lost 2 of 2,001 at the end)."""
    from ums_control.ros.replay import replay_bag

    recorded = list(read_messages(bag, ["/joint_states"]))
    n = len(recorded)
    proc, out = _probe(tmp_path, "/joint_states", n)
    # the SIGCONT comes from another process: rclpy's wait for acknowledgements holds the
    # GIL, so a thread of this process could not send it before that wait ends
    resume: list[Any] = []

    def stall() -> None:
        os.kill(proc.pid, signal.SIGSTOP)
        resume.append(subprocess.Popen(["sh", "-c", f"sleep 1.5; kill -CONT {proc.pid}"]))

    try:
        res = replay_bag(
            bag,
            rate=4.0,
            topics=["joint_states"],
            wait_for=["/joint_states"],
            delay=0.3,
            on_start=stall,
        )
    finally:
        for p in resume:
            p.wait()
        os.kill(proc.pid, signal.SIGCONT)
    data = _finish(proc, out)
    assert res.messages == n and res.unacknowledged == ()
    assert [h for _, _, h in data["got"]] == [m.rawdata.hex() for m in recorded]


def test_replay_cli_rejects_unknown_topics(bag: Path, domain: int) -> None:
    from ums_control.cli import main

    assert main(["replay", str(bag), "--topics", "/nope", "--delay", "0"]) == 2


# --------------------------------------------------------------------------- reobserve


def test_reobserve_with_the_bags_own_observer_reproduces_its_estimates(bag: Path) -> None:
    from ums_control.analysis.reobserve import reobserve

    res = reobserve(bag, SCENARIO)
    assert res.samples == int(T * 1000) + 1
    assert res.recorded is not None and res.truth is not None
    np.testing.assert_array_equal(res.estimate, res.recorded)
    assert res.rms_vs_recorded == [0.0, 0.0, 0.0, 0.0]
    assert res.rms_new_error == res.rms_recorded_error


def test_reobserve_with_another_observer(bag: Path, tmp_path: Path, capsys: Any) -> None:
    from ums_control.cli import main

    js = tmp_path / "reobs.json"
    npz = tmp_path / "reobs.npz"
    code = main(
        ["reobserve", str(bag), "--scenario", "fjm_smo_hsmc", "--json", str(js), "--out", str(npz)]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert "truth - new" in text and "dq_l" in text
    data = json.loads(js.read_text())
    assert data["observer"]["kind"] == "smo" and data["bag_scenario"] == SCENARIO
    assert all(v > 0 for v in data["rms_new_minus_recorded"])
    assert all(np.isfinite(data["rms_truth_minus_new"]))
    with np.load(npz) as z:
        assert z["q_l_hat"].shape == (int(T * 1000) + 1,)
        assert "q_l_hat_recorded" in z.files and "q_l" in z.files
