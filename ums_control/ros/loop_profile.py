"""Where a node process spends a lock-step sample: off unless ``$UMS_LOOP_PROFILE`` is set.

With ``UMS_LOOP_PROFILE=DIR`` in a node process's environment (``ums-control
benchmark`` sets it for its profiled runs; docs/benchmarks.md, "Where a sample's time
goes"), every subscription callback and every ``publish`` of the ums_control nodes in
it (:class:`~.runner.UmsNode` hooks them) is timed, and the totals are written to
``DIR/<pid>.json`` whenever one of its nodes is destroyed (the last write wins). Per
``node topic``:

* ``callbacks``: count, wall ns (``time.perf_counter_ns``) and CPU ns of the calling
  thread (``time.thread_time_ns``) inside the callback, and of those the wall and CPU
  ns spent in the ``publish`` calls the callback made (the rest is our code: decoding,
  the plant's RK4, the observer's and controller's mathematics, filling messages);
* ``publishes``: count, wall ns and CPU ns of every ``publish`` (rclpy's serialisation
  and Fast DDS' write), in a callback or not (timers, ``/diagnostics``).

Per process: the span from the first callback's entry to the last callback's exit
(wall ns) and, over the same span, the CPU ns of the spinning thread (executor,
``take`` and deserialisation in the EventsExecutor, timers, our callbacks) and of the
whole process (the others are Fast DDS' and rclpy's own threads). Without the variable
nothing is wrapped (no cost); with it, a callback costs four clock reads and a publish
four more (about 2 µs per sample here), and no number the nodes compute changes (the
lock-step equality tests compare bags). No ROS import here.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ENV = "UMS_LOOP_PROFILE"
"""Environment variable naming the directory of the profiles (unset: no profile)."""

_wall = time.perf_counter_ns
_cpu = time.thread_time_ns
_proc = time.process_time_ns


class LoopProfile:
    """Totals of one process (module docstring); :data:`PROFILE` is the process's own.

    Parameters
    ----------
    directory : path
        Where :meth:`dump` writes ``<pid>.json``.
    """

    def __init__(self, directory: str | Path) -> None:
        self.directory = Path(directory)
        self.callbacks: dict[str, list[int]] = {}
        """``node topic`` → [count, wall ns, CPU ns, publish wall ns, publish CPU ns]."""
        self.publishes: dict[str, list[int]] = {}
        """``node topic`` → [count, wall ns, CPU ns]."""
        self.nodes: list[str] = []
        self._depth = 0
        self._pub_wall = 0
        self._pub_cpu = 0
        self._first: tuple[int, int, int] | None = None
        self._last: tuple[int, int, int] = (0, 0, 0)

    def callback(self, node: str, topic: str, fn: Callable[[Any], None]) -> Callable[[Any], None]:
        """``fn`` timed as the callback of ``node``'s subscription of ``topic``."""
        rec = self.callbacks.setdefault(f"{node} {topic}", [0, 0, 0, 0, 0])

        def timed(msg: Any) -> None:
            t0 = _wall()
            c0 = _cpu()
            if self._first is None:
                self._first = (t0, c0, _proc())
            outer = (self._pub_wall, self._pub_cpu)
            self._pub_wall = self._pub_cpu = 0
            self._depth += 1
            try:
                fn(msg)
            finally:
                self._depth -= 1
                c1 = _cpu()
                t1 = _wall()
                rec[0] += 1
                rec[1] += t1 - t0
                rec[2] += c1 - c0
                rec[3] += self._pub_wall
                rec[4] += self._pub_cpu
                self._pub_wall = outer[0] + self._pub_wall
                self._pub_cpu = outer[1] + self._pub_cpu
                self._last = (t1, c1, _proc())

        return timed

    def publisher(self, node: str, topic: str, pub: Any) -> None:
        """Time ``pub.publish`` (an rclpy publisher of ``node`` on ``topic``) in place."""
        rec = self.publishes.setdefault(f"{node} {topic}", [0, 0, 0])
        publish = pub.publish

        def timed(msg: Any) -> None:
            t0 = _wall()
            c0 = _cpu()
            publish(msg)
            c1 = _cpu()
            t1 = _wall()
            rec[0] += 1
            rec[1] += t1 - t0
            rec[2] += c1 - c0
            if self._depth:
                self._pub_wall += t1 - t0
                self._pub_cpu += c1 - c0

        pub.publish = timed

    def as_dict(self) -> dict[str, Any]:
        """The totals as plain data (what :meth:`dump` writes)."""
        first = self._first or (0, 0, 0)
        last = self._last if self._first is not None else first
        return {
            "pid": os.getpid(),
            "nodes": list(self.nodes),
            "span_wall_ns": last[0] - first[0],
            "span_thread_cpu_ns": last[1] - first[1],
            "span_process_cpu_ns": last[2] - first[2],
            "callbacks": {k: list(v) for k, v in self.callbacks.items()},
            "publishes": {k: list(v) for k, v in self.publishes.items()},
        }

    def dump(self) -> Path:
        """Write :meth:`as_dict` to ``<directory>/<pid>.json`` (atomically)."""
        self.directory.mkdir(parents=True, exist_ok=True)
        path = self.directory / f"{os.getpid()}.json"
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(self.as_dict()), encoding="utf-8")
        tmp.replace(path)
        return path


def _from_environment() -> LoopProfile | None:
    where = os.environ.get(ENV, "")
    return LoopProfile(where) if where else None


PROFILE: LoopProfile | None = _from_environment()
"""This process's profile, or None (``$UMS_LOOP_PROFILE`` unset: nothing is timed)."""


def read_profiles(directory: str | Path) -> list[dict[str, Any]]:
    """Every process profile written into ``directory`` (:meth:`LoopProfile.dump`)."""
    out = []
    for path in sorted(Path(directory).glob("*.json")):
        try:
            out.append(dict(json.loads(path.read_text(encoding="utf-8"))))
        except (OSError, ValueError):
            continue
    return out


__all__ = ["ENV", "PROFILE", "LoopProfile", "read_profiles"]
