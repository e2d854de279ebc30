"""Stamps and sample indices: t_k = k·dt from integer nanoseconds (docs/design.md §7, §7.1).

Our plant stamps *sample times*: sample k is stamped ``k * dt_ns`` nanoseconds,
never by accumulating floats, so a bag maps back to sample indices exactly
(:func:`sample_index`); the float time of the numerics is ``k * dt`` with
``dt = 1 / rate``, as in the offline simulator (:func:`sample_time`). A plant we did
not write stamps with its own clock: :class:`StampTracker` classifies any stamp
stream and maps a stamp to the time the numerics use (:meth:`StampTracker.time_of`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Final, NamedTuple

from .checks import MessageRejected

NS_PER_S: Final = 1_000_000_000


def period_ns(rate: float) -> int:
    """Sample period [ns] of a sample rate [Hz], rounded to the nearest nanosecond.

    Raises
    ------
    ValueError
        Non-positive, non-finite rate or a period below 1 ns.
    """
    if not (math.isfinite(rate) and rate > 0.0):
        raise ValueError(f"rate must be positive and finite, got {rate!r}")
    dt_ns = round(NS_PER_S / rate)
    if dt_ns < 1:
        raise ValueError(f"rate {rate:g} Hz gives a period below 1 ns")
    return int(dt_ns)


def sample_stamp(k: int, dt_ns: int) -> tuple[int, int]:
    """(sec, nanosec) of sample ``k``: exactly ``k * dt_ns`` nanoseconds."""
    return divmod(int(k) * int(dt_ns), NS_PER_S)


def sample_time(k: int, dt: float) -> float:
    """Float time t_k = k·dt [s], as the offline simulator computes it (docs/design.md §3)."""
    return k * dt


def stamp_to_ns(stamp: Any) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/Time``-like object.

    Raises
    ------
    MessageRejected
        Negative time or ``nanosec`` out of [0, 1e9).
    """
    sec = int(stamp.sec)
    nsec = int(stamp.nanosec)
    if sec < 0 or not 0 <= nsec < NS_PER_S:
        raise MessageRejected(f"invalid stamp {sec}.{nsec:09d}")
    return sec * NS_PER_S + nsec


def sample_index(stamp: Any, dt_ns: int) -> int:
    """Sample index k of a stamp on the grid t_k = k·dt.

    Raises
    ------
    MessageRejected
        The stamp is not an exact multiple of the sample period.
    """
    return index_from_ns(stamp_to_ns(stamp), dt_ns)


def index_from_ns(ns: int, dt_ns: int) -> int:
    """Sample index k of a time ``ns`` [ns] on the grid t_k = k·dt.

    Raises
    ------
    MessageRejected
        ``ns`` is not an exact multiple of the sample period.
    """
    k, rem = divmod(int(ns), int(dt_ns))
    if rem:
        raise MessageRejected(
            f"stamp {ns / NS_PER_S:.9f} s is not on the sample grid of period {dt_ns} ns"
        )
    return k


def fill_stamp(stamp: Any, k: int, dt_ns: int) -> None:
    """Write the stamp of sample ``k`` into a ``builtin_interfaces/Time``-like object."""
    stamp.sec, stamp.nanosec = sample_stamp(k, dt_ns)


def fill_clock(msg: Any, k: int, dt_ns: int) -> None:
    """``rosgraph_msgs/Clock`` of sample ``k``."""
    fill_stamp(msg.clock, k, dt_ns)


def fill_stamp_ns(stamp: Any, ns: int) -> None:
    """Write ``ns`` nanoseconds into a ``builtin_interfaces/Time``-like object."""
    stamp.sec, stamp.nanosec = divmod(int(ns), NS_PER_S)


RESYNC_AFTER: Final = 10
"""Consecutive older stamps (increasing among themselves) that mean the source restarted."""


class StampVerdict(NamedTuple):
    """What :meth:`StampTracker.check` says of a stamp (docs/design.md §7, §7.1).

    Attributes
    ----------
    kind : {"first", "next", "duplicate", "gap", "resume", "restart"}
        ``first``: the first accepted stamp (or the first after :meth:`StampTracker.reset`);
        ``next``: 0 < Δ ≤ ``max_gap``; ``duplicate``: Δ = 0 (answer with the stored
        output); ``gap``: Δ > ``max_gap`` (the observer re-initialises); ``resume``: the
        same after a pause asked for (:meth:`StampTracker.resume`: a lifecycle node
        activated again), not a fault; ``restart``:
        :data:`RESYNC_AFTER` consecutive older stamps in order among themselves (the
        source started a new run; the time origin follows it).
    stamp_ns : int
        The stamp [ns].
    interval_ns : int
        Δ = stamp − previous accepted stamp [ns] (0 for ``first`` and ``restart``).
    """

    kind: str
    stamp_ns: int
    interval_ns: int


class StampTracker:
    """Order and timing of an input's stamps, for any clock (docs/design.md §7.1).

    Stamps may come from our plant (t_k = k·dt exactly), from a robot's wall clock
    (jittered, off the grid, at another rate, with samples lost) or from a
    simulator's ``/clock``. The tracker keeps the last accepted stamp and the time
    origin t0 (the first accepted stamp unless fixed), classifies each new stamp
    (:class:`StampVerdict`) and maps stamps to the float time of the numerics
    (:meth:`time_of`).

    Parameters
    ----------
    dt_ns : int
        Nominal sample period [ns] (``1/rate``).
    dt : float
        The same period as the float the offline simulator uses [s].
    max_gap_ns : int
        Longest interval between accepted stamps that is integrated through [ns];
        a longer one is a ``gap``.
    time_origin_ns : int or None
        Fixed t0 [ns]; None: the first accepted stamp.
    max_lead_ns : int
        A ``first`` or ``gap`` stamp more than this ahead of the node's clock is
        rejected (a far-future stamp must not take the stream over) [ns]; 0 disables.
    """

    def __init__(
        self,
        dt_ns: int,
        dt: float,
        max_gap_ns: int,
        time_origin_ns: int | None = None,
        max_lead_ns: int = 0,
    ) -> None:
        self.dt_ns = int(dt_ns)
        self.dt = float(dt)
        self.max_gap_ns = int(max_gap_ns)
        self.fixed_origin_ns = time_origin_ns
        self.max_lead_ns = int(max_lead_ns)
        self.origin_ns: int | None = time_origin_ns
        self.last_ns: int | None = None
        self._streak_start: int | None = None
        self._streak_last: int | None = None
        self._streak = 0
        self._resuming = False

    def reset(self) -> None:
        """Forget the stream: the next stamp is ``first`` (t0 re-taken unless fixed)."""
        self.origin_ns = self.fixed_origin_ns
        self.last_ns = None
        self._streak_start = self._streak_last = None
        self._streak = 0
        self._resuming = False

    def resume(self) -> None:
        """The input was paused on purpose (a lifecycle node deactivated, then activated).

        Until the next :meth:`accept`, a stamp more than ``max_gap`` after the last
        accepted one is a ``resume`` instead of a ``gap``; the time origin is kept.
        """
        self._resuming = True

    def _check_lead(self, stamp_ns: int, clock: Callable[[], int] | None) -> None:
        if self.max_lead_ns <= 0 or clock is None:
            return
        now_ns = clock()
        if now_ns > 0 and stamp_ns - now_ns > self.max_lead_ns:
            raise MessageRejected(
                f"stamp {stamp_ns / NS_PER_S:.9f} s is {(stamp_ns - now_ns) / NS_PER_S:.3f} s "
                f"ahead of this node's clock (more than max_stamp_lead = "
                f"{self.max_lead_ns / NS_PER_S:g} s)"
            )

    def check(self, stamp_ns: int, clock: Callable[[], int] | None = None) -> StampVerdict:
        """Classify ``stamp_ns``; call :meth:`accept` once the sample was used.

        Parameters
        ----------
        stamp_ns : int
            The message's stamp [ns].
        clock : callable, optional
            The node's clock [ns], read only for a ``first`` or ``gap`` stamp (a
            reading of 0, sim time before any ``/clock``, skips the lead check).

        Raises
        ------
        MessageRejected
            Older than the last accepted stamp (and not a restart), or a ``first`` /
            ``gap`` / ``resume`` stamp too far ahead of the node's clock.
        """
        last = self.last_ns
        if last is None:
            self._check_lead(stamp_ns, clock)
            return StampVerdict("first", stamp_ns, 0)
        delta = stamp_ns - last
        if delta == 0:
            return StampVerdict("duplicate", stamp_ns, 0)
        if delta > 0:
            self._streak = 0
            if delta <= self.max_gap_ns:
                return StampVerdict("next", stamp_ns, delta)
            self._check_lead(stamp_ns, clock)
            return StampVerdict("resume" if self._resuming else "gap", stamp_ns, delta)
        prev = self._streak_last
        if prev is not None and 0 < stamp_ns - prev <= self.max_gap_ns:
            self._streak += 1
        else:
            self._streak, self._streak_start = 1, stamp_ns
        self._streak_last = stamp_ns
        if self._streak >= RESYNC_AFTER:
            start = self._streak_start
            self._streak, self._streak_start, self._streak_last = 0, None, None
            if self.fixed_origin_ns is None:
                self.origin_ns = start
            return StampVerdict("restart", stamp_ns, 0)
        raise MessageRejected(
            f"stamp {stamp_ns / NS_PER_S:.9f} s is older than the last accepted "
            f"{last / NS_PER_S:.9f} s"
        )

    def accept(self, stamp_ns: int) -> None:
        """Record ``stamp_ns`` as the last accepted stamp (the first one sets t0)."""
        if self.origin_ns is None:
            self.origin_ns = stamp_ns
        self.last_ns = stamp_ns
        self._resuming = False

    def time_of(self, stamp_ns: int) -> float:
        """Time of a stamp relative to t0 [s], as the numerics use it.

        On the grid of t0 (``(stamp − t0) = k·dt_ns``) this is ``k * dt``, the float
        the offline simulator computes (docs/design.md §3); off the grid ``(stamp − t0)/1e9``.
        """
        origin = stamp_ns if self.origin_ns is None else self.origin_ns
        k, rem = divmod(stamp_ns - origin, self.dt_ns)
        if rem == 0:
            return k * self.dt
        return (stamp_ns - origin) / NS_PER_S

    def grid_index(self, stamp_ns: int) -> int | None:
        """Sample index k of a stamp on the grid of t0, or None when off the grid."""
        origin = stamp_ns if self.origin_ns is None else self.origin_ns
        k, rem = divmod(stamp_ns - origin, self.dt_ns)
        return None if rem else k
