"""The loop profile (``$UMS_LOOP_PROFILE``): what it counts, what it leaves out.

Pure Python (no rclpy): a stand-in publisher and callbacks that sleep or spin for
known times.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from ums_control.ros import loop_profile as lp


class _Pub:
    def __init__(self) -> None:
        self.sent: list[Any] = []

    def publish(self, msg: Any) -> None:
        time.sleep(0.002)  # 2 ms off-CPU inside the write
        self.sent.append(msg)


def _spin(seconds: float) -> None:
    end = time.thread_time() + seconds
    while time.thread_time() < end:
        pass


def test_callbacks_and_publishes_are_counted_and_split(tmp_path: Path) -> None:
    prof = lp.LoopProfile(tmp_path)
    pub = _Pub()
    prof.publisher("plant", "joint_states", pub)

    def on_cmd(msg: Any) -> None:
        _spin(0.003)  # 3 ms of "our code" on the CPU
        pub.publish(msg)

    cb = prof.callback("plant", "effort_controller/commands", on_cmd)
    for k in range(lp.CPU_EVERY + 1):
        cb(k)
    pub.publish("outside")  # a timer's publish: not in a callback
    assert pub.sent[: lp.CPU_EVERY + 1] == list(range(lp.CPU_EVERY + 1))  # messages unchanged
    n = lp.CPU_EVERY + 1
    count, wall, pub_wall, cpu_n, cpu = prof.callbacks["plant effort_controller/commands"]
    assert count == n and cpu_n == 2  # calls 0 and CPU_EVERY read the CPU clock
    assert pub_wall >= n * 2_000_000  # the publishes made in the callbacks
    assert wall - pub_wall >= n * 3_000_000  # our code: at least the spin
    assert cpu >= 2 * 3_000_000 and cpu < 2 * 3_000_000 + 2 * 1_500_000  # no 2 ms sleep
    pcount, pwall, pcpu_n, _pcpu, in_cb = prof.publishes["plant joint_states"]
    assert pcount == n + 1 and in_cb == n and pcpu_n == 2
    assert pwall >= (n + 1) * 2_000_000


def test_waits_are_left_out_of_the_callback_and_the_span(tmp_path: Path) -> None:
    prof = lp.LoopProfile(tmp_path)

    def finishing(msg: Any) -> None:
        token = prof.pause()
        time.sleep(0.05)  # e.g. await_acks at the end of the run
        prof.resume(token)

    cb = prof.callback("plant", "cmd", finishing)
    cb(0)
    cb(1)
    _count, wall, *_ = prof.callbacks["plant cmd"]
    assert wall < 20_000_000  # two 50 ms waits, none counted
    d = prof.as_dict()
    assert d["excluded_wall_ns"] >= 100_000_000
    assert 0 <= d["span_wall_ns"] < 20_000_000


def test_dump_and_read_back(tmp_path: Path) -> None:
    prof = lp.LoopProfile(tmp_path / "p")
    prof.nodes.append("observer")
    cb = prof.callback("observer", "joint_states", lambda m: None)
    for k in range(3 * lp.CPU_EVERY):
        cb(k)
    path = prof.dump()
    (back,) = lp.read_profiles(tmp_path / "p")
    assert path.name.endswith(".json") and back["nodes"] == ["observer"]
    assert back["callbacks"]["observer joint_states"][0] == 3 * lp.CPU_EVERY
    assert back["cpu_window_wall_ns"] > 0 and back["cpu_window_thread_ns"] >= 0


def test_off_without_the_variable(monkeypatch: Any) -> None:
    monkeypatch.delenv(lp.ENV, raising=False)
    assert lp._from_environment() is None
    monkeypatch.setenv(lp.ENV, "/tmp/somewhere")
    prof = lp._from_environment()
    assert prof is not None and prof.directory == Path("/tmp/somewhere")
