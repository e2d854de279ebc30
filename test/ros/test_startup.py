"""Start-up of a run: every node at once, discovery at once, no settle, the benchmark row.

Before (issue 23, finding 5): 4.5-7.8 s from ``ums-control run`` to the plant's sample 0.
The launcher waited for the recorder's status file before it started the other nodes,
the UDP-only recorder and the shared-memory loop nodes matched only at the next 3 s
participant announcement when created more than 0.5 s apart, and the plant settled
0.25 s more after every match was already confirmed.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest

from ums_control.bench.startup import log_events
from ums_control.system import nodes as system

ros = pytest.mark.skipif(importlib.util.find_spec("rclpy") is None, reason="rclpy not installed")
NS = "{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}"


def _discovery(path: str) -> ET.Element:
    root = ET.parse(path).getroot()
    (part,) = root.iter(f"{NS}participant")
    assert part.get("is_default_profile") == "true"
    (disc,) = part.iter(f"{NS}discovery_config")
    return disc


def test_every_node_of_a_run_gets_the_discovery_profile(tmp_path: Path) -> None:
    plan = system.prepare_run("fjm_pbsmo_pbhsmc", tmp_path, mode="lockstep", duration=0.1)
    files = set()
    for n in plan.nodes:
        env = dict(n.env)
        files.add(env[system.DISCOVERY_ENV_VAR])
        if n.name == "recorder":
            assert env["FASTDDS_BUILTIN_TRANSPORTS"] == "UDPv4"
    (path,) = files
    assert Path(path) == tmp_path / system.DISCOVERY_PROFILE_NAME
    disc = _discovery(path)
    count = disc.find(f"{NS}initialAnnouncements/{NS}count")
    period = disc.find(f"{NS}initialAnnouncements/{NS}period/{NS}nanosec")
    lease = disc.find(f"{NS}leaseDuration/{NS}sec")
    assert count is not None and period is not None and lease is not None
    n, dt = system.DISCOVERY_ANNOUNCEMENTS
    assert int(count.text or 0) == n and int(period.text or 0) == round(dt * 1e9)
    assert n * dt >= 3.0  # covers nodes created seconds apart on a loaded machine
    assert int(lease.text or 0) == system.PARTICIPANT_LEASE >= 60.0
    # a profiles file the user set wins
    user = {system.DISCOVERY_ENV_VAR: "/etc/mine.xml"}
    assert plan.nodes[0].environment(user)[system.DISCOVERY_ENV_VAR] == "/etc/mine.xml"


def test_a_recorded_run_does_not_settle_after_the_matches(tmp_path: Path) -> None:
    plan = system.prepare_run("fjm_pbsmo_pbhsmc", tmp_path, mode="lockstep", duration=0.1)
    plant = plan.parameters["/**/plant"]["ros__parameters"]
    assert plant["wait_settle"] == system.SETTLE_WITH_RECORDER == 0.0
    bare = system.prepare_run(
        "fjm_pbsmo_pbhsmc", tmp_path, mode="lockstep", duration=0.1, recorder=False
    )
    assert "wait_settle" not in bare.parameters["/**/plant"]["ros__parameters"]
    raw = {
        "/**": {"ros__parameters": {"model": "fjm"}},
        "/**/plant": {"ros__parameters": {"wait_settle": 0.5}},
    }
    doc = system.run_parameter_file(raw, mode="lockstep")
    assert doc["/**/plant"]["ros__parameters"]["wait_settle"] == 0.5  # the scenario's wins


def test_log_events_reads_the_start_up_stamps(tmp_path: Path) -> None:
    (tmp_path / "recorder.log").write_text(
        "[INFO] [100.500] [recorder]: recording 8 topics\n"
        "[INFO] [102.250] [recorder]: all publishers matched: recording\n"
    )
    (tmp_path / "plant.log").write_text(
        "some stray line\n"
        "[INFO] [101.000] [plant]: fjm plant, lockstep\n"
        "[INFO] [102.375] [plant]: starting at sample 0\n"
        "[INFO] [103.000] [plant]: starting at sample 0\n"
    )
    (tmp_path / "controller.log").write_text("[WARN] [101.125] [controller]: gains\n")
    ev = log_events(tmp_path)
    assert ev == {"nodes_configured": 101.125, "recorder_ready": 102.25, "sample0": 102.375}


@ros
@pytest.mark.ros
def test_the_launcher_starts_every_node_before_the_recorder_is_up(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """All four processes are started before the recorder could write its status file
    (its process needs most of a second to import rclpy): nothing waits on it, the
    plant's ``wait_for`` holds sample 0 instead; and the run is still complete."""
    from ums_control.system import launcher, processes

    spawned: list[tuple[str, bool]] = []
    real = subprocess.Popen

    def popen(cmd: list[str], *args: Any, **kwargs: Any) -> Any:
        params = Path(cmd[cmd.index("--params-file") + 1])
        spawned.append((cmd[2], (params.parent / "recorder_status.json").exists()))
        return real(cmd, *args, **kwargs)

    monkeypatch.setattr(processes.subprocess, "Popen", popen)
    res = launcher.run_system(
        "fjm_pbsmo_pbhsmc",
        mode="lockstep",
        duration=0.1,
        bag=tmp_path / "b",
        progress=False,
        work_parent=tmp_path,
    )
    assert res.exit_code == 0, res.message
    assert [m.rsplit(".", 1)[1] for m, _ in spawned] == [
        "recorder_node",
        "controller_node",
        "observer_node",
        "plant_node",
    ]
    assert not any(up for _, up in spawned), spawned
    assert res.counts["/joint_states"] == 101


_PEER = r"""
import sys, time
import rclpy
from std_msgs.msg import Empty
role, life = sys.argv[1], float(sys.argv[2])
rclpy.init()
start_at = float(sys.stdin.readline())  # monotonic time to create the node at
time.sleep(max(0.0, start_at - time.monotonic()))
node = rclpy.create_node("startup_peer_" + role)
created = time.monotonic()
if role == "sub":
    ent = node.create_subscription(Empty, "startup_probe", lambda m: None, 10)
    count = ent.get_publisher_count
else:
    ent = node.create_publisher(Empty, "startup_probe", 10)
    count = ent.get_subscription_count
print(f"created {created:.6f}", flush=True)
while count() < 1 and time.monotonic() - created < life:
    time.sleep(0.005)
print(f"matched {time.monotonic():.6f}", flush=True)
time.sleep(0.5)
"""


def _peer(role: str, env: dict[str, str]) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-c", _PEER, role, "8"],
        env=env,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )


def _start(proc: subprocess.Popen[str], at: float) -> None:
    assert proc.stdin is not None
    proc.stdin.write(f"{at}\n")
    proc.stdin.flush()


def _stamps(proc: subprocess.Popen[str]) -> dict[str, float]:
    out, _ = proc.communicate(timeout=30)
    return {k: float(v) for k, v in (ln.split() for ln in out.split("\n") if ln.strip())}


@ros
@pytest.mark.ros
@pytest.mark.realtime  # wall-clock: the match delay of two processes
def test_a_udp_only_and_a_shared_memory_peer_match_at_once(tmp_path: Path) -> None:
    """The recorder's case: a UDP-only participant and a default (shared memory + UDP)
    one created 1 s apart (each told when, after its imports). With Fast DDS' defaults
    they often matched only at the earlier one's next 3 s announcement (hand-run: 1.3-3.0
    s after the later one was created; with this test and the profile's count set back to
    Fast DDS' 5, 4 of 7 runs failed); with the run's discovery profile within 0.03 s.
    Asserted: within 1 s."""
    plan = system.prepare_run("fjm_pbsmo_pbhsmc", tmp_path, mode="lockstep", duration=0.1)
    profile = dict(plan.nodes[0].env)[system.DISCOVERY_ENV_VAR]
    env = dict(os.environ)
    env[system.DISCOVERY_ENV_VAR] = profile
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    early = _peer("sub", {**env, "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"})
    late = _peer("pub", env)
    at = time.monotonic() + 3.0  # both have imported rclpy by then
    _start(early, at)
    _start(late, at + 1.0)  # after the early one's first burst of announcements (0.5 s)
    a, b = _stamps(early), _stamps(late)
    assert b["created"] - a["created"] >= 0.6, (a, b)
    assert b["matched"] - b["created"] < 1.0, (a, b)
    assert a["matched"] - b["created"] < 1.0, (a, b)
