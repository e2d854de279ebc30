"""A plant that is not ours: a robot-like FJM or a vessel-like USV, for the §7.1 tests.

Written apart from ``ums_control`` on purpose: it imports nothing of the package.
Its dynamics are written out below from the paper (Eq. 48 for the FJM, Eq. 50 for
the USV) and integrated in wall-clock time with its own RK4; it publishes the way a
robot's drivers do (docs/design.md §7.1), not the way our plant_node does:

* FJM, like a ros2_control robot with joint_state_broadcaster and an effort
  forward_command_controller named ``effort_controller``: ``joint_states`` stamped
  with the wall clock at about ``--rate`` Hz (timer jitter included), joints
  ``link``, ``motor`` and an extra ``gripper`` in that order, velocities present,
  the effort field holding the torque applied over the last interval for the motor
  and NaN for the unactuated link (``--effort present``), or no effort field at all
  (``--effort absent``); commands from ``effort_controller/commands``.
* USV, like a localisation node: ``odom`` stamped with the wall clock at ``--rate``
  Hz; commands from ``cmd_wrench``.
* ``--qos best_effort``: the measurements go out best effort, as a driver or simulator
  bridge on the sensor-data QoS publishes them (default ``reliable``).
* ``--drop P`` of the samples are not published (seeded), and one ``--pause`` of
  that many seconds without publishing starts at ``--pause-at`` (the physics goes on).
* ``--clock wall`` (default): stamps and physics follow the wall clock, as on a robot;
  ``--clock sim``: like a simulator, the plant's own time advances by a jittered
  period (±20 %) per timer tick, stamps come from it (from 0), and a stalled plant
  process stalls its physics too.
* ``--scale NAME=FACTOR`` (repeatable): the plant's physical parameter NAME (FJM: L, I, m,
  K, B_m, J, g; USV: m11 .. d33) times FACTOR, a plant that differs from the model our
  nodes are given (``--scale m=0.8 --scale K=1.2``).

At the end it writes a JSON summary (``--out``): samples published, commands
received, non-finite commands, the largest |command| received (FJM: |u|; USV: the largest
of |τu|, |τr|), each command's delay after the last publication (p50, p99, max [ms]), the
longest interval between ticks [ms], the plant's parameters, and the tracking error against
the paper's reference evaluated at t − t0, t0 = the first published stamp (FJM: e3 RMS over
the window; USV: RMS of the position error |p − p_d| over the window).

Usage: ``python test/support/foreign_plant.py --model fjm --duration 15 --out r.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sys
import time

import rclpy
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

# Table 1 (FJM) and Sec. 5.2 (USV) of the paper.
FJM = {"L": 1.0, "I": 2.0, "m": 2.0, "K": 10.0, "B_m": 0.5, "J": 0.5, "g": 9.81}
USV = {"m11": 200.0, "m22": 250.0, "m33": 80.0, "d11": 70.0, "d22": 100.0, "d33": 50.0}
MAX_STEP = 0.0005  # longest RK4 step of the physics [s]


def fjm_rhs(x: list[float], u: float) -> list[float]:
    """Eq. 48: motor (q_m, dq_m), link (q_l, dq_l) coupled by the spring K."""
    p = FJM
    q1, w1, q2, w2 = x
    acc_m = (p["K"] * (q2 - q1) - p["B_m"] * w1 + u) / p["J"]
    acc_l = (p["K"] * (q1 - q2) - p["m"] * p["g"] * p["L"] * math.sin(q2)) / p["I"]
    return [w1, acc_m, w2, acc_l]


def usv_rhs(s: list[float], tau: tuple[float, float]) -> list[float]:
    """Eq. 50: kinematics in the earth frame, surge/sway/yaw dynamics; τ = (τu, τr)."""
    p = USV
    x, y, psi, u, v, r = s
    tau_u, tau_r = tau
    return [
        u * math.cos(psi) - v * math.sin(psi),
        u * math.sin(psi) + v * math.cos(psi),
        r,
        (p["m22"] * v * r - p["d11"] * u + tau_u) / p["m11"],
        (-p["m11"] * u * r - p["d22"] * v) / p["m22"],
        ((p["m11"] - p["m22"]) * u * v - p["d33"] * r + tau_r) / p["m33"],
    ]


def rk4(f, x: list[float], u, h: float) -> list[float]:
    k1 = f(x, u)
    k2 = f([a + 0.5 * h * b for a, b in zip(x, k1)], u)
    k3 = f([a + 0.5 * h * b for a, b in zip(x, k2)], u)
    k4 = f([a + h * b for a, b in zip(x, k3)], u)
    return [a + h / 6.0 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4)]


def link_reference(t: float) -> float:
    """The paper's link reference x3d = 0.5 sin t + sin 0.5t [rad]."""
    return 0.5 * math.sin(t) + math.sin(0.5 * t)


class ForeignPlant:
    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.node = rclpy.create_node("foreign_plant")
        self.rng = random.Random(args.seed)
        self.fjm = args.model == "fjm"
        out_qos = QoSProfile(
            depth=100,
            reliability=ReliabilityPolicy.BEST_EFFORT
            if args.qos == "best_effort"
            else ReliabilityPolicy.RELIABLE,
        )
        if self.fjm:
            self.state = [0.0, 0.0, 0.0, 0.0]
            self.command: object = 0.0
            self.pub = self.node.create_publisher(JointState, "joint_states", out_qos)
            self.node.create_subscription(
                Float64MultiArray, "effort_controller/commands", self._on_effort, 100
            )
            self.watch = ("joint_states", "effort_controller/commands")
        else:
            self.state = [2.0, 0.0, 0.0, 0.0, 0.0, 0.0]
            self.command = (0.0, 0.0)
            self.pub = self.node.create_publisher(Odometry, "odom", out_qos)
            self.node.create_subscription(WrenchStamped, "cmd_wrench", self._on_wrench, 100)
            self.watch = ("odom", "cmd_wrench")
        self.published = 0
        self.commands = 0
        self.nonfinite = 0
        self.peak_command = 0.0
        self.published_at: float | None = None  # time.monotonic() of the last publication
        self.latencies: list[float] = []
        self.t0_ns: int | None = None
        self.last_ns: int | None = None
        self.log: list[tuple[float, list[float]]] = []
        self.done = False
        self.diverged = False
        self.sim_ns: int | None = None

    # --- commands
    def _on_effort(self, msg: Float64MultiArray) -> None:
        self.commands += 1
        self._arrived()
        u = float(msg.data[0]) if len(msg.data) == 1 else math.nan
        if math.isfinite(u):
            self.command = u
            self.peak_command = max(self.peak_command, abs(u))
        else:
            self.nonfinite += 1

    def _on_wrench(self, msg: WrenchStamped) -> None:
        self.commands += 1
        self._arrived()
        tau = (float(msg.wrench.force.x), float(msg.wrench.torque.z))
        if all(math.isfinite(v) for v in tau):
            self.command = tau
            self.peak_command = max(self.peak_command, *(abs(v) for v in tau))
        else:
            self.nonfinite += 1

    def _arrived(self) -> None:
        """A command's delay after the last publication [s] (the loop's latency when it
        answers that measurement; less when it answers an older one)."""
        if self.published_at is not None:
            self.latencies.append(time.monotonic() - self.published_at)

    # --- physics
    def _integrate(self, now_ns: int) -> None:
        if self.last_ns is None:
            self.last_ns = now_ns
            return
        span = (now_ns - self.last_ns) * 1e-9
        self.last_ns = now_ns
        if span <= 0.0:
            return
        n = max(1, math.ceil(span / MAX_STEP))
        f = fjm_rhs if self.fjm else usv_rhs
        try:
            for _ in range(n):
                state = rk4(f, self.state, self.command, span / n)
                if not all(math.isfinite(v) and abs(v) < 1e12 for v in state):
                    raise OverflowError
                self.state = state
        except (OverflowError, ValueError):  # the loop went unstable: freeze, report
            self.diverged = True

    def _publish(self, now_ns: int) -> None:
        sec, nsec = divmod(now_ns, 1_000_000_000)
        if self.fjm:
            q1, w1, q2, w2 = self.state
            m = JointState()
            m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
            m.name = ["link", "motor", "gripper"]
            m.position = [q2, q1, 0.0]
            m.velocity = [w2, w1, 0.0]
            if self.args.effort == "present":
                m.effort = [math.nan, float(self.command), 0.0]
        else:
            x, y, psi, u, v, r = self.state
            m = Odometry()
            m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
            m.header.frame_id, m.child_frame_id = "odom", "base_link"
            m.pose.pose.position.x, m.pose.pose.position.y = x, y
            m.pose.pose.orientation.z = math.sin(psi / 2.0)
            m.pose.pose.orientation.w = math.cos(psi / 2.0)
            m.twist.twist.linear.x, m.twist.twist.linear.y = u, v
            m.twist.twist.angular.z = r
        self.pub.publish(m)
        self.published_at = time.monotonic()
        self.published += 1

    def _now_ns(self) -> int:
        if self.args.clock == "wall":
            return int(self.node.get_clock().now().nanoseconds)
        if self.sim_ns is None:
            self.sim_ns = 0
        else:
            self.sim_ns += int(1e9 / self.args.rate * self.rng.uniform(0.8, 1.2))
        return self.sim_ns

    def tick(self) -> None:
        now_ns = self._now_ns()
        self._integrate(now_ns)
        if self.t0_ns is None:
            self.t0_ns = now_ns
        t = (now_ns - self.t0_ns) * 1e-9
        self.log.append((t, list(self.state)))
        if t >= self.args.duration:
            self.done = True
            return
        a = self.args
        paused = a.pause > 0.0 and a.pause_at <= t < a.pause_at + a.pause
        if t > 0.0 and (paused or self.rng.random() < a.drop):
            return
        self._publish(now_ns)

    def connected(self) -> bool:
        """Our nodes are up: someone reads the measurements and publishes commands."""
        meas, cmd = self.watch
        readers = self.args.measurement_readers
        ok = self.node.count_subscribers(meas) >= readers and self.node.count_publishers(cmd) >= 1
        if self.fjm:  # and the observer's estimate reaches the controller
            est = "joint_states/estimate"
            ok = ok and self.node.count_subscribers(est) >= 1
        return ok

    def summary(self) -> dict[str, object]:
        lo, hi = self.args.window
        errors = []
        for t, s in self.log:
            if lo <= t <= hi:
                if self.fjm:
                    errors.append(s[2] - link_reference(t))
                else:
                    errors.append(math.hypot(s[0] - t, s[1] - t))
        rms = math.sqrt(sum(e * e for e in errors) / len(errors)) if errors else math.nan
        lat = sorted(self.latencies)
        pick = (lambda q: lat[min(len(lat) - 1, int(q * len(lat)))] * 1e3) if lat else None
        intervals = sorted(b[0] - a[0] for a, b in zip(self.log, self.log[1:]))
        return {
            "published": self.published,
            "commands": self.commands,
            "nonfinite_commands": self.nonfinite,
            "peak_command": self.peak_command,
            "command_delay_ms": {
                q: pick(p) if pick else math.nan
                for q, p in (("p50", 0.5), ("p99", 0.99), ("max", 1.0))
            },
            "max_interval_ms": intervals[-1] * 1e3 if intervals else math.nan,
            "parameters": dict(FJM if self.fjm else USV),
            "ticks": len(self.log),
            "rate_hz": len(self.log) / self.log[-1][0] if self.log and self.log[-1][0] else 0.0,
            "error_rms": rms,
            "window": [lo, hi],
            "final_state": self.state,
            "diverged": self.diverged,
        }


def apply_scales(ap: argparse.ArgumentParser, model: str, scales: list[str]) -> None:
    """``NAME=FACTOR`` each: the plant's parameter NAME times FACTOR (a usage error otherwise)."""
    params = FJM if model == "fjm" else USV
    for item in scales:
        name, sep, text = item.partition("=")
        if not sep or name not in params:
            ap.error(f"--scale {item}: want NAME=FACTOR, NAME one of {', '.join(params)}")
        try:
            factor = float(text)
        except ValueError:
            factor = math.nan
        if not (math.isfinite(factor) and factor > 0.0):
            ap.error(f"--scale {item}: FACTOR must be a positive number")
        params[name] *= factor


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", choices=("fjm", "usv"), default="fjm")
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--duration", type=float, default=15.0)
    ap.add_argument("--effort", choices=("present", "absent"), default="present")
    ap.add_argument("--qos", choices=("reliable", "best_effort"), default="reliable")
    ap.add_argument("--drop", type=float, default=0.1)
    ap.add_argument("--pause", type=float, default=0.2)
    ap.add_argument("--pause-at", type=float, default=8.0)
    ap.add_argument("--window", type=float, nargs=2, default=(5.0, 15.0))
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--clock", choices=("wall", "sim"), default="wall")
    ap.add_argument("--connect-timeout", type=float, default=30.0)
    ap.add_argument(
        "--measurement-readers", type=int, default=1,
        help="start once the measurements have this many subscribers (a test's client too)",
    )  # fmt: skip
    ap.add_argument(
        "--scale", action="append", default=[], metavar="NAME=FACTOR",
        help="the plant's parameter NAME times FACTOR (repeatable): a model error",
    )  # fmt: skip
    ap.add_argument("--out", required=True)
    ap.add_argument("--log", help="also write t and the state at every tick to this CSV file")
    args = ap.parse_args(argv)
    apply_scales(ap, args.model, args.scale)
    rclpy.init()
    plant = ForeignPlant(args)
    ex = SingleThreadedExecutor()
    ex.add_node(plant.node)
    deadline = time.monotonic() + args.connect_timeout
    while not plant.connected():
        ex.spin_once(timeout_sec=0.05)
        if time.monotonic() > deadline:
            print("foreign_plant: the observer/controller never connected", file=sys.stderr)
            return 3
    time.sleep(0.5)  # let the remaining matches settle
    plant.node.create_timer(1.0 / args.rate, plant.tick)
    while not plant.done:
        ex.spin_once(timeout_sec=0.1)
    ended = time.time()  # wall clock, as the nodes' log stamps: after it, nothing is published
    with open(args.out, "w") as fh:
        start = None if plant.t0_ns is None else plant.t0_ns / 1e9  # the log's t = 0
        json.dump({**plant.summary(), "ended_wall": ended, "start_stamp": start}, fh)
    if args.log:
        with open(args.log, "w") as fh:
            for t, state in plant.log:
                fh.write(",".join(f"{v:.9g}" for v in (t, *state)) + "\n")
    plant.node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
