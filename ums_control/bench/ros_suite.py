"""The ROS part of ``ums-control benchmark``, every part in one run (docs/benchmarks.md).

:func:`ros_benchmarks` runs the parts of :data:`.parts.ROS_PARTS` in order, each in its
own ``ROS_DOMAIN_ID`` (:mod:`.ros`): start-up to sample 0 (:mod:`.startup`), the bare
ring (:func:`.lockstep.ring_part`), the lock-step pipeline and its breakdown
(:func:`.lockstep.pipeline_part`), real time at 1 kHz on the default scheduler and
with SCHED_FIFO (:func:`.ros.measure_realtime`), composed mode
(:func:`.lockstep.composed_part`).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from .lockstep import composed_part, pipeline_part, ring_part
from .parts import PartStatus, run_part
from .ros import FIFO_PRIORITY, FULL, QUICK, SCENARIO, _domains, _realtime, _startup


def ros_benchmarks(
    quick: bool = False, status: dict[str, PartStatus] | None = None
) -> dict[str, float | int | str]:
    """ROS 2 figures (module docstring), every part of :data:`.parts.ROS_PARTS` through
    :func:`.parts.run_part` (``status`` gets what each produced); failures become
    ``*_error`` entries. ``quick``: :data:`QUICK` sizes (seconds per part)."""
    sizes = QUICK if quick else FULL
    status = {} if status is None else status
    out: dict[str, Any] = {
        "ros_scenario": SCENARIO,
        "ros_loadavg_1min_at_start": round(os.getloadavg()[0], 2),
    }
    work = Path(tempfile.mkdtemp(prefix="ums_ros_bench_"))
    try:
        doms = _domains(7)
        steps: list[tuple[str, Any]] = [
            ("startup", lambda: _startup(out, sizes, doms[6], work)),
            ("ring", lambda: ring_part(out, sizes, doms[:2])),
            ("lockstep", lambda: pipeline_part(out, sizes, doms[2], work)),
            ("realtime", lambda: _realtime(out, sizes, doms[3], work)),
            ("realtime_fifo", lambda: _realtime(out, sizes, doms[5], work, FIFO_PRIORITY)),
            ("composed", lambda: composed_part(out, sizes, doms[4], work)),
        ]
        for name, fn in steps:
            run_part(name, out, status, fn)
        out["ros_loadavg_1min_at_end"] = round(os.getloadavg()[0], 2)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return {k: (float(v) if isinstance(v, np.floating) else v) for k, v in out.items()}


__all__ = ["ros_benchmarks"]
