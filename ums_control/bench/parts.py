"""The parts of ``ums-control benchmark`` and what each produced (no ROS import here).

Every part of the benchmark (bag writing, the offline FJM run, ``simulate`` against a
plain-numpy loop, the Monte Carlo, the large task; start-up, the bare ring, the
lock-step pipeline, observer and controller fused, real time at 1 kHz on the default
scheduler, with SCHED_FIFO and with the default scheduler's options, composed mode) runs
through :func:`run_part`: its figures go into the flat result, an exception becomes
``<part>_error``, and :class:`PartStatus` says how many rows it produced and which
``*_error`` entries it left. ``ums-control benchmark`` prints the status of every part at
the end and exits 1 when one failed; the CI smoke test
(``test/analysis/test_benchmark_smoke.py``) runs ``--quick`` and asserts exactly that.
"""

from __future__ import annotations

import time
from collections.abc import Callable, MutableMapping
from dataclasses import dataclass, field
from typing import Any

OFFLINE_PARTS = (
    "bag_writing", "fjm_run", "simulate_process", "class1", "montecarlo", "large_task"
)  # fmt: skip
"""The offline parts, in the order they run (the last two: ``--montecarlo`` too)."""
ROS_PARTS = (
    "startup", "ring", "lockstep", "fused", "realtime", "realtime_fifo", "realtime_options",
    "composed",
)  # fmt: skip
"""The ROS parts, in the order they run."""


@dataclass
class PartStatus:
    """What one part produced.

    Attributes
    ----------
    rows : int
        Figures it added that are not errors.
    errors : dict
        Its ``*_error`` entries (key → message); empty when it worked.
    seconds : float
        Its wall time [s].
    """

    rows: int = 0
    errors: dict[str, str] = field(default_factory=dict)
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        """Rows and no error."""
        return self.rows > 0 and not self.errors

    def as_dict(self) -> dict[str, Any]:
        """Plain data (the ``parts`` entry of ``--json``)."""
        return {"rows": self.rows, "errors": dict(self.errors), "seconds": self.seconds}


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return f"{type(exc).__name__}: {text.splitlines()[0]}"[:300]


def run_part(
    name: str,
    out: MutableMapping[str, Any],
    status: MutableMapping[str, PartStatus],
    fn: Callable[[], Any],
) -> None:
    """Run part ``name``; ``fn`` adds its figures to ``out`` (or returns a dict of them).

    An exception of ``fn`` is caught into ``out[name + "_error"]``; the part's
    :class:`PartStatus` goes into ``status[name]``.
    """
    before = set(out)
    t0 = time.monotonic()
    try:
        got = fn()
        if isinstance(got, dict):
            out.update(got)
    except Exception as exc:  # noqa: BLE001 - a failing part is a row of the result
        out[f"{name}_error"] = _one_line(exc)
    new = [k for k in out if k not in before]
    errors = {k: str(out[k]) for k in new if k.endswith("_error")}
    status[name] = PartStatus(len(new) - len(errors), errors, round(time.monotonic() - t0, 1))


def status_lines(status: MutableMapping[str, PartStatus]) -> list[str]:
    """One line per part: ``ok`` with its rows and seconds, or ``FAILED`` and why."""
    lines = []
    for name, st in status.items():
        if st.ok:
            lines.append(f"  part {name:18s} ok      {st.rows:3d} rows  {st.seconds:6.1f} s")
        else:
            why = "; ".join(f"{k}: {v}" for k, v in st.errors.items()) or "no rows"
            lines.append(
                f"  part {name:18s} FAILED  {st.rows:3d} rows  {st.seconds:6.1f} s  {why}"
            )
    return lines


__all__ = ["OFFLINE_PARTS", "ROS_PARTS", "PartStatus", "run_part", "status_lines"]
