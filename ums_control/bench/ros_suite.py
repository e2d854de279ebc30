"""The ROS part of ``ums-control benchmark``, every part in one run (docs/benchmarks.md).

:func:`ros_benchmarks` runs the parts of :data:`.parts.ROS_PARTS` in order, each in its
own ``ROS_DOMAIN_ID`` (:mod:`.ros`): start-up to sample 0 (:mod:`.startup`), the bare
ring (:func:`.lockstep.ring_part`), the lock-step pipeline and its breakdown
(:func:`.lockstep.pipeline_part`), observer and controller fused
(:func:`.lockstep.fused_part`), real time at 1 kHz on the default scheduler, with
SCHED_FIFO (:func:`.ros.measure_realtime`) and with the default scheduler's options
(:func:`.ros.realtime_options`), composed mode (:func:`.lockstep.composed_part`).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from .children import _domains
from .lockstep import composed_part, fused_part, pipeline_part, ring_part
from .parts import PartStatus, run_part
from .ros import FIFO_PRIORITY, FULL, QUICK, SCENARIO, _realtime, _startup, realtime_options


def ros_benchmarks(
    quick: bool = False, status: dict[str, PartStatus] | None = None
) -> dict[str, float | int | str]:
    """ROS 2 figures (module docstring), every part of :data:`.parts.ROS_PARTS` through
    :func:`.parts.run_part` (``status`` gets what each produced); failures become
    ``*_error`` entries.

    ``quick``: :data:`.ros.QUICK` sizes, and the parts run :data:`QUICK_CONCURRENCY` at a
    time (their own domains and files; the figures, never comparable with ``--quick``,
    are then those of a machine the parts share): most of a tiny part's wall time is its
    processes starting and discovering each other, which overlap.
    """
    sizes = QUICK if quick else FULL
    status = {} if status is None else status
    out: dict[str, Any] = {
        "ros_scenario": SCENARIO,
        "ros_loadavg_1min_at_start": round(os.getloadavg()[0], 2),
    }
    work = Path(tempfile.mkdtemp(prefix="ums_ros_bench_"))
    try:
        doms = _domains(10)
        steps: list[tuple[str, Callable[[dict[str, Any]], None]]] = [
            ("startup", lambda o: _startup(o, sizes, doms[6], work)),
            ("ring", lambda o: ring_part(o, sizes, doms[:2])),
            ("lockstep", lambda o: pipeline_part(o, sizes, doms[2], work)),
            ("fused", lambda o: fused_part(o, sizes, doms[7], work)),
            ("realtime", lambda o: _realtime(o, sizes, doms[3], work)),
            ("realtime_fifo", lambda o: _realtime(o, sizes, doms[5], work, FIFO_PRIORITY)),
            ("realtime_options", lambda o: realtime_options(o, sizes, doms[8:10], work)),
            ("composed", lambda o: composed_part(o, sizes, doms[4], work)),
        ]
        if quick:
            _warm_imports()
            with ThreadPoolExecutor(max_workers=QUICK_CONCURRENCY) as pool:
                done = [pool.submit(_one_part, name, fn, dict(out)) for name, fn in steps]
                results = [f.result() for f in done]
        else:  # one after the other; a part sees the figures before it (the ring's floor)
            results = []
            for name, fn in steps:
                results.append(_one_part(name, fn, out))
                out.update(results[-1][0])
        for (new, st), (name, _fn) in zip(results, steps):
            out.update(new)
            status[name] = st
        out["ros_loadavg_1min_at_end"] = round(os.getloadavg()[0], 2)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return {k: (float(v) if isinstance(v, np.floating) else v) for k, v in out.items()}


QUICK_CONCURRENCY = 3
"""ROS parts running at once with ``--quick``."""


def _one_part(
    name: str, fn: Callable[[dict[str, Any]], None], base: dict[str, Any]
) -> tuple[dict[str, Any], PartStatus]:
    """Part ``name`` on a copy of ``base``: its new figures and its status."""
    o = dict(base)
    st: dict[str, PartStatus] = {}
    run_part(name, o, st, lambda: fn(o))
    return {k: v for k, v in o.items() if k not in base}, st[name]


def _warm_imports() -> None:
    """Import what the parts import lazily before the threads start: a module loaded (a
    shared library opened) in one thread while another forks a node process could leave
    the loader's lock held in the child."""
    import psutil  # noqa: F401

    from ..bag import read_messages  # noqa: F401
    from ..bag.signals import signals_from_bag  # noqa: F401
    from ..ros.loop_profile import read_profiles  # noqa: F401
    from ..system.launcher import run_system  # noqa: F401
    from ..system.nodes import prepare_run  # noqa: F401
    from .startup import startup_benchmark  # noqa: F401
