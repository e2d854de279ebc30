"""What the documentation says the ROS side does, tested (docs/ros.md: nodes, running).

* the controller counts its clamped samples (``effort_limit``) as ``saturations`` and
  a non-finite control output as ``nonfinite_outputs`` on ``/diagnostics``, and
  commands zero in place of the latter;
* the real-time plant holds the latest command (zero-order hold) and counts
  ``late_commands`` and ``deadline_misses`` on ``/diagnostics`` — driven here by a fake
  clock, so the counts are exact and nothing depends on this machine's speed;
* an observer gain changed at run time (``ros2 param set``) acts from the next
  sample: the estimates equal the core observer's with the gains switched there;
* ``ums-control replay --loop`` starts over at the end of the bag, until Ctrl-C;
* ``ums-control demo fjm`` (shortened) writes the two bags, the report, the table,
  ``metrics.json`` and Figs. 3-8, and says each bag equals the offline simulation
  with a difference of 0.

The nodes of the first three are built in this process on a private context and
never spun: their subscription callbacks are called directly, their publishers
recorded.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import time
import types
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _inprocess import capture, node_in_process, ros_context
from _procs import child_env
from _repo import REPO
from _scenarios import write_changed

rclpy = pytest.importorskip("rclpy")

from geometry_msgs.msg import WrenchStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from ums_control import interface as itf  # noqa: E402
from ums_control.bag import BagWriter, check_bag  # noqa: E402
from ums_control.config import ScenarioFile, load_scenario  # noqa: E402
from ums_control.core.simulate import simulate  # noqa: E402
from ums_control.core.steppers import FJMObserver  # noqa: E402

pytestmark = pytest.mark.ros

_NAMES = iter(range(10**6))


@pytest.fixture(scope="module")
def ctx() -> Iterator[Context]:
    with ros_context() as context:
        yield context


def make_node(
    cls: type,
    ctx: Context,
    sf: ScenarioFile,
    section: str,
    namespace: str | None = None,
    **over: Any,
) -> Any:
    name = f"{section}_claims{os.getpid()}_{next(_NAMES)}"
    values = {**sf.sections[section], **over}
    return node_in_process(cls, ctx, name, values, namespace=namespace)


def record(pub: Any) -> list[Any]:
    """Replace ``pub.publish`` by an append of a copy (nodes reuse their messages)."""
    return capture(pub, copy.deepcopy)


def diagnostics(node: Any) -> dict[str, str]:
    """The key/values of the node's next ``/diagnostics`` message."""
    sent = record(node._diag_pub)
    node.publish_diagnostics()
    (msg,) = sent
    (status,) = msg.status
    return {kv.key: kv.value for kv in status.values}


# --------------------------------------------------------------------------- controller


def _estimate(k: int, dt_ns: int, xh: Any) -> JointState:
    m = JointState()
    itf.fill_estimate(m, k, dt_ns, [float(v) for v in xh])
    return m


def test_controller_counts_saturations_and_nonfinite_outputs(ctx: Context, tmp_path: Path) -> None:
    """FJM: the clamped samples are ``saturations``; an absurd estimate → zero effort."""
    from ums_control.ros.controller_node import ControllerNode

    sf = load_scenario(write_changed(tmp_path, "fjm_changed"))
    scn, n = sf.scenario, 400
    free = simulate(scn, duration=(n - 1) * scn.run.dt)  # the file's clamp acts later
    limit = 0.5 * float(np.max(np.abs(free["u"])))
    scn = dataclasses.replace(
        scn, controller=dataclasses.replace(scn.controller, effort_limit=limit)
    )
    ref = simulate(scn, duration=(n - 1) * scn.run.dt)
    clamped = int(np.count_nonzero(ref["u"] != ref["u_raw"]))
    assert 0 < clamped < n and np.max(np.abs(ref["u"])) == limit
    node = make_node(
        ControllerNode, ctx, sf, "controller", watchdog_timeout=30.0, effort_limit=limit
    )
    try:
        cmds, rows = record(node._cmd_pub), record(node._status_pub)
        xh = np.stack([ref[c] for c in ("q_m_hat", "dq_m_hat", "q_l_hat", "dq_l_hat")], axis=1)
        for k in range(n):
            node._on_estimate(_estimate(k, node.dt_ns, xh[k]))
        assert [itf.decode_effort_command(m) for m in cmds] == [float(u) for u in ref["u"]]
        diag = diagnostics(node)
        assert diag["saturations"] == str(clamped) and diag.get("nonfinite_outputs", "0") == "0"
        # a finite but absurd estimate: the control law's output is not finite
        node._on_estimate(_estimate(n, node.dt_ns, [1.7e308, 1.7e308, -1.7e308, -1.7e308]))
        assert itf.decode_effort_command(cmds[-1]) == 0.0
        row = itf.decode_status(rows[-1], itf.FJM_STATUS_FIELDS)
        assert row["u"] == 0.0  # the status reports the zero actually commanded
        diag = diagnostics(node)
        assert diag["nonfinite_outputs"] == "1" and diag["saturations"] == str(clamped)
        assert diag["rejected"] == "0"
    finally:
        node.destroy_node()


def test_usv_controller_counts_saturations(ctx: Context, tmp_path: Path) -> None:
    """USV: a sample whose τu or τr hit ``effort_limit`` counts once."""
    from ums_control.ros.controller_node import ControllerNode

    sf = load_scenario(write_changed(tmp_path, "usv_changed"))  # effort_limit [600, 300]
    n = 300
    ref = simulate(sf.scenario, duration=(n - 1) * sf.scenario.run.dt)
    node = make_node(ControllerNode, ctx, sf, "controller", watchdog_timeout=30.0)
    try:
        cmds = record(node._cmd_pub)
        for k in range(n):
            m = Odometry()
            state = [float(ref[c][k]) for c in ("x", "y", "psi", "surge", "sway", "yaw_rate")]
            itf.fill_odometry(m, k, node.dt_ns, state)
            node._on_odom(m)
        got = [(w.wrench.force.x, w.wrench.torque.z) for w in cmds]
        assert got == [(float(a), float(b)) for a, b in zip(ref["tau_u"], ref["tau_r"])]
        lim_u, lim_r = sf.scenario.controller.effort_limit
        at_limit = (np.abs(ref["tau_u"]) == lim_u) | (np.abs(ref["tau_r"]) == lim_r)
        hit = int(np.count_nonzero(at_limit))
        assert 0 < hit < n
        assert diagnostics(node)["saturations"] == str(hit)
    finally:
        node.destroy_node()


# --------------------------------------------------------------------------- real-time plant


class FakeClock:
    """``time.monotonic`` of the plant module, advanced by the test."""

    def __init__(self) -> None:
        self.now = 1000.0

    def monotonic(self) -> float:
        return self.now


@pytest.mark.parametrize("model", ["fjm", "usv"])
def test_realtime_plant_counts_late_commands_and_deadline_misses(
    ctx: Context, monkeypatch: pytest.MonkeyPatch, model: str
) -> None:
    """Ticks driven by a fake clock: every provoked late command and missed deadline counts.

    A tick without a command since the previous one (FJM) or whose newest command is
    stamped before t_{k-1} (USV) is late, and the previous command is held; a tick
    more than 1.5 periods after the previous one is a deadline miss.
    """
    from ums_control.ros import plant_node, plant_realtime
    from ums_control.ros.plant_node import PlantNode

    clock = FakeClock()
    for module in (plant_node, plant_realtime):  # the start; the ticks
        monkeypatch.setattr(module, "time", types.SimpleNamespace(monotonic=clock.monotonic))
    sf = load_scenario("fjm_pbsmo_pbhsmc" if model == "fjm" else "usv_pbhsmc")
    node = make_node(PlantNode, ctx, sf, "plant", mode="realtime", duration=1.0)
    late, missed = {4, 9, 10}, {6, 13}
    n = 16
    try:
        meas = record(node._meas_pub)
        node._start()
        assert node.mode == "realtime"
        held = []
        current = (0.0, 0.0)
        for k in range(n):
            if k > 0:
                clock.now += (2.0 if k in missed else 1.0) * node.dt
            if k not in late:  # the command computed from sample k-1 arrives
                current = (0.1 * k, -0.05 * k)
                if model == "fjm":
                    node._on_effort(Float64MultiArray(data=[current[0]]))
                else:
                    w = WrenchStamped()
                    itf.fill_wrench(w, max(k - 1, 0), node.dt_ns, *current)
                    node._on_wrench(w)
            elif model == "usv":  # a stale one: stamped t_{k-3}
                w = WrenchStamped()
                itf.fill_wrench(w, k - 3, node.dt_ns, 9.0, 9.0)
                node._on_wrench(w)
                current = (9.0, 9.0)
            node._tick()
            held.append(current[0] if model == "fjm" else current)
        diag = diagnostics(node)
        assert diag["late_commands"] == str(len(late)), diag
        assert diag["deadline_misses"] == str(len(missed)), diag
        assert diag.get("command_timeouts", "0") == "0"
        assert len(meas) == n
        if model == "fjm":  # zero-order hold: sample k+1 carries the command held at tick k
            efforts = [itf.decode_measurement(m).effort for m in meas]
            assert efforts[1:] == held[:-1]
    finally:
        node.destroy_node()


# --------------------------------------------------------------------------- observer


def _measurement(k: int, dt_ns: int, y1: float, y3: float, u: float) -> JointState:
    m = JointState()
    itf.fill_measurement(m, k, dt_ns, y1, y3, u)
    return m


def test_observer_gain_changed_at_run_time_acts_from_the_next_sample(
    ctx: Context, tmp_path: Path
) -> None:
    """``ros2 param set observer eta/mu`` at sample J: x̂_J is already the new gains'."""
    import dataclasses

    from ums_control.ros.observer_node import ObserverNode

    sf = load_scenario(write_changed(tmp_path, "fjm_changed"))
    scn = sf.scenario
    n, switch = 60, 25
    ref = simulate(scn, duration=(n - 1) * scn.run.dt)
    y1, y3 = [float(v) for v in ref["q_m"]], [float(v) for v in ref["q_l"]]
    u_prev = [0.0, *(float(v) for v in ref["u"][:-1])]
    new_eta, new_mu = [0.9, 0.4, 0.8, 0.9], [0.4, 0.2, 0.3, 0.1]
    node = make_node(ObserverNode, ctx, sf, "observer")
    try:
        out = record(node._pub)
        for k in range(n):
            if k == switch:
                results = node.set_parameters(
                    [Parameter("eta", value=new_eta), Parameter("mu", value=new_mu)]
                )
                assert all(r.successful for r in results), [r.reason for r in results]
            node._on_sample(_measurement(k, node.dt_ns, y1[k], y3[k], u_prev[k]))
        got = [(m.position[0], m.velocity[0], m.position[1], m.velocity[1]) for m in out]
    finally:
        node.destroy_node()
    # the core observer, gains switched before the step to x̂_switch
    obs = FJMObserver(scn.observer, scn.params, scn.initial_estimate, scn.run.dt)
    want = [obs.estimate]
    for k in range(1, n):
        if k == switch:
            obs.gains = dataclasses.replace(scn.observer, eta=tuple(new_eta), mu=tuple(new_mu))
        obs.advance(y1[k - 1], y3[k - 1], u_prev[k], (k - 1) * scn.run.dt)
        want.append(obs.estimate)
    assert got == want
    before = [tuple(float(ref[c][k]) for c in ("q_m_hat", "dq_m_hat", "q_l_hat", "dq_l_hat"))
              for k in range(n)]  # fmt: skip
    assert got[:switch] == before[:switch]
    assert got[switch] != before[switch]  # the change mattered from the next sample on


# --------------------------------------------------------------------------- replay --loop


def _small_bag(path: Path, n: int) -> Path:
    from rosbags.typesys import Stores, get_typestore

    types_ = get_typestore(Stores.ROS2_JAZZY).types
    with BagWriter(path, parameters={"model": "fjm"}) as bag:
        cid = bag.add_topic("/joint_states", itf.MSG_JOINT_STATE)
        for k in range(n):
            m = types_[itf.MSG_JOINT_STATE](
                header=types_["std_msgs/msg/Header"](
                    stamp=types_["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id=""
                ),
                name=[],
                position=np.zeros(0),
                velocity=np.zeros(0),
                effort=np.zeros(0),
            )
            itf.fill_measurement(m, k, 10_000_000, 0.01 * k, -0.01 * k, 0.0)
            bag.write_message(cid, k * 10_000_000, m)
    return path


def test_replay_loop_starts_over_until_interrupted(tmp_path: Path) -> None:
    """``ums-control replay BAG --loop``: the bag's messages again and again; Ctrl-C: 130."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    n = 20
    bag = _small_bag(tmp_path / "small", n)
    env = child_env(tmp_path)
    context = Context()
    rclpy.init(context=context, domain_id=int(env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("loop_listener", context=context)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    stamps: list[int] = []
    qos = QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1000
    )
    node.create_subscription(
        JointState,
        "/joint_states",
        lambda m: stamps.append(itf.decode_measurement(m).stamp_ns),
        qos,
    )
    proc = subprocess.Popen(
        [sys.executable, "-m", "ums_control.cli", "replay", str(bag), "--loop", "--rate", "4",
         "--wait-for", "/joint_states"],
        cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60.0
        while len(stamps) < 3 * n and time.monotonic() < deadline and proc.poll() is None:
            ex.spin_once(timeout_sec=0.05)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    one_pass = [k * 10_000_000 for k in range(n)]
    assert len(stamps) >= 3 * n, (len(stamps), err)
    assert stamps[: 3 * n] == one_pass * 3  # the bag, three times, in order
    assert proc.returncode == 130, err
    assert "pass(es)" in out and "replayed" in out, out


# --------------------------------------------------------------------------- demo


@pytest.mark.parametrize("compose", [False, True], ids=["processes", "composed"])
def test_demo_writes_bags_report_and_figures_equal_to_offline(
    tmp_path: Path, compose: bool
) -> None:
    """``ums-control demo fjm [--compose]`` shortened to 0.3 s: what the README says it
    writes (``make demo`` composes the three nodes in one process: the same bags)."""
    out = tmp_path / "demo"
    proc = subprocess.run(
        [sys.executable, "-m", "ums_control.cli", "demo", "fjm", "--duration", "0.3",
         "--out", str(out), "-q", *(["--compose"] if compose else [])],
        cwd=REPO, env=child_env(tmp_path), capture_output=True, text=True, timeout=240,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    processes = [
        ln.split("processes: ")[1] for ln in proc.stderr.splitlines() if "processes: " in ln
    ]
    expected = "plant, recorder)" if compose else "controller, observer, plant, recorder)"
    assert processes == [expected] * 2, proc.stderr
    from ums_control.analysis.run_files import incomplete, load_run

    names = ("fjm_smo_hsmc", "fjm_pbsmo_pbhsmc")
    for name in names:
        check = check_bag(out / "bags" / name)
        assert check.incomplete == () and check.counts["/joint_states"] >= 301
        run = load_run(out / "bags" / name)
        assert incomplete(run) == [], (name, run.meta["missing"], incomplete(run))
        assert f"{name}: bag metrics equal to the offline simulation" in proc.stderr, proc.stderr
    equal = [ln for ln in proc.stderr.splitlines() if "equal to the offline simulation" in ln]
    assert len(equal) == 2 and all("max relative difference 0)" in ln for ln in equal), equal
    metrics = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert sorted(metrics) == sorted(names)
    assert all(math.isfinite(metrics[n]["peak_effort"]) for n in names)
    assert (out / "table.md").is_file() and (out / "report.md").is_file()
    figures = {p.name[:5] for p in out.glob("fig*.png")}
    assert figures == {"fig03", "fig04", "fig05", "fig07"}  # Figs. 3-8 (5-6, 7-8 paired)
    assert f"report: {out / 'report.md'}" in proc.stdout


# --------------------------------------------------------------------------- input QoS


@pytest.mark.parametrize("reliability, best_effort_matched", [("reliable", 0), ("best_effort", 1)])
@pytest.mark.parametrize(
    "scenario, section, topic, msgtype",
    [
        ("fjm_pbsmo_pbhsmc", "observer", itf.TOPIC_JOINT_STATES, JointState),
        ("usv_pbhsmc", "controller", itf.TOPIC_ODOM, Odometry),
    ],
    ids=["observer-joint_states", "controller-odom"],
)
def test_input_reliability_decides_whether_a_best_effort_publisher_is_heard(
    ctx: Context,
    scenario: str,
    section: str,
    topic: str,
    msgtype: type,
    reliability: str,
    best_effort_matched: int,
) -> None:
    """A robot publishing its measurements best effort (sensor-data QoS) reaches the node
    only with ``input_reliability: best_effort``; a reliable publisher is heard either way."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from ums_control.ros.controller_node import ControllerNode
    from ums_control.ros.observer_node import ObserverNode

    cls = {"observer": ObserverNode, "controller": ControllerNode}[section]
    ns = f"/qos{os.getpid()}_{next(_NAMES)}"
    node = make_node(
        cls, ctx, load_scenario(scenario), section, namespace=ns, input_reliability=reliability
    )
    peer = rclpy.create_node("robot", namespace=ns, context=ctx, enable_rosout=False)
    try:
        best = peer.create_publisher(
            msgtype, topic, QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        )
        reliable = peer.create_publisher(
            msgtype, topic, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        )
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and (
            reliable.get_subscription_count() < 1
            or best.get_subscription_count() < best_effort_matched
        ):
            time.sleep(0.02)
        assert reliable.get_subscription_count() == 1  # the node's input is discovered
        time.sleep(0.3)  # an incompatible pair never matches; give it the chance anyway
        assert best.get_subscription_count() == best_effort_matched
    finally:
        peer.destroy_node()
        node.destroy_node()


def test_input_reliability_is_checked(ctx: Context) -> None:
    from ums_control.ros.observer_node import ObserverNode

    sf = load_scenario("fjm_pbsmo_pbhsmc")
    with pytest.raises(Exception, match="input_reliability"):
        make_node(ObserverNode, ctx, sf, "observer", input_reliability="sometimes")
