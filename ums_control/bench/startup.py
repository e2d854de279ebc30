"""Start-up figures of ``ums-control benchmark``: from the launcher's start to sample 0.

:func:`startup_benchmark` runs the lock-step ``fjm_pbsmo_pbhsmc`` system a few times
through :func:`ums_control.system.launcher.run_system` (0.2 s of simulated time, every
node a process, localhost discovery, its own ``ROS_DOMAIN_ID``) and reads the time of
three events from the node logs (the ROS log stamp of each line, wall clock):

* **nodes configured**: the last node's first log line (each node logs once it has
  imported rclpy and ums_control, created its participant and configured itself);
* **recorder ready**: the recorder's "all publishers matched" (DDS discovery done);
* **sample 0**: the plant's "starting at sample 0" (its ``wait_for`` held and its
  ``wait_settle`` passed).

Each is measured from the call of :func:`run_system`; the figures are the medians over
the runs. Printed by the caller, never asserted. No rclpy import here (the nodes are
processes).
"""

from __future__ import annotations

import os
import re
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

SCENARIO = "fjm_pbsmo_pbhsmc"
LOG_FORMAT = "[{severity}] [{time}] [{name}]: {message}"
"""``RCUTILS_CONSOLE_OUTPUT_FORMAT`` of the measured runs (the stamps read back)."""
_LINE = re.compile(r"^\[(?:DEBUG|INFO|WARN|ERROR|FATAL)\] \[(\d+(?:\.\d+)?)\] \[[^\]]*\]: (.*)$")
EVENTS = {
    "recorder_ready": ("recorder", "all publishers matched"),
    "sample0": ("plant", "starting at sample 0"),
}
"""Figure → (node log, start of its message)."""


def log_events(log_dir: Path) -> dict[str, float]:
    """Wall-clock stamps [s since the epoch] of the start-up events in a run's node logs.

    ``nodes_configured`` is the latest first log line over the node logs, the others
    are :data:`EVENTS`; a figure whose line is missing is left out.
    """
    out: dict[str, float] = {}
    firsts: list[float] = []
    for log in sorted(Path(log_dir).glob("*.log")):
        first = True
        for line in log.read_text(encoding="utf-8", errors="replace").splitlines():
            m = _LINE.match(line.strip())
            if m is None:
                continue
            stamp, message = float(m.group(1)), m.group(2)
            if first:
                firsts.append(stamp)
                first = False
            for key, (node, text) in EVENTS.items():
                if log.stem == node and message.startswith(text) and key not in out:
                    out[key] = stamp
    if firsts:
        out["nodes_configured"] = max(firsts)
    return out


def one_startup(work: Path, domain_id: int, tag: str) -> dict[str, float]:
    """One short lock-step run: seconds from :func:`run_system` to each start-up event."""
    from ..system.launcher import child_env, run_system

    env = child_env(domain_id)
    env["RCUTILS_CONSOLE_OUTPUT_FORMAT"] = LOG_FORMAT
    t0 = time.time()
    res = run_system(
        SCENARIO,
        mode="lockstep",
        duration=0.2,
        bag=work / f"bag_startup_{tag}",
        domain_id=domain_id,
        progress=False,
        verbose=False,
        keep_logs=True,
        env=env,
        work_parent=work,
    )
    if res.exit_code != 0 or res.log_dir is None:
        raise RuntimeError(f"start-up run failed: {res.message}")
    events = log_events(res.log_dir)
    if "sample0" not in events:
        raise RuntimeError(f"no 'starting at sample 0' in the plant's log ({res.log_dir})")
    out = {k: round(v - t0, 3) for k, v in events.items()}
    out["wall_s"] = round(res.wall_time, 3)
    return out


def startup_benchmark(domain_id: int, runs: int = 3, work: Path | None = None) -> dict[str, Any]:
    """Medians of :func:`one_startup` over ``runs`` runs (``startup_*`` figures)."""
    base = Path(tempfile.mkdtemp(prefix="ums_startup_")) if work is None else Path(work)
    base.mkdir(parents=True, exist_ok=True)
    per_run = [one_startup(base, domain_id, str(i)) for i in range(runs)]
    out: dict[str, Any] = {
        "startup_runs": runs,
        "startup_loadavg_1min": round(os.getloadavg()[0], 2),
    }
    for key in ("nodes_configured", "recorder_ready", "sample0"):
        values = [r[key] for r in per_run if key in r]
        if values:
            out[f"startup_{key}_median_s"] = round(statistics.median(values), 2)
    out["startup_sample0_all_s"] = " ".join(f"{r['sample0']:.2f}" for r in per_run)
    return out


if __name__ == "__main__":  # pragma: no cover - hand-run: python -m ums_control.bench.startup
    import json
    import shutil

    from ..system.launcher import free_domain_id  # not .ros, which imports this module

    tmp = Path(tempfile.mkdtemp(prefix="ums_startup_"))
    try:
        print(json.dumps(startup_benchmark(free_domain_id(), runs=5, work=tmp), indent=1))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
