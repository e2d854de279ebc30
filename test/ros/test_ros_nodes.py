"""The ROS 2 nodes against the offline simulator and under abuse (docs/design.md §3, §7).

* lock-step runs through the three node *processes* reproduce
  ``simulate(load_scenario(...).scenario)`` bit for bit (max difference exactly 0)
  on every state, estimate and effort, on shipped scenarios and on files whose every
  section differs from the nodes' defaults (``test/support/_scenarios.py``: model
  parameters, rate, initial state and estimate, disturbance, every gain), in the
  root namespace and namespaced: a node that ignored a value of its file fails;
* the same composed in one process on one executor;
* bad messages (NaN, Inf, wrong lengths, unknown/missing/duplicated joint names,
  stale stamps) are rejected, counted and leave the state untouched (off-grid
  stamps are valid input since docs/design.md §7.1: test_foreign_plant.py);
* the controller watchdog, the realtime plant's command timeout, ``param set``
  acceptance/rejection, and two systems side by side in two namespaces.

Every test uses a private rclpy Context on the process's own ROS domain
(``conftest.py``), so ``pytest -n 2`` is safe.
"""

from __future__ import annotations

import dataclasses
import math
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from _repo import REPO
from _scenarios import assert_every_section_changed, write_changed

rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import WrenchStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rosgraph_msgs.msg import Clock as ClockMsg  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from ums_control import interface as itf  # noqa: E402
from ums_control.config import load_scenario  # noqa: E402
from ums_control.core.controllers import fjm_control  # noqa: E402
from ums_control.core.sim_result import SimResult  # noqa: E402
from ums_control.core.simulate import simulate  # noqa: E402
from ums_control.ros.compose import compose  # noqa: E402
from ums_control.ros.controller_node import ControllerNode  # noqa: E402
from ums_control.ros.observer_node import ObserverNode  # noqa: E402
from ums_control.ros.plant_node import PlantNode  # noqa: E402
from ums_control.ros.runner import make_executor  # noqa: E402
from ums_control.systems import system_for  # noqa: E402

pytestmark = pytest.mark.ros

CONFIG = REPO / "config"
FJM_STATE = ("q_m", "dq_m", "q_l", "dq_l")
FJM_EST = tuple(f"{n}_hat" for n in FJM_STATE)
USV_STATE = ("x", "y", "psi", "surge", "sway", "yaw_rate")


def record_qos() -> QoSProfile:
    """Deep reliable queue: a recorder must not lose samples."""
    return QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=20000
    )


# --------------------------------------------------------------------------- harness


class Harness:
    """A private rclpy context, an executor and a test node (spun from the test thread)."""

    def __init__(self, domain_id: int, executor: str = "events") -> None:
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.executor = make_executor(executor, self.ctx)
        self.node = Node(f"ums_test_{id(self):x}", context=self.ctx)
        self.executor.add_node(self.node)
        self.nodes: list[Node] = []

    def add(self, node: Node) -> Node:
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.005)

    def spin_until(self, pred: Callable[[], bool], timeout: float, what: str) -> None:
        end = time.monotonic() + timeout
        while not pred():
            if time.monotonic() > end:
                raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.005)

    def close(self) -> None:
        try:
            self.executor.shutdown(timeout_sec=1.0)
        except Exception:
            pass
        for n in [*self.nodes, self.node]:
            n.destroy_node()
        self.ctx.try_shutdown()


@pytest.fixture()
def harness(ros_domain_id: int) -> Iterator[Harness]:
    h = Harness(ros_domain_id)
    try:
        yield h
    finally:
        h.close()


def scenario_file(scenario: str | Path) -> Path:
    """A shipped scenario by name, or a file written by the test."""
    return scenario if isinstance(scenario, Path) else CONFIG / f"{scenario}.yaml"


def changed_scenario(tmp: Path, name: str) -> Path:
    """``_scenarios.write_changed``, checked to differ from the defaults everywhere."""
    path = write_changed(tmp, name)
    assert_every_section_changed(load_scenario(path), name)
    return path


def node_args(scenario: str | Path, *extra_files: Path) -> list[str]:
    args = ["--ros-args", "--params-file", str(scenario_file(scenario))]
    for f in extra_files:
        args += ["--params-file", str(f)]
    return args


def overrides_file(path: Path, sections: dict[str, dict[str, Any]]) -> Path:
    """A parameter file holding only ``sections`` ({node: {name: value}})."""
    path.write_text(yaml.safe_dump({k: {"ros__parameters": v} for k, v in sections.items()}))
    return path


def namespaced_copy(
    path: Path, scenario: str | Path, overrides: dict[str, dict[str, Any]]
) -> Path:
    """The scenario file with node sections keyed ``/**/<node>`` (any namespace) + overrides.

    A key ``plant`` in a parameter file only matches the node ``/plant``; under
    ``-r __ns:=/a`` the node is ``/a/plant``, which ``/**/plant`` matches.
    """
    raw = yaml.safe_load(scenario_file(scenario).read_text())
    out: dict[str, Any] = {}
    for key, body in raw.items():
        name = key if key == "/**" else "/**/" + str(key).removeprefix("/**/").lstrip("/")
        params = dict(body["ros__parameters"])
        params.update(overrides.get(str(key).removeprefix("/**/").lstrip("/"), {}))
        out[name] = {"ros__parameters": params}
    for node, params in overrides.items():
        out.setdefault(f"/**/{node}", {"ros__parameters": dict(params)})
    path.write_text(yaml.safe_dump(out))
    return path


# --------------------------------------------------------------------------- recording


class SystemRecording:
    """Everything one system publishes, decoded with :mod:`ums_control.interface`."""

    def __init__(self, h: Harness, model: str, dt: float, ns: str = "") -> None:
        self.h, self.model, self.dt = h, model, dt
        self.dt_ns = itf.period_ns(1.0 / dt)
        self.ns = ns.rstrip("/")
        self.meas: dict[int, Any] = {}
        self.gt: dict[int, Any] = {}
        self.est: dict[int, tuple[float, ...]] = {}
        self.cmd: list[Any] = []
        self.status: dict[int, dict[str, float]] = {}
        self.subs: list[Any] = []
        self._meas_sub: Any = None

    def topic(self, name: str) -> str:
        return f"{self.ns}/{name}" if self.ns else name

    def _k(self, stamp_ns: int) -> int:
        return itf.index_from_ns(stamp_ns, self.dt_ns)

    def subscribe_loop(self) -> None:
        """Everything but the measurement (the plant waits for that subscriber)."""
        n, q = self.h.node, record_qos()
        if self.model == "fjm":
            self.subs += [
                n.create_subscription(
                    JointState, self.topic(itf.TOPIC_GROUND_TRUTH), self._on_gt, q
                ),
                n.create_subscription(JointState, self.topic(itf.TOPIC_ESTIMATE), self._on_est, q),
                n.create_subscription(
                    Float64MultiArray, self.topic(itf.TOPIC_EFFORT_COMMANDS), self._on_cmd, q
                ),
            ]
        else:
            self.subs.append(
                n.create_subscription(
                    WrenchStamped, self.topic(itf.TOPIC_CMD_WRENCH), self._on_wrench, q
                )
            )
        self.subs.append(
            n.create_subscription(
                Float64MultiArray, self.topic(itf.TOPIC_STATUS), self._on_status, q
            )
        )

    def loop_matched(self) -> bool:
        return all(s.get_publisher_count() >= 1 for s in self.subs)

    def subscribe_measurement(self) -> None:
        n, q = self.h.node, record_qos()
        if self.model == "fjm":
            self._meas_sub = n.create_subscription(
                JointState, self.topic(itf.TOPIC_JOINT_STATES), self._on_meas, q
            )
        else:
            self._meas_sub = n.create_subscription(
                Odometry, self.topic(itf.TOPIC_ODOM), self._on_odom, q
            )

    def _on_meas(self, msg: JointState) -> None:
        m = itf.decode_measurement(msg)
        self.meas[self._k(m.stamp_ns)] = m

    def _on_gt(self, msg: JointState) -> None:
        s = itf.decode_ground_truth(msg)
        self.gt[self._k(s.stamp_ns)] = s

    def _on_est(self, msg: JointState) -> None:
        s = itf.decode_estimate(msg)
        self.est[self._k(s.stamp_ns)] = s.state

    def _on_cmd(self, msg: Float64MultiArray) -> None:
        self.cmd.append(itf.decode_effort_command(msg))

    def _on_odom(self, msg: Odometry) -> None:
        s = itf.decode_odometry(msg)
        self.meas[self._k(s.stamp_ns)] = s.state

    def _on_wrench(self, msg: WrenchStamped) -> None:
        w = itf.decode_wrench(msg)
        self.cmd.append((self._k(w.stamp_ns), w.tau_u, w.tau_r))

    def _on_status(self, msg: Float64MultiArray) -> None:
        st = itf.decode_status(msg, system_for(self.model).status_fields)
        self.status[int(round(st["t"] / self.dt))] = st

    def complete(self, n: int) -> bool:
        base = len(self.meas) > n and len(self.status) > n and len(self.cmd) > n
        if self.model == "fjm":
            return base and len(self.gt) > n and len(self.est) > n
        return base


def _max_diff(a: Any, b: Any) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, (a.shape, b.shape)
    return float(np.max(np.abs(a - b))) if a.size else 0.0


def compare_with_offline(rec: SystemRecording, ref: SimResult) -> dict[str, float]:
    """Max |ROS − offline| per signal group; every sample 0..N must be present."""
    n = len(ref["t"]) - 1
    ks = list(range(n + 1))
    for name, got in (("measurement", rec.meas), ("status", rec.status)):
        missing = [k for k in ks if k not in got]
        assert not missing, f"{name}: {len(missing)} samples missing, first {missing[:5]}"
    diffs: dict[str, float] = {}
    if rec.model == "fjm":
        for name, got in (("ground truth", rec.gt), ("estimate", rec.est)):
            missing = [k for k in ks if k not in got]
            assert not missing, f"{name}: {len(missing)} samples missing, first {missing[:5]}"
        x_ref = np.stack([ref[c] for c in FJM_STATE], axis=1)
        diffs["state"] = _max_diff([rec.gt[k].state for k in ks], x_ref)
        diffs["estimate"] = _max_diff(
            [rec.est[k] for k in ks], np.stack([ref[c] for c in FJM_EST], axis=1)
        )
        diffs["measurement"] = _max_diff(
            [(rec.meas[k].y1, rec.meas[k].y3) for k in ks], x_ref[:, [0, 2]]
        )
        cmd = list(rec.cmd)
        while len(cmd) > n + 1 and cmd[0] == cmd[1]:  # start-up re-send answered twice
            cmd.pop(0)
        assert len(cmd) == n + 1, f"{len(cmd)} commands for {n + 1} samples"
        u = ref["u"]
        diffs["effort command"] = _max_diff(cmd, u)
        applied = np.array([rec.meas[k].effort for k in ks])
        gt_applied = np.array([rec.gt[k].effort for k in ks])
        diffs["effort applied"] = max(
            _max_diff(applied, np.r_[0.0, u[:-1]]), _max_diff(gt_applied, np.r_[0.0, u[:-1]])
        )
        diffs["status"] = max(
            _max_diff([rec.status[k][f] for k in ks], ref[f]) for f in ("S", "s1", "s2", "u_raw")
        )
    else:
        diffs["state"] = _max_diff(
            [rec.meas[k] for k in ks], np.stack([ref[c] for c in USV_STATE], axis=1)
        )
        by_k = {k: (tu, tr) for k, tu, tr in rec.cmd}
        missing = [k for k in ks if k not in by_k]
        assert not missing, f"wrench: {len(missing)} samples missing"
        diffs["effort command"] = _max_diff(
            [by_k[k] for k in ks], np.stack([ref["tau_u"], ref["tau_r"]], axis=1)
        )
        diffs["status"] = max(
            _max_diff([rec.status[k][f] for k in ks], ref[f]) for f in ("S1", "S2", "z1e")
        )
    return diffs


# --------------------------------------------------------------------------- processes


class SystemProcesses:
    """Plant, observer (FJM) and controller node processes of one system."""

    def __init__(
        self,
        scenario: str | Path,
        env: dict[str, str],
        logdir: Path,
        files: Sequence[Path],
        ns: str | None = None,
        executor: str | None = None,
        use_config: bool = True,
    ) -> None:
        self.model = load_scenario(scenario_file(scenario)).model
        nodes = (
            ("observer", "controller", "plant") if self.model == "fjm" else ("controller", "plant")
        )
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.logs: dict[str, Path] = {}
        args = ["--ros-args"]
        if use_config:
            args += ["--params-file", str(scenario_file(scenario))]
        for f in files:
            args += ["--params-file", str(f)]
        args += ["-p", "use_sim_time:=true"]
        if ns:
            # Each lock-step system runs on its own sim clock (/<ns>/clock): two plants on
            # one /clock would make every node's sim time jump between the two runs.
            args += ["-r", f"__ns:={ns}", "-r", "/clock:=clock"]
        if executor:
            args += ["-p", f"executor:={executor}"]
        for name in nodes:
            log = logdir / f"{(ns or '').strip('/')}_{name}.log"
            self.logs[name] = log
            with log.open("wb") as fh:
                self.procs[name] = subprocess.Popen(
                    [sys.executable, "-m", f"ums_control.ros.{name}_node", *args],
                    env=env,
                    cwd=str(REPO),
                    stdout=fh,
                    stderr=subprocess.STDOUT,
                )

    def alive(self) -> bool:
        return all(p.poll() is None for n, p in self.procs.items() if n != "plant") and (
            self.procs["plant"].poll() in (None, 0)
        )

    def output(self) -> str:
        parts = []
        for name, log in self.logs.items():
            text = log.read_text(errors="replace").strip().splitlines()
            parts.append(f"--- {name} (rc {self.procs[name].poll()}):\n" + "\n".join(text[-15:]))
        return "\n".join(parts)

    def stop(self) -> dict[str, int]:
        """SIGTERM what still runs, one process at a time; return codes (0: clean).

        One at a time: a participant torn down while another one leaves can hit a
        Fast DDS 2.14 teardown race (see ``ums_control.ros.runner.run_node``).
        """
        codes = {}
        for name, p in self.procs.items():
            if p.poll() is None:
                time.sleep(0.2)  # let the graph settle after the previous exit
                p.send_signal(signal.SIGTERM)
            try:
                codes[name] = p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                codes[name] = p.wait()
        return codes


def run_lockstep_processes(
    h: Harness,
    systems: Sequence[tuple[str | Path, str]],
    duration: float,
    env: dict[str, str],
    tmp: Path,
    executors: Sequence[str | None] | None = None,
) -> tuple[list[SystemRecording], float]:
    """Run lock-step systems [(scenario, namespace)] as processes; record them.

    Returns the recordings and the lock-step throughput [samples/s] of the slowest.
    """
    recs, groups = [], []
    try:
        for i, (scenario, ns) in enumerate(systems):
            sf = load_scenario(scenario_file(scenario))
            meas = itf.TOPIC_JOINT_STATES if sf.model == "fjm" else itf.TOPIC_ODOM
            # History for the whole run: this test's recorder may fall far behind the loop
            # on a loaded machine (a lock-step plant waits for the controller, not for it).
            depth = {"qos_depth": int(round(duration / sf.scenario.run.dt)) + 100}
            plant = {
                "duration": duration,
                "exit_on_done": True,
                "wait_for": ["auto", f"{meas}:2"],
                # the start conditions count this test's readers as the graph sees them;
                # give every writer time to match them too before sample 0 (volatile QoS:
                # a writer not yet matched never resends)
                "wait_settle": 1.0,
                **depth,
            }
            sections = {"plant": plant, "controller": dict(depth)}  # copies: no YAML aliases
            if sf.model == "fjm":
                sections["observer"] = dict(depth)
            tag = f"{i}_{sf.name}"
            if ns:
                files = [namespaced_copy(tmp / f"{tag}.yaml", scenario, sections)]
                use_config = False
            else:
                files = [overrides_file(tmp / f"{tag}.yaml", sections)]
                use_config = True
            rec = SystemRecording(h, sf.model, sf.scenario.run.dt, ns)
            rec.subscribe_loop()
            recs.append(rec)
            ex = executors[i] if executors else None
            groups.append(SystemProcesses(scenario, env, tmp, files, ns, ex, use_config))
        h.spin_until(
            lambda: all(r.loop_matched() for r in recs) or not all(g.alive() for g in groups),
            60.0,
            "the node processes",
        )
        assert all(g.alive() for g in groups), "\n".join(g.output() for g in groups)
        for r in recs:
            r.subscribe_measurement()
        steps = [int(round(duration / r.dt)) for r in recs]  # the systems' rates differ
        h.spin_until(
            lambda: all(r.meas for r in recs) or not all(g.alive() for g in groups),
            60.0,
            "sample 0",
        )
        t0 = time.monotonic()

        def done() -> bool:
            return all(r.complete(n) for r, n in zip(recs, steps))

        try:
            h.spin_until(
                lambda: done() or not all(g.alive() for g in groups),
                120.0,
                "the lock-step run",
            )
        except AssertionError as exc:
            raise AssertionError(f"{exc}\n" + "\n".join(g.output() for g in groups)) from None
        rate = (min(steps) + 1) / (time.monotonic() - t0)
        assert done(), "\n".join(g.output() for g in groups)
        for g in groups:
            assert g.procs["plant"].wait(timeout=20) == 0, g.output()
    finally:
        codes = [g.stop() for g in groups]
    for g, c in zip(groups, codes):
        assert all(v == 0 for v in c.values()), f"exit codes {c}\n{g.output()}"
    return recs, rate


# --------------------------------------------------------------------------- (1) lock-step


@pytest.mark.parametrize(
    "scenario",
    [
        "fjm_pbsmo_pbhsmc",
        "usv_pbhsmc",
        "fjm_changed",
        "usv_changed",
        "fjm_integral",
        "fjm_robust",
        "usv_robust",
    ],
)
def test_lockstep_processes_equal_offline(
    harness: Harness, ros_env: dict[str, str], tmp_path: Path, scenario: str
) -> None:
    """Three node processes in lock-step reproduce the offline simulator bit for bit.

    2 s (docs/design.md §3); ``*_changed``: every section of the file differs from the nodes'
    defaults and from the shipped file (``test/support/_scenarios.py``), so each value must
    reach the nodes; ``fjm_changed`` is the SPR variant with new model, rate, initial
    state and estimate, disturbance, observer and controller gains (saturation σ, an
    effort clamp that acts). ``fjm_integral``: the integral surface (extension,
    docs/design.md §1.5), whose z the controller node keeps (u differs from k_i = 0 from
    sample 29 on). ``fjm_robust``: the disturbance observer and its compensation
    (extension, docs/design.md §1.6), whose (d̂_m, d̂_l) travel in the estimate's effort.
    ``usv_robust``: ILOS guidance of the heading (extension, docs/design.md §2.1), whose
    states the controller node keeps (a node that ignored the guidance: a wrench 973 off
    within the 2 s; both start on the effort clamp).

    Why 2 s is enough: offline, every parameter of these four files set to its default
    (or x1.05 where the file holds the default) changes the run within the first 1.6 s
    if it changes it within 5 s at all; the last to show are ``fjm_pbsmo_pbhsmc``'s φ
    (1.56 s) and ``fjm_changed``'s effort clamp (1.40 s) and φ (1.14 s). 5 s runs took
    ~2.5x as long (at 110 samples/s on a loaded machine, 45 s of loop per FJM file).
    The measurement: docs/notes/test-run-lengths.md.
    """
    duration = 2.0
    path = changed_scenario(tmp_path, scenario) if scenario.endswith("_changed") else None
    (rec,), rate = run_lockstep_processes(
        harness, [(path or scenario, "")], duration, ros_env, tmp_path
    )
    ref = simulate(load_scenario(path or scenario_file(scenario)).scenario, duration=duration)
    diffs = compare_with_offline(rec, ref)
    print(f"{scenario}: {rate:.0f} samples/s, max diff {diffs}")
    assert max(diffs.values()) == 0.0, diffs


# --------------------------------------------------------------------------- (7) composed


@pytest.mark.parametrize(("executor", "fuse"), [("events", False), ("single", False),
                                                ("events", True)])  # fmt: skip
def test_composed_lockstep_equals_offline(
    ros_domain_id: int, tmp_path: Path, executor: str, fuse: bool
) -> None:
    """Plant, observer and controller in this process on one executor equal offline.

    On ``fjm_changed`` (every section differs from the defaults), bit for bit; ``fuse``:
    the estimate handed to the controller by a call (``run --fuse``), the controller
    subscribing no estimate.
    """
    h = Harness(ros_domain_id, executor)
    try:
        duration = 1.0 if executor == "events" else 0.3
        ov = overrides_file(
            tmp_path / "ov.yaml",
            {"plant": {"duration": duration, "wait_for": ["auto", "joint_states:2"]}},
        )
        path = changed_scenario(tmp_path, "fjm_changed")
        sf = load_scenario(path)
        rec = SystemRecording(h, "fjm", sf.scenario.run.dt)
        rec.subscribe_loop()
        rec.subscribe_measurement()
        args = [*node_args(path, ov), "-p", "use_sim_time:=true"]
        nodes = compose(context=h.ctx, cli_args=args, fuse=fuse)
        for n in nodes:
            h.add(n)
        plant = nodes[0]
        subscribed = [s.topic_name for s in nodes[2].subscriptions]
        assert ("/joint_states/estimate" in subscribed) is not fuse
        assert isinstance(plant, PlantNode)
        steps = int(round(duration / sf.scenario.run.dt))
        h.spin_until(lambda: rec.complete(steps) and plant.done, 60.0, "the composed run")
        ref = simulate(sf.scenario, duration=duration)
        diffs = compare_with_offline(rec, ref)
        assert max(diffs.values()) == 0.0, diffs
        assert plant.health.rejected == 0
        assert [n.health.rejected for n in nodes] == [0, 0, 0]
    finally:
        h.close()


# --------------------------------------------------------------------------- (2) bad messages


def _measurement(k: int, dt_ns: int, ref: SimResult) -> JointState:
    msg = JointState()
    u_prev = float(ref["u"][k - 1]) if k > 0 else 0.0
    itf.fill_measurement(msg, k, dt_ns, float(ref["q_m"][k]), float(ref["q_l"][k]), u_prev)
    return msg


def _junk_measurements(k: int, dt_ns: int, ref: SimResult) -> list[JointState]:
    """Invalid variants of sample k (each must be rejected)."""
    out = []
    m = _measurement(k, dt_ns, ref)
    m.position[0] = math.nan
    out.append(m)
    m = _measurement(k, dt_ns, ref)
    m.effort[0] = math.inf
    out.append(m)
    m = _measurement(k, dt_ns, ref)
    m.position = [1.0, 2.0, 3.0]
    out.append(m)
    m = _measurement(k, dt_ns, ref)
    m.name = ["motor", "elbow"]
    out.append(m)
    m = _measurement(k, dt_ns, ref)
    m.name = ["motor"]
    m.position = [0.0]
    m.effort = [0.0]
    out.append(m)
    m = _measurement(k, dt_ns, ref)
    m.name = ["motor", "motor"]
    out.append(m)
    if k >= 2:
        out.append(_measurement(k - 2, dt_ns, ref))  # older than the last sample
    return out


def test_observer_rejects_bad_messages(harness: Harness, tmp_path: Path) -> None:
    """Junk on joint_states is rejected and counted; estimates equal a clean run's."""
    h = harness
    params = namespaced_copy(tmp_path / "p.yaml", "fjm_pbsmo_pbhsmc", {})
    sf = load_scenario(CONFIG / "fjm_pbsmo_pbhsmc.yaml")
    ref = simulate(sf.scenario, duration=0.05)
    dt_ns = itf.period_ns(1.0 / sf.scenario.run.dt)
    est: dict[str, dict[int, tuple[float, ...]]] = {"clean": {}, "junk": {}}
    pubs = {}
    for ns in ("clean", "junk"):
        h.add(
            ObserverNode(
                context=h.ctx, namespace=ns, cli_args=["--ros-args", "--params-file", str(params)]
            )
        )
        pubs[ns] = h.node.create_publisher(JointState, f"/{ns}/joint_states", record_qos())

        def on_est(msg: JointState, ns: str = ns) -> None:
            s = itf.decode_estimate(msg)
            est[ns][itf.index_from_ns(s.stamp_ns, dt_ns)] = s.state

        h.node.create_subscription(JointState, f"/{ns}/joint_states/estimate", on_est, 100)
    h.spin_until(
        lambda: all(p.get_subscription_count() >= 1 for p in pubs.values()), 20.0, "observers"
    )
    obs_clean, obs_junk = h.nodes
    assert isinstance(obs_junk, ObserverNode)
    assert obs_junk.observer.gains == sf.scenario.observer
    n_junk = 0
    n = len(ref["t"]) - 1
    for k in range(n + 1):
        if k % 5 == 3:
            for m in _junk_measurements(k, dt_ns, ref):
                pubs["junk"].publish(m)
                n_junk += 1
        clean = _measurement(k, dt_ns, ref)
        pubs["clean"].publish(clean)
        if k % 7 == 4:  # joints in another order: mapped by name, accepted
            clean.name = ["link", "motor"]
            clean.position = [clean.position[1], clean.position[0]]
            clean.effort = [clean.effort[1], clean.effort[0]]
        pubs["junk"].publish(clean)
        h.spin_until(lambda k=k: k in est["clean"] and k in est["junk"], 10.0, f"estimate {k}")
    assert obs_clean.health.rejected == 0
    assert obs_junk.health.rejected == n_junk
    assert est["junk"] == est["clean"]
    offline = np.stack([ref[c] for c in FJM_EST], axis=1)
    assert _max_diff([est["junk"][k] for k in range(n + 1)], offline) == 0.0
    # The rejection count is on /diagnostics.
    diags: list[DiagnosticArray] = []
    h.node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 100)
    h.spin_for(0.2)

    def reported() -> bool:
        obs_junk.publish_diagnostics()
        h.spin_for(0.05)
        for d in diags:
            for st in d.status:
                if st.name == "/junk/observer":
                    vals = {kv.key: kv.value for kv in st.values}
                    return vals.get("rejected") == str(n_junk)
        return False

    h.spin_until(reported, 10.0, "the rejected count on /diagnostics")


def _estimate_msg(k: int, dt_ns: int, ref: SimResult) -> JointState:
    msg = JointState()
    itf.fill_estimate(msg, k, dt_ns, [float(ref[c][k]) for c in FJM_EST])
    return msg


def _junk_estimates(k: int, dt_ns: int, ref: SimResult) -> list[JointState]:
    out = []
    m = _estimate_msg(k, dt_ns, ref)
    m.velocity[1] = math.nan
    out.append(m)
    m = _estimate_msg(k, dt_ns, ref)
    m.position[0] = -math.inf
    out.append(m)
    m = _estimate_msg(k, dt_ns, ref)
    m.velocity = [0.0]
    out.append(m)
    m = _estimate_msg(k, dt_ns, ref)
    m.name = ["shoulder", "link"]
    out.append(m)
    if k >= 2:
        out.append(_estimate_msg(k - 2, dt_ns, ref))  # older than the last sample used
    return out


def test_controller_rejects_bad_messages(harness: Harness, tmp_path: Path) -> None:
    """Junk on joint_states/estimate is rejected and counted; commands are unchanged."""
    h = harness
    # a long watchdog: a CPU-starved test process must not see zero commands
    params = namespaced_copy(
        tmp_path / "p.yaml", "fjm_smo_hsmc", {"controller": {"watchdog_timeout": 30.0}}
    )
    sf = load_scenario(CONFIG / "fjm_smo_hsmc.yaml")
    ref = simulate(sf.scenario, duration=0.05)
    dt_ns = itf.period_ns(1.0 / sf.scenario.run.dt)
    cmds: dict[str, list[float]] = {"clean": [], "junk": []}
    pubs = {}
    for ns in ("clean", "junk"):
        h.add(
            ControllerNode(
                context=h.ctx, namespace=ns, cli_args=["--ros-args", "--params-file", str(params)]
            )
        )
        pubs[ns] = h.node.create_publisher(
            JointState, f"/{ns}/joint_states/estimate", record_qos()
        )

        def on_cmd(msg: Float64MultiArray, ns: str = ns) -> None:
            cmds[ns].append(itf.decode_effort_command(msg))

        h.node.create_subscription(
            Float64MultiArray, f"/{ns}/effort_controller/commands", on_cmd, 100
        )
    h.spin_until(
        lambda: all(p.get_subscription_count() >= 1 for p in pubs.values()), 20.0, "controllers"
    )
    ctl_clean, ctl_junk = h.nodes
    assert isinstance(ctl_junk, ControllerNode)
    assert ctl_junk.config.scenario.controller.kind == "hsmc"
    n = len(ref["t"]) - 1
    n_junk = 0
    for k in range(n + 1):
        if k % 4 == 1:
            for m in _junk_estimates(k, dt_ns, ref):
                pubs["junk"].publish(m)
                n_junk += 1
        pubs["clean"].publish(_estimate_msg(k, dt_ns, ref))
        pubs["junk"].publish(_estimate_msg(k, dt_ns, ref))
        h.spin_until(
            lambda k=k: len(cmds["clean"]) > k and len(cmds["junk"]) > k, 10.0, f"command {k}"
        )
    h.spin_for(0.05)
    assert ctl_clean.health.rejected == 0
    assert ctl_junk.health.rejected == n_junk
    assert cmds["junk"] == cmds["clean"]
    assert _max_diff(cmds["junk"], ref["u"]) == 0.0


# --------------------------------------------------------------------------- (3) watchdog


def test_watchdog_zero_effort_and_resume(harness: Harness) -> None:
    """No fresh estimate for watchdog_timeout → zero effort; resumes when data returns."""
    h = harness
    sf = load_scenario(CONFIG / "fjm_pbsmo_pbhsmc.yaml")
    ref = simulate(sf.scenario, duration=0.2)
    dt_ns = itf.period_ns(1000.0)
    ctl = h.add(
        ControllerNode(
            context=h.ctx,
            cli_args=node_args("fjm_pbsmo_pbhsmc"),
            parameter_overrides=[Parameter("watchdog_timeout", value=0.5)],
        )
    )
    assert isinstance(ctl, ControllerNode)
    got: list[tuple[float, float]] = []
    h.node.create_subscription(
        Float64MultiArray,
        itf.TOPIC_EFFORT_COMMANDS,
        lambda m: got.append((time.monotonic(), itf.decode_effort_command(m))),
        100,
    )
    pub = h.node.create_publisher(JointState, itf.TOPIC_ESTIMATE, 100)
    h.spin_until(lambda: pub.get_subscription_count() >= 1, 20.0, "the controller")
    # Not armed before the first message: no zero commands while idle.
    h.spin_for(0.5)
    assert got == [] and not ctl.tripped
    for k in range(20):
        pub.publish(_estimate_msg(k, dt_ns, ref))
        h.spin_for(0.01)
    h.spin_until(lambda: len(got) >= 20, 5.0, "20 commands")
    assert _max_diff([u for _, u in got[:20]], ref["u"][:20]) == 0.0
    assert all(u != 0.0 for _, u in got[:20])
    last_input = ctl.health.last_input
    assert last_input is not None
    h.spin_until(lambda: ctl.tripped and len(got) > 21, 5.0, "the watchdog")
    zeros = got[20:]
    assert all(u == 0.0 for _, u in zeros)
    assert zeros[0][0] - last_input >= 0.5 - 1e-3  # not before watchdog_timeout
    assert ctl.health.extra["watchdog_trips"] == 1
    # Data returns: commands resume (computed, not zero) and the watchdog releases.
    n_before = len(got)
    pub.publish(_estimate_msg(20, dt_ns, ref))
    h.spin_until(lambda: len(got) > n_before and got[-1][1] != 0.0, 5.0, "resumed command")
    assert abs(got[-1][1] - ref["u"][20]) == 0.0
    assert not ctl.tripped


def test_watchdog_not_tripped_by_paused_sim_time(harness: Harness) -> None:
    """On sim time, a paused /clock (lock-step loop paused or done) does not trip it."""
    h = harness
    sf = load_scenario(CONFIG / "fjm_pbsmo_pbhsmc.yaml")
    ref = simulate(sf.scenario, duration=0.05)
    dt_ns = itf.period_ns(1000.0)
    ctl = h.add(
        ControllerNode(
            context=h.ctx,
            cli_args=node_args("fjm_pbsmo_pbhsmc"),
            parameter_overrides=[
                Parameter("watchdog_timeout", value=0.1),
                Parameter("use_sim_time", value=True),
            ],
        )
    )
    assert isinstance(ctl, ControllerNode)
    clock_pub = h.node.create_publisher(ClockMsg, "/clock", 10)
    pub = h.node.create_publisher(JointState, itf.TOPIC_ESTIMATE, 100)
    h.spin_until(lambda: pub.get_subscription_count() >= 1, 20.0, "the controller")
    h.spin_until(lambda: clock_pub.get_subscription_count() >= 1, 20.0, "the time source")
    clock = ClockMsg()
    for k in range(10):
        itf.fill_clock(clock, k, dt_ns)
        clock_pub.publish(clock)
        pub.publish(_estimate_msg(k, dt_ns, ref))
        h.spin_for(0.01)
    h.spin_for(0.6)  # > watchdog_timeout of wall time, sim time stays at t_9
    assert not ctl.tripped
    itf.fill_clock(clock, 9 + 500, dt_ns)  # sim time moves on without estimates
    clock_pub.publish(clock)
    h.spin_until(lambda: ctl.tripped, 5.0, "the watchdog on advancing sim time")


def test_watchdog_quiet_after_the_announced_end_of_run(harness: Harness) -> None:
    """On wall time: inputs that stop at the sample ``plant/done`` announces are a finished
    run (no trip, no zero command); inputs that stop anywhere else still trip it."""
    from builtin_interfaces.msg import Time as TimeMsg
    from rclpy.qos import DurabilityPolicy

    h = harness
    sf = load_scenario(CONFIG / "fjm_pbsmo_pbhsmc.yaml")
    ref = simulate(sf.scenario, duration=0.05)
    dt_ns = itf.period_ns(1000.0)
    ctl = h.add(
        ControllerNode(
            context=h.ctx,
            cli_args=node_args("fjm_pbsmo_pbhsmc"),
            parameter_overrides=[Parameter("watchdog_timeout", value=0.1)],
        )
    )
    assert isinstance(ctl, ControllerNode)
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    done_pub = h.node.create_publisher(TimeMsg, itf.TOPIC_RUN_DONE, latched)
    pub = h.node.create_publisher(JointState, itf.TOPIC_ESTIMATE, 100)
    h.spin_until(lambda: pub.get_subscription_count() >= 1, 20.0, "the controller")
    h.spin_until(lambda: done_pub.get_subscription_count() >= 1, 20.0, "the done subscription")
    for k in range(10):
        pub.publish(_estimate_msg(k, dt_ns, ref))
        h.spin_for(0.01)
    h.spin_until(lambda: ctl.last_index == 9, 5.0, "sample 9")
    done = TimeMsg()
    done.sec, done.nanosec = itf.sample_stamp(9, dt_ns)  # the run's last sample was t_9
    done_pub.publish(done)
    h.spin_for(0.6)  # > watchdog_timeout of wall time after the end of the run
    assert not ctl.tripped
    assert ctl.health.extra["watchdog_trips"] == ctl.health.extra["watchdog_zero_commands"] == 0
    for k in range(10, 20):  # the run goes on (duration extended), then its inputs stop
        pub.publish(_estimate_msg(k, dt_ns, ref))
        h.spin_for(0.01)
    h.spin_until(lambda: ctl.tripped, 5.0, "the watchdog after a stop at t_19, not t_9")


def test_finished_lockstep_run_on_wall_time_does_not_trip(
    harness: Harness, tmp_path: Path
) -> None:
    """Issue 10.3: plant, observer, controller as by ``ros2 run`` with a shipped file (no
    use_sim_time) in lock-step: after the run the controller stays quiet."""
    h = harness
    ov = overrides_file(
        tmp_path / "ov.yaml",
        {"plant": {"duration": 0.05, "wait_settle": 0.0}, "controller": {"watchdog_timeout": 0.1}},
    )
    args = node_args("fjm_pbsmo_pbhsmc", ov)
    plant = h.add(PlantNode(context=h.ctx, cli_args=args))
    h.add(ObserverNode(context=h.ctx, cli_args=args))
    ctl = h.add(ControllerNode(context=h.ctx, cli_args=args))
    assert isinstance(plant, PlantNode) and isinstance(ctl, ControllerNode)
    assert not ctl.get_parameter("use_sim_time").value
    h.spin_until(lambda: plant.done, 30.0, "the run")
    trips = ctl.health.extra["watchdog_trips"]  # a CPU-starved loop may trip it mid-run
    h.spin_until(lambda: ctl.last_index == plant.k, 5.0, "the last sample")
    h.spin_for(0.6)  # > watchdog_timeout of wall time after the end of the run
    assert not ctl.tripped
    assert ctl.health.extra["watchdog_trips"] == trips


# --------------------------------------------------------------------------- (4) realtime


def test_realtime_plant_command_timeout(harness: Harness) -> None:
    """Realtime: ZOH of the latest command, zero effort after command_timeout."""
    h = harness
    plant = h.add(
        PlantNode(
            context=h.ctx,
            cli_args=node_args("fjm_pbsmo_pbhsmc"),
            parameter_overrides=[
                Parameter("mode", value="realtime"),
                Parameter("rate", value=200.0),
                Parameter("command_timeout", value=0.1),
                Parameter("wait_settle", value=0.0),
            ],
        )
    )
    assert isinstance(plant, PlantNode) and plant.mode == "realtime"
    effort: list[tuple[float, int, float]] = []
    dt_ns = itf.period_ns(200.0)

    def on_meas(msg: JointState) -> None:
        m = itf.decode_measurement(msg)
        effort.append((time.monotonic(), itf.index_from_ns(m.stamp_ns, dt_ns), m.effort))

    h.node.create_subscription(JointState, itf.TOPIC_JOINT_STATES, on_meas, 1000)
    pub = h.node.create_publisher(Float64MultiArray, itf.TOPIC_EFFORT_COMMANDS, 100)
    h.spin_until(lambda: len(effort) > 10, 10.0, "realtime samples")
    assert all(u == 0.0 for _, _, u in effort)  # no command yet: zero
    cmd = Float64MultiArray()
    itf.fill_effort_command(cmd, 1.5)
    # command every ~5 ms for 0.4 s (and until the effort field shows it)
    t0 = time.monotonic()
    t_last = t0
    while time.monotonic() < t0 + 0.4 or effort[-1][2] != 1.5:
        assert time.monotonic() < t0 + 10.0, "the command never showed in the effort field"
        t_last = time.monotonic()
        pub.publish(cmd)
        h.spin_for(0.005)
    n_stop = len(effort)
    h.spin_until(lambda: len(effort) >= n_stop + 80, 10.0, "0.4 s of samples after the stop")
    after = effort[n_stop:]
    values = [u for _, _, u in after]
    assert set(values) <= {0.0, 1.5}, values
    held = [i for i, u in enumerate(values) if u != 0.0]
    first_final_zero = held[-1] + 1 if held else 0
    # zero effort for good once the command is older than command_timeout ...
    assert len(values) - first_final_zero >= 10, values
    # ... and not before: that sample was published at least command_timeout after the
    # last command was sent (its reception cannot precede either)
    assert after[first_final_zero][0] - t_last >= 0.1 - 0.002
    # zero-order hold in between (unless this process was starved of CPU meanwhile)
    gaps = [b[0] - a[0] for a, b in zip(effort[n_stop - 1 :], after)]
    if max(gaps) < 0.04:
        assert values[0] == 1.5 and first_final_zero > 0, values
    assert plant.health.extra["command_timeouts"] > 0
    # Consecutive samples, stamps on the grid.
    ks = [k for _, k, _ in effort]
    assert ks == list(range(ks[0], ks[0] + len(ks)))
    # A non-finite command is rejected and zero is held.
    pub.publish(cmd)
    h.spin_until(lambda: effort[-1][2] == 1.5, 5.0, "command applied again")
    bad = Float64MultiArray()
    bad.data = [math.nan]
    pub.publish(bad)
    n_bad = len(effort)
    h.spin_until(lambda: len(effort) > n_bad + 5, 5.0, "samples after the NaN command")
    assert effort[-1][2] == 0.0
    assert plant.health.rejected == 1


# --------------------------------------------------------------------------- (5) param set


@pytest.mark.parametrize("executor", ["single", "events"])
def test_param_set_accepted_and_rejected(ros_domain_id: int, executor: str) -> None:
    """``ros2 param set`` via the service: accepted gains act on the next sample."""
    h = Harness(ros_domain_id, executor)
    try:
        sf = load_scenario(CONFIG / "fjm_pbsmo_pbhsmc.yaml")
        scn = sf.scenario
        ref = simulate(scn, duration=0.01)
        dt_ns = itf.period_ns(1000.0)
        ctl = h.add(
            ControllerNode(
                context=h.ctx,
                cli_args=node_args("fjm_pbsmo_pbhsmc"),
                parameter_overrides=[Parameter("watchdog_timeout", value=30.0)],
            )
        )
        got: list[float] = []
        h.node.create_subscription(
            Float64MultiArray,
            itf.TOPIC_EFFORT_COMMANDS,
            lambda m: got.append(itf.decode_effort_command(m)),
            100,
        )
        pub = h.node.create_publisher(JointState, itf.TOPIC_ESTIMATE, 100)
        client = h.node.create_client(SetParameters, "/controller/set_parameters")
        h.spin_until(lambda: client.service_is_ready(), 20.0, "the parameter service")
        h.spin_until(lambda: pub.get_subscription_count() >= 1, 20.0, "the controller")

        def set_params(**values: Any) -> Any:
            req = SetParameters.Request()
            req.parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
            fut = client.call_async(req)
            h.spin_until(fut.done, 10.0, "set_parameters")
            return fut.result().results

        def command(k: int) -> float:
            n = len(got)
            pub.publish(_estimate_msg(k, dt_ns, ref))
            h.spin_until(lambda: len(got) > n, 10.0, f"command {k}")
            return got[-1]

        xh = lambda k: tuple(float(ref[c][k]) for c in FJM_EST)  # noqa: E731
        assert command(0) == ref["u"][0]
        (res,) = set_params(k1=3.0)
        assert res.successful, res.reason
        g3 = dataclasses.replace(scn.controller, k1=3.0)
        assert ctl.get_parameter("k1").value == 3.0
        u1 = command(1)
        assert u1 == fjm_control(xh(1), 1 * 0.001, g3, scn.params).u
        assert u1 != ref["u"][1]  # the old gains would give another torque
        # Rejected: negative gain, zero gain (schema: > 0), read-only, wrong length.
        for bad in ({"k1": -1.0}, {"k2": 0.0}, {"type": "hsmc"}, {"c": [1.0]}):
            (res,) = set_params(**bad)
            assert not res.successful and res.reason, bad
        (res,) = set_params(k1=-1.0)
        assert res.reason == "/controller: controller.k1: must be > 0, got -1"  # as the README
        (res,) = set_params(k2=0.0)
        assert "must be > 0" in res.reason
        assert ctl.get_parameter("k1").value == 3.0
        assert command(2) == fjm_control(xh(2), 2 * 0.001, g3, scn.params).u
    finally:
        h.close()


# --------------------------------------------------------------------------- (6) namespaces


def test_two_namespaced_systems_side_by_side(
    harness: Harness, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """/a, /b, /c run different scenarios at once; each equals its own offline run.

    All three files differ from the defaults in every section (``/**/<node>`` keys),
    at three sample rates (800, 500, 500 Hz): bit for bit, no cross-talk.
    """
    h = harness
    stray: list[Any] = []
    for cls, topic in (
        (JointState, "/joint_states"),
        (Float64MultiArray, "/effort_controller/commands"),
        (Odometry, "/odom"),
    ):
        h.node.create_subscription(cls, topic, stray.append, 10)
    duration = 1.0
    names = ("fjm_hsmc_changed", "fjm_changed", "usv_changed")
    files = [changed_scenario(tmp_path, name) for name in names]
    recs, _ = run_lockstep_processes(
        h,
        list(zip(files, ("/a", "/b", "/c"))),
        duration,
        ros_env,
        tmp_path,
        executors=["single", "events", "events"],
    )
    for rec, path in zip(recs, files):
        ref = simulate(load_scenario(path).scenario, duration=duration)
        diffs = compare_with_offline(rec, ref)
        assert max(diffs.values()) == 0.0, (path.name, diffs)
    assert stray == []
    # The two FJM runs differ (so the comparison above cannot pass by cross-talk).
    assert _max_diff(recs[0].est[400], recs[1].est[250]) > 1e-6


# --------------------------------------------------------------------------- process CLI


def test_config_error_exits_2_with_one_line(ros_env: dict[str, str], tmp_path: Path) -> None:
    """An invalid value in a parameter file: exit code 2, one line, no traceback."""
    bad = overrides_file(tmp_path / "bad.yaml", {"controller": {"k2": -1.0}})
    p = subprocess.run(
        [sys.executable, "-m", "ums_control.ros.controller_node", *node_args("fjm_smo_hsmc", bad)],
        env=ros_env,
        cwd=str(REPO),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 2, p.stderr
    err = [line for line in p.stderr.splitlines() if "error" in line]
    assert len(err) == 1 and "k2" in err[0], p.stderr
    assert "Traceback" not in p.stderr
    p = subprocess.run(
        [sys.executable, "-m", "ums_control.ros.observer_node", *node_args("usv_pbhsmc")],
        env=ros_env,
        cwd=str(REPO),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 2 and "no observer" in p.stderr and "Traceback" not in p.stderr


# --------------------------------------------------------------------------- interface


def test_interface_round_trips_rclpy_and_rosbags_messages() -> None:
    """fill_* / decode_* agree on rclpy and rosbags messages; stamps are exact."""
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    js_cls = ts.types[itf.MSG_JOINT_STATE]
    hdr, tm = ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]
    empty = np.array([], dtype=np.float64)

    def bag_js() -> Any:
        return js_cls(
            header=hdr(stamp=tm(sec=0, nanosec=0), frame_id=""),
            name=[],
            position=empty,
            velocity=empty,
            effort=empty,
        )

    dt_ns = itf.period_ns(1000.0)
    k = 123_456_789  # t = 123456.789 s: float accumulation would drift, integers do not
    for msg in (JointState(), bag_js()):
        itf.fill_measurement(msg, k, dt_ns, 0.1, -0.2, 0.3)
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (123456, 789_000_000)
        m = itf.decode_measurement(msg)
        assert itf.index_from_ns(m.stamp_ns, dt_ns) == k
        assert (m.y1, m.y3, m.effort) == (0.1, -0.2, 0.3)
        assert all(type(v) is float for v in (m.y1, m.y3, m.effort))
    bag = bag_js()
    itf.fill_ground_truth(bag, 7, dt_ns, (1.0, 2.0, 3.0, 4.0), 5.0)
    raw = ts.serialize_cdr(bag, itf.MSG_JOINT_STATE)
    back = itf.decode_ground_truth(ts.deserialize_cdr(raw, itf.MSG_JOINT_STATE))
    assert back.state == (1.0, 2.0, 3.0, 4.0) and back.effort == 5.0
    # Reordered joint names are mapped by name; unknown ones rejected.
    msg = JointState(name=["link", "motor"], position=[3.0, 1.0], velocity=[4.0, 2.0])
    assert itf.decode_estimate(msg).state == (1.0, 2.0, 3.0, 4.0)
    for names in (["link", "elbow"], ["motor"], ["motor", "link", "extra"]):
        with pytest.raises(itf.MessageRejected):
            itf.decode_estimate(JointState(name=names, position=[0.0] * len(names)))
    # USV: yaw round trip, wrench, status layout.
    od = Odometry()
    itf.fill_odometry(od, 3, dt_ns, (1.0, 2.0, 0.7, 0.1, -0.2, 0.05))
    s = itf.decode_odometry(od)
    assert s.state == (1.0, 2.0, 0.7, 0.1, -0.2, 0.05)  # lossless, heading included
    for psi in np.random.default_rng(0).uniform(-math.pi, math.pi, 2000):
        q = itf.yaw_quaternion(float(psi))
        assert itf.quaternion_yaw(*q) == psi and abs(math.hypot(*q) - 1.0) < 1e-15
    assert od.header.frame_id == "odom" and od.child_frame_id == "base_link"
    od.pose.pose.orientation.w = 2.0
    with pytest.raises(itf.MessageRejected):
        itf.decode_odometry(od)
    assert abs(itf.unwrap_angle(-math.pi + 0.01, math.pi - 0.01) - (math.pi + 0.01)) < 1e-12
    w = WrenchStamped()
    itf.fill_wrench(w, 9, dt_ns, 10.0, -3.0)
    assert itf.decode_wrench(w) == (9 * dt_ns, 10.0, -3.0)
    w.wrench.force.y = math.nan
    with pytest.raises(itf.MessageRejected):
        itf.decode_wrench(w)
    from std_msgs.msg import MultiArrayDimension

    st = Float64MultiArray()
    vals = tuple(float(i) for i in range(len(itf.USV_STATUS_FIELDS)))
    itf.fill_status(st, itf.USV_STATUS_FIELDS, vals, MultiArrayDimension)
    assert st.layout.dim[0].label == ",".join(itf.USV_STATUS_FIELDS)
    assert tuple(itf.decode_status(st, itf.USV_STATUS_FIELDS).values()) == vals
    for bad_cmd in ([], [1.0, 2.0], [math.inf]):
        with pytest.raises(itf.MessageRejected):
            itf.decode_effort_command(Float64MultiArray(data=bad_cmd))


def test_parameters_declared_from_schema(harness: Harness, tmp_path: Path) -> None:
    """Schema parameters with descriptors; YAML integers accepted where floats are due."""
    from ums_control.params import specs_for

    h = harness
    ov = overrides_file(
        tmp_path / "ints.yaml", {"plant": {"duration": 2, "initial_state": [0, 0, 1, 0]}}
    )
    plant = h.add(PlantNode(context=h.ctx, cli_args=node_args("fjm_smo_hsmc", ov)))
    assert isinstance(plant, PlantNode)
    assert plant.steps == 2000 and plant.plant.state == (0.0, 0.0, 1.0, 0.0)
    assert plant.get_parameter("duration").type_ == Parameter.Type.DOUBLE
    assert plant.qos.depth == 1000 and plant.qos.reliability == ReliabilityPolicy.RELIABLE
    assert set(specs_for("fjm", "plant")) <= set(plant._parameters)
    for name in ("model", "mode", "rate", "disturbance"):
        assert plant.describe_parameter(name).read_only, name
    d = plant.describe_parameter("duration")
    assert not d.read_only and "duration" in d.description
    # bounds as text: an rclpy range would answer `param set` before the schema's reason
    assert not d.floating_point_range and "> 0" in d.additional_constraints
    ctl = h.add(ControllerNode(context=h.ctx, cli_args=node_args("fjm_smo_hsmc")))
    assert ctl.describe_parameter("type").read_only
    assert ctl.describe_parameter("k1").additional_constraints == "> 0"
    assert ctl.get_parameter("type").value == "hsmc"
    assert not ctl.has_parameter("eta")  # observer gains belong to the observer


def test_lockstep_resend_when_the_controller_starts_late(harness: Harness, tmp_path: Path) -> None:
    """Sample 0 is re-published until the loop answers; the run still equals offline."""
    h = harness
    duration = 0.2
    ov = overrides_file(
        tmp_path / "ov.yaml",
        {
            "plant": {
                "duration": duration,
                "wait_for": ["joint_states:2"],  # do not wait for the controller
                "wait_settle": 0.0,
                "lockstep_resend": 0.3,
            }
        },
    )
    sf = load_scenario(CONFIG / "fjm_pbsmo_pbhsmc.yaml")
    rec = SystemRecording(h, "fjm", sf.scenario.run.dt)
    rec.subscribe_loop()
    rec.subscribe_measurement()
    # on sim time: the watchdog must not trip while the loop waits for the controller
    args = [*node_args("fjm_pbsmo_pbhsmc", ov), "-p", "use_sim_time:=true"]
    plant = h.add(PlantNode(context=h.ctx, cli_args=args))
    h.add(ObserverNode(context=h.ctx, cli_args=args))
    assert isinstance(plant, PlantNode)
    h.spin_until(lambda: plant.health.extra["resends"] >= 2, 10.0, "two re-sends")
    assert plant.k == 0 and plant.waiting
    h.add(ControllerNode(context=h.ctx, cli_args=args))
    steps = int(round(duration / sf.scenario.run.dt))
    h.spin_until(lambda: rec.complete(steps) and plant.done, 30.0, "the run")
    diffs = compare_with_offline(rec, simulate(sf.scenario, duration=duration))
    assert max(diffs.values()) == 0.0, diffs
    assert plant.health.extra["unexpected_commands"] == 0
    assert h.nodes[2].health.extra["watchdog_trips"] == 0


def test_composed_process_main(ros_env: dict[str, str], tmp_path: Path) -> None:
    """``python -m ums_control.ros.runner``: the whole system in one process, exit 0."""
    ov = overrides_file(tmp_path / "ov.yaml", {"plant": {"duration": 0.1, "exit_on_done": True}})
    p = subprocess.run(
        [sys.executable, "-m", "ums_control.ros.runner", *node_args("usv_pbhsmc", ov)],
        env=ros_env,
        cwd=str(REPO),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr
    assert "run done: samples 0..100" in p.stderr
