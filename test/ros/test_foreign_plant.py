"""Observer and controller against plants we did not write (docs/design.md §7.1).

* In-process: the observer and controller nodes fed the way a robot feeds them —
  wall-clock stamps off the sample grid, jitter, lost samples, pauses, extra joints,
  joints in another order, no effort field — and compared with the core run over
  the same intervals; effort source, time origin, re-initialisation after a pause,
  far-future stamps, joint-name parameters, the received-rate check.
* Processes: ``test/support/foreign_plant.py`` (a robot-like FJM and a vessel-like USV
  written apart from the package: its own Eq. 48 / Eq. 50 and RK4, wall-clock
  stamps, 10 % of the samples dropped, one 200 ms pause) closed with the observer
  and controller node processes, against the offline run with the same gains.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _repo import SUPPORT

rclpy = pytest.importorskip("rclpy")

from _procs import child_env, start_nodes, stop_processes  # noqa: E402
from _scenarios import tuned  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from ums_control import interface as itf  # noqa: E402
from ums_control.config import ScenarioFile, load_scenario  # noqa: E402
from ums_control.core.controllers import fjm_control  # noqa: E402
from ums_control.core.simulate import simulate  # noqa: E402
from ums_control.core.steppers import FJMObserver  # noqa: E402

pytestmark = pytest.mark.ros

NS = itf.NS_PER_S
T0_NS = 1_797_000_000_123_456_789  # a wall-clock epoch stamp, off any grid
FOREIGN = SUPPORT / "foreign_plant.py"
_COUNT = iter(range(10**6))


@pytest.fixture(scope="module")
def ctx() -> Iterator[Context]:
    c = Context()
    rclpy.init(
        context=c,
        domain_id=int(os.environ["ROS_DOMAIN_ID"]),
        signal_handler_options=SignalHandlerOptions.NO,
    )
    try:
        yield c
    finally:
        rclpy.try_shutdown(context=c)


@pytest.fixture(scope="module")
def fjm() -> ScenarioFile:
    return load_scenario("fjm_pbsmo_pbhsmc")


def make(cls: type, ctx: Context, sf: ScenarioFile, section: str, **ros: Any) -> Any:
    """A node with the scenario's section plus ROS-only parameters as overrides."""
    values = {**sf.sections[section], **ros}
    return cls(
        node_name=f"{section}_fp{os.getpid()}_{next(_COUNT)}",
        context=ctx,
        parameter_overrides=[Parameter(k, value=v) for k, v in values.items()],
        start_parameter_services=False,
        enable_rosout=False,
    )


def robot_joint_states(
    stamp_ns: int, q_m: float, q_l: float, effort: float | None, names=("link", "motor", "gripper")
) -> JointState:
    """As a joint_state_broadcaster publishes: extra joint, other order, NaN link effort."""
    m = JointState()
    itf.fill_stamp_ns(m.header.stamp, stamp_ns)
    values = {"motor": q_m, "link": q_l}
    m.name = list(names)
    m.position = [values.get(n, 0.0) for n in names]
    m.velocity = [0.0] * len(names)
    if effort is not None:
        m.effort = [effort if n == "motor" else (math.nan if n == "link" else 0.0) for n in names]
    return m


def jittered_stamps(n: int, seed: int, period_ns: int = 1_000_000) -> list[int]:
    """Wall-clock-like stamps: t0 off the grid, intervals 0.6..1.7 periods, some lost."""
    rng = np.random.default_rng(seed)
    stamps, t = [], T0_NS
    for _ in range(n):
        stamps.append(t)
        t += int(period_ns * rng.uniform(0.6, 1.7)) * (2 if rng.random() < 0.1 else 1)
    return stamps


def capture(pub: Any) -> list[Any]:
    """Replace ``pub.publish`` by a list of copies of (stamp, names, positions, velocities)."""
    out: list[Any] = []

    def keep(msg: Any) -> None:
        if isinstance(msg, JointState):
            out.append(
                (
                    itf.stamp_to_ns(msg.header.stamp),
                    tuple(msg.name),
                    tuple(msg.position),
                    tuple(msg.velocity),
                )
            )
        else:
            out.append(tuple(msg.data))

    pub.publish = keep
    return out


def measurements(n: int, seed: int) -> list[tuple[int, float, float, float]]:
    """(stamp, q_m, q_l, u) of a smooth motion at jittered stamps."""
    out = []
    for s in jittered_stamps(n, seed):
        t = (s - T0_NS) / NS
        out.append((s, 0.3 * math.sin(2 * t), 0.2 * math.sin(1.5 * t), 2.0 * math.cos(t)))
    return out


# --------------------------------------------------------------------------- observer


def test_observer_follows_a_robot_clock(ctx: Context, fjm: ScenarioFile) -> None:
    """Off-grid stamps: Euler substeps over the real intervals, t from the first stamp.

    The estimates equal the core observer advanced over the same intervals with the
    measurement interpolated from the previous sample to this one and the effort of each
    interval (docs/design.md §7.1), published with the measurement's stamp and the
    configured joint names.
    """
    from ums_control.ros.observer_node import ObserverNode

    node = make(ObserverNode, ctx, fjm, "observer")
    got = capture(node._pub)
    data = measurements(300, seed=1)
    try:
        for s, q_m, q_l, u in data:
            node._on_sample(robot_joint_states(s, q_m, q_l, u))
        assert node.health.rejected == 0, node.health.last_reason
        assert node.effort_in_use == "joint_states"
        assert node.stamps.origin_ns == T0_NS
    finally:
        node.destroy_node()
    scn = fjm.scenario
    ref = FJMObserver(scn.observer, scn.params, list(scn.initial_estimate), scn.run.dt)
    expected = [tuple(float(v) for v in ref.estimate)]
    for (s0, y1, y3, _), (s1, z1, z3, u) in zip(data, data[1:]):
        ref.advance_interval(y1, y3, u, (s0 - T0_NS) / NS, (s1 - s0) / NS, (z1, z3))
        expected.append(tuple(float(v) for v in ref.estimate))
    assert [g[0] for g in got] == [d[0] for d in data]
    assert {g[1] for g in got} == {("motor", "link")}
    assert [(g[2][0], g[3][0], g[2][1], g[3][1]) for g in got] == expected


def test_observer_takes_the_command_when_joint_states_has_no_effort(
    ctx: Context, fjm: ScenarioFile
) -> None:
    """No effort field: ``auto`` integrates the last command (0 before the first)."""
    from ums_control.ros.observer_node import ObserverNode

    node = make(ObserverNode, ctx, fjm, "observer")
    got = capture(node._pub)
    data = measurements(200, seed=2)
    try:
        for j, (s, q_m, q_l, u) in enumerate(data):
            node._on_sample(robot_joint_states(s, q_m, q_l, None))
            if j % 3 != 2:  # a command after most estimates (one in three never comes)
                cmd = Float64MultiArray()
                itf.fill_effort_command(cmd, u)
                node._on_command(cmd)
        assert node.health.rejected == 0, node.health.last_reason
        assert node.effort_in_use == "command"
        assert node.diagnostic_values()["effort_source"] == "command (auto)"
    finally:
        node.destroy_node()
    scn = fjm.scenario
    ref = FJMObserver(scn.observer, scn.params, list(scn.initial_estimate), scn.run.dt)
    held = 0.0
    expected = [tuple(ref.estimate)]
    for j in range(1, len(data)):
        if (j - 1) % 3 != 2:
            held = data[j - 1][3]
        (s0, y1, y3, _), (s1, z1, z3, _) = data[j - 1], data[j]
        ref.advance_interval(y1, y3, held, (s0 - T0_NS) / NS, (s1 - s0) / NS, (z1, z3))
        expected.append(tuple(ref.estimate))
    assert [(g[2][0], g[3][0], g[2][1], g[3][1]) for g in got] == expected


@pytest.mark.parametrize(
    ("source", "effort", "rejected"),
    [
        ("joint_states", None, "no effort field"),
        ("joint_states", math.nan, "not finite"),
        ("command", math.nan, None),  # the field is not read at all
        ("auto", 1.5, None),
    ],
)
def test_effort_source_parameter(
    ctx: Context, fjm: ScenarioFile, source: str, effort: float | None, rejected: str | None
) -> None:
    from ums_control.ros.observer_node import ObserverNode

    node = make(ObserverNode, ctx, fjm, "observer", effort_source=source)
    try:
        for s, q_m, q_l, _ in measurements(5, seed=3):
            node._on_sample(robot_joint_states(s, q_m, q_l, effort))
        if rejected is None:
            assert node.health.rejected == 0 and node.health.samples == 5
        else:
            assert node.health.rejected == 5 and node.health.samples == 0
            assert rejected in node.health.last_reason
    finally:
        node.destroy_node()


def test_a_pause_longer_than_max_gap_reinitialises_the_observer(
    ctx: Context, fjm: ScenarioFile
) -> None:
    """After 2 s without measurements x̂ restarts from (y1, 0, y3, 0), counted."""
    from ums_control.ros.observer_node import ObserverNode

    node = make(ObserverNode, ctx, fjm, "observer", max_gap=0.5)
    got = capture(node._pub)
    data = measurements(100, seed=4)
    try:
        for s, q_m, q_l, u in data[:50]:
            node._on_sample(robot_joint_states(s, q_m, q_l, u))
        late = 2 * NS
        for s, q_m, q_l, u in data[50:]:
            node._on_sample(robot_joint_states(s + late, q_m, q_l, u))
        assert node.health.rejected == 0
        assert node.health.extra["reinitialisations"] == 1
        _, _, pos, vel = got[50]
        assert pos == (data[50][1], data[50][2]) and vel == (0.0, 0.0)
        assert all(math.isfinite(v) for g in got for v in g[2] + g[3])
    finally:
        node.destroy_node()


def test_far_future_and_older_stamps_are_rejected(ctx: Context, fjm: ScenarioFile) -> None:
    """A first stamp ~11 years ahead of the wall clock is junk; so is an older one."""
    from ums_control.ros.observer_node import ObserverNode

    node = make(ObserverNode, ctx, fjm, "observer")
    try:
        now = node.get_clock().now().nanoseconds
        node._on_sample(robot_joint_states((2**31 - 1) * NS, 0.0, 0.0, 0.0))
        assert node.health.rejected == 1 and "ahead of this node's clock" in (
            node.health.last_reason
        )
        node._on_sample(robot_joint_states(now, 0.0, 0.0, 0.0))
        node._on_sample(robot_joint_states(now + 1_234_567, 0.0, 0.0, 0.0))
        node._on_sample(robot_joint_states(now + 1_000_000, 0.0, 0.0, 0.0))  # older
        assert node.health.rejected == 2 and "older" in node.health.last_reason
        assert node.health.samples == 2
    finally:
        node.destroy_node()


def test_joint_names_are_parameters(ctx: Context, fjm: ScenarioFile) -> None:
    """``joint_names``: the robot's names; a missing one is rejected and named."""
    from ums_control.ros.observer_node import ObserverNode

    names = ["arm_motor_joint", "arm_link_joint"]
    node = make(ObserverNode, ctx, fjm, "observer", joint_names=names)
    got = capture(node._pub)
    try:
        s = T0_NS
        node._on_sample(robot_joint_states(s, 0.1, 0.2, 0.0, ("wheel", *names[::-1])))
        node._on_sample(robot_joint_states(s + 10**6, 0.1, 0.2, 0.0, ("motor", "link")))
        assert node.health.samples == 1 and node.health.rejected == 1
        assert "arm_motor_joint" in node.health.last_reason
        assert got[0][1] == tuple(names)
    finally:
        node.destroy_node()


# --------------------------------------------------------------------------- controller


@pytest.mark.parametrize("origin", [-1.0, 1_797_000_000.0])
def test_controller_evaluates_the_reference_at_t_minus_t0(
    ctx: Context, fjm: ScenarioFile, origin: float
) -> None:
    """u = fjm_control(x̂, t − t0): t0 = the first stamp, or ``time_origin``."""
    from ums_control.ros.controller_node import ControllerNode

    node = make(ControllerNode, ctx, fjm, "controller", time_origin=origin)
    cmds = capture(node._cmd_pub)
    stamps = jittered_stamps(50, seed=5)
    rng = np.random.default_rng(6)
    states = [tuple(float(v) for v in rng.uniform(-0.5, 0.5, 4)) for _ in stamps]
    try:
        for s, x in zip(stamps, states):
            m = JointState()
            itf.fill_estimate_ns(m, s, x)
            node._on_estimate(m)
        assert node.health.rejected == 0
    finally:
        node.destroy_node()
    t0 = stamps[0] if origin < 0 else round(origin * NS)
    scn = fjm.scenario
    want = [
        fjm_control(x, (s - t0) / NS, scn.controller, scn.params).u for s, x in zip(stamps, states)
    ]
    assert [c[0] for c in cmds] == want


def test_controller_steps_the_rate_of_d_l_by_the_measured_interval(ctx: Context) -> None:
    """fjm_robust (disturbance observer, extension; docs/design.md §1.6, §7.1): off-grid
    stamps, d̂_l in the estimate's effort. The commands equal the core controller's with each
    sample's interval since the previous (not dt: that makes the rate Δ/dt too large)."""
    from ums_control.core.fjm_loop import FJMLoop
    from ums_control.ros.controller_node import ControllerNode

    robust = load_scenario("fjm_robust")
    node = make(ControllerNode, ctx, robust, "controller")
    cmds = capture(node._cmd_pub)
    stamps = jittered_stamps(80, seed=7)
    rng = np.random.default_rng(8)
    states = [tuple(float(v) for v in rng.uniform(-0.5, 0.5, 4)) for _ in stamps]
    d_hats = [(0.1, 3.0 * (s - T0_NS) / NS) for s in stamps]  # d̂_l a ramp of 3 N·m/s
    try:
        for s, x, d in zip(stamps, states, d_hats):
            m = JointState()
            itf.fill_estimate_ns(m, s, x, disturbance=d)
            node._on_estimate(m)
        assert node.health.rejected == 0, node.health.last_reason
    finally:
        node.destroy_node()
    dt = robust.scenario.run.dt
    measured, fixed = (
        FJMLoop(robust.scenario).controller(dt),
        FJMLoop(robust.scenario).controller(dt),
    )
    want, old = [], []
    for k, (s, x, d) in enumerate(zip(stamps, states, d_hats)):
        t, h = (s - T0_NS) / NS, (s - stamps[k - 1]) / NS if k else None
        want.append(measured.control(x, t, None, d, h).u)
        old.append(fixed.control(x, t, None, d).u)
    assert [c[0] for c in cmds] == want
    assert want != old


def test_controller_measures_the_rate_it_receives(ctx: Context) -> None:
    """50 Hz odometry with the paper's USV gains: ρ = (k1/φ + k2)·Δt = 2.0, reported."""
    from nav_msgs.msg import Odometry

    from ums_control.ros.controller_node import ControllerNode

    usv = load_scenario("usv_pbhsmc")
    node = make(ControllerNode, ctx, usv, "controller")
    try:
        for j in range(40):
            m = Odometry()
            itf.fill_odometry(m, 0, 1, (2.0 + 0.02 * j, 0.0, 0.0, 1.0, 0.0, 0.0))
            itf.fill_stamp_ns(m.header.stamp, T0_NS + j * 20_000_000)
            node._on_odom(m)
        node.check_input_rate()
        assert node.input_rate == pytest.approx(50.0)
        assert node.boundary_layer_ratio == pytest.approx((0.001 / 0.1 + 100.0) * 0.02)
        assert node.diagnostic_values()["input_rate_hz"] == "50.0"
    finally:
        node.destroy_node()


# --------------------------------------------------------------------------- processes


def run_foreign(
    tmp_path: Path,
    scenario: str,
    nodes: tuple[str, ...],
    plant_args: list[str],
    observer: dict[str, Any] | None = None,
    **controller: Any,
) -> tuple[dict[str, Any], dict[str, str]]:
    """Our node processes + the foreign plant; returns its summary and our nodes' logs."""
    env = child_env(tmp_path)
    params = str(tuned(tmp_path, scenario, {"controller": controller, "observer": observer or {}}))
    procs, logs = start_nodes(nodes, params, env, tmp_path)
    out = tmp_path / "summary.json"
    try:
        plant = subprocess.run(
            [sys.executable, str(FOREIGN), *plant_args, "--out", str(out)],
            env=env,
            capture_output=True,
            text=True,
            timeout=180,
        )
    finally:
        stop_processes(procs)
    text = {k: v.read_text(errors="replace") for k, v in logs.items()}
    assert plant.returncode == 0, plant.stderr + "\n".join(text.values())
    return json.loads(out.read_text()), text


def _offline_fjm_e3_rms(window: tuple[float, float]) -> float:
    sf = load_scenario("fjm_pbsmo_pbhsmc")
    res = simulate(sf.scenario, duration=window[1])
    t, e3 = res["t"], res["q_l"] - res["q_l_ref"]
    sel = (t >= window[0]) & (t <= window[1])
    return float(np.sqrt(np.mean(e3[sel] ** 2)))


def assert_fjm_loop_closed(
    summary: dict[str, Any], logs: dict[str, str], window: tuple[float, float]
) -> None:
    """No non-finite command, >= 95 % of the measurements answered, e3 RMS over ``window``
    within 2x of the offline run with the same gains, nothing rejected by the observer."""
    offline = _offline_fjm_e3_rms(window)
    report = f"{summary} offline e3 RMS {offline:.4g}"
    rms = summary["error_rms"]
    print(f"e3 RMS {list(window)} s: {rms:.4g} rad = {rms / offline:.2f}x offline; {report}")
    assert summary["nonfinite_commands"] == 0 and not summary["diverged"], report
    assert summary["commands"] >= 0.95 * summary["published"], report
    assert rms <= 2.0 * offline, report
    assert "rejected" not in logs["observer"], logs["observer"]


@pytest.mark.slow
@pytest.mark.realtime
@pytest.mark.parametrize("effort", ["present", "absent"])
def test_fjm_robot_closes_the_loop_with_our_nodes(tmp_path: Path, effort: str) -> None:
    """A robot-like FJM at ~1 kHz wall-clock stamps, 10 % lost, a 200 ms pause at 8 s.

    No non-finite command, at least 95 % of the published measurements answered by a
    command, and link tracking e3 RMS over [5, 15] s within 2x of the offline run
    with the same gains (fjm_pbsmo_pbhsmc). The robot-side choice: a watchdog
    (0.3 s) longer than the robot's longest pause (0.2 s), so the pause is ridden
    through; the shipped 0.1 s trips during it (next test).
    """
    summary, logs = run_foreign(
        tmp_path,
        "fjm_pbsmo_pbhsmc",
        ("observer", "controller"),
        ["--model", "fjm", "--effort", effort, "--duration", "15", "--window", "5", "15"],
        watchdog_timeout=0.3,
    )
    assert_fjm_loop_closed(summary, logs, (5.0, 15.0))
    used = "effort field of joint_states" if effort == "present" else "last effort_controller"
    assert f"effort_source auto: using the {used}" in logs["observer"]
    # The pause is ridden through: no trip while the robot runs. Once it has stopped
    # publishing, the watchdog rightly trips if the nodes are not yet stopped. (A fresh-clone
    # CI run logged one 15.87 s after the controller started; from the robot's 15 s run,
    # discovery and settle we infer it came after the robot's end: that summary had no end.)
    trips = re.findall(r"\[(\d+\.\d+)\] \[controller\]: [^\n]*zero effort", logs["controller"])
    assert all(float(t) > summary["ended_wall"] for t in trips), (trips, summary["ended_wall"])


@pytest.mark.slow
@pytest.mark.realtime
def test_fjm_robot_publishing_best_effort_closes_the_loop(tmp_path: Path) -> None:
    """The same robot with its joint_states best effort (sensor-data QoS), the observer
    told so (``input_reliability: best_effort``): the loop closes as above. With the
    default, reliable, the observer would hear nothing (test_node_claims)."""
    summary, logs = run_foreign(
        tmp_path,
        "fjm_pbsmo_pbhsmc",
        ("observer", "controller"),
        ["--model", "fjm", "--qos", "best_effort", "--duration", "10", "--window", "5", "10"],
        observer={"input_reliability": "best_effort"},
        watchdog_timeout=0.3,
    )
    assert_fjm_loop_closed(summary, logs, (5.0, 10.0))


@pytest.mark.slow
@pytest.mark.realtime
def test_fjm_robot_pause_trips_the_shipped_watchdog(tmp_path: Path) -> None:
    """With the shipped 0.1 s watchdog a 200 ms pause commands zero effort, then resumes.

    Safety first: the loop never sends a non-finite command, the watchdog trips and is
    released, and the link stays bounded; its tracking is worse (the zero-effort
    interval is a disturbance the paper's slow sliding mode takes seconds to reject).
    """
    summary, logs = run_foreign(
        tmp_path,
        "fjm_pbsmo_pbhsmc",
        ("observer", "controller"),
        ["--model", "fjm", "--duration", "12", "--window", "5", "12"],
    )
    print(f"shipped watchdog: e3 RMS [5, 12] s {summary['error_rms']:.4g} rad; {summary}")
    assert summary["nonfinite_commands"] == 0, summary
    assert "no fresh input for more than 0.1 s: zero effort" in logs["controller"]
    assert "input is back: watchdog released" in logs["controller"]
    assert all(math.isfinite(v) for v in summary["final_state"]), summary
    assert summary["error_rms"] < 1.0, summary


def _offline_usv_position_rms(window: tuple[float, float]) -> float:
    sf = load_scenario("usv_pbhsmc")
    res = simulate(sf.scenario, duration=window[1], disturbance="none")
    t = res["t"]
    err = np.hypot(res["x"] - t, res["y"] - t)
    sel = (t >= window[0]) & (t <= window[1])
    return float(np.sqrt(np.mean(err[sel] ** 2)))


@pytest.mark.slow
@pytest.mark.realtime
def test_vessel_odometry_at_200_hz_closes_the_loop(tmp_path: Path) -> None:
    """Jittered odometry at 200 Hz, 10 % lost, a 200 ms pause: tracks the line.

    The vessel runs on its own simulated clock (``--clock sim``: a simulator's time,
    intervals 5 ms ± 20 %): the paper's USV gains (k2 = k4 = 100 1/s) put the
    discrete boundary layer at ρ ≈ 100·Δt, so on a loaded test machine a wall-clock
    plant stalled for 20 ms would itself be an unstable sample (ρ ≥ 2) — a property
    of the gains (the controller warns about it), not of the interface under test.
    """
    window = (10.0, 30.0)
    summary, logs = run_foreign(
        tmp_path,
        "usv_pbhsmc",
        ("controller",),
        ["--model", "usv", "--rate", "200", "--duration", "30", "--window", "10", "30",
         "--pause-at", "15", "--clock", "sim"],
    )  # fmt: skip
    offline = _offline_usv_position_rms(window)
    report = f"{summary} offline position RMS {offline:.4g}"
    ratio = summary["error_rms"] / offline
    print(
        f"position RMS [10, 30] s: {summary['error_rms']:.4g} m = {ratio:.2f}x offline; {report}"
    )
    assert summary["nonfinite_commands"] == 0 and not summary["diverged"], report
    assert summary["commands"] >= 0.95 * summary["published"], report
    assert summary["error_rms"] <= 2.0 * offline, report
    assert "boundary layer fails" not in logs["controller"], logs["controller"]


@pytest.mark.slow
@pytest.mark.realtime
def test_controller_warns_about_50_hz_odometry(tmp_path: Path) -> None:
    """The paper's USV gains at 50 Hz: ρ = 2, the node says so (and check-gains agrees)."""
    _, logs = run_foreign(
        tmp_path,
        "usv_pbhsmc",
        ("controller",),
        ["--model", "usv", "--rate", "50", "--duration", "4", "--drop", "0", "--pause", "0",
         "--window", "0", "4"],
    )  # fmt: skip
    line = next((ln for ln in logs["controller"].splitlines() if "boundary layer" in ln), "")
    assert "the discrete boundary layer fails at this rate" in line, logs["controller"]
    assert "rho = 2" in line
    cli = subprocess.run(
        [sys.executable, "-m", "ums_control.cli", "check-gains", "usv_pbhsmc", "--rate", "50",
         "--json", "-"],
        capture_output=True, text=True, env=child_env(tmp_path),
    )  # fmt: skip
    assert cli.returncode == 1, cli.stderr  # its verdict: FAIL at 50 Hz
    bl = json.loads(cli.stdout)["boundary_layer"]
    assert bl["dt"] == pytest.approx(0.02) and not bl["stable"]
