"""The bare ring of the ROS benchmarks: the transport floor of the lock-step pipeline.

Three bare rclpy processes with the same message types and sizes as the loop
(JointState → JointState → Float64MultiArray → back, one message in flight, no
control mathematics); :func:`_ring` is its round trips per second over a fixed wall
window, with the EventsExecutor or the SingleThreadedExecutor (:mod:`.lockstep`
compares the pipeline with it).
"""

from __future__ import annotations

import subprocess
import sys
from typing import Any

from .children import _env, _kill, _last_json

_RING = r"""
import json, sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy, DurabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

role, kind, window, life = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
rclpy.init()
node = rclpy.create_node("ring_" + role)
qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                 depth=10, durability=DurabilityPolicy.VOLATILE)
if kind == "events":
    from rclpy.experimental import EventsExecutor
    ex = EventsExecutor()
else:
    from rclpy.executors import SingleThreadedExecutor
    ex = SingleThreadedExecutor()
names = ["motor", "link"]
state = {"seq": 0, "n": 0, "t0": None, "sent": 0.0, "done": False}

if role == "a":
    pub = node.create_publisher(JointState, "ring/joint_states", qos)
    msg = JointState()
    msg.name = names

    def send():
        s = state["seq"]
        msg.header.stamp.sec = s // 1000
        msg.header.stamp.nanosec = (s % 1000) * 1000000
        msg.position = [0.1 * s, 0.2]
        msg.effort = [0.3, 0.0]
        state["sent"] = time.monotonic()
        pub.publish(msg)

    def on_cmd(m):
        if int(m.data[0]) != state["seq"] or state["done"]:
            return
        now = time.monotonic()
        if state["t0"] is None:
            state["t0"] = now
        else:
            state["n"] += 1
        if now - state["t0"] >= window:
            state["done"] = True
            state["t1"] = now
            return
        state["seq"] += 1
        send()

    sub = node.create_subscription(Float64MultiArray, "ring/commands", on_cmd, qos)
elif role == "b":
    pub = node.create_publisher(JointState, "ring/estimate", qos)
    out = JointState()
    out.name = names

    def on_js(m):
        out.header.stamp = m.header.stamp
        out.position = [m.position[0], m.position[1]]
        out.velocity = [0.0, 0.0]
        pub.publish(out)

    sub = node.create_subscription(JointState, "ring/joint_states", on_js, qos)
else:
    pub = node.create_publisher(Float64MultiArray, "ring/commands", qos)
    out = Float64MultiArray()

    def on_est(m):
        out.data = [float(m.header.stamp.sec * 1000 + m.header.stamp.nanosec // 1000000)]
        pub.publish(out)

    sub = node.create_subscription(JointState, "ring/estimate", on_est, qos)

ex.add_node(node)
start = time.monotonic()
ready = None
while time.monotonic() - start < life:
    ex.spin_once(timeout_sec=0.05)
    if role != "a":
        continue
    if state["done"]:
        break
    now = time.monotonic()
    if ready is None:
        if pub.get_subscription_count() >= 1 and sub.get_publisher_count() >= 1:
            ready = now
        continue
    if state["t0"] is None and now - ready > 1.0 and now - state["sent"] > 1.0:
        state["seq"] += 1  # first message (or a lost one during discovery): a new seq
        send()
if role == "a":
    t1 = state.get("t1")
    secs = (t1 - state["t0"]) if (t1 is not None and state["t0"] is not None) else 0.0
    print(json.dumps({"round_trips": state["n"], "seconds": secs}), flush=True)
"""


def _ring(kind: str, window: float, domain_id: int) -> float:
    """Round trips per second of the bare three-process ring."""
    env = _env(domain_id)
    life = window + 40.0
    procs: list[subprocess.Popen[Any]] = []
    try:
        for role in ("c", "b"):
            procs.append(
                subprocess.Popen(
                    [sys.executable, "-c", _RING, role, kind, str(window), str(life)],
                    env=env,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
            )
        a = subprocess.Popen(
            [sys.executable, "-c", _RING, "a", kind, str(window), str(life)],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        procs.append(a)
        out, err = a.communicate(timeout=life + 10.0)
        res = _last_json(out + "\n" + err)
        if res["seconds"] <= 0.0:
            raise RuntimeError("the ring never closed (no round trip)")
        return float(res["round_trips"]) / float(res["seconds"])
    finally:
        _kill(procs)
