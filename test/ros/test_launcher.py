"""``ums-control run`` / :func:`run_system`: start, stop, node death, Ctrl-C, node table.

Every run is a real system of separate ROS 2 processes on a private domain with
localhost-only discovery (the launcher sets both), short lock-step runs.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from _repo import REPO

from ums_control.bag import read_messages, read_parameters, topic_counts
from ums_control.config import load_scenario
from ums_control.system import nodes as system

ROOT = REPO
LAUNCH_FILE = ROOT / "launch" / "ums_control.launch.py"
LOOP_TOPICS = (
    "joint_states",
    "joint_states/ground_truth",
    "joint_states/estimate",
    "effort_controller/commands",
    "controller/status",
)


def _rclpy_available() -> bool:
    return importlib.util.find_spec("rclpy") is not None


ros = pytest.mark.skipif(not _rclpy_available(), reason="rclpy not installed")


@pytest.fixture
def private_domain() -> int:
    """This test process's own ROS domain (test/conftest.py: distinct per xdist worker)."""
    return int(os.environ["ROS_DOMAIN_ID"])


def _load_launch_module() -> Any:
    spec = importlib.util.spec_from_file_location("ums_control_launch", LAUNCH_FILE)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _stamps(bag: Path, topic: str) -> list[int]:
    out = []
    for m in read_messages(bag, [topic]):
        st = m.decode().header.stamp
        out.append(st.sec * 1_000_000_000 + st.nanosec)
    return out


# --------------------------------------------------------------------------- node table


def test_launch_file_is_valid_python_and_lazy() -> None:
    src = LAUNCH_FILE.read_text(encoding="utf-8")
    compile(src, str(LAUNCH_FILE), "exec")
    mod = _load_launch_module()  # importing it must not need launch / launch_ros
    assert callable(mod.generate_launch_description)
    assert "launch_ros" not in sys.modules or importlib.util.find_spec("launch_ros")


@pytest.mark.parametrize(
    ("scenario", "names"),
    [
        ("fjm_pbsmo_pbhsmc", ["recorder", "controller", "observer", "plant"]),
        ("usv_pbhsmc", ["recorder", "controller", "plant"]),
        ("fjm_class1", ["recorder", "controller", "observer", "plant"]),
    ],
)
def test_launch_file_node_table_equals_launcher(
    scenario: str, names: list[str], tmp_path: Path
) -> None:
    mod = _load_launch_module()
    args = {"scenario": scenario, "mode": "lockstep", "duration": "4", "namespace": "robot1"}
    table = mod.node_table(args, work_dir=str(tmp_path))
    plan = system.prepare_run(
        scenario,
        tmp_path,
        mode="lockstep",
        duration=4.0,
        namespace="robot1",
        run_info={"launcher": "launch/ums_control.launch.py"},
        executor="events",
    )
    assert table == plan.node_table()
    assert [n["name"] for n in table] == names
    assert {n["namespace"] for n in table} == {"/robot1"}
    assert all(n["remappings"] == [["/clock", "clock"]] for n in table)
    assert all(n["module"] == f"ums_control.ros.{n['executable']}" for n in table)
    for n in table:  # every executable is shipped for `ros2 run`
        assert (ROOT / "resource" / "bin" / n["executable"]).is_file()
    # one parameter file for all, node sections that also match under a namespace
    doc = plan.parameters
    assert set(doc) == {"/**", *(f"/**/{n}" for n in names)}
    plant = doc["/**/plant"]["ros__parameters"]
    assert plant["duration"] == 4.0 and plant["mode"] == "lockstep"
    assert plant["use_sim_time"] is True and plant["exit_on_done"] is True
    assert plant["qos_depth"] == system.LOOP_QOS_DEPTH == 5000
    assert "recorder/ready:0:1" in plant["wait_for"]
    # the loop nodes wait for their writers to match the readers (the recorder's too)
    ctl = doc["/**/controller"]["ros__parameters"]["wait_subscribers"]
    if "observer" in names:
        assert ctl == ["effort_controller/commands:2", "controller/status:1"]
        obs = doc["/**/observer"]["ros__parameters"]
        assert obs["wait_subscribers"] == ["joint_states/estimate:2"]
    else:
        assert ctl == ["cmd_wrench:2", "controller/status:1"]
    rec = doc["/**/recorder"]["ros__parameters"]
    assert "parameters_yaml" in rec and "run_info" in rec
    assert (
        rec["executor"] == system.RECORDER_EXECUTOR == "events"
        and doc["/**"]["ros__parameters"]["executor"] == "events"
    )


def test_a_class1_run_gives_the_plants_joint_names_to_observer_and_controller(
    tmp_path: Path,
) -> None:
    """A class-(1) file names its joints in the plant's section (``joint_names``, default
    ``[actuated, unactuated]``); the observer and controller of a run read the same."""
    import yaml

    raw = yaml.safe_load((ROOT / "config" / "fjm_class1.yaml").read_text(encoding="utf-8"))
    raw["/**/plant"]["ros__parameters"]["joint_names"] = ["cart", "pole"]
    path = tmp_path / "cartpole.yaml"
    path.write_text(yaml.safe_dump(raw), encoding="utf-8")
    doc = system.prepare_run(path, tmp_path, mode="lockstep").parameters
    for role in ("plant", "observer", "controller"):
        assert doc[f"/**/{role}"]["ros__parameters"]["joint_names"] == ["cart", "pole"], role
    del raw["/**/plant"]["ros__parameters"]["joint_names"]  # the schema's default
    path.write_text(yaml.safe_dump(raw), encoding="utf-8")
    doc = system.prepare_run(path, tmp_path, mode="lockstep").parameters
    for role in ("observer", "controller"):
        names = doc[f"/**/{role}"]["ros__parameters"]["joint_names"]
        assert names == ["actuated", "unactuated"], role
    # the FJM's observer and controller keep their own default ([motor, link])
    doc = system.prepare_run("fjm_pbsmo_pbhsmc", tmp_path, mode="lockstep").parameters
    assert "joint_names" not in doc["/**/observer"]["ros__parameters"]


def test_node_table_of_the_models() -> None:
    assert system.node_names("fjm") == ("plant", "observer", "controller", "recorder")
    assert system.node_names("usv") == ("plant", "controller", "recorder")
    assert system.expected_publishers("fjm")["/diagnostics"] == 3
    assert system.expected_publishers("usv")["odom"] == 1
    wait = system.plant_wait_for("fjm", "lockstep")
    assert wait[0] == "auto" and wait[-1] == "recorder/ready:0:1"
    # the plant's topics need the recorder too (observer + recorder on joint_states)
    assert "joint_states:2:1" in wait and "joint_states/ground_truth:1:1" in wait
    assert "effort_controller/commands:2:1" in wait
    # a recorded realtime run waits for the same ("auto" alone is empty in realtime)
    assert system.plant_wait_for("fjm", "realtime") == wait
    assert system.plant_wait_for("usv", "lockstep", recorder=False) == ["auto"]
    assert "odom:2:1" in system.plant_wait_for("usv", "realtime")
    assert system.node_wait_subscribers("usv", "controller") == [
        "cmd_wrench:2",
        "controller/status:1",
    ]


def test_bad_overrides_are_config_errors(tmp_path: Path) -> None:
    from ums_control.config import ConfigError
    from ums_control.system.launcher import run_system

    with pytest.raises(ConfigError, match="nominal"):
        run_system("usv_pbhsmc", disturbance="nominal", bag=tmp_path / "b", verbose=False)
    existing = tmp_path / "exists"
    existing.mkdir()
    with pytest.raises(ConfigError, match="already exists"):
        run_system("fjm_pbsmo_pbhsmc", bag=existing, verbose=False)


def test_domain_probe_sees_a_bound_port() -> None:
    import socket

    from ums_control.system.launcher import domain_in_use

    d = 231
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("0.0.0.0", 7410 + 250 * d))
        except OSError:
            pytest.skip("port already in use")
        assert domain_in_use(d)


# --------------------------------------------------------------------------- runs


@ros
@pytest.mark.ros
def test_run_starts_and_stops_cleanly(tmp_path: Path, private_domain: int) -> None:
    """A namespaced lock-step run: every node exits 0, every sample of every loop topic and
    of the system's own /clock is in the bag. 1 s: nothing asserted depends on the length
    (the writers' history, 5000 samples, is not reached by a 3 s run either)."""
    from ums_control.system.launcher import run_system

    bag = tmp_path / "run"
    res = run_system(
        "fjm_pbsmo_pbhsmc",
        duration=1.0,
        bag=bag,
        namespace="ums_test",
        progress=False,
        keep_logs=True,
        work_parent=tmp_path,
    )
    assert res.exit_code == 0, res.message
    assert res.bag == bag.resolve() and (bag / "metadata.yaml").is_file()
    assert res.log_dir is not None and res.log_dir.parent == tmp_path
    assert res.exit_codes == {"recorder": 0, "controller": 0, "observer": 0, "plant": 0}
    assert res.domain_id == private_domain
    counts = topic_counts(bag)
    for t in LOOP_TOPICS:
        assert counts[f"/ums_test/{t}"] == 1001, (t, counts)
    assert counts["/ums_test/clock"] == 1001  # a namespaced system has its own sim clock
    assert "/clock" not in counts
    assert res.counts == counts
    assert res.sim_time == pytest.approx(1.0)
    run = read_parameters(bag)["run"]
    assert run["namespace"] == "/ums_test" and run["mode"] == "lockstep"
    assert run["domain_id"] == private_domain
    # the nodes ran with the run's parameters (node sections under a namespace)
    log = (res.log_dir / "plant.log").read_text()  # type: ignore[operator]
    assert "N = 1000 samples" in log


@ros
@pytest.mark.ros
def test_node_death_stops_the_run_and_keeps_the_bag(tmp_path: Path, private_domain: int) -> None:
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    from ums_control.system.launcher import run_system

    killed: dict[str, Any] = {}

    def on_poll(state: dict[str, Any]) -> None:
        pid = state["pids"].get("controller")
        if not killed and pid and state["sim_time"] > 0.5:
            os.kill(pid, signal.SIGKILL)
            killed["pid"] = pid
            killed["t"] = state["sim_time"]

    bag = tmp_path / "death"
    res = run_system(
        "fjm_pbsmo_pbhsmc",
        duration=30.0,
        bag=bag,
        progress=False,
        on_poll=on_poll,
        work_parent=tmp_path,
    )
    assert killed, "the controller was never killed"
    assert res.exit_code == 1
    assert res.failed_node == "controller"
    assert "controller" in res.message and "SIGKILL" in res.message
    assert res.exit_codes["controller"] == -signal.SIGKILL
    assert all(res.exit_codes[n] is not None for n in res.exit_codes)  # all stopped
    assert res.sim_time < 29.0
    # the bag was closed properly: both readers open it, counts agree
    with AnyReader([bag]) as reader:
        counts = {t: i.msgcount for t, i in reader.topics.items()}
        n = sum(1 for _ in reader.messages())
    assert n == sum(counts.values()) > 0
    with (next(bag.glob("*.mcap"))).open("rb") as fh:
        r = make_reader(fh)
        summary = r.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == n
        assert sum(1 for _ in r.iter_messages()) == n
    assert counts["/joint_states"] > 500


@ros
@pytest.mark.ros
def test_ctrl_c_stops_cleanly_and_loses_nothing(tmp_path: Path, private_domain: int) -> None:
    bag = tmp_path / "ctrlc"
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    cmd = [sys.executable, "-m", "ums_control.cli", "run", "fjm_pbsmo_pbhsmc"]
    cmd += ["--duration", "60", "--bag", str(bag), "-q"]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=tmp_path
    )
    try:
        deadline = time.monotonic() + 60
        mcap = None
        while time.monotonic() < deadline and proc.poll() is None:
            files = list(bag.glob("*.mcap")) if bag.exists() else []
            if files and files[0].stat().st_size > 200_000:  # flushed data: running
                mcap = files[0]
                break
            time.sleep(0.1)
        assert mcap is not None, "the run did not start"
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = out.decode() + err.decode()
    assert proc.returncode == 130, text
    assert "interrupted" in text and f"bag: {bag.resolve()}" in text
    counts = topic_counts(bag)
    n = counts["/joint_states"]
    assert 200 < n < 60001
    # everything the plant published up to the stop is in the bag: on each of its
    # topics the sample stamps are exactly 0..count-1 (no gap, nothing lost at the
    # end); the plant publishes /clock, ground truth, measurement in that order, so
    # the stop may fall between them (counts differ by at most one, in that order)
    dt_ns = 1_000_000
    gt = counts["/joint_states/ground_truth"]
    assert _stamps(bag, "/joint_states") == [k * dt_ns for k in range(n)]
    assert _stamps(bag, "/joint_states/ground_truth") == [k * dt_ns for k in range(gt)]
    assert n <= gt <= counts["/clock"] <= n + 1
    # the observer answered every measurement, the controller every estimate
    assert counts["/joint_states/estimate"] == n
    assert counts["/effort_controller/commands"] == counts["/controller/status"]
    assert counts["/controller/status"] in (n - 1, n)
    # the plant's own count (its last /diagnostics) never exceeds the bag's
    plant_samples = 0
    for m in read_messages(bag, ["/diagnostics"]):
        for st in m.decode().status:
            if st.name.endswith("/plant"):
                kv = {v.key: v.value for v in st.values}
                plant_samples = max(plant_samples, int(kv["samples"]))
    assert plant_samples <= n
    # same parameters as the scenario, with the duration override
    params = read_parameters(bag)
    assert params["plant"]["duration"] == 60.0
    assert params["controller"] == load_scenario("fjm_pbsmo_pbhsmc").sections["controller"]


@ros
@pytest.mark.ros
def test_realtime_run_is_recorded_completely(tmp_path: Path, private_domain: int) -> None:
    """At 1 kHz in realtime the recorder keeps up: every plant sample is in the bag."""
    from ums_control.system.launcher import run_system

    bag = tmp_path / "rt"
    res = run_system(
        "fjm_pbsmo_pbhsmc",
        mode="realtime",
        duration=2.0,
        bag=bag,
        progress=False,
        work_parent=tmp_path,
    )
    assert res.exit_code == 0, res.message
    counts = topic_counts(bag)
    assert counts["/joint_states"] == counts["/joint_states/ground_truth"] == 2001
    assert counts.get("/clock", 0) == 0  # realtime: no /clock unless realtime_clock
    assert _stamps(bag, "/joint_states") == [k * 1_000_000 for k in range(2001)]
    assert read_parameters(bag)["plant"]["mode"] == "realtime"
    # the run's timing, from the plant's last /diagnostics (the line the run ends with)
    assert res.timing is not None and int(res.timing["ticks"]) == 2001, res.timing
    assert res.timing["state"] == "done" and float(res.timing["achieved_rate_hz"]) > 0.0
    assert not any(t.endswith("plant/done") for t in counts)  # docs/ros.md: not recorded


STALL_BACKLOG = 1800
"""Samples the plant publishes past the stall before the stopped recorder resumes (the
backlog of the mid-run stall; with the old writer depth of 1000 such a stall lost ~940
samples per topic)."""
END_BACKLOG = 250
"""Fewest samples of the end-of-run stall between the SIGSTOP and the plant's last sample."""
STALL_GUARD = 120.0
"""Wall-clock guard [s] of a stall (never reached unless the plant stops sampling)."""


class RecorderStall:
    """``on_poll`` of :func:`run_system`: stop the recorder on the plant's sample clock.

    SIGSTOP once the plant's ``/clock`` passed ``after_s``; SIGCONT once ``until(clock)``
    holds (or after :data:`STALL_GUARD`, which fails the test). Records the plant's
    clock at both signals and whether the plant still ran at the SIGCONT.
    """

    def __init__(
        self, clock: Any, after_s: float, until: Callable[[Any], bool], what: str
    ) -> None:
        self.clock = clock
        self.after_ns = round(after_s * 1e9)
        self.until = until
        self.what = what
        self.pid: int | None = None
        self.stopped_ns = -1
        self.resumed_ns = -1
        self.plant_alive_at_resume: bool | None = None
        self.guard_hit = False
        self._t_stop = 0.0

    def __call__(self, state: dict[str, Any]) -> None:
        pid = state["pids"].get("recorder")
        if self.pid is None:
            if pid and self.clock.latest_ns > self.after_ns:
                os.kill(pid, signal.SIGSTOP)
                self.pid, self.stopped_ns = pid, self.clock.latest_ns
                self._t_stop = time.monotonic()
            return
        if self.resumed_ns < 0:
            self.guard_hit = time.monotonic() - self._t_stop > STALL_GUARD
            if self.until(self.clock) or self.guard_hit:
                self.resumed_ns = self.clock.latest_ns
                self.plant_alive_at_resume = "plant" in state["pids"]
                self.release()

    def release(self) -> None:
        """SIGCONT the recorder if it is stopped (also after a failed run)."""
        if self.pid is not None:
            if self.resumed_ns < 0:
                self.resumed_ns = self.clock.latest_ns
            try:
                os.kill(self.pid, signal.SIGCONT)
            except ProcessLookupError:
                pass

    def check(self) -> None:
        assert self.pid is not None, "the recorder was never stopped"
        assert not self.guard_hit, f"{self.what}: not reached within {STALL_GUARD:g} s"

    @property
    def backlog(self) -> int:
        """Samples the plant published while the recorder was stopped (dt = 1 ms)."""
        return (self.resumed_ns - self.stopped_ns) // 1_000_000


@pytest.fixture()
def plant_clock(private_domain: int) -> Iterator[Any]:
    from _plant_clock import PlantClock

    clock = PlantClock(private_domain)
    try:
        yield clock
    finally:
        clock.close()


@ros
@pytest.mark.ros
@pytest.mark.realtime  # a stall of STALL_BACKLOG samples in a lock-step run: run alone (setup.cfg)
@pytest.mark.known_defect  # loses a stall's samples now and then: docs/reliability.md
def test_a_stalled_recorder_loses_nothing(
    tmp_path: Path, private_domain: int, plant_clock: Any
) -> None:
    """The lock-step loop does not wait for the recorder: stopped (SIGSTOP) at t = 1 s
    until the plant has published STALL_BACKLOG (1,800) more samples (its ``/clock``),
    it must still get every one of them back from the writers' history
    (``system.LOOP_QOS_DEPTH``) over UDP (``system.RECORDER_ENV``). Measured: with depth
    1000 this lost ~940 samples per topic; over shared memory even a 0.8 s stall lost
    samples."""
    from ums_control.system.launcher import run_system

    stall = RecorderStall(
        plant_clock,
        1.0,
        lambda c: (c.latest_ns - stall.stopped_ns) // 1_000_000 >= STALL_BACKLOG,
        f"{STALL_BACKLOG} samples past the stall",
    )
    bag = tmp_path / "stall"
    try:
        res = run_system(
            "fjm_pbsmo_pbhsmc",
            duration=6.0,
            bag=bag,
            progress=False,
            on_poll=stall,
            work_parent=tmp_path,
        )
    finally:
        stall.release()
    stall.check()
    assert res.exit_code == 0, res.message
    assert stall.backlog >= STALL_BACKLOG, stall.backlog
    assert stall.plant_alive_at_resume  # the stall ended mid-run, not at the end
    assert_every_sample_once(bag, 6000)


def assert_every_sample_once(bag: Path, n: int) -> None:
    """Every loop topic holds samples 0..n, each once at its sample time — except that
    sample 0's measurement may be there again: the plant's start-up re-send
    (``lockstep_resend``, when a loaded machine answered sample 0 late) is a second
    publication of the same sample, which the recorder rightly keeps."""
    times: dict[str, list[int]] = {}
    for m in read_messages(bag, [f"/{t}" for t in (*LOOP_TOPICS, "clock")]):
        times.setdefault(m.topic, []).append(m.timestamp_ns)
    assert len(times) == len(LOOP_TOPICS) + 1, sorted(times)
    for topic, ts in times.items():
        count = Counter(ts)
        assert sorted(count) == [k * 1_000_000 for k in range(n + 1)], topic
        again = {t for t, c in count.items() if c > 1}
        assert not again or (topic == "/joint_states" and again == {0}), (topic, again)


@ros
@pytest.mark.ros
@pytest.mark.realtime  # a stall across the end of a lock-step run: run alone (setup.cfg)
@pytest.mark.known_defect  # lost 1,999 of 4,001 estimates in 1 of 5 runs: docs/reliability.md
def test_a_recorder_stalled_at_the_end_loses_nothing(
    tmp_path: Path, private_domain: int, plant_clock: Any
) -> None:
    """The plant, done, exits only once its readers acknowledged everything: a recorder
    stopped (SIGSTOP) at t = 2.0 s on the plant's clock and continued only once the
    plant announced its last sample (``plant/done``) still records every sample of the
    plant's topics, and the plant was still waiting for it then (before, the plant's
    exit took the unsent tail with it: hand-run trials on a loaded machine lost the last
    ~0.4 s of /clock and markers). The run is 4 s long: the plant does not wait for this
    test's own /clock reader, which on an idle machine matched only ~1.9 s into a 2 s run
    (the stall then came too late, or never)."""
    from ums_control.system.launcher import run_system

    stall = RecorderStall(
        plant_clock, 2.0, lambda c: c.done_ns is not None, "the plant's plant/done"
    )
    bag = tmp_path / "stall_end"
    try:
        res = run_system(
            "fjm_pbsmo_pbhsmc",
            duration=4.0,
            bag=bag,
            progress=False,
            on_poll=stall,
            work_parent=tmp_path,
        )
    finally:
        stall.release()
    stall.check()
    assert plant_clock.done_ns == 4_000_000_000, plant_clock.done_ns
    assert stall.stopped_ns <= 4_000_000_000 - END_BACKLOG * 1_000_000, stall.stopped_ns
    assert stall.plant_alive_at_resume, "the plant exited with its readers' data unacknowledged"
    assert res.exit_code == 0, res.message
    counts = topic_counts(bag)
    for t in (*LOOP_TOPICS, "clock"):
        assert counts[f"/{t}"] == 4001, (t, counts)
    assert counts["/visualization/markers"] == 4000 // 33 + 1, counts


def test_a_quiet_recorder_short_of_the_plants_samples_has_not_drained() -> None:
    """The drain after a lock-step run waits for the samples, not for quiet: a recorder
    whose counts stood still for the quiet time with half the estimates missing (the
    writers still repeating them after a stall) was taken as drained, the observer was
    stopped and took the rest with it (1,999 of 4,001 estimates lost)."""
    from ums_control.system.stopping import DRAIN_QUIET, DrainWatch

    targets = {"/joint_states": 4001, "/joint_states/estimate": 4001}
    short = {"counts": {"/joint_states": 4001, "/joint_states/estimate": 2002}}
    watch = DrainWatch(0.0, timeout=10.0, targets=targets)
    for k in range(20):  # 2 s of polls, counts standing still
        assert not watch.update(short, 0.1 * k), k
    assert 2.0 > DRAIN_QUIET
    full = {"counts": {"/joint_states": 4002, "/joint_states/estimate": 4001}}
    assert watch.update(full, 2.1)
    assert DrainWatch(0.0, timeout=10.0, targets=targets).update(short, 10.0)  # the bound
    quiet = DrainWatch(0.0)  # no targets (real time, a failed plant): the quiet rule
    assert not quiet.update(short, 0.0) and quiet.update(short, DRAIN_QUIET)


def test_drain_targets_are_the_lockstep_loop_topics_of_a_finished_plant(tmp_path: Path) -> None:
    from ums_control.system.processes import NodeProcess
    from ums_control.system.stopping import drain_targets

    log = tmp_path / "plant.log"
    log.write_text("[INFO] [1.0] [plant]: run done: samples 0..4000 published\n")
    done = subprocess.Popen([sys.executable, "-c", "pass"])
    done.wait()
    plant = NodeProcess("plant", [], done, log, open(os.devnull, "wb"))  # noqa: SIM115
    try:
        counts = {f"/{t}": 7 for t in (*LOOP_TOPICS, "clock")}
        status = {"model": "fjm", "counts": counts}
        assert drain_targets(plant, status) == {
            "/joint_states": 4001,
            "/joint_states/estimate": 4001,
            "/effort_controller/commands": 4001,
        }
        realtime = {"model": "fjm", "counts": {**counts, "/clock": 0}}
        assert drain_targets(plant, realtime) == {}  # no /clock: not lock-step
        log.write_text("[INFO] [1.0] [plant]: starting at sample 0\n")
        assert drain_targets(plant, status) == {}  # not finished: nothing promised
    finally:
        plant.log.close()


LEASE_STALL_S = 25.0
"""Wall-clock length of the stall that outlasts Fast DDS' default participant lease (20 s)."""


@ros
@pytest.mark.ros
@pytest.mark.realtime  # a 25 s wall-clock stall in a real-time run: run alone (setup.cfg)
@pytest.mark.known_defect  # the plant's topics stop reaching the recorder now and then
def test_a_recorder_stalled_longer_than_the_default_lease_loses_nothing(
    tmp_path: Path, private_domain: int
) -> None:
    """A recorder that does not run for longer than its participant lease is dropped by
    the writers, which then forget what it had not acknowledged: the mid-run stall of
    ``test_a_stalled_recorder_loses_nothing`` on a loaded machine (1,800 lock-step
    samples took more than 20 s) lost exactly the stall, on one topic or on all. Here
    the stall is in wall time: real time at 100 Hz, the recorder stopped (SIGSTOP) at
    t = 2 s for 25 s, 2,500 samples (within the writers' history of 5,000). With
    Fast DDS' default lease of 20 s this lost exactly the stall on every topic (hand-run
    trials); with the run's lease (``system.PARTICIPANT_LEASE``) nothing."""
    import yaml

    from ums_control.system.launcher import run_system

    raw = yaml.safe_load((ROOT / "config" / "fjm_pbsmo_pbhsmc.yaml").read_text())
    raw["/**"]["ros__parameters"]["rate"] = 100.0
    raw["/**/plant"]["ros__parameters"].update(mode="realtime", duration=32.0, command_timeout=0.5)
    raw["/**/controller"]["ros__parameters"]["watchdog_timeout"] = 0.5
    scenario = tmp_path / "fjm_100hz.yaml"
    scenario.write_text(yaml.safe_dump(raw, sort_keys=False))
    stall: dict[str, Any] = {"pid": None, "t": 0.0, "sim": -1.0, "resumed": False}

    def on_poll(state: dict[str, Any]) -> None:
        pid = state["pids"].get("recorder")
        if stall["pid"] is None:
            if pid and state["sim_time"] > 2.0:
                os.kill(pid, signal.SIGSTOP)
                stall.update(pid=pid, t=time.monotonic())
        elif not stall["resumed"] and time.monotonic() - stall["t"] >= LEASE_STALL_S:
            os.kill(stall["pid"], signal.SIGCONT)
            stall["resumed"] = True
            stall["plant_alive"] = "plant" in state["pids"]

    bag = tmp_path / "stall_lease"
    try:
        res = run_system(scenario, bag=bag, progress=False, on_poll=on_poll, work_parent=tmp_path)
    finally:
        if stall["pid"] is not None and not stall["resumed"]:
            with contextlib.suppress(ProcessLookupError):
                os.kill(stall["pid"], signal.SIGCONT)
    assert stall["resumed"] and stall["plant_alive"], stall  # the stall ended mid-run
    assert res.exit_code == 0, res.message
    seen: dict[str, set[int]] = {}
    for m in read_messages(bag, [f"/{t}" for t in LOOP_TOPICS]):
        seen.setdefault(m.topic, set()).add(round(m.timestamp_ns / 10_000_000))
    for topic in LOOP_TOPICS:
        missing = set(range(3200)) - seen.get(f"/{topic}", set())
        assert not missing, (topic, len(missing), min(missing), max(missing))


def test_a_bag_missing_the_tail_of_a_finished_run_fails_it(tmp_path: Path) -> None:
    """A recorder whose readers stopped getting the plant's data mid-run (seen once after
    a 25 s stall: ``joint_states`` ended at 3.15 s of a 45 s run) left a bag without
    gaps below its last sample: the launcher's check compared the bag with itself and
    the run ended with exit 0. A finished run's plant published samples 0..N, so a
    missing tail is counted too."""
    from ums_control.bag import BagWriter
    from ums_control.system.run_report import missing_samples as _missing_samples

    bag = tmp_path / "tail"
    with BagWriter(bag) as w:
        cid = w.add_topic("/joint_states", "sensor_msgs/msg/JointState")
        for k in range(300):
            w.write(cid, k * 1_000_000, b"\x00\x01\x00\x00")
    counts = {"/joint_states": 300}
    assert _missing_samples(bag, "fjm", 0.001, counts) is None  # a prefix: no gap
    msg = _missing_samples(bag, "fjm", 0.001, counts, published=4501)
    assert msg is not None and "misses 4201 of the 4501 joint_states samples" in msg, msg
    assert _missing_samples(bag, "fjm", 0.001, counts, published=300) is None


def test_a_lockstep_bag_short_of_estimates_fails_the_run() -> None:
    """A bag with every measurement but half the estimates (the observer left before a
    stalled recorder had its backlog) ended with exit 0: only the measurement topic
    was counted. Every lock-step loop topic is now."""
    from ums_control.system.run_report import short_loop_topics

    full = {f"/{t}": 4001 for t in LOOP_TOPICS}
    assert short_loop_topics("fjm", full, 4001) is None
    assert short_loop_topics("fjm", {**full, "/joint_states": 4002}, 4001) is None  # re-send
    msg = short_loop_topics("fjm", {**full, "/joint_states/estimate": 2002}, 4001)
    assert msg is not None and "2002 of the 4001 joint_states/estimate messages" in msg, msg


def test_commands_wait_for_rows_repaired_long_after_a_stall() -> None:
    """On a loaded machine (load 15) the rows of a stalled recorder came more than 5 s
    after their commands: with a 5 s wait 1,725 commands of a 1,800-sample stall were
    logged at one sample time (and ``assert_every_sample_once`` failed on them). Rows
    20 s late still give every command its own sample time."""
    from ums_control.ros.recorder_stamps import CommandStamper

    st = CommandStamper()
    out = []
    for k in range(5):
        out += st.command(float(k), b"c%d" % k, 100.0)
    out += st.expire(120.0)
    for k in range(5):
        out += st.status(k * 1_000_000, float(k), 120.0)
    assert out == [(k * 1_000_000, b"c%d" % k) for k in range(5)]
    assert st.strays == 0


def test_the_plant_log_says_how_many_samples_it_published(tmp_path: Path) -> None:
    """The tail check counts what the plant says it published (its last "run done"
    line: a ``duration`` set at run time changes it), not the planned N."""
    from ums_control.system.run_report import published_samples as _published_samples

    log = tmp_path / "plant.log"
    log.write_text(
        "[INFO] [1.0] [plant]: run done: samples 0..2000 published\n"
        "[INFO] [2.0] [plant]: duration extended: continuing to sample 3000\n"
        "[INFO] [3.0] [plant]: run done: samples 0..3000 published\n"
    )
    assert _published_samples(log) == 3001
    log.write_text("[INFO] [1.0] [plant]: starting at sample 0\n")
    assert _published_samples(log) is None
    assert _published_samples(tmp_path / "missing.log") is None
