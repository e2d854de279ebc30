"""What a ums_control node counts and reports on ``/diagnostics`` (docs/design.md §7).

:class:`Health` holds the counters :class:`~.node.UmsNode` publishes;
:func:`diagnostic_level` is a ``DiagnosticStatus`` level as the int it publishes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticStatus


@dataclass
class Health:
    """Counters a node reports on ``/diagnostics``.

    Attributes
    ----------
    samples : int
        Valid inputs processed (or samples published, for the plant).
    rejected : int
        Messages rejected by validation (never entered any state).
    saturations : int
        Samples whose effort hit the controller's limit.
    deadline_misses : int
        Samples whose processing took longer than one sample period (the realtime
        plant: ticks more than 1.5 periods after the previous one).
    last_input : float or None
        ``time.monotonic()`` of the last valid input.
    last_reason : str
        Reason of the last rejection.
    extra : dict
        Node-specific counters.
    """

    samples: int = 0
    rejected: int = 0
    saturations: int = 0
    deadline_misses: int = 0
    last_input: float | None = None
    last_reason: str = ""
    extra: dict[str, int] = field(default_factory=dict)
    _rate_mark: tuple[float, int] = (0.0, 0)

    def count(self, key: str, n: int = 1) -> None:
        """Add ``n`` to the node-specific counter ``key``."""
        self.extra[key] = self.extra.get(key, 0) + n

    def rate(self, now: float) -> float:
        """Samples per second since the previous call."""
        t0, n0 = self._rate_mark
        self._rate_mark = (now, self.samples)
        if t0 == 0.0 or now <= t0:
            return 0.0
        return (self.samples - n0) / (now - t0)


def diagnostic_level(name: str) -> int:
    """``DiagnosticStatus`` level constant (``OK``, ``WARN``, ``ERROR``, ``STALE``) as int."""
    return int.from_bytes(getattr(DiagnosticStatus, name), "little")
