"""The disturbance-observer file against a plant we did not write (issue 24 item 7).

``config/fjm_robust.yaml`` (docs/design.md §1.6) through our observer and controller node
processes against ``test/support/foreign_plant.py`` with its m ×0.8 and K ×1.2
(``--scale m=0.8 --scale K=1.2``; our nodes keep the nominal m = 2 kg, K = 10 N·m/rad):
``joint_states`` at about 1 kHz (the rate the other foreign-FJM tests use) stamped with
the wall clock, none lost and no pause (test_foreign_plant has those: here the model
error alone), a 12 s run. From the robot's own record (t and its state per tick) against
the paper's reference x3d = 0.5 sin t + sin 0.5t at t − t0, the metrics of
docs/design.md §4: settling in the 2 % band of max|x3d| (not settled if later than
T − 5 s), overshoot of q_l, and the largest |u| the robot received. Issue 24's targets:
settling ≤ 1.5 s, overshoot ≤ 0.5 %, peak |u| ≤ 25 N·m. 12 s, because over [0, 12] s x3d
reaches both of its extremes (±1.299 rad), so the overshoot is the one of a 30 s run.

The second case is the mutation: the same run with the paper's file
(``fjm_pbsmo_pbhsmc``, no disturbance observer) misses the targets.
The robot-side choice of the other foreign-plant tests: a watchdog of 0.3 s.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _repo import SUPPORT

pytest.importorskip("rclpy")

from _procs import child_env, start_nodes, stop_processes  # noqa: E402
from _scenarios import tuned  # noqa: E402

from ums_control.core.metrics import SETTLING_BAND, settling_time  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.realtime]

FOREIGN = SUPPORT / "foreign_plant.py"
DURATION = 12.0
SCALES = ("m=0.8", "K=1.2")
SETTLING_TARGET = 1.5  # [s]
OVERSHOOT_TARGET = 0.5  # [%]
EFFORT_TARGET = 25.0  # [N m]


def run_robot(
    tmp_path: Path, scenario: str, extra: tuple[str, ...] = ()
) -> tuple[dict[str, Any], np.ndarray]:
    """Our observer and controller processes with ``scenario`` and the foreign FJM with
    m ×0.8, K ×1.2; returns the robot's summary and its record (t, q_m, dq_m, q_l, dq_l)."""
    env = child_env(tmp_path)
    params = str(tuned(tmp_path, scenario, {"controller": {"watchdog_timeout": 0.3}}))
    procs, logs = start_nodes(("observer", "controller"), params, env, tmp_path)
    out, log = tmp_path / "summary.json", tmp_path / "robot.csv"
    scales = [a for s in SCALES for a in ("--scale", s)]
    try:
        plant = subprocess.run(
            [sys.executable, str(FOREIGN), "--model", "fjm", "--duration", str(DURATION),
             "--drop", "0", "--pause", "0", "--window", "0", str(DURATION), *scales, *extra,
             "--out", str(out), "--log", str(log)],
            env=env, capture_output=True, text=True, timeout=180,
        )  # fmt: skip
    finally:
        stop_processes(procs)
    text = "\n".join(v.read_text(errors="replace") for v in logs.values())
    assert plant.returncode == 0, plant.stderr + text
    return json.loads(out.read_text()), np.loadtxt(log, delimiter=",")


def link_metrics(robot: np.ndarray) -> tuple[float | None, float]:
    """Settling time [s] (None: not settled) and overshoot [%] of q_l against the paper's
    x3d at the robot's own tick times, as docs/design.md §4 defines them."""
    t, q_l = robot[:, 0], robot[:, 3]
    x3d = 0.5 * np.sin(t) + np.sin(0.5 * t)
    amp = float(np.max(np.abs(x3d)))
    over = max(0.0, q_l.max() - x3d.max(), x3d.min() - q_l.min())
    return settling_time(t, q_l - x3d, SETTLING_BAND * amp), 100.0 * over / amp


def measure(
    tmp_path: Path, scenario: str, clock: str = "wall"
) -> tuple[dict[str, Any], float | None, float, bool]:
    summary, robot = run_robot(tmp_path, scenario, ("--clock", clock))
    settle, over = link_metrics(robot)
    t, x3d = robot[:, 0], 0.5 * np.sin(robot[:, 0]) + np.sin(0.5 * robot[:, 0])
    late = float(np.max(np.abs(robot[:, 3] - x3d)[t >= SETTLING_TARGET]))
    band = SETTLING_BAND * float(np.max(np.abs(x3d)))
    peak = summary["peak_command"]
    met = (
        settle is not None
        and settle <= SETTLING_TARGET
        and over <= OVERSHOOT_TARGET
        and peak <= EFFORT_TARGET
    )
    print(
        f"{scenario} vs foreign FJM {' '.join(SCALES)}, {clock} clock, "
        f"{summary['rate_hz']:.0f} Hz: "
        f"settling {settle} s (max |e3| after {SETTLING_TARGET:g} s: {late:.3g} rad, band "
        f"{band:.3g} rad), overshoot {over:.4g} %, peak |u| {peak:.4g} N m, "
        f"e3 RMS [0, {DURATION:g}] s {summary['error_rms']:.4g} rad; longest interval "
        f"{summary['max_interval_ms']:.3g} ms, command delay {summary['command_delay_ms']} ms; "
        f"targets met: {met}; "
        f"{summary}"
    )
    assert summary["parameters"]["m"] == pytest.approx(1.6), summary
    assert summary["parameters"]["K"] == pytest.approx(12.0), summary
    assert summary["nonfinite_commands"] == 0 and not summary["diverged"], summary
    assert all(math.isfinite(v) for v in robot.ravel())
    return summary, settle, over, met


# Not reliably met on this 2-core machine (2026-12-24): before the nodes followed the measured
# interval (design §7.1) wall clock 0 of 6 runs at load 6-11, sim clock 3 of 6; since, wall
# clock 16 of 20 at load 3.7-7.2 and 0 of 5 at load 9-13, sim clock 4 of 5 (docs/robots.md,
# docs/reliability.md); the targets are not loosened.
@pytest.mark.known_defect
@pytest.mark.parametrize("clock", ["wall", "sim"])
def test_robust_file_meets_the_targets_on_a_foreign_plant_with_model_error(
    tmp_path: Path, clock: str
) -> None:
    """fjm_robust: settling ≤ 1.5 s, overshoot ≤ 0.5 %, peak |u| ≤ 25 N·m; with the
    robot's wall clock, and with its simulated clock (``--clock sim``: 1 ms ± 20 % of the
    plant's own time per tick, so a stalled process does not stretch its intervals)."""
    summary, settle, over, _ = measure(tmp_path, "fjm_robust", clock)
    assert settle is not None and settle <= SETTLING_TARGET, (settle, summary)
    assert over <= OVERSHOOT_TARGET, (over, summary)
    assert summary["peak_command"] <= EFFORT_TARGET, summary


def test_papers_file_misses_the_targets_on_the_same_plant(tmp_path: Path) -> None:
    """The mutation: fjm_pbsmo_pbhsmc (no disturbance observer) on the same robot misses
    at least one target, so the first case measures what the extension buys."""
    _, _, _, met = measure(tmp_path, "fjm_pbsmo_pbhsmc")
    assert not met
