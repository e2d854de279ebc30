"""A node's control-loop topics (docs/design.md §7, §7.1): QoS, stamps, readers, values.

The loop QoS (:func:`loop_qos`), the stamp check of a node's input
(:func:`input_tracker`), the ``wait_subscribers`` entries
(:func:`parse_wait_subscribers`) and the finiteness of a state (:func:`all_finite`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ...config import ConfigError
from ...interface import NS_PER_S, StampTracker
from ...params import DEFAULT_INPUT_RELIABILITY, INPUT_RELIABILITIES


def loop_qos(depth: int, reliability: str = DEFAULT_INPUT_RELIABILITY) -> QoSProfile:
    """QoS of the control-loop topics: reliable, keep-last ``depth``, volatile (docs/design.md §7).

    ``reliability="best_effort"`` is for a measured input only (``input_reliability``): a
    best-effort subscription also matches a best-effort publisher (a driver or simulator
    bridge on the sensor-data QoS), which a reliable one never does.
    """
    if reliability not in INPUT_RELIABILITIES:
        raise ValueError(f"reliability {reliability!r}: expected one of {INPUT_RELIABILITIES}")
    policy = ReliabilityPolicy[reliability.upper()]
    return QoSProfile(  # type: ignore[no-untyped-call]
        reliability=policy,
        history=HistoryPolicy.KEEP_LAST,
        depth=int(depth),
        durability=DurabilityPolicy.VOLATILE,
    )


def parse_wait_subscribers(entries: Sequence[str]) -> list[tuple[str, int]]:
    """``wait_subscribers`` entries ``topic:n`` as (topic, n); blanks are skipped.

    Raises
    ------
    ConfigError
        An entry that is not ``topic:n`` with n >= 0.
    """
    out = []
    for entry in entries:
        text = str(entry).strip()
        if not text:
            continue
        topic, _, count = text.rpartition(":")
        if not topic or not count.isdigit():
            raise ConfigError(f"wait_subscribers: {text!r} is not 'topic:n' (n >= 0)")
        out.append((topic, int(count)))
    return out


def input_tracker(dt_ns: int, dt: float, ros: Mapping[str, Any]) -> StampTracker:
    """The :class:`~ums_control.interface.StampTracker` of a node's input (docs/design.md §7.1).

    From the node's ROS-only parameters ``max_gap``, ``time_origin`` (< 0: the first
    accepted stamp) and ``max_stamp_lead`` [s].
    """
    origin = float(ros["time_origin"])
    return StampTracker(
        dt_ns,
        dt,
        max_gap_ns=round(float(ros["max_gap"]) * NS_PER_S),
        time_origin_ns=None if origin < 0.0 else round(origin * NS_PER_S),
        max_lead_ns=round(float(ros["max_stamp_lead"]) * NS_PER_S),
    )


def all_finite(values: Iterable[Any]) -> bool:
    """Every value is a finite number (scalars of a core state tuple)."""
    try:
        return all(math.isfinite(v) for v in values)
    except TypeError:
        return False
