"""The lock-step handshake of the plant node (docs/design.md §7): one command per sample.

Steps 3 to 5 of the protocol in :mod:`.plant_node`: a command answers the awaited
sample k (:meth:`PlantLockstep._step` advances and publishes k+1, or ends the run
after N); until sample 0 is answered its measurement is published again every
``lockstep_resend`` s, and since a Float64MultiArray has no stamp the repeated
answers to sample 0 are absorbed as ``duplicate_commands`` so that none is taken
for u_1.
"""

from __future__ import annotations

import time
from typing import Any

from ..interface import MessageRejected
from .plant_sampling import PlantSampling


class PlantLockstep(PlantSampling):
    """The lock-step half of :class:`~.plant_node.PlantNode` (module docstring)."""

    _resend: float
    _resend_timer: Any
    _final: tuple[float, ...] | None
    _answers0: int
    _u0: tuple[float, ...]
    _absorb_until: float
    _wait_since: float

    def _check_resend(self) -> None:
        if not (self.waiting and self.k == 0):
            if self._resend_timer is not None and self.k > 0:
                self._resend_timer.cancel()
            return
        now = time.monotonic()
        if self._answers0:
            if now >= self._absorb_until:
                self._answers0 = 0
                self._step(self._u0)
            return
        if now - self._wait_since >= self._resend:
            self.health.count("resends")
            self.get_logger().warning(
                "no command for sample 0 yet: publishing sample 0 again", throttle_duration_sec=1.0
            )
            self._publish_sample(0, measurement_only=True)
            self._wait_since = now

    def _lockstep_command(self, u: tuple[float, ...]) -> None:
        if not self.waiting:
            self.health.count("unexpected_commands")
            return
        now = time.monotonic()
        self.health.last_input = now
        resends = self.health.extra["resends"]
        if self.k == 0 and resends and self._loop is not None:
            # Sample 0 went out 1 + resends times and a Float64MultiArray command has no
            # stamp: take the first answer, absorb the repeats (same value) until all
            # came or 2 resend periods passed, so none is mistaken for u_1.
            self._answers0 += 1
            if self._answers0 == 1:
                self._u0 = u
                self._absorb_until = now + 2.0 * self._resend
            else:
                self.health.count("duplicate_commands")
            if self._answers0 <= resends and now < self._absorb_until:
                return
            u = self._u0
            self._answers0 = 0
        self._step(u)

    def _step(self, u: tuple[float, ...]) -> bool:
        """Accept u_k: advance and publish sample k+1, or finish after sample N.

        Returns False (command rejected and counted, still waiting) when ``u`` would
        make the state non-finite.
        """
        if self.k >= self.steps:
            self._final = u
            self._finish()
            return True
        try:
            self._advance(u)
        except MessageRejected as exc:
            self.reject(self._cmd_topic, exc.reason)
            if not self._finite_successor(self._zero):
                self._diverge(u)
            return False
        self._publish_sample(self.k)
        self._wait_since = time.monotonic()
        return True
