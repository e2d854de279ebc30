"""Bag-writing figure of ``ums-control benchmark``: a 30 s FJM bag through BagWriter.

What the recorder node writes for a 30 s FJM run at 1 kHz, written as fast as
:class:`~ums_control.bag.writer.BagWriter` takes it: per sample ``joint_states``,
``joint_states/ground_truth``, ``joint_states/estimate`` (JointState, 2 joints),
``effort_controller/commands`` (Float64MultiArray, 1 value), ``controller/status``
(Float64MultiArray, one row) and ``/clock``; ``visualization/markers`` at 30 Hz and
``/diagnostics`` at 1 Hz; a :meth:`~ums_control.bag.writer.BagWriter.flush` every simulated
second (the recorder's ``flush_period``). The CDR bytes are made before the clock
starts (one template per topic, its stamp patched per sample); the time is from
``open()`` to the end of ``close()`` (file, summary, ``metadata.yaml``, fsync), best
of ``repeats`` (wall and process CPU time; on a shared machine the CPU time is the
steadier figure), each into a fresh directory.

Run it alone (the figure of the old and the new writer were measured this way)::

    python -m ums_control.bench.bag_writing [--duration 30] [--repeats 5]
"""

from __future__ import annotations

import argparse
import shutil
import struct
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

RATE_HZ = 1000
MARKERS_HZ = 30
DIAGNOSTICS_HZ = 1

__all__ = ["bag_writing", "main"]


def _templates() -> dict[str, tuple[str, bytes, bool]]:
    """Topic -> (type, CDR bytes, stamp at offset 4) of one sample, via rosbags."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    t = store.types
    stamp = t["builtin_interfaces/msg/Time"](sec=1, nanosec=0)
    header = t["std_msgs/msg/Header"](stamp=stamp, frame_id="")
    two = np.array([0.1, -0.2])
    joints = t["sensor_msgs/msg/JointState"](
        header=header, name=["motor", "link"], position=two, velocity=two, effort=two
    )

    def array(values: int, label: str) -> Any:
        dim = t["std_msgs/msg/MultiArrayDimension"](label=label, size=values, stride=values)
        layout = t["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0)
        return t["std_msgs/msg/Float64MultiArray"](layout=layout, data=np.linspace(0, 1, values))

    key_values = [
        t["diagnostic_msgs/msg/KeyValue"](key=f"counter_{i}", value=str(1000 + i))
        for i in range(12)
    ]
    status = t["diagnostic_msgs/msg/DiagnosticStatus"](
        level=0, name="plant", message="ok", hardware_id="ums", values=key_values
    )
    diagnostics = t["diagnostic_msgs/msg/DiagnosticArray"](header=header, status=[status] * 3)
    pose = t["geometry_msgs/msg/Pose"](
        position=t["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
        orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
    )
    marker = t["visualization_msgs/msg/Marker"](
        header=header,
        ns="fjm",
        id=0,
        type=0,
        action=0,
        pose=pose,
        scale=t["geometry_msgs/msg/Vector3"](x=0.1, y=0.1, z=0.1),
        color=t["std_msgs/msg/ColorRGBA"](r=1.0, g=0.0, b=0.0, a=1.0),
        lifetime=t["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
        frame_locked=False,
        points=[],
        colors=[],
        texture_resource="",
        texture=t["sensor_msgs/msg/CompressedImage"](
            header=header, format="", data=np.zeros(0, np.uint8)
        ),
        uv_coordinates=[],
        text="",
        mesh_resource="",
        mesh_file=t["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, np.uint8)),
        mesh_use_embedded_materials=False,
    )
    markers = t["visualization_msgs/msg/MarkerArray"](markers=[marker] * 4)
    clock = t["rosgraph_msgs/msg/Clock"](clock=stamp)

    def cdr(msg: Any) -> bytes:
        return bytes(store.serialize_cdr(msg, msg.__msgtype__))

    js = "sensor_msgs/msg/JointState"
    fa = "std_msgs/msg/Float64MultiArray"
    return {
        "/joint_states": (js, cdr(joints), True),
        "/joint_states/ground_truth": (js, cdr(joints), True),
        "/joint_states/estimate": (js, cdr(joints), True),
        "/effort_controller/commands": (fa, cdr(array(1, "effort")), False),
        "/controller/status": (fa, cdr(array(16, "t,s1,s2,u")), False),
        "/clock": ("rosgraph_msgs/msg/Clock", cdr(clock), True),
        "/visualization/markers": ("visualization_msgs/msg/MarkerArray", cdr(markers), False),
        "/diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", cdr(diagnostics), True),
    }


def _messages(duration: float) -> tuple[dict[str, str], list[tuple[str, int, bytes]]]:
    """The topics and the (topic, log time, CDR) list of a ``duration`` s run."""
    templates = _templates()
    samples = round(duration * RATE_HZ) + 1
    dt_ns = 1_000_000_000 // RATE_HZ
    every = {"/visualization/markers": RATE_HZ // MARKERS_HZ, "/diagnostics": RATE_HZ}
    out: list[tuple[str, int, bytes]] = []
    for k in range(samples):
        ns = k * dt_ns
        for topic, (_, raw, stamped) in templates.items():
            if k % every.get(topic, 1):
                continue
            if stamped:
                buf = bytearray(raw)
                struct.pack_into("<iI", buf, 4, *divmod(ns, 1_000_000_000))
                raw = bytes(buf)
            out.append((topic, ns, raw))
    return {topic: kind for topic, (kind, _, _) in templates.items()}, out


def _write(
    path: Path, topics: dict[str, str], messages: list[tuple[str, int, bytes]]
) -> tuple[float, float]:
    """Wall and CPU seconds of writing ``messages`` into a new bag at ``path``."""
    from ..bag import BagWriter

    flush_ns = 1_000_000_000
    t0, c0 = time.perf_counter(), time.process_time()
    with BagWriter(path, {"run": {"benchmark": "bag_writing"}}, "bag-writing benchmark") as bag:
        ids = {topic: bag.add_topic(topic, kind) for topic, kind in topics.items()}
        next_flush = flush_ns
        for topic, ns, raw in messages:
            if ns >= next_flush:
                bag.flush()
                next_flush += flush_ns
            bag.write(ids[topic], ns, raw)
    return time.perf_counter() - t0, time.process_time() - c0


def bag_writing(duration: float = 30.0, repeats: int = 5) -> dict[str, Any]:
    """Figures of writing a ``duration`` s FJM bag (seconds, µs per message, MB)."""
    topics, messages = _messages(duration)
    root = Path(tempfile.mkdtemp(prefix="ums_bench_bag_"))
    try:
        times: list[float] = []
        cpu: list[float] = []
        size = 0
        for i in range(repeats):
            path = root / f"bag{i}"
            wall, used = _write(path, topics, messages)
            times.append(wall)
            cpu.append(used)
            size = sum(f.stat().st_size for f in path.iterdir())
            shutil.rmtree(path)
    finally:
        shutil.rmtree(root, ignore_errors=True)
    best = min(times)
    tag = f"bag_write_{duration:g}s_fjm"
    return {
        f"{tag}_messages": len(messages),
        f"{tag}_MB": round(size / 1e6, 2),
        f"{tag}_best_s": round(best, 3),
        f"{tag}_median_s": round(float(np.median(times)), 3),
        f"{tag}_cpu_best_s": round(min(cpu), 3),
        f"{tag}_us_per_message": round(best / len(messages) * 1e6, 2),
    }


def main(argv: list[str] | None = None) -> int:
    """Print the figures of :func:`bag_writing`."""
    ap = argparse.ArgumentParser(prog="python -m ums_control.bench.bag_writing")
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    for key, value in bag_writing(args.duration, args.repeats).items():
        print(f"{key:40s} {value}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
