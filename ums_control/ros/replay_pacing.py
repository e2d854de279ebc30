"""The wall-clock schedule of ``ums-control replay``: when each message goes out.

A pass publishes message i at ``t0_wall + (stamp_i - stamp_0) / rate`` (wall seconds),
the schedule anchored at the pass's first message. A publication that comes late by
at most :data:`CATCH_UP` (a sleep that overslept, a scheduling hiccup) is caught up:
the next messages keep the anchored schedule, so the replay does not drift. One that
comes later than that (the process was not scheduled, a garbage collection, a first
publication that had to open the reader's transport) moves the schedule on by its
lateness: the replay resumes from there with the bag's spacing, as if paused, instead
of sending everything that fell due meanwhile in one burst. Before, a replay at rate 4
whose loop was held up 0.3 s just after its first message published the next ~1,200
messages at once (receive-time slope 0.09 instead of 0.25 in
``test_replay_rate_namespace_and_clock``, once on a loaded machine).

No rclpy here: the clock and the sleep are parameters, so the rule is tested with a
fake clock (``test/ros/test_replay_pacing.py``).
"""

from __future__ import annotations

import time
from collections.abc import Callable

__all__ = ["CATCH_UP", "Pacer"]

CATCH_UP = 0.02
"""Largest lateness [s] of a publication that the replay catches up (bursting at most
that much of the schedule); a later one moves the schedule on (:class:`Pacer`)."""


class Pacer:
    """The schedule of one replay pass (module docstring).

    Parameters
    ----------
    rate : float
        Playback speed (2 = twice as fast); positive.
    catch_up : float
        [s]; default :data:`CATCH_UP`.
    clock : callable
        Monotonic wall time [s] (default :func:`time.monotonic`).
    sleep : callable
        Sleeps the given seconds (default :func:`time.sleep`).
    first_index : int
        Number of the pass's first message in :attr:`shifts` (the messages of earlier
        passes of a looping replay).

    Attributes
    ----------
    shifts : list of (int, float)
        (message number, seconds) where the schedule was moved on.
    max_lag : float
        Largest lateness of a publication behind its schedule [s], before any shift.
    """

    def __init__(
        self,
        rate: float,
        *,
        catch_up: float = CATCH_UP,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        first_index: int = 0,
    ) -> None:
        self.rate = float(rate)
        self.catch_up = float(catch_up)
        self.clock = clock
        self.sleep = sleep
        self.t0_bag: int | None = None
        self.t0_wall = 0.0
        self.shifts: list[tuple[int, float]] = []
        self.max_lag = 0.0
        self._index = int(first_index)

    @property
    def started(self) -> bool:
        """The pass's first message was released."""
        return self.t0_bag is not None

    @property
    def paused(self) -> float:
        """Seconds the schedule was moved on in all [s]."""
        return sum(s for _, s in self.shifts)

    def target(self, stamp_ns: int) -> float:
        """Wall time [s] at which the message of bag time ``stamp_ns`` is due."""
        if self.t0_bag is None:
            return self.clock()
        return self.t0_wall + (stamp_ns - self.t0_bag) * 1e-9 / self.rate

    def bag_ns(self, now: float) -> int:
        """The bag time [ns] the schedule gives wall time ``now`` (for ``/clock``)."""
        if self.t0_bag is None:
            return 0
        return self.t0_bag + int((now - self.t0_wall) * self.rate * 1e9)

    def wait(self, stamp_ns: int, tick: Callable[[float], float] | None = None) -> None:
        """Sleep until the message of bag time ``stamp_ns`` is due.

        ``tick(now)`` is called at every wake-up (the ``/clock`` publisher) and returns
        the wall time [s] it wants to be called next; the sleep never passes it.
        """
        if self.t0_bag is None:
            return  # the first message starts the schedule when it is released
        target = self.target(stamp_ns)
        while True:
            now = self.clock()
            wake = tick(now) if tick is not None else target
            wait = min(target, wake) - now
            if now >= target:
                return
            if wait > 0.002:
                self.sleep(wait - 0.001)
            else:
                self.sleep(0)

    def release(self, stamp_ns: int) -> float:
        """The message of bag time ``stamp_ns`` goes out now: its lateness [s].

        The first message of the pass anchors the schedule; a lateness beyond
        ``catch_up`` moves the schedule on by it (recorded in :attr:`shifts`).
        """
        now = self.clock()
        index = self._index
        self._index += 1
        if self.t0_bag is None:
            self.t0_bag, self.t0_wall = stamp_ns, now
            return 0.0
        lag = now - self.target(stamp_ns)
        if lag > self.max_lag:
            self.max_lag = lag
        if lag > self.catch_up:
            self.t0_wall += lag
            self.shifts.append((index, lag))
        return lag
