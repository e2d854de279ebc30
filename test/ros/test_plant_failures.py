"""The plant node when the simulation diverges or real time is not held (issue 23, items 2, 3).

* A state that no command, not even zero effort, advances to a finite state stops the
  plant with one ERROR line (time, sample, state, "diverged"), level ERROR on
  ``/diagnostics`` and exit code 1, in realtime (the fallback zero step used to raise
  out of the timer callback: a traceback, ``[FATAL]``) and in lock-step (the plant used
  to wait for ever for a command it could accept); as a process: exit 1, no traceback.
* The realtime plant's ticks: the deadline misses of the last second set the level
  (WARN above 1 %, ERROR above 10 %) and the achieved rate is reported; fed with
  synthetic tick times, so the test does not depend on the machine's speed.

In-process tests drive the node's tick directly (no spinning), on a private context.
"""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from _inprocess import ros_context
from _repo import REPO

from ums_control.ros.timing import DeadlineWindow

CONFIG = REPO / "config"


# --------------------------------------------------------------------------- the window


@pytest.mark.parametrize(
    ("misses", "level"),
    [(0, "OK"), (10, "OK"), (11, "WARN"), (100, "WARN"), (101, "ERROR"), (1000, "ERROR")],
)
def test_window_levels_at_the_thresholds(misses: int, level: str) -> None:
    """1000 samples in the last second: > 1 % missed is WARN, > 10 % ERROR."""
    w = DeadlineWindow(1000.0)
    for i in range(3000):  # 2 s on time, then the last second with the misses at its end
        w.add(97.0 + (i + 1) * 1e-3, i >= 3000 - misses, 0.0)
    rep = w.report(100.0)
    assert (rep.samples, rep.misses, rep.level) == (1000, misses, level)
    assert rep.rate_hz == pytest.approx(1000.0)
    assert ("not real time" in rep.message) == (level != "OK")


def test_window_rate_totals_and_silence() -> None:
    """The achieved rate over the run, the worst latency, and no sample at all = ERROR."""
    w = DeadlineWindow(1000.0)
    for i in range(401):  # 400 Hz where 1000 Hz is due: every tick is 1.5 periods late
        w.add(10.0 + i / 400.0, i > 0, 1.5e-3 if i else 0.0)
    assert w.achieved_rate() == pytest.approx(400.0)
    assert (w.samples, w.misses) == (401, 400)
    assert w.worst_latency == pytest.approx(1.5e-3)
    rep = w.report(11.0)
    assert rep.level == "ERROR" and rep.rate_hz == pytest.approx(400.0, rel=0.01)
    assert "400 Hz of 1000 Hz" in rep.message
    silent = w.report(13.0)
    assert (silent.samples, silent.level) == (0, "ERROR")
    assert "no sample in the last 1 s" in silent.message


# --------------------------------------------------------------------------- the node

rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402

from ums_control.ros.plant_node import PlantNode  # noqa: E402
from ums_control.ros.runner import diagnostic_level, nodes_exit_code  # noqa: E402


@pytest.fixture()
def ctx(ros_domain_id: int) -> Iterator[Any]:
    with ros_context(ros_domain_id) as c:
        yield c


def _plant(ctx: Any, tmp_path: Path, scenario: str, plant: dict[str, Any]) -> PlantNode:
    ov = tmp_path / "ov.yaml"
    ov.write_text(yaml.safe_dump({"plant": {"ros__parameters": plant}}))
    args = ["--ros-args", "--params-file", str(CONFIG / f"{scenario}.yaml")]
    return PlantNode(context=ctx, cli_args=[*args, "--params-file", str(ov)])


def _diagnostics(ctx: Any, node: PlantNode) -> list[Any]:
    """What ``node`` publishes on /diagnostics while it publishes once more."""
    from rclpy.executors import SingleThreadedExecutor

    probe = rclpy.create_node(f"diag_probe_{id(node):x}", context=ctx)
    seen: list[Any] = []
    probe.create_subscription(DiagnosticArray, "/diagnostics", seen.append, 10)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(probe)
    try:
        end = time.monotonic() + 10.0
        while not seen and time.monotonic() < end:
            node.publish_diagnostics()
            ex.spin_once(timeout_sec=0.05)
    finally:
        ex.shutdown(timeout_sec=1.0)
        probe.destroy_node()
    return [s for m in seen for s in m.status if s.name == node.get_fully_qualified_name()]


def test_realtime_plant_that_diverges_stops_with_one_error_line(ctx: Any, tmp_path: Path) -> None:
    """The zero-effort fallback step diverges too: no exception out of the tick, one
    ERROR (time, state, "diverged"), /diagnostics ERROR, exit code 1, ticks stop."""
    node = _plant(ctx, tmp_path, "usv_pbhsmc", {"mode": "realtime", "duration": 1.0})
    try:
        node.started = True
        node.k = 7
        huge = (0.0, 0.0, 0.0, 1e200, 1e200, 1e200)  # no RK4 step from here is finite
        node.plant.state = huge
        node._realtime_command((3.0, 0.5), None)
        node._tick()  # raised MessageRejected out of the timer callback before
        assert node.diverged and node.failure == node.diverged
        assert "diverged at t = 0.007000 s (sample 7)" in node.diverged
        assert "1e+200" in node.diverged and "[3.0, 0.5]" in node.diverged
        assert node.exit_requested and node.exit_code == 1
        assert nodes_exit_code([node]) == 1
        assert node.plant.state == huge and node.k == 7  # x_k kept, nothing advanced
        published = node.health.samples
        node._tick()
        assert node.health.samples == published  # no more samples once diverged
        (status,) = _diagnostics(ctx, node)[-1:]
        assert int.from_bytes(status.level, "little") == diagnostic_level("ERROR")
        assert "diverged" in status.message
        values = {kv.key: kv.value for kv in status.values}
        assert values["state"] == "diverged"
    finally:
        node.destroy_node()


def test_lockstep_plant_that_diverges_stops(ctx: Any, tmp_path: Path) -> None:
    """Lock-step: a command rejected from a state that zero effort cannot advance either
    is a divergence (the plant waited for ever for an acceptable command before)."""
    node = _plant(ctx, tmp_path, "fjm_pbsmo_pbhsmc", {"mode": "lockstep", "duration": 1.0})
    try:
        node.started = node.waiting = True
        node.k = 3
        node.plant.state = (0.0, 0.0, 0.0, 0.0)
        assert node._step((1e308,)) is False  # a finite but absurd command: rejected only
        assert not node.diverged and node.exit_code == 0 and node.waiting
        node.plant.state = (1e308, 1e308, -1e308, -1e308)
        assert node._step((1.0,)) is False
        assert "diverged at t = 0.003000 s (sample 3)" in node.diverged
        assert node.exit_requested and node.exit_code == 1 and not node.waiting
    finally:
        node.destroy_node()


def test_a_diverging_plant_process_exits_1_without_traceback(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    """``ums-plant-node`` whose state diverges: one ERROR line, exit status 1, no FATAL."""
    ov = tmp_path / "ov.yaml"
    plant = {
        "mode": "realtime",
        "duration": 2.0,
        "initial_state": [0.0, 0.0, 0.0, 1e200, 1e200, 1e200],
    }
    ov.write_text(yaml.safe_dump({"plant": {"ros__parameters": plant}}))
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "ums_control.ros.plant_node",
            "--ros-args",
            "--params-file",
            str(CONFIG / "usv_pbhsmc.yaml"),
            "--params-file",
            str(ov),
        ],
        env=ros_env,
        cwd=str(REPO),
        capture_output=True,
        text=True,
        timeout=60,
    )
    out = p.stdout + p.stderr
    assert p.returncode == 1, out
    errors = [ln for ln in out.splitlines() if "[ERROR]" in ln]
    assert len(errors) == 1 and "diverged at t = 0.000000 s (sample 0)" in errors[0], out
    assert "Traceback" not in out and "FATAL" not in out, out


def test_realtime_plant_reports_missed_deadlines(ctx: Any, tmp_path: Path) -> None:
    """Ticks at 400 Hz where 1000 Hz is due: level ERROR, the achieved rate and the
    misses in the values; ticks on time: OK; 5 % late: WARN."""
    node = _plant(ctx, tmp_path, "usv_pbhsmc", {"mode": "realtime", "duration": 10.0})
    try:
        node.started = True
        assert node.diagnostic_level() == (diagnostic_level("OK"), "running")  # no tick yet
        now = time.monotonic()

        def tick_at(times: list[float]) -> None:
            for t in times:
                node._note_tick(t)
                node.k += 1

        node._last_tick = now - 3.0
        tick_at([now - 3.0 + i * 1e-3 for i in range(1, 1001)])  # on time, 1 s ago
        level, message = node.diagnostic_level()
        assert level == diagnostic_level("ERROR")  # nothing in the last second
        assert "no sample in the last 1 s" in message
        tick_at([now - 1.0 + i * 1e-3 for i in range(1, 1001)])  # on time, the last second
        assert node.diagnostic_level() == (diagnostic_level("OK"), "running")
        node.timing = DeadlineWindow(1000.0)
        node._last_tick = now - 1.0
        late = {i for i in range(0, 1000, 20)}  # 5 %: 1 tick in 20 comes 2 periods late
        times, t = [], now - 1.0
        for i in range(1000):
            t += 2e-3 if i in late else 1e-3
            times.append(t)
        shift = times[-1] - now
        tick_at([x - shift for x in times])
        level, message = node.diagnostic_level()
        assert level == diagnostic_level("WARN"), message
        node.timing = DeadlineWindow(1000.0)
        node._last_tick = now - 1.0
        misses_before = node.health.deadline_misses
        tick_at([now - 1.0 + i / 400.0 for i in range(1, 401)])
        assert node.health.deadline_misses - misses_before == 400
        level, message = node.diagnostic_level()
        assert level == diagnostic_level("ERROR"), message
        assert "missed their deadline (100.0 %)" in message and "of 1000 Hz" in message
        values = node.diagnostic_values()
        assert float(values["achieved_rate_hz"]) == pytest.approx(400.0, rel=1e-6)
        assert float(values["worst_latency_ms"]) == pytest.approx(1.5, rel=1e-6)
        assert values["deadline_misses_last_1s"] == values["ticks_last_1s"] > 350
        node.done = True  # once done: the verdict over the whole run
        level, message = node.diagnostic_level()
        assert level == diagnostic_level("ERROR") and message.startswith("run done; not real")
    finally:
        node.destroy_node()
