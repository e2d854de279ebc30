"""The observer and the controller as ROS 2 lifecycle nodes (docs/design.md §7; issue 9 item 4).

Transitions are requested the way ``ros2 lifecycle set`` does, through the nodes'
``lifecycle_msgs/srv/ChangeState`` and ``GetState`` services, from a test node:

* ``autostart: false`` waits unconfigured: no command publisher, no output;
* configure with an invalid value fails and the node stays unconfigured; a
  ``param set`` while unconfigured is checked value by value; configure then works;
* activate starts commanding (the command equals the core law's);
* deactivate publishes exactly one zero command, then nothing (inputs ignored, no
  watchdog zeros), reactivate commands again, cleanup goes back to unconfigured
  (its publishers destroyed), shutdown finalizes and ends the process;
* the observer estimates only while active;
* a node *process* started with ``autostart:=false`` is brought up by the services.

The default (``autostart: true``) is what every other ROS test runs: composition,
the launcher and the lock-step equality with ``ums-control simulate``
(``test_ros_nodes.py``).
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

rclpy = pytest.importorskip("rclpy")

from _procs import REPO, child_env  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from lifecycle_msgs.msg import State, Transition  # noqa: E402
from lifecycle_msgs.srv import ChangeState, GetState  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from ums_control import interface as itf  # noqa: E402
from ums_control.config import load_scenario  # noqa: E402
from ums_control.core.controllers import fjm_control  # noqa: E402
from ums_control.ros.controller_node import ControllerNode  # noqa: E402
from ums_control.ros.observer_node import ObserverNode  # noqa: E402

pytestmark = pytest.mark.ros

SCENARIO = REPO / "config" / "fjm_smo_hsmc.yaml"
TIMEOUT = 30.0
STATE = (0.1, -0.2, 0.05, 0.3)
"""An estimate x̂ (q_m, dq_m, q_l, dq_l) the controller is fed."""


class Probe:
    """A private context, an executor, a test node; the nodes under test on the same executor."""

    def __init__(self, domain_id: int) -> None:
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.node = rclpy.create_node(f"lifecycle_probe_{id(self):x}", context=self.ctx)
        self.executor.add_node(self.node)
        self.nodes: list[Any] = []

    def add(self, node: Any) -> Any:
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def spin_until(self, pred: Callable[[], bool], what: str) -> None:
        end = time.monotonic() + TIMEOUT
        while not pred():
            assert time.monotonic() < end, f"timed out waiting for {what}"
            self.executor.spin_once(timeout_sec=0.01)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def call(self, srv_type: Any, name: str, request: Any) -> Any:
        client = self.node.create_client(srv_type, name)
        self.spin_until(client.service_is_ready, f"service {name}")
        fut = client.call_async(request)
        self.spin_until(fut.done, f"answer of {name}")
        self.node.destroy_client(client)
        return fut.result()

    def transition(self, fqn: str, transition_id: int) -> bool:
        req = ChangeState.Request(transition=Transition(id=transition_id))
        return bool(self.call(ChangeState, f"{fqn}/change_state", req).success)

    def state(self, fqn: str) -> str:
        return str(self.call(GetState, f"{fqn}/get_state", GetState.Request()).current_state.label)

    def set_params(self, fqn: str, **values: Any) -> Any:
        req = SetParameters.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        )
        return self.call(SetParameters, f"{fqn}/set_parameters", req).results

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        for n in [*self.nodes, self.node]:
            n.destroy_node()
        self.ctx.try_shutdown()


@pytest.fixture()
def probe(ros_domain_id: int) -> Iterator[Probe]:
    p = Probe(ros_domain_id)
    try:
        yield p
    finally:
        p.close()


def ros_args(ns: str, *extra: str) -> list[str]:
    return ["--ros-args", "-r", f"__ns:={ns}", "--params-file", str(SCENARIO), *extra]


def estimate(k: int, dt_ns: int) -> JointState:
    msg = JointState()
    itf.fill_estimate(msg, k, dt_ns, STATE)
    return msg


class Loop:
    """Estimates into a controller, its commands out."""

    def __init__(self, p: Probe, ns: str) -> None:
        self.p = p
        self.commands: list[float] = []
        self.pub = p.node.create_publisher(JointState, f"{ns}/{itf.TOPIC_ESTIMATE}", 100)
        p.node.create_subscription(
            Float64MultiArray,
            f"{ns}/{itf.TOPIC_EFFORT_COMMANDS}",
            lambda m: self.commands.append(itf.decode_effort_command(m)),
            100,
        )
        self.topic = f"{ns}/{itf.TOPIC_EFFORT_COMMANDS}"

    def command_for(self, k: int, dt_ns: int) -> float:
        """Publish estimate k and wait for the command that answers it."""
        n = len(self.commands)
        self.p.spin_until(lambda: self.pub.get_subscription_count() >= 1, "the controller")
        self.pub.publish(estimate(k, dt_ns))
        self.p.spin_until(lambda: len(self.commands) > n, f"the command of sample {k}")
        return self.commands[-1]


def test_controller_transitions(probe: Probe) -> None:
    """unconfigured → (bad configure) → inactive → active → inactive → active → cleanup."""
    p = probe
    ns = "/lc"
    fqn = f"{ns}/controller"
    sf = load_scenario(SCENARIO)
    scn = sf.scenario
    dt_ns = itf.period_ns(1.0 / scn.run.dt)
    ctl = p.add(
        ControllerNode(
            context=p.ctx,
            cli_args=ros_args(
                ns, "-p", "autostart:=false", "-p", "k1:=-1.0", "-p", "watchdog_timeout:=0.05"
            ),
        )
    )
    loop = Loop(p, ns)
    assert p.state(fqn) == "unconfigured"
    assert p.node.count_publishers(loop.topic) == 0  # nothing before configure
    # configure with an invalid value: fails, stays unconfigured
    assert not p.transition(fqn, Transition.TRANSITION_CONFIGURE)
    assert p.state(fqn) == "unconfigured"
    assert ctl.configure_error == "/lc/controller: controller.k1: must be > 0, got -1"
    # while unconfigured each value is checked alone; then configure works
    (bad,) = p.set_params(fqn, k2=0.0)
    assert not bad.successful and "controller.k2: must be > 0" in bad.reason
    (ok,) = p.set_params(fqn, k1=2.0)
    assert ok.successful, ok.reason
    assert p.transition(fqn, Transition.TRANSITION_CONFIGURE)
    assert p.state(fqn) == "inactive"
    gains = ctl.config.scenario.controller
    assert gains.k1 == 2.0 and gains.kind == "hsmc"
    p.spin_until(lambda: p.node.count_publishers(loop.topic) == 1, "the command publisher")
    # inactive: an estimate is not answered
    p.spin_until(lambda: loop.pub.get_subscription_count() >= 1, "the controller")
    loop.pub.publish(estimate(0, dt_ns))
    p.spin_for(0.3)
    assert loop.commands == [] and ctl.health.samples == 0
    # activate: commanding, with the configured gains
    assert p.transition(fqn, Transition.TRANSITION_ACTIVATE)
    assert p.state(fqn) == "active"
    u1 = loop.command_for(1, dt_ns)
    assert u1 == fjm_control(STATE, 0.0, gains, scn.params).u  # t0 = the first stamp used
    assert u1 != 0.0
    u2 = loop.command_for(2, dt_ns)
    assert u2 == fjm_control(STATE, 1 * scn.run.dt, gains, scn.params).u
    # deactivate: exactly one zero command, then nothing (inputs ignored, no watchdog zeros)
    n = len(loop.commands)
    assert p.transition(fqn, Transition.TRANSITION_DEACTIVATE)
    assert p.state(fqn) == "inactive"
    p.spin_until(lambda: len(loop.commands) > n, "the zero command")
    for k in range(3, 8):
        loop.pub.publish(estimate(k, dt_ns))
    p.spin_for(0.5)  # ten watchdog periods
    assert loop.commands[n:] == [0.0]
    assert ctl.health.extra["watchdog_zero_commands"] == 0
    # reactivate: commanding again
    assert p.transition(fqn, Transition.TRANSITION_ACTIVATE)
    assert loop.command_for(8, dt_ns) == fjm_control(STATE, 7 * scn.run.dt, gains, scn.params).u
    # deactivate + cleanup: unconfigured, its publishers gone; configure again works
    assert p.transition(fqn, Transition.TRANSITION_DEACTIVATE)
    assert p.transition(fqn, Transition.TRANSITION_CLEANUP)
    assert p.state(fqn) == "unconfigured"
    p.spin_until(lambda: p.node.count_publishers(loop.topic) == 0, "the publisher's end")
    assert ctl.parameters.config is None
    assert p.transition(fqn, Transition.TRANSITION_CONFIGURE)
    assert p.state(fqn) == "inactive"
    assert p.transition(fqn, Transition.TRANSITION_INACTIVE_SHUTDOWN)
    assert p.state(fqn) == "finalized"
    assert ctl.exit_requested


INTEGRAL = REPO / "config" / "fjm_integral.yaml"
NEAR = (0.0, 2.8, 0.01, 1.0)
"""An estimate near the paper's reference at t = 0 (x1d, x2d, x3d, x4d = 0, 2.837, 0, 1):
S inside fjm_integral's boundary layer, u within its clamp, so z shows in u."""


def test_controller_keeps_and_resets_the_integral(probe: Probe) -> None:
    """The integral surface's z (extension, docs/design.md §1.5) on the node: it advances
    sample by sample as offline (:class:`FJMController`), restarts at 0 when the node is
    activated again, and ``integral_gain`` set at run time applies from the next sample with
    z kept."""
    import dataclasses

    from ums_control.core.integral import FJMController

    p = probe
    ns = "/li"
    fqn = f"{ns}/controller"
    scn = load_scenario(INTEGRAL).scenario
    dt = scn.run.dt
    dt_ns = itf.period_ns(1.0 / dt)
    args = ["--ros-args", "-r", f"__ns:={ns}", "--params-file", str(INTEGRAL)]
    p.add(ControllerNode(context=p.ctx, cli_args=args))
    loop = Loop(p, ns)

    def command(k: int) -> float:
        n = len(loop.commands)
        p.spin_until(lambda: loop.pub.get_subscription_count() >= 1, "the controller")
        msg = JointState()
        itf.fill_estimate(msg, k, dt_ns, NEAR)
        loop.pub.publish(msg)
        p.spin_until(lambda: len(loop.commands) > n, f"the command of sample {k}")
        return loop.commands[-1]

    offline = FJMController(scn.controller, scn.params, dt)  # type: ignore[arg-type]
    for k in range(1, 4):
        out = offline.control(NEAR, (k - 1) * dt)
        assert abs(out.u) < scn.controller.effort_limit  # type: ignore[union-attr]
        assert command(k) == out.u
    assert offline.z != 0.0
    assert p.transition(fqn, Transition.TRANSITION_DEACTIVATE)
    assert p.transition(fqn, Transition.TRANSITION_ACTIVATE)
    fresh = FJMController(scn.controller, scn.params, dt)  # type: ignore[arg-type]
    went_on = offline.control(NEAR, 9 * dt).u
    u = command(10)
    assert u == fresh.control(NEAR, 9 * dt).u != went_on  # z reset on activation
    (ok,) = p.set_params(fqn, integral_gain=1.0)
    assert ok.successful, ok.reason
    after = FJMController(
        dataclasses.replace(scn.controller, integral_gain=1.0),
        scn.params,
        dt,  # type: ignore[arg-type]
    )
    after.z = fresh.z
    assert command(11) == after.control(NEAR, 10 * dt).u  # new k_i, z kept


def test_observer_estimates_only_while_active(probe: Probe) -> None:
    p = probe
    ns = "/lo"
    fqn = f"{ns}/observer"
    dt_ns = itf.period_ns(1000.0)
    obs = p.add(ObserverNode(context=p.ctx, cli_args=ros_args(ns, "-p", "autostart:=false")))
    estimates: list[int] = []
    p.node.create_subscription(
        JointState,
        f"{ns}/{itf.TOPIC_ESTIMATE}",
        lambda m: estimates.append(itf.decode_estimate(m).stamp_ns),
        100,
    )
    pub = p.node.create_publisher(JointState, f"{ns}/{itf.TOPIC_JOINT_STATES}", 100)

    def measurement(k: int) -> JointState:
        msg = JointState()
        itf.fill_measurement(msg, k, dt_ns, 0.01 * k, 0.02 * k, 0.5)
        return msg

    assert p.state(fqn) == "unconfigured"
    assert p.transition(fqn, Transition.TRANSITION_CONFIGURE)
    p.spin_until(lambda: pub.get_subscription_count() >= 1, "the observer")
    pub.publish(measurement(0))
    p.spin_for(0.3)
    assert estimates == []  # inactive
    assert p.transition(fqn, Transition.TRANSITION_ACTIVATE)
    pub.publish(measurement(1))
    p.spin_until(lambda: estimates == [dt_ns], "the first estimate")
    assert obs.observer.gains.kind == "smo"
    assert p.transition(fqn, Transition.TRANSITION_DEACTIVATE)
    pub.publish(measurement(2))
    p.spin_for(0.3)
    assert estimates == [dt_ns]


def test_diagnostics_report_the_lifecycle_state(probe: Probe) -> None:
    """An unconfigured node reports OK with its state (not a fault), then its values."""
    p = probe
    ns = "/ld"
    ctl = p.add(
        ControllerNode(
            context=p.ctx, cli_args=ros_args(ns, "-p", "autostart:=false", "-p", "k1:=-1.0")
        )
    )
    seen: list[dict[str, str]] = []

    def on_diag(msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name == f"{ns}/controller":
                seen.append({"message": st.message, **{kv.key: kv.value for kv in st.values}})

    p.node.create_subscription(DiagnosticArray, itf.TOPIC_DIAGNOSTICS, on_diag, 100)
    p.spin_until(lambda: p.node.count_publishers(itf.TOPIC_DIAGNOSTICS) >= 1, "diagnostics")
    p.spin_for(0.2)
    ctl.publish_diagnostics()
    p.spin_until(lambda: bool(seen), "a diagnostic status")
    assert seen[-1]["lifecycle_state"] == "unconfigured"
    assert seen[-1]["message"] == "unconfigured" and "watchdog" not in seen[-1]


def test_node_process_waits_then_comes_up_by_service(tmp_path: Path) -> None:
    """``controller_node ... -p autostart:=false``: unconfigured until configure + activate."""
    env = child_env(tmp_path)
    ns = "/lp"
    fqn = f"{ns}/controller"
    cmd = [
        sys.executable, "-m", "ums_control.ros.controller_node",
        *ros_args(ns, "-p", "autostart:=false", "-p", "watchdog_timeout:=30.0"),
    ]  # fmt: skip
    proc = subprocess.Popen(
        cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    p = Probe(int(env["ROS_DOMAIN_ID"]))
    try:
        loop = Loop(p, ns)
        assert p.state(fqn) == "unconfigured"
        assert p.node.count_publishers(loop.topic) == 0
        assert p.transition(fqn, Transition.TRANSITION_CONFIGURE)
        assert p.transition(fqn, Transition.TRANSITION_ACTIVATE)
        assert p.state(fqn) == "active"
        scn = load_scenario(SCENARIO).scenario
        dt_ns = itf.period_ns(1.0 / scn.run.dt)
        assert loop.command_for(0, dt_ns) == fjm_control(STATE, 0.0, scn.controller, scn.params).u
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=TIMEOUT) == 0
        # stopped while commanding: its last word is a zero command
        p.spin_until(lambda: loop.commands[-1] == 0.0, "the stop's zero command")
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        p.close()
    assert "Traceback" not in (proc.stderr.read() if proc.stderr else "")


def test_states_are_the_standard_ones(probe: Probe) -> None:
    """The state labels ``ros2 lifecycle get`` shows are the lifecycle_msgs ones."""
    p = probe
    ns = "/ls"
    p.add(ControllerNode(context=p.ctx, cli_args=ros_args(ns)))
    assert p.state(f"{ns}/controller") == "active"  # autostart (the default)
    labels = {State.PRIMARY_STATE_ACTIVE: "active", State.PRIMARY_STATE_INACTIVE: "inactive"}
    assert p.transition(f"{ns}/controller", Transition.TRANSITION_DEACTIVATE)
    assert p.state(f"{ns}/controller") == labels[State.PRIMARY_STATE_INACTIVE]


def test_first_command_waits_for_the_subscribers_it_is_told(
    probe: Probe, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``wait_subscribers`` (the launcher sets it so a recorder gets sample 0): the first
    command waits until the command publisher has matched that many subscriptions — the
    whole timeout when one of two never comes, only the matching when both exist — and
    only the first one waits."""
    from ums_control.ros.runner import node as runner  # where the timeout is read

    p = probe
    scn = load_scenario(SCENARIO).scenario
    dt_ns = itf.period_ns(1.0 / scn.run.dt)
    two = Parameter("wait_subscribers", value=[f"{itf.TOPIC_EFFORT_COMMANDS}:2"])

    monkeypatch.setattr(runner, "WAIT_SUBSCRIBERS_TIMEOUT", 1.0)
    p.add(ControllerNode(context=p.ctx, cli_args=ros_args("/ws1"), parameter_overrides=[two]))
    loop = Loop(p, "/ws1")  # one reader of the two
    t0 = time.monotonic()
    loop.command_for(0, dt_ns)
    assert time.monotonic() - t0 >= 1.0
    t0 = time.monotonic()
    loop.command_for(1, dt_ns)
    assert time.monotonic() - t0 < 0.5

    monkeypatch.setattr(runner, "WAIT_SUBSCRIBERS_TIMEOUT", 5.0)
    p.add(ControllerNode(context=p.ctx, cli_args=ros_args("/ws2"), parameter_overrides=[two]))
    loop = Loop(p, "/ws2")
    p.node.create_subscription(
        Float64MultiArray, f"/ws2/{itf.TOPIC_EFFORT_COMMANDS}", lambda m: None, 10
    )
    t0 = time.monotonic()
    loop.command_for(0, dt_ns)
    assert time.monotonic() - t0 < 4.0
