"""Fault injection on real node processes: kill -9 a node, Ctrl-C the launcher.

Realtime (the safety paths: controller watchdog, plant command timeout), each node a
separate ``python -m ums_control.ros.<node>`` process reading one generated per-run
parameter file (:func:`ums_control.system.prepare_run`, ``/**/<node>`` sections),
observed by this test process through a private rclpy Context on its own domain:

1. plant killed    -> the controller's watchdog: zero effort, WARN on /diagnostics;
2. controller killed -> the realtime plant applies zero effort (joint_states effort);
3. observer killed -> the controller's watchdog again.

Lock-step runs through the launcher (:func:`ums_control.system.launcher.run_system` and the
``ums_control.cli run`` process):

4. plant killed mid-run -> exit 1 naming the plant, a closed, gap-free bag;
5. SIGINT at a seeded random sample of the plant's clock -> exit 130, a closed,
   gap-free bag holding every sample up to it;
6. recorder killed mid-run -> the unfinished .mcap is recoverable (recover_mcap).

Every process gets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, this test process's
private ROS_DOMAIN_ID (conftest.py) and a temporary ROS_LOG_DIR; processes are
stopped by pid only, always in ``finally``.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from _repo import REPO

rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from ums_control import interface as itf  # noqa: E402
from ums_control.bag import read_messages, recover_mcap, topic_counts  # noqa: E402
from ums_control.system import nodes as system  # noqa: E402
from ums_control.system.launcher import child_env  # noqa: E402

pytestmark = pytest.mark.ros

SCENARIO = "fjm_pbsmo_pbhsmc"
RATE = 200.0  # realtime tests: gentle on 2 cores
WATCHDOG_TIMEOUT = 0.2
COMMAND_TIMEOUT = 0.1
MARGIN = 1.0  # [s] scheduling slack on a loaded 2-core machine
WARN = 1
SEED = int(os.environ.get("UMS_FAULT_SEED", "20261213"))


# --------------------------------------------------------------------------- helpers


def _env(tmp: Path) -> dict[str, str]:
    """The nodes' environment: the launcher's child_env on this test's private domain."""
    base = dict(os.environ)
    log_dir = tmp / "ros_log"
    log_dir.mkdir(exist_ok=True)
    base["ROS_LOG_DIR"] = str(log_dir)
    env = child_env(int(os.environ["ROS_DOMAIN_ID"]), base)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    return env


def _stop(p: subprocess.Popen[bytes]) -> int:
    """SIGINT by pid, then SIGKILL by pid if it does not exit."""
    if p.poll() is None:
        try:
            os.kill(p.pid, signal.SIGINT)
            return p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.kill(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return p.wait(timeout=10)


def _kill9(p: subprocess.Popen[bytes]) -> float:
    """SIGKILL by pid; returns the monotonic time of the kill."""
    t = time.monotonic()
    os.kill(p.pid, signal.SIGKILL)
    assert p.wait(timeout=10) == -signal.SIGKILL
    return t


def _diag_values(st: Any) -> dict[str, str]:
    return {kv.key: kv.value for kv in st.values}


def _stamps(bag: Path, topic: str) -> list[int]:
    out = []
    for m in read_messages(bag, [topic]):
        st = m.decode().header.stamp
        out.append(st.sec * 1_000_000_000 + st.nanosec)
    return out


class Observer:
    """This test's node on a private rclpy Context: records loop topics and /diagnostics."""

    def __init__(self, domain_id: int) -> None:
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.node = Node(f"ums_fault_test_{os.getpid()}", context=self.ctx)
        self.executor.add_node(self.node)
        self.commands: list[tuple[float, float]] = []  # (arrival, u)
        self.efforts: list[tuple[float, int, float]] = []  # (arrival, k, u_{k-1})
        self.diags: list[tuple[float, str, int, str, dict[str, str]]] = []
        dt_ns = itf.period_ns(RATE)
        n = self.node

        def on_cmd(msg: Float64MultiArray) -> None:
            self.commands.append((time.monotonic(), itf.decode_effort_command(msg)))

        def on_meas(msg: JointState) -> None:
            m = itf.decode_measurement(msg)
            self.efforts.append((time.monotonic(), itf.index_from_ns(m.stamp_ns, dt_ns), m.effort))

        def on_diag(msg: DiagnosticArray) -> None:
            for st in msg.status:
                level = (
                    int.from_bytes(st.level, "little") if isinstance(st.level, bytes) else st.level
                )
                self.diags.append(
                    (time.monotonic(), st.name, int(level), st.message, _diag_values(st))
                )

        n.create_subscription(Float64MultiArray, itf.TOPIC_EFFORT_COMMANDS, on_cmd, 1000)
        n.create_subscription(JointState, itf.TOPIC_JOINT_STATES, on_meas, 1000)
        n.create_subscription(DiagnosticArray, itf.TOPIC_DIAGNOSTICS, on_diag, 100)

    def diag_of(self, node: str, since: float = 0.0) -> list[tuple[int, str, dict[str, str]]]:
        return [
            (lvl, msg, vals)
            for t, name, lvl, msg, vals in self.diags
            if name.endswith(f"/{node}") and t >= since
        ]

    def spin_until(self, pred: Callable[[], bool], timeout: float, what: str) -> None:
        end = time.monotonic() + timeout
        while not pred():
            if time.monotonic() > end:
                raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.005)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.005)

    def close(self) -> None:
        try:
            self.executor.shutdown(timeout_sec=1.0)
        except Exception:
            pass
        self.node.destroy_node()
        self.ctx.try_shutdown()


@pytest.fixture()
def observer(ros_domain_id: int) -> Iterator[Observer]:
    o = Observer(ros_domain_id)
    try:
        yield o
    finally:
        o.close()


class RealtimeSystem:
    """Observer, controller and plant processes of one realtime FJM run (no recorder)."""

    def __init__(self, tmp: Path) -> None:
        plan = system.prepare_run(
            SCENARIO, tmp, mode="realtime", duration=60.0, recorder=False, executor="events"
        )
        doc = plan.parameters
        doc["/**"]["ros__parameters"]["rate"] = RATE
        for name in ("plant", "observer", "controller"):
            doc[f"/**/{name}"]["ros__parameters"]["diagnostics_period"] = 0.1
        doc["/**/controller"]["ros__parameters"]["watchdog_timeout"] = WATCHDOG_TIMEOUT
        doc["/**/plant"]["ros__parameters"]["command_timeout"] = COMMAND_TIMEOUT
        doc["/**/plant"]["ros__parameters"]["exit_on_done"] = False
        # the generated per-run file, with the test's settings (every node reads it)
        plan.params_file.write_text(system.parameter_file_text(doc), encoding="utf-8")
        self.env = _env(tmp)
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.logs: dict[str, Path] = {}
        for spec in plan.nodes:  # controller, observer, plant
            log = tmp / f"{spec.name}.log"
            self.logs[spec.name] = log
            with log.open("wb") as fh:
                self.procs[spec.name] = subprocess.Popen(  # noqa: S603
                    [sys.executable, "-m", spec.module, *spec.ros_args()],
                    env=self.env,
                    cwd=str(REPO),
                    stdin=subprocess.DEVNULL,
                    stdout=fh,
                    stderr=subprocess.STDOUT,
                )

    def alive(self, *names: str) -> bool:
        return all(self.procs[n].poll() is None for n in names or self.procs)

    def output(self) -> str:
        parts = []
        for name, log in self.logs.items():
            lines = log.read_text(errors="replace").strip().splitlines()
            rc = self.procs[name].poll()
            parts.append(f"--- {name} (rc {rc}):\n" + "\n".join(lines[-12:]))
        return "\n".join(parts)

    def stop(self) -> None:
        """One at a time (Fast DDS teardown race, see test_ros_nodes.SystemProcesses)."""
        for p in self.procs.values():
            if p.poll() is None:
                time.sleep(0.1)
            _stop(p)


@pytest.fixture()
def rt_system(tmp_path: Path) -> Iterator[RealtimeSystem]:
    s = RealtimeSystem(tmp_path)
    try:
        yield s
    finally:
        s.stop()


def _wait_running(o: Observer, s: RealtimeSystem) -> None:
    """The loop is closed: non-zero commands reach the plant (its effort field shows them)."""
    try:
        o.spin_until(
            lambda: (
                not s.alive()
                or (
                    sum(1 for _, u in o.commands if u != 0.0) >= 20
                    and sum(1 for _, _, u in o.efforts if u != 0.0) >= 20
                    and bool(o.diag_of("controller"))
                    and bool(o.diag_of("plant"))
                )
            ),
            60.0,
            "the realtime loop to run (non-zero effort applied)",
        )
    except AssertionError as exc:
        raise AssertionError(f"{exc}\n{s.output()}") from None
    assert s.alive(), s.output()


# --------------------------------------------------------------------------- 1, 3


@pytest.mark.ros
@pytest.mark.realtime  # a latency in wall-clock time: run alone (setup.cfg)
@pytest.mark.parametrize("victim", ["plant", "observer"])
def test_kill9_upstream_trips_the_controller_watchdog(
    observer: Observer, rt_system: RealtimeSystem, victim: str
) -> None:
    """kill -9 plant (1) or observer (3): the controller's input stops -> zero effort
    within watchdog_timeout (+ slack), watchdog_trips >= 1 and WARN on /diagnostics."""
    o, s = observer, rt_system
    _wait_running(o, s)
    diag0 = o.diag_of("controller")[-1]
    # (under load a start-up stall of > watchdog_timeout may already have tripped it
    # once and released it: count from here)
    assert diag0[2]["watchdog"] == "ok", diag0
    trips0 = int(diag0[2]["watchdog_trips"])
    zeros0 = int(diag0[2]["watchdog_zero_commands"])
    n_cmd = len(o.commands)
    t_kill = _kill9(s.procs[victim])

    def tripped() -> bool:
        return any(
            lvl == WARN and int(v["watchdog_trips"]) > trips0 and v["watchdog"] == "tripped"
            for lvl, _, v in o.diag_of("controller", t_kill)
        )

    o.spin_until(
        lambda: tripped() and sum(1 for _, u in o.commands[n_cmd:] if u == 0.0) >= 3,
        10.0,
        f"the controller watchdog after killing the {victim}",
    )
    # zero for good: three more commands (the watchdog's, every half timeout), counted
    # rather than slept for, so a loaded machine checks as many as an idle one
    n_seen = len(o.commands)
    o.spin_until(lambda: len(o.commands) >= n_seen + 3, 10.0, "three more zero commands")
    assert s.alive("controller"), s.output()
    after = o.commands[n_cmd:]
    first_zero = next(i for i, (_, u) in enumerate(after) if u == 0.0)
    # zero for good once tripped (no input comes back)
    assert all(u == 0.0 for _, u in after[first_zero:]), after[first_zero:]
    delay = after[first_zero][0] - t_kill
    assert delay <= WATCHDOG_TIMEOUT + MARGIN, f"zero effort {delay:.3f} s after the kill"
    lvl, msg, vals = o.diag_of("controller")[-1]
    assert lvl == WARN and "watchdog" in msg, (lvl, msg)
    assert int(vals["watchdog_trips"]) == trips0 + 1 >= 1, vals
    assert int(vals["watchdog_zero_commands"]) >= zeros0 + 3, vals


# --------------------------------------------------------------------------- 2


@pytest.mark.ros
@pytest.mark.realtime  # a latency in wall-clock time: run alone (setup.cfg)
def test_kill9_controller_realtime_plant_applies_zero(
    observer: Observer, rt_system: RealtimeSystem
) -> None:
    """kill -9 controller: within command_timeout on the plant's own sample clock (at most
    COMMAND_TIMEOUT·RATE + 1 samples hold the last command) the plant holds zero effort
    (joint_states effort = u_{k-1} = 0.0), command_timeouts > 0 and WARN."""
    o, s = observer, rt_system
    _wait_running(o, s)
    n_eff = len(o.efforts)
    t_kill = _kill9(s.procs["controller"])
    o.spin_until(
        lambda: (
            len(o.efforts) >= n_eff + 60
            and any(
                lvl == WARN for lvl, _, _ in o.diag_of("plant", t_kill + COMMAND_TIMEOUT + 0.2)
            )
        ),
        15.0,
        "0.3 s of plant samples and its diagnostics after the kill",
    )
    assert s.alive("plant", "observer"), s.output()
    after = o.efforts[n_eff:]
    values = [u for _, _, u in after]
    held = [i for i, u in enumerate(values) if u != 0.0]
    first_final_zero = held[-1] + 1 if held else 0
    assert len(values) - first_final_zero >= 20, values  # zero for good
    arrival, k_zero, _ = after[first_final_zero]
    # On the plant's own sample clock (the stamps k·dt of its joint_states): the last
    # command it got is applied from sample k_held on (the run of equal efforts before
    # the zeros: nothing fresh came), and zero from k_zero. The plant ticks at RATE and
    # times out after COMMAND_TIMEOUT, so at most COMMAND_TIMEOUT·RATE + 1 samples hold
    # it however loaded the machine (a late tick only makes fewer samples of the window).
    every = o.efforts
    i_zero = n_eff + first_final_zero
    last_u = every[i_zero - 1][2]
    i_held = i_zero - 1
    while i_held > 0 and every[i_held - 1][2] == last_u:
        i_held -= 1
    k_held = every[i_held][1]
    dt = 1.0 / RATE
    sample_zero = min(a - k * dt for a, k, _ in o.efforts[:n_eff]) + k_zero * dt
    info = (
        f"zero effort from sample {k_zero}, the last command held from sample {k_held}; "
        f"in this test's time {arrival - t_kill:.3f} s after the kill (the plant's sample "
        f"clock placed by its least-lag sample: {sample_zero - t_kill:.3f} s)"
    )
    assert every[i_zero - 1][1] == k_zero - 1, info  # no sample lost between them
    assert 1 <= k_zero - k_held <= round(COMMAND_TIMEOUT * RATE) + 1, info
    ks = [k for _, k, _ in after]
    assert ks == list(range(ks[0], ks[0] + len(ks)))  # the plant kept sampling
    lvl, msg, vals = o.diag_of("plant")[-1]
    # WARN, or the timing's ERROR on a very loaded machine; the timeout is always named
    assert lvl >= WARN and msg.startswith("command timeout"), (lvl, msg)
    assert int(vals["command_timeouts"]) > 0, vals


@pytest.mark.ros
def test_a_command_timeout_is_named_beside_missed_deadlines() -> None:
    """Tier run on a loaded machine: the real-time plant timed out on the killed controller
    and missed deadlines in the same second; its /diagnostics said only "not real time: 4
    of 97 samples ... missed their deadline", so the command timeout was invisible."""
    from types import SimpleNamespace

    from ums_control.ros.plant_node import PlantNode

    late = "not real time: 4 of 97 samples in the last 1 s missed their deadline (4.1 %)"
    plant = SimpleNamespace(
        diverged="",
        started=True,
        done=False,
        mode="realtime",
        _timed_out=True,
        _timing_level=lambda message: ("WARN", late),
    )
    lvl, msg = PlantNode.diagnostic_level(plant)  # type: ignore[arg-type]
    assert lvl == WARN and msg == f"command timeout: zero effort; {late}", msg
    plant._timing_level = lambda message: ("OK", message)
    assert PlantNode.diagnostic_level(plant) == (WARN, "command timeout: zero effort")  # type: ignore[arg-type]
    plant._timed_out = False
    assert PlantNode.diagnostic_level(plant)[1] == "running"  # type: ignore[arg-type]


# --------------------------------------------------------------------------- 4


@pytest.mark.ros
def test_launcher_plant_sigkill_keeps_a_complete_bag(tmp_path: Path) -> None:
    from ums_control.system.launcher import run_system

    killed: dict[str, Any] = {}

    def on_poll(state: dict[str, Any]) -> None:
        pid = state["pids"].get("plant")
        if not killed and pid and state["sim_time"] > 0.5:
            os.kill(pid, signal.SIGKILL)
            killed.update(pid=pid, t=state["sim_time"])

    bag = tmp_path / "plant_killed"
    res = run_system(
        SCENARIO,
        mode="lockstep",
        duration=30.0,
        bag=bag,
        progress=False,
        on_poll=on_poll,
        work_parent=tmp_path,
        env={**os.environ, "ROS_LOG_DIR": str(tmp_path / "ros_log")},
    )
    assert killed, f"the plant was never killed: {res.message}"
    assert res.exit_code == 1, res.message
    assert res.failed_node == "plant"
    assert "plant" in res.message and "SIGKILL" in res.message, res.message
    assert res.exit_codes["plant"] == -signal.SIGKILL
    assert all(c is not None for c in res.exit_codes.values()), res.exit_codes
    assert res.bag == bag.resolve() and (bag / "metadata.yaml").is_file()
    counts = topic_counts(bag)
    n = counts["/joint_states"]
    assert n > 400, counts  # killed after t = 0.5 s (dt = 1 ms)
    assert n < 30001
    dt_ns = 1_000_000
    assert _stamps(bag, "/joint_states") == [k * dt_ns for k in range(n)]
    gt = counts["/joint_states/ground_truth"]
    assert _stamps(bag, "/joint_states/ground_truth") == [k * dt_ns for k in range(gt)]
    assert all(n - 1 <= c <= n + 1 for c in (gt, counts["/clock"])), counts
    # The sample in flight at the SIGKILL may be missing on either side: the dying
    # plant's last measurement can reach the recorder and not the observer, or the
    # observer and not the recorder (a writer killed while its last sample waits in
    # the reader's history). Every topic is still a gap-free prefix.
    est = _stamps(bag, "/joint_states/estimate")
    assert est == [k * dt_ns for k in range(len(est))]
    assert n - 1 <= len(est) <= n + 1, (n, len(est), counts)
    assert len(est) - 1 <= counts["/controller/status"] <= len(est), counts


# --------------------------------------------------------------------------- 5


@pytest.mark.ros
def test_cli_sigint_at_a_random_moment(tmp_path: Path, ros_domain_id: int) -> None:
    """SIGINT when the plant's sample clock (its ``/clock``) reaches a seeded random
    sample: exit 130, and every sample up to it is in the closed, gap-free bag."""
    from _plant_clock import PlantClock

    k_sigint = random.Random(SEED).randrange(1000, 3000)
    bag = tmp_path / "sigint"
    env = _env(tmp_path)
    cmd = [sys.executable, "-m", "ums_control.cli", "run", SCENARIO, "--mode", "lockstep"]
    cmd += ["--duration", "60", "--bag", str(bag), "-q"]
    clock = PlantClock(ros_domain_id)
    proc = subprocess.Popen(  # noqa: S603
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=tmp_path
    )
    try:
        clock.wait_for(
            lambda: clock.latest_ns >= k_sigint * 1_000_000 or proc.poll() is not None,
            120.0,
            f"the plant's sample {k_sigint}",
        )
        assert proc.poll() is None, "the run ended before the SIGINT"
        os.kill(proc.pid, signal.SIGINT)
        k_seen = clock.latest_ns // 1_000_000
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait()
        clock.close()
    text = out.decode() + err.decode()
    info = f"seed {SEED}, SIGINT at the plant's sample {k_seen} (>= {k_sigint})\n{text}"
    assert proc.returncode == 130, info
    assert "interrupted" in text, info
    counts = topic_counts(bag)
    n = counts["/joint_states"]
    assert 0 < n < 60001, info
    stamps = _stamps(bag, "/joint_states")
    last = stamps[-1] // 1_000_000
    assert n == last + 1, info  # no gap: count == last sample index + 1
    assert stamps == [k * 1_000_000 for k in range(n)], info
    assert n >= k_seen + 1, info  # everything the plant had published at the SIGINT


# --------------------------------------------------------------------------- 6


@pytest.mark.ros
def test_recorder_sigkill_bag_is_recoverable(tmp_path: Path) -> None:
    """A recorder killed with SIGKILL leaves an unfinished .mcap (no summary, no
    metadata.yaml). A user recovers it with::

        python -c "from ums_control.bag import recover_mcap; \\
                   print(recover_mcap('bags/run', 'bags/run_recovered'))"

    (``recover_mcap(src, dst)``: src the bag directory or its .mcap, dst a new
    directory; it returns the number of messages salvaged). The launcher does the
    same by itself into ``<bag>_recovered`` when its recorder died.
    """
    from ums_control.system.launcher import run_system

    bag = tmp_path / "rec_killed"
    killed: dict[str, Any] = {}

    def on_poll(state: dict[str, Any]) -> None:
        pid = state["pids"].get("recorder")
        files = list(bag.glob("*.mcap")) if bag.exists() else []
        flushed = bool(files) and files[0].stat().st_size > 100_000
        if not killed and pid and state["sim_time"] > 1.0 and flushed:
            os.kill(pid, signal.SIGKILL)
            killed.update(pid=pid, t=state["sim_time"])

    res = run_system(
        SCENARIO,
        mode="lockstep",
        duration=30.0,
        bag=bag,
        progress=False,
        on_poll=on_poll,
        work_parent=tmp_path,
        env={**os.environ, "ROS_LOG_DIR": str(tmp_path / "ros_log")},
    )
    assert killed, f"the recorder was never killed: {res.message}"
    assert res.exit_code == 1, res.message
    assert res.failed_node == "recorder" and "recorder" in res.message, res.message
    assert res.exit_codes["recorder"] == -signal.SIGKILL
    assert not (bag / "metadata.yaml").exists()  # unfinished
    mcap = next(bag.glob("*.mcap"))
    # what a user does: recover into a new bag, read it back
    dst = tmp_path / "manual_recovered"
    n = recover_mcap(mcap, dst)
    assert n > 0
    counts = topic_counts(dst)
    assert sum(counts.values()) == n, counts
    js = counts["/joint_states"]
    assert js > 0, counts
    assert _stamps(dst, "/joint_states") == [k * 1_000_000 for k in range(js)]
    # the launcher salvaged it too
    assert res.bag == bag.with_name(bag.name + "_recovered").resolve(), res.bag
    assert topic_counts(res.bag) == counts
