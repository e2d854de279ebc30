"""Where a node process spends a lock-step sample: off unless ``$UMS_LOOP_PROFILE`` is set.

With ``UMS_LOOP_PROFILE=DIR`` in a node process's environment (``ums-control
benchmark`` sets it for its profiled runs; docs/benchmarks.md, "Where a sample's time
goes"), every subscription callback and every ``publish`` of the ums_control nodes in
it (:class:`~.runner.UmsNode` hooks them) is timed, and the totals are written to
``DIR/<pid>.json`` whenever one of its nodes is destroyed (the last write wins). Per
``node topic``:

* ``callbacks``: count and wall ns (``time.perf_counter_ns``, every call) inside the
  callback, and of it the wall ns of the ``publish`` calls the callback made (the rest
  is our code: decoding, the plant's RK4, the observer's and controller's
  mathematics, filling messages); the calling thread's CPU ns
  (``time.thread_time_ns``) of one call in :data:`CPU_EVERY`;
* ``publishes``: count and wall ns of every ``publish`` (rclpy's serialisation and Fast
  DDS' write), how many were made in a callback, and the CPU ns of one in
  :data:`CPU_EVERY`.

A callback called from inside another (the fused controller's ``take_estimate``,
:mod:`.fuse`) is timed as its own node's and left out of the caller's time (wall and
CPU; its CPU is read at every such call).

Per process: the span from the first callback's entry to the last callback's exit
(wall ns; the one-off waits of :meth:`LoopProfile.pause` left out) and the CPU rates
of the spinning thread (executor, ``take`` and deserialisation in the EventsExecutor,
timers, our callbacks) and of the whole process (the others are Fast DDS' and rclpy's
own threads), from snapshots every :data:`CPU_EVERY` callbacks. Without the variable
nothing is wrapped (no cost); with it, a callback or a publish costs two
``perf_counter_ns`` reads and a little bookkeeping (``timeit`` here: ~1.6 µs per
callback, ~1 µs per publish; some 15 µs per FJM sample), and no number the nodes compute changes
(the lock-step equality tests compare bags). No ROS import here.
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
CPU_EVERY = 32
"""One callback (and one publish) of every this many of each topic also reads the thread's
CPU clock; so do the process snapshots, once per this many callbacks. ``time.thread_time_ns``
and ``time.process_time_ns`` are system calls here (3 µs each, against 0.16 µs for
``time.perf_counter_ns``): read at every call they would cost ~100 µs per sample."""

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
        """``node topic`` → [count, wall ns, publish wall ns, CPU-sampled count, their CPU
        ns] (wall: every call; CPU: one call of :data:`CPU_EVERY`, the wait excluded)."""
        self.publishes: dict[str, list[int]] = {}
        """``node topic`` → [count, wall ns, CPU-sampled count, their CPU ns, count in a
        callback]."""
        self.nodes: list[str] = []
        self._depth = 0
        self._pub_wall = 0
        self._ex_wall = 0
        self._ex_cpu = 0
        self._calls = 0
        self._first: tuple[int, int, int] | None = None
        self._last_wall = 0
        self._snap: tuple[int, ...] = (0, 0, 0, 0, 0, 0)
        self._pending = [0, 0, 0]
        self.excluded = [0, 0, 0]
        """Wall, thread CPU and process CPU ns of the waits (:meth:`pause`) in the span."""

    def callback(self, node: str, topic: str, fn: Callable[[Any], None]) -> Callable[[Any], None]:
        """``fn`` timed as the callback of ``node``'s subscription of ``topic``."""
        rec = self.callbacks.setdefault(f"{node} {topic}", [0, 0, 0, 0, 0])

        def timed(msg: Any) -> None:
            sampled = rec[0] % CPU_EVERY == 0
            nested = self._depth > 0  # a call made by another callback (:mod:`.fuse`)
            c0 = _cpu() if sampled or nested or self._first is None else 0
            t0 = _wall()
            if self._first is None:
                self._first = (t0, c0, _proc())
            outer = (self._pub_wall, self._ex_wall, self._ex_cpu)
            self._pub_wall = self._ex_wall = self._ex_cpu = 0
            self._depth += 1
            try:
                fn(msg)
            finally:
                self._depth -= 1
                t1 = _wall()
                rec[0] += 1
                rec[1] += t1 - t0 - self._ex_wall
                rec[2] += self._pub_wall
                c1 = _cpu() if sampled or nested else 0
                if sampled:
                    rec[3] += 1
                    rec[4] += c1 - c0 - self._ex_cpu
                if nested:  # the caller's callback leaves this one's time out of its own
                    self._pub_wall = outer[0]
                    self._ex_wall = outer[1] + (t1 - t0)
                    self._ex_cpu = outer[2] + (c1 - c0)
                else:
                    self._pub_wall += outer[0]
                    self._ex_wall += outer[1]
                    self._ex_cpu += outer[2]
                self._last_wall = t1
                if self._pending[0]:  # waits up to here are inside the span
                    for i in range(3):
                        self.excluded[i] += self._pending[i]
                    self._pending = [0, 0, 0]
                self._calls += 1
                if self._calls % CPU_EVERY == 0:
                    self._snap = (t1, _cpu(), _proc(), *self.excluded)

        return timed

    def pause(self) -> tuple[int, int, int]:
        """Start of a wait that is not the loop's work (give the token to :meth:`resume`).

        The nodes' one-off blocking waits (:meth:`~.runner.UmsNode.await_subscribers`
        before the first output, :meth:`~.runner.UmsNode.await_acks` as the plant
        finishes) are left out of the callback they block and of the span.
        """
        return (_wall(), _cpu(), _proc())

    def resume(self, token: tuple[int, int, int]) -> None:
        """End of the wait :meth:`pause` started."""
        wall, cpu, proc = _wall() - token[0], _cpu() - token[1], _proc() - token[2]
        if self._depth:
            self._ex_wall += wall
            self._ex_cpu += cpu
        if self._first is not None:
            self._pending = [self._pending[0] + wall, self._pending[1] + cpu,
                             self._pending[2] + proc]  # fmt: skip

    def publisher(self, node: str, topic: str, pub: Any) -> None:
        """Time ``pub.publish`` (an rclpy publisher of ``node`` on ``topic``) in place."""
        rec = self.publishes.setdefault(f"{node} {topic}", [0, 0, 0, 0, 0])
        publish = pub.publish

        def timed(msg: Any) -> None:
            if rec[0] % CPU_EVERY:
                t0 = _wall()
                publish(msg)
                t1 = _wall()
            else:
                c0 = _cpu()
                t0 = _wall()
                publish(msg)
                t1 = _wall()
                rec[2] += 1
                rec[3] += _cpu() - c0
            rec[0] += 1
            rec[1] += t1 - t0
            if self._depth:
                rec[4] += 1
                self._pub_wall += t1 - t0

        pub.publish = timed

    def as_dict(self) -> dict[str, Any]:
        """The totals as plain data (what :meth:`dump` writes).

        ``span_wall_ns``: first callback entry to last callback exit, waits excluded;
        ``cpu_window_*``: wall, thread CPU and process CPU ns from the first callback to
        the last process snapshot (waits excluded), whose ratios are the CPU rates.
        """
        first = self._first or (0, 0, 0)
        snap = self._snap if self._snap[0] else (*first, 0, 0, 0)
        span = self._last_wall - first[0] - self.excluded[0] if self._first else 0
        return {
            "pid": os.getpid(),
            "nodes": list(self.nodes),
            "cpu_every": CPU_EVERY,
            "span_wall_ns": span,
            "excluded_wall_ns": self.excluded[0],
            "cpu_window_wall_ns": snap[0] - first[0] - snap[3],
            "cpu_window_thread_ns": snap[1] - first[1] - snap[4],
            "cpu_window_process_ns": snap[2] - first[2] - snap[5],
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
