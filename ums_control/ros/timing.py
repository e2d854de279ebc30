"""Deadline misses and the achieved rate of a real-time loop, over a sliding window.

A real-time node (the ``realtime`` plant) owes one sample per period dt. Each sample
is noted with :meth:`DeadlineWindow.add` (its wall time, whether it missed its
deadline, how late it came); :meth:`DeadlineWindow.report` says what happened over
the last :data:`WINDOW` seconds and how bad that is: ``OK``, ``WARN`` above
:data:`WARN_FRACTION` of the samples missed, ``ERROR`` above :data:`ERROR_FRACTION`
(or no sample at all in the window while the loop should run). The totals since
the first sample (:attr:`~DeadlineWindow.misses`, :attr:`~DeadlineWindow.worst_latency`,
:meth:`~DeadlineWindow.achieved_rate`) are what ``ums-control run`` prints at the end
(docs/ros.md, "Lock-step and real time").

Standard library only (no rclpy): the diagnostics are computed from plain times,
so tests feed synthetic sample times.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

WINDOW = 1.0
"""Length of the sliding window [s]."""
WARN_FRACTION = 0.01
"""Fraction of missed samples in the window above which the level is WARN."""
ERROR_FRACTION = 0.10
"""Fraction of missed samples in the window above which the level is ERROR."""


@dataclass(frozen=True)
class TimingReport:
    """The window's figures and their verdict.

    Attributes
    ----------
    samples : int
        Samples in the window.
    misses : int
        Of those, samples that missed their deadline.
    rate_hz : float
        Achieved rate over the window [Hz]: intervals / time from its first to its last
        sample (samples / window length with fewer than two).
    level : {"OK", "WARN", "ERROR"}
    message : str
        One line for the diagnostic status ("" when OK).
    """

    samples: int
    misses: int
    rate_hz: float
    level: str
    message: str

    @property
    def miss_fraction(self) -> float:
        """misses / samples (0 without samples)."""
        return self.misses / self.samples if self.samples else 0.0


class DeadlineWindow:
    """Sample times, misses and latencies of a loop at ``rate_hz``.

    Parameters
    ----------
    rate_hz : float
        The loop's nominal rate 1/dt [Hz].
    window : float
        Sliding window [s] (default :data:`WINDOW`).
    """

    def __init__(self, rate_hz: float, window: float = WINDOW) -> None:
        self.rate_hz = float(rate_hz)
        self.window = float(window)
        self._recent: deque[tuple[float, bool]] = deque()
        self._recent_misses = 0
        self.samples = 0
        """Samples since the first."""
        self.misses = 0
        """Missed deadlines since the first sample."""
        self.worst_latency = 0.0
        """Largest lateness of a sample [s] since the first."""
        self.first: float | None = None
        """Wall time of the first sample [s]."""
        self.last: float | None = None
        """Wall time of the last sample [s]."""

    def add(self, now: float, missed: bool, latency: float = 0.0) -> None:
        """A sample at wall time ``now`` [s]: it ``missed`` its deadline, ``latency`` [s] late."""
        if self.first is None:
            self.first = now
        self.last = now
        self.samples += 1
        self.misses += int(missed)
        self.worst_latency = max(self.worst_latency, float(latency))
        self._recent.append((now, missed))
        self._recent_misses += int(missed)
        self._trim(now)

    def _trim(self, now: float) -> None:
        start = now - self.window
        recent = self._recent
        while recent and recent[0][0] <= start:
            _, missed = recent.popleft()
            self._recent_misses -= int(missed)

    def achieved_rate(self) -> float:
        """Samples per second from the first to the last sample [Hz] (0 before two samples)."""
        if self.first is None or self.last is None or self.last <= self.first:
            return 0.0
        return (self.samples - 1) / (self.last - self.first)

    def report(self, now: float) -> TimingReport:
        """The last ``window`` seconds before ``now`` [s], with their level."""
        self._trim(now)
        n, m = len(self._recent), self._recent_misses
        span = self._recent[-1][0] - self._recent[0][0] if n > 1 else 0.0
        rate = (n - 1) / span if span > 0.0 else n / self.window
        if n == 0:
            since = "" if self.last is None else f" (last one {now - self.last:.1f} s ago)"
            message = f"not real time: no sample in the last {self.window:g} s{since}"
            return TimingReport(0, 0, 0.0, "ERROR", message)
        frac = m / n
        level = "ERROR" if frac > ERROR_FRACTION else ("WARN" if frac > WARN_FRACTION else "OK")
        message = ""
        if level != "OK":
            message = (
                f"not real time: {m} of {n} samples in the last {self.window:g} s missed their "
                f"deadline ({100.0 * frac:.1f} %), {rate:.0f} Hz of {self.rate_hz:g} Hz"
            )
        return TimingReport(n, m, rate, level, message)


__all__ = ["ERROR_FRACTION", "WARN_FRACTION", "WINDOW", "DeadlineWindow", "TimingReport"]
