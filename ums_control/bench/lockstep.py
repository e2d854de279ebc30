"""The lock-step figures of ``ums-control benchmark``: pipeline, composed mode, breakdown.

* :func:`pipeline_part` — the bare three-process rclpy ring (the transport floor, with
  the EventsExecutor and the SingleThreadedExecutor), the lock-step pipeline of three
  node processes and the recorder (``ums-control run``; samples per second: the growth
  of the recorder's ``/joint_states`` count between the first and the last status-file
  observation that changed), and a second, profiled run of the same pipeline
  (``$UMS_LOOP_PROFILE``, :mod:`ums_control.ros.loop_profile`) whose breakdown per
  sample (:mod:`.breakdown`, keys ``pipeline_*``) says where the time goes;
* :func:`composed_part` — the three nodes in one process: bare, without a recorder
  (:func:`ums_control.ros.compose.compose` on one EventsExecutor, samples per second
  from the plant's start to its end), then ``ums-control run --compose`` (the
  recorder in its own process, the same bag), unprofiled for its rate beside the
  pipeline's and profiled for its breakdown (keys ``composed_*``);
* :func:`fused_part` — observer and controller fused (``ums-control run --fuse``: two
  node processes and the recorder, two hops per sample), unprofiled beside the pipeline
  and the ring, profiled for its breakdown (keys ``fused_*``), and composed and fused
  (bare, and ``run --compose --fuse``; keys ``composed_fused_*``, ``compose_fuse_run_*``).

The profiled runs' own rates are reported too (``*_profiled_samples_per_s``): the
instrumentation costs a few clock reads per callback and publish. With ``--quick``
(:data:`.ros.QUICK`) only the profiled runs are made.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from .breakdown import breakdown, breakdown_text
from .children import _env, _kill, _last_json
from .ring import _ring
from .ros import SCENARIO, Sizes, _bag_samples, _Poll, _run

_COMPOSED = r"""
import json, sys, time
import rclpy
from ums_control.ros.compose import compose
from ums_control.ros.command_line import remember_arguments
from ums_control.ros.runner import make_executor

params, kind, life = sys.argv[1], sys.argv[2], float(sys.argv[3])
fuse = sys.argv[4] == "fuse"
ros_args = ["composed", "--ros-args", "--params-file", params]
rclpy.init(args=ros_args)
remember_arguments(rclpy.utilities.get_default_context(), ros_args)  # the nodes read them
nodes = compose(fuse=fuse)
ex = make_executor(kind)
for n in nodes:
    ex.add_node(n)
plant = nodes[0]
t0 = None
t_end = None
start = time.monotonic()
while time.monotonic() - start < life:
    ex.spin_once(timeout_sec=0.05)
    if t0 is None and plant.started:
        t0 = time.perf_counter()
    if plant.done or plant.exit_requested:
        t_end = time.perf_counter()
        break
res = {"samples": int(plant.health.samples), "k": int(plant.k), "dt": float(plant.dt),
       "done": bool(plant.done)}
if t0 is not None and t_end is not None:
    res["loop_wall_s"] = t_end - t0
print(json.dumps(res), flush=True)
for n in nodes:
    n.destroy_node()
"""


def _rate_run(
    out: dict[str, Any],
    key: str,
    duration: float,
    dom: int,
    work: Path,
    compose: bool,
    fuse: bool = False,
) -> float | None:
    """An unprofiled lock-step run through the launcher: samples per second, bag samples."""
    poll = _Poll(False)
    t0 = time.monotonic()
    res = _run("lockstep", duration, dom, work, poll, tag=key, compose=compose, fuse=fuse)
    out[f"{key}_bag_samples"] = _bag_samples(res)
    out[f"{key}_total_wall_s"] = round(time.monotonic() - t0, 2)
    rate = poll.rate()
    if rate is not None:
        out[f"{key}_samples_per_s_recorder_count_over_wall"] = round(rate, 1)
    return rate


def profiled_run(
    label: str,
    duration: float,
    dom: int,
    work: Path,
    compose: bool = False,
    fuse: bool = False,
) -> dict[str, Any]:
    """A lock-step run with ``$UMS_LOOP_PROFILE`` set: :func:`.breakdown.breakdown` figures.

    The recorder's CPU over the loop's span (psutil, scaled from the running part the
    launcher's polls saw) is added as ``<label>_cpu_recorder_us``.
    """
    from ..ros.loop_profile import ENV, read_profiles

    pdir = work / f"profile_{label}"
    env = dict(os.environ)
    env[ENV] = str(pdir)
    poll = _Poll(True)
    res = _run("lockstep", duration, dom, work, poll, tag=f"profiled_{label}", compose=compose,
               env=env, fuse=fuse)  # fmt: skip
    profiles = read_profiles(pdir)
    span_s = max((float(p.get("span_wall_ns", 0)) for p in profiles), default=0.0) / 1e9
    extra = {}
    rec = poll.cpu.get("recorder", [])
    if len(rec) == 2 and rec[1][0] > rec[0][0]:
        extra["recorder"] = (rec[1][1] - rec[0][1]) / (rec[1][0] - rec[0][0]) * span_s
    out = breakdown(profiles, label, extra)
    out[f"{label}_profiled_bag_samples"] = _bag_samples(res)
    rate = poll.rate()
    if rate is not None:
        out[f"{label}_profiled_samples_per_s"] = round(rate, 1)
    out[f"{label}_loadavg_1min"] = round(os.getloadavg()[0], 2)
    return out


def ring_part(out: dict[str, Any], sizes: Sizes, doms: list[int]) -> None:
    """The bare ring's round trips per second, EventsExecutor and SingleThreadedExecutor."""
    for kind, dom in (("events", doms[0]), ("single", doms[1])):
        try:
            floor = _ring(kind, sizes.ring_window, dom)
            out[f"ring_floor_{kind}_round_trips_per_s"] = round(floor, 1)
        except Exception as exc:  # noqa: BLE001
            out[f"ring_floor_{kind}_error"] = str(exc)[:200]


def pipeline_part(out: dict[str, Any], sizes: Sizes, dom: int, work: Path) -> None:
    """The pipeline's rate (against the ring's, when measured) and its breakdown."""
    try:
        if sizes.rate_runs:
            rate = _rate_run(out, "lockstep_pipeline", sizes.lockstep, dom, work, False)
            floor = out.get("ring_floor_events_round_trips_per_s")
            if rate is not None and floor:
                out["lockstep_pipeline_over_ring_floor_events"] = round(rate / float(floor), 3)
    except Exception as exc:  # noqa: BLE001
        out["lockstep_pipeline_error"] = str(exc)[:300]
    try:
        out.update(profiled_run("pipeline", sizes.lockstep, dom, work))
    except Exception as exc:  # noqa: BLE001
        out["pipeline_breakdown_error"] = str(exc)[:300]


def _bare_composed(
    out: dict[str, Any], duration: float, dom: int, work: Path, fuse: bool = False
) -> None:
    from ..system.nodes import prepare_run

    key = "composed_fused" if fuse else "composed"
    cdir = work / key
    cdir.mkdir(exist_ok=True)
    plan = prepare_run(
        SCENARIO,
        cdir,
        mode="lockstep",
        duration=duration,
        recorder=False,
        executor="events",
        fuse=fuse,
    )
    life = duration * 20.0 + 60.0
    how = "fuse" if fuse else "topic"
    proc = subprocess.Popen(
        [sys.executable, "-c", _COMPOSED, str(plan.params_file), "events", str(life), how],
        env=_env(dom),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        o, e = proc.communicate(timeout=life + 20.0)
    finally:
        _kill([proc])
    res = _last_json(o + "\n" + e)
    if "loop_wall_s" not in res or res["loop_wall_s"] <= 0:
        raise RuntimeError(f"composed run did not finish: {res}")
    wall = float(res["loop_wall_s"])
    sim = int(res["k"]) * float(res["dt"])
    out[f"{key}_samples"] = int(res["samples"])
    out[f"{key}_samples_per_s_plant_start_to_done"] = round(int(res["samples"]) / wall, 1)
    out[f"{key}_sim_s_per_wall_s"] = round(sim / wall, 2)


def composed_part(out: dict[str, Any], sizes: Sizes, dom: int, work: Path) -> None:
    """Composed mode: bare, ``run --compose`` and its breakdown (module docstring)."""
    try:
        _bare_composed(out, sizes.composed, dom, work)
    except Exception as exc:  # noqa: BLE001
        out["composed_error"] = str(exc)[:300]
    try:
        rate = (
            _rate_run(out, "compose_run", sizes.lockstep, dom, work, True)
            if sizes.rate_runs
            else None
        )
        if rate is not None:
            out["compose_run_sim_s_per_wall_s"] = round(rate * _dt(), 2)
            pipe = out.get("lockstep_pipeline_samples_per_s_recorder_count_over_wall")
            if pipe:
                out["compose_run_over_pipeline"] = round(rate / float(pipe), 2)
    except Exception as exc:  # noqa: BLE001
        out["compose_run_error"] = str(exc)[:300]
    try:
        out.update(profiled_run("composed", sizes.lockstep, dom, work, compose=True))
    except Exception as exc:  # noqa: BLE001
        out["composed_breakdown_error"] = str(exc)[:300]


def fused_part(out: dict[str, Any], sizes: Sizes, dom: int, work: Path) -> None:
    """Observer and controller fused (``run --fuse``): its rate beside the pipeline's and the
    ring's, its breakdown (``fused_*``), and composed and fused (bare, ``run --compose
    --fuse``)."""
    try:
        if sizes.rate_runs:
            rate = _rate_run(out, "lockstep_fused", sizes.lockstep, dom, work, False, True)
            floor = out.get("ring_floor_events_round_trips_per_s")
            pipe = out.get("lockstep_pipeline_samples_per_s_recorder_count_over_wall")
            if rate is not None and floor:
                out["lockstep_fused_over_ring_floor_events"] = round(rate / float(floor), 3)
            if rate is not None and pipe:
                out["lockstep_fused_over_pipeline"] = round(rate / float(pipe), 2)
    except Exception as exc:  # noqa: BLE001
        out["lockstep_fused_error"] = str(exc)[:300]
    try:
        out.update(profiled_run("fused", sizes.lockstep, dom, work, fuse=True))
    except Exception as exc:  # noqa: BLE001
        out["fused_breakdown_error"] = str(exc)[:300]
    try:
        _bare_composed(out, sizes.composed, dom, work, fuse=True)
    except Exception as exc:  # noqa: BLE001
        out["composed_fused_error"] = str(exc)[:300]
    try:
        if sizes.rate_runs:
            rate = _rate_run(out, "compose_fuse_run", sizes.lockstep, dom, work, True, True)
            if rate is not None:
                out["compose_fuse_run_sim_s_per_wall_s"] = round(rate * _dt(), 2)
    except Exception as exc:  # noqa: BLE001
        out["compose_fuse_run_error"] = str(exc)[:300]


def _dt() -> float:
    from ..config import load_scenario

    return float(load_scenario(SCENARIO).scenario.run.dt)


def breakdown_tables(figures: dict[str, Any]) -> str:
    """The pipeline's and the composed run's breakdown tables (what the benchmark prints)."""
    return "\n".join(
        breakdown_text(figures, label)
        for label in ("pipeline", "fused", "composed")
        if f"{label}_wall_us" in figures
    )


__all__ = [
    "breakdown_tables",
    "composed_part",
    "fused_part",
    "pipeline_part",
    "profiled_run",
    "ring_part",
]
