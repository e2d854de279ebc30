"""The verdict that opens ``report.md``: each Table 2 claim judged for its own scheme.

One sentence per scheme present, and one on the tracking and chattering rows of Table 2
when both schemes ran with the same disturbance (:func:`verdict_markdown`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from ..core.metrics import FJM_WINDOW_START
from ..core.sim_result import SimResult
from ..systems import system_for
from .claims import CLAIMS, SchemeClaim
from .report_table import _md, _num, judge_claim, scheme_of


def _runs_list(items: Sequence[str]) -> str:
    if len(items) <= 2:
        return " and ".join(items)
    return ", ".join(items[:-1]) + ", and " + items[-1]


def _claim_sentence(
    claim: SchemeClaim,
    own: Sequence[tuple[str, SimResult]],
    metrics: Mapping[str, Mapping[str, Any]],
) -> str:
    """One sentence: ``claim`` judged on each run of its own scheme."""
    said = {"yes": "holds", "no": "does not hold", "n/a": "cannot be judged"}
    clauses = []
    for verdict in ("yes", "no", "n/a"):
        runs = []
        for lb, r in own:
            v, nums = judge_claim(metrics[lb], float(r["t"][-1]), claim)
            if v == verdict:
                runs.append(f"{_md(lb)} ({nums})")
        if runs:
            clauses.append(f"{said[verdict]} in {_runs_list(runs)}")
    return (
        f"The {claim.role} scheme's Table 2 claim ({claim.name}: {claim.text}) "
        + "; ".join(clauses)
        + "."
    )


def _all_less(
    key: str,
    proposed: Sequence[tuple[str, SimResult]],
    baseline: Sequence[tuple[str, SimResult]],
    metrics: Mapping[str, Mapping[str, Any]],
) -> bool | None:
    """Every proposed run's ``key`` below every baseline run's (None: not all measured)."""
    p = [metrics[lb].get(key) for lb, _ in proposed]
    b = [metrics[lb].get(key) for lb, _ in baseline]
    if any(v is None for v in p + b):
        return None
    return max(float(v) for v in p) < min(float(v) for v in b)  # type: ignore[arg-type]


def _comparison_sentence(
    proposed: Sequence[tuple[str, SimResult]],
    baseline: Sequence[tuple[str, SimResult]],
    metrics: Mapping[str, Mapping[str, Any]],
) -> str:
    """Table 2's tracking and chattering rows: the proposed runs against the baseline's."""

    def nums(key: str, runs: Sequence[tuple[str, SimResult]]) -> str:
        return ", ".join(_num(metrics[lb].get(key)) for lb, _ in runs)

    parts = []
    for row, key, what, unit in (
        ("tracking (proposed 'very good', baseline 'good')", "e3_rms", "e3 RMS", "rad"),
        (
            "chattering (proposed 'approximately none', baseline 'yes')",
            "effort_tv_ss",
            "TV(u)",
            "N·m",
        ),
    ):
        ok = _all_less(key, proposed, baseline, metrics)
        said = {True: "holds", False: "does not hold", None: "cannot be judged"}[ok]
        parts.append(
            f"{row} {said}: {what} over [{FJM_WINDOW_START:g} s, T] "
            f"{nums(key, proposed)} {unit} against {nums(key, baseline)} {unit}"
        )
    return "Of the comparisons between the schemes, " + "; ".join(parts) + "."


def _disturbance(r: SimResult) -> tuple[Any, Any]:
    return r.meta.get("disturbance"), r.meta.get("disturbance_scale", 1.0)


def verdict_markdown(
    runs: Sequence[tuple[str, SimResult]], metrics: Mapping[str, Mapping[str, Any]]
) -> str:
    """The verdict that opens ``report.md``: each Table 2 claim for its own scheme.

    One sentence per scheme present (its settling/overshoot claim on each of its runs,
    :func:`judge_claim`), and, when both schemes ran with the same disturbance, one
    on the tracking (e3 RMS) and chattering (TV of u over the steady window) rows,
    which compare the schemes. Runs of neither scheme, and USV runs (Table 2 is the
    FJM's), are said to be unjudged.
    """
    fjm = [(lb, r) for lb, r in runs if system_for(r.model).paper_table2]
    if not fjm:
        return (
            "**Verdict.** The paper's Table 2 compares the schemes on the flexible-joint "
            "manipulator only; this report has no FJM run, so no Table 2 claim is judged."
        )
    out = []
    by_role = {c.role: [(lb, r) for lb, r in fjm if scheme_of(r) is c] for c in CLAIMS}
    for claim in CLAIMS:
        if by_role[claim.role]:
            out.append(_claim_sentence(claim, by_role[claim.role], metrics))
    proposed, baseline = by_role["proposed"], by_role["baseline"]
    if proposed and baseline:
        same = _disturbance(baseline[0][1])
        p_same = [(lb, r) for lb, r in proposed if _disturbance(r) == same]
        b_same = [(lb, r) for lb, r in baseline if _disturbance(r) == same]
        if p_same:
            out.append(_comparison_sentence(p_same, b_same, metrics))
    other = [lb for lb, r in fjm if scheme_of(r) is None]
    if other:
        names = _runs_list([_md(lb) for lb in other])
        out.append(f"No Table 2 claim is judged for {names}: neither scheme of Table 2.")
    return "**Verdict.** " + " ".join(out)
