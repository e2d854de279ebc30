"""The controller node's check of the rate it receives (docs/design.md §5, §7.1).

The node measures the rate it actually receives and warns when the discrete boundary-layer
check of docs/design.md §5 fails at that rate (ρ ≥ 1: S alternates sign every sample; ρ ≥ 2:
unstable). Moved verbatim from ``ros/controller_node.py`` (one concept per module);
:class:`~.controller_node.ControllerNode` derives from :class:`ReceivedRateCheck`.
"""

from __future__ import annotations

import statistics
import time
from collections import deque
from typing import Any

from ..core.gain_layer import sampled_boundary_layer
from ..interface import NS_PER_S
from .managed import UmsLifecycleNode

__all__ = [
    "RATE_CHECK_PERIOD",
    "RATE_MIN_SAMPLES",
    "RATE_WARN_PERIOD",
    "RATE_WINDOW",
    "ReceivedRateCheck",
]

RATE_WINDOW = 200
"""Accepted inputs whose median interval gives the received rate."""
RATE_MIN_SAMPLES = 20
"""Inputs needed before the received rate is judged."""
RATE_CHECK_PERIOD = 1.0
"""Period of the received-rate check [s] (wall clock)."""
RATE_WARN_PERIOD = 10.0
"""A failing boundary-layer check at the received rate warns at most this often [s]."""


class ReceivedRateCheck(UmsLifecycleNode):
    """The received-rate part of :class:`~.controller_node.ControllerNode` (module doc).

    The node sets the attributes below in ``on_configured``.
    """

    _intervals: deque[int]
    _scenario: Any
    input_rate: float | None
    boundary_layer_ratio: float | None
    _rate_warned_at: float

    def check_input_rate(self) -> None:
        """Measure the received input rate; warn when the boundary layer fails at it.

        The rate is 1 / median interval of the last :data:`RATE_WINDOW` accepted
        inputs; the check is docs/design.md §5's discrete boundary layer
        (:func:`~ums_control.core.gain_layer.sampled_boundary_layer`) at that period:
        ρ ≥ 1 makes S alternate sign every sample, ρ ≥ 2 is unstable. A failing
        check warns at once and then every :data:`RATE_WARN_PERIOD` seconds.
        """
        if len(self._intervals) < RATE_MIN_SAMPLES:
            return
        period = statistics.median(self._intervals) / NS_PER_S
        if period <= 0.0:
            return
        self.input_rate = 1.0 / period
        bl = sampled_boundary_layer(self._scenario.controller, period)
        self.boundary_layer_ratio = float(bl["ratio"])
        if bl["monotone"]:
            return
        now = time.monotonic()
        if now - self._rate_warned_at < RATE_WARN_PERIOD:
            return
        self._rate_warned_at = now
        what = "unstable (rho >= 2)" if not bl["stable"] else "S alternates sign (rho >= 1)"
        self.get_logger().warning(
            f"input rate {self.input_rate:.1f} Hz: the discrete boundary layer fails at this "
            f"rate, rho = {self.boundary_layer_ratio:.3g}: {what}; lower the reaching gains or "
            f"raise the rate (ums-control check-gains SCENARIO --rate {self.input_rate:.0f})"
        )
