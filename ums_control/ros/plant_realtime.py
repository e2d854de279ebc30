"""The realtime half of the plant node (docs/design.md §7): a steady-clock tick per sample.

At tick k the node publishes sample k, then advances holding the latest valid command
(zero-order hold); no command for ``command_timeout`` s → zero effort; a late command
or a tick later than 1.5 periods is counted. The ticks' timing (:mod:`.timing`) makes
the diagnostics' rate, misses and worst latency, and their level.
"""

from __future__ import annotations

import time
from typing import Any

from ..interface import MessageRejected
from .plant_sampling import PlantSampling
from .timing import ERROR_FRACTION, WARN_FRACTION, DeadlineWindow


class PlantRealtime(PlantSampling):
    """The realtime half of :class:`~.plant_node.PlantNode` (module docstring)."""

    timing: DeadlineWindow
    _command_timeout: float
    _latest: tuple[float, ...] | None
    _latest_wall: float
    _latest_stamp: int | None
    _fresh: bool
    _timed_out: bool
    _last_tick: float

    def _realtime_command(self, u: tuple[float, ...], stamp_ns: int | None) -> None:
        self._latest = u
        self._latest_wall = time.monotonic()
        self._latest_stamp = stamp_ns
        self._fresh = True
        self.health.last_input = self._latest_wall

    def _held_command(self, now: float) -> tuple[float, ...]:
        latest = self._latest
        if latest is None or now - self._latest_wall > self._command_timeout:
            self.health.count("command_timeouts")
            if not self._timed_out and latest is not None:
                self.get_logger().warning(
                    f"no command for {self._command_timeout:g} s: applying zero effort",
                    throttle_duration_sec=1.0,
                )
            self._timed_out = latest is not None
            self._fresh = False
            return self._zero
        if self._timed_out:
            self.get_logger().info("commands resumed")
            self._timed_out = False
        if self._latest_stamp is None:
            if not self._fresh and self.k > 0:
                self.health.count("late_commands")
        elif self._latest_stamp < (self.k - 1) * self.dt_ns:
            self.health.count("late_commands")
        self._fresh = False
        return latest

    def _tick(self) -> None:
        if self.done or self.diverged:
            return
        now = time.monotonic()
        self._note_tick(now)
        self._publish_sample(self.k)
        if self.k >= self.steps:
            self._finish()
            return
        u = self._held_command(now)
        try:
            self._advance(u)
        except MessageRejected as exc:
            self.reject(self._cmd_topic, exc.reason)
            self._realtime_command(self._zero, None)
            try:
                self._advance(self._zero)
            except MessageRejected:
                self._diverge(u)

    def _note_tick(self, now: float) -> None:
        """Count a tick later than 1.5 periods as a deadline miss; note its timing."""
        late = 0.0
        missed = False
        if self.k > 0:
            interval = now - self._last_tick
            late = max(0.0, interval - self.dt)
            missed = interval > 1.5 * self.dt
        if missed:
            self.health.deadline_misses += 1
        self.timing.add(now, missed, late)
        self._last_tick = now

    def _timing_values(self) -> dict[str, Any]:
        """The ticks' timing for :meth:`~.plant_node.PlantNode.diagnostic_values`."""
        tm = self.timing
        win = tm.report(time.monotonic())
        return {
            "rate_target_hz": f"{tm.rate_hz:g}",
            "achieved_rate_hz": f"{tm.achieved_rate():.1f}",
            "ticks": tm.samples,
            "worst_latency_ms": f"{1e3 * tm.worst_latency:.3f}",
            "rate_last_1s_hz": f"{win.rate_hz:.1f}",
            "deadline_misses_last_1s": win.misses,
            "ticks_last_1s": win.samples,
        }

    def _timing_level(self, message: str) -> tuple[str, str]:
        """Realtime: the last second's misses while running, the run's once done."""
        tm = self.timing
        if tm.last is None:  # started, the first tick not yet come
            return "OK", message
        if not self.done:
            win = tm.report(time.monotonic())
            return win.level, win.message or message
        frac = tm.misses / tm.samples if tm.samples else 0.0
        level = "ERROR" if frac > ERROR_FRACTION else ("WARN" if frac > WARN_FRACTION else "OK")
        if level != "OK":
            message += (
                f"; not real time: {tm.misses} of {tm.samples} samples missed their deadline "
                f"({100.0 * frac:.1f} %), {tm.achieved_rate():.0f} Hz of {tm.rate_hz:g} Hz"
            )
        return level, message
