"""The replay's pacing rule (ums_control/ros/replay_pacing.py) on a fake clock: no rclpy."""

from __future__ import annotations

import numpy as np

from ums_control.ros.replay_pacing import CATCH_UP, Pacer

RATE = 4.0
STAMPS = [k * 1_000_000 for k in range(2001)]
"""A 2 s bag at 1 kHz, as test_replay.py's demo bag [ns]."""


class FakeClock:
    """Wall time that moves only when slept on (and by what a test adds)."""

    def __init__(self, oversleep: float = 0.0) -> None:
        self.now = 100.0
        self.oversleep = oversleep

    def clock(self) -> float:
        return self.now

    def sleep(self, s: float) -> None:
        self.now += s + self.oversleep if s > 0 else 1e-6  # sleep(0) yields a moment


def play(fake: FakeClock, held: dict[int, float], **kwargs: float) -> tuple[np.ndarray, Pacer]:
    """Release STAMPS as replay_bag does; ``held[i]`` s pass right after message i goes
    out (a publication that blocked, a process not scheduled). The release times [s]."""
    pacer = Pacer(RATE, clock=fake.clock, sleep=fake.sleep, **kwargs)
    out = []
    for i, stamp in enumerate(STAMPS):
        pacer.wait(stamp)
        pacer.release(stamp)
        out.append(fake.now)
        fake.now += held.get(i, 0.0)
    return np.array(out), pacer


def _compression(t: np.ndarray) -> float:
    """Most any stretch of the releases came earlier than the bag's spacing allows [s]:
    max over i < j of (s_j - s_i) / rate - (t_j - t_i)."""
    due = (np.array(STAMPS) - STAMPS[0]) * 1e-9 / RATE
    lead = due - (t - t[0])  # how far ahead of the first-anchored schedule
    return float(np.max(lead - np.minimum.accumulate(lead)))


def test_a_replay_held_up_after_its_first_message_resumes_paced_not_in_a_burst() -> None:
    """The flake of test_replay_rate_namespace_and_clock (slope 0.093 for 0.25): held up
    0.3 s after the first message, the old rule (an anchored schedule, everything late
    sent at once) published the next ~1,200 messages in one burst. Now the schedule
    moves on by the 0.3 s once and every later gap is the bag's gap / rate."""
    t, pacer = play(FakeClock(), {0: 0.3})
    assert _compression(t) <= CATCH_UP, _compression(t)
    gaps = np.diff(t[1:])
    assert np.all(gaps >= 0.001 / RATE - 1e-9), gaps.min()
    assert len(pacer.shifts) == 1 and pacer.shifts[0][0] == 1
    assert abs(pacer.shifts[0][1] - (0.3 - 0.001 / RATE)) < 1e-9
    slope = np.polyfit(np.array(STAMPS[1:]) * 1e-9, t[1:], 1)[0]
    assert abs(slope - 1 / RATE) < 1e-3
    # the whole pass: the bag's length / rate plus the pause, nothing squeezed out
    assert abs((t[-1] - t[0]) - (2.0 / RATE + pacer.paused)) < 1e-3


def test_a_hold_up_mid_pass_pauses_the_schedule() -> None:
    """The same 0.3 s in the middle: the messages due meanwhile go out one by one after it."""
    t, pacer = play(FakeClock(), {1000: 0.3})
    assert _compression(t) <= CATCH_UP, _compression(t)
    assert [i for i, _ in pacer.shifts] == [1001]
    assert np.all(np.diff(t[1001:]) >= 0.001 / RATE - 1e-9)


def test_small_lateness_is_caught_up_without_drift() -> None:
    """Every sleep oversleeping 0.5 ms (and a 10 ms hiccup, under CATCH_UP) moves nothing:
    the last message goes out on the first-anchored schedule (no drift)."""
    fake = FakeClock(oversleep=0.0005)
    t, pacer = play(fake, {700: 0.010})
    assert pacer.shifts == []
    assert 0.009 < pacer.max_lag <= CATCH_UP
    assert abs((t[-1] - t[0]) - 2.0 / RATE) < 0.002
