"""The paper's Table 2 settling/overshoot claims, one definition for every report.

Table 2 claims, for the link position q_l, "output settles in 2.5 s without overshoot"
for the proposed scheme (PBSMO + PBHSMC) and "output settles in 12 s with overshoot
≤ 20 %" for the baseline (SMO + HSMC). The first is a bound; the second describes what
the baseline does, so it is read as a settling time near 12 s (±3 s) with an overshoot
(more than the no-overshoot tolerance) of at most 20 %. Both ``report.md``
(:mod:`.report`) and ``docs/reproduction.md`` (:mod:`.reproduce`) judge with these, each
claim only for runs of its own scheme. Metrics as in docs/design.md §4 (settling band
2 % of max|x3d|, overshoot in % of max|x3d|).

Imports: nothing of ours.
"""

from __future__ import annotations

from dataclasses import dataclass

NO_OVERSHOOT_TOL_PCT = 0.5
"""Overshoot [% of max|x3d|] up to which a run counts as "without overshoot"."""


@dataclass(frozen=True)
class SchemeClaim:
    """One scheme's settling/overshoot claim of Table 2 (link position q_l).

    Attributes
    ----------
    role : str
        ``"proposed"`` or ``"baseline"``, the paper's words for the two schemes.
    observer, controller : str
        The scheme's observer and controller kinds.
    text : str
        The claim as written in the table.
    settling_min, settling_max : float
        Settling times [s] that meet the claim, inclusive.
    overshoot_max : float
        Largest overshoot [%] that meets the claim, inclusive.
    overshoot_above : float or None
        The overshoot [%] must exceed this ("with overshoot"); None: no lower bound.
    """

    role: str
    observer: str
    controller: str
    text: str
    settling_min: float
    settling_max: float
    overshoot_max: float
    overshoot_above: float | None = None

    @property
    def name(self) -> str:
        """``"PBSMO + PBHSMC"``: the scheme as the paper names it."""
        return f"{self.observer.upper()} + {self.controller.upper()}"

    @property
    def reading(self) -> str:
        """How the claim is judged, in words (``"settling ≤ 2.5 s, overshoot ≤ 0.5 %"``)."""
        if self.settling_min > 0.0:
            settle = f"settling in [{self.settling_min:g}, {self.settling_max:g}] s"
        else:
            settle = f"settling ≤ {self.settling_max:g} s"
        if self.overshoot_above is None:
            over = f"overshoot ≤ {self.overshoot_max:g} %"
        else:
            over = f"overshoot in ({self.overshoot_above:g}, {self.overshoot_max:g}] %"
        return f"{settle}, {over}"

    def meets(self, settling_time: float | None, overshoot_pct: float | None) -> bool:
        """Does a run with these metrics meet the claim (not settled: no)?"""
        if settling_time is None or overshoot_pct is None:
            return False
        ts, ov = float(settling_time), float(overshoot_pct)
        if not self.settling_min <= ts <= self.settling_max or ov > self.overshoot_max:
            return False
        return self.overshoot_above is None or ov > self.overshoot_above


PROPOSED = SchemeClaim(
    "proposed",
    "pbsmo",
    "pbhsmc",
    "settles in ≤ 2.5 s without overshoot",
    settling_min=0.0,
    settling_max=2.5,
    overshoot_max=NO_OVERSHOOT_TOL_PCT,
)
BASELINE = SchemeClaim(
    "baseline",
    "smo",
    "hsmc",
    "settles in 12 s with overshoot ≤ 20 %",
    settling_min=9.0,
    settling_max=15.0,
    overshoot_max=20.0,
    overshoot_above=NO_OVERSHOOT_TOL_PCT,
)
CLAIMS: tuple[SchemeClaim, ...] = (PROPOSED, BASELINE)
"""Table 2's per-scheme claims; each is judged only for runs of its own scheme."""
