"""The Markdown of ``table.md``: one column per run, one row per metric with its unit.

For FJM runs the table also has the two settling/overshoot claims of the paper's Table 2,
each judged yes/no with the numbers for the runs of its own scheme only
(:data:`~ums_control.analysis.claims.CLAIMS`, :func:`scheme_of`, :func:`judge_claim`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from ..core.metrics import FJM_WINDOW_START, SETTLING_MARGIN
from ..core.sim_result import SimResult
from ..systems import SYSTEMS, system_for
from .claims import CLAIMS, SchemeClaim
from .run_files import incomplete


def _num(v: Any) -> str:
    if v is None:
        return "—"
    f = float(v)
    if not math.isfinite(f):
        return "—"
    if f == 0.0:
        return "0"
    a = abs(f)
    if a >= 1e4:
        return f"{f:,.0f}"
    if a < 1e-3:
        return f"{f:.3e}"
    return f"{f:.4g}"


def _time(v: Any, none: str) -> str:
    return none if v is None else f"{float(v):.3f}"


def _pct(v: Any) -> str:
    return "—" if v is None else f"{float(v):.2f}"


def _md(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _value(m: Mapping[str, Any], key: str) -> Any:
    if "." in key:
        name, idx = key.split(".")
        seq = m.get(name)
        return None if seq is None else seq[int(idx)]
    return m.get(key)


def _cell(v: Any, kind: str) -> str:
    if isinstance(v, list):  # a batch run that was not expanded
        return ", ".join(_cell(x, kind) for x in v)
    if kind == "settle":
        return _time(v, "not settled")
    if kind == "reach":
        return _time(v, "never")
    if kind == "pct":
        return _pct(v)
    return _num(v)


def _kind_of(result: SimResult, section: str) -> str:
    sec = result.meta.get(section)
    if not isinstance(sec, Mapping):
        return "—"
    default = "pbhsmc" if section == "controller" and "k4" in sec else "—"  # USV: one law
    kind = str(sec.get("kind", default))
    sigma = sec.get("sigma")
    return f"{kind} ({sigma} σ)" if section == "controller" and sigma else kind


def _settings_rows(runs: Sequence[tuple[str, SimResult]]) -> list[list[str]]:
    def meta(r: SimResult, k: str) -> str:
        v = r.meta.get(k)
        return "—" if v is None else _md(v)

    def dist(r: SimResult) -> str:
        d = r.meta.get("disturbance")
        if d is None:
            return "—"
        scale = r.meta.get("disturbance_scale")
        return _md(d if scale in (None, 1, 1.0) or d == "none" else f"{d} × {scale}")

    def ms(r: SimResult) -> str:
        dt = r.meta.get("dt")
        return "—" if dt is None else f"{1e3 * float(dt):g}"

    rows = [
        ["scenario", "", *(meta(r, "scenario") for _, r in runs)],
        ["disturbance", "", *(dist(r) for _, r in runs)],
        ["sample period dt", "ms", *(ms(r) for _, r in runs)],
        ["duration T", "s", *(f"{float(r['t'][-1]):g}" for _, r in runs)],
        ["seed", "", *(meta(r, "seed") for _, r in runs)],
    ]
    if runs and system_for(runs[0][1].model).has_observer:
        rows.insert(1, ["observer", "", *(_kind_of(r, "observer") for _, r in runs)])
        rows.insert(2, ["controller", "", *(_kind_of(r, "controller") for _, r in runs)])
    else:
        rows.insert(1, ["controller", "", *(_kind_of(r, "controller") for _, r in runs)])
    return rows


OTHER_SCHEME = "— (not this scheme's claim)"
"""A claim row's cell for a run of the other (or of neither) scheme."""


def scheme_of(result: SimResult) -> SchemeClaim | None:
    """The Table 2 scheme an FJM run belongs to (by its observer and controller), or None."""
    if not system_for(result.model).paper_table2:
        return None
    kinds = []
    for section in ("observer", "controller"):
        sec = result.meta.get(section)
        kinds.append(str(sec.get("kind", "")) if isinstance(sec, Mapping) else "")
    return next((c for c in CLAIMS if [c.observer, c.controller] == kinds), None)


def _claim_numbers(ts: Any, ov: Any) -> str:
    settle = "not settled" if ts is None else f"settles at {float(ts):.3f} s"
    return f"{settle}, overshoot {_pct(ov)} %"


def judge_claim(m: Mapping[str, Any], T: float, claim: SchemeClaim) -> tuple[str, str]:
    """``(verdict, numbers)`` of ``claim`` on one run's metrics ``m`` of duration ``T`` [s].

    ``verdict`` is ``"yes"``, ``"no"`` or ``"n/a"`` (a run too short to settle within
    the claim: a settling time later than T − 5 s counts as not settled).
    """
    ts, ov = m.get("settling_time"), m.get("overshoot_pct")
    nums = _claim_numbers(ts, ov)
    if ts is None and T - SETTLING_MARGIN < claim.settling_max:
        return "n/a", f"run too short (T − 5 s = {T - SETTLING_MARGIN:g} s); {nums}"
    return ("yes" if claim.meets(ts, ov) else "no"), nums


def _claim_cell(m: Mapping[str, Any], T: float, claim: SchemeClaim, result: SimResult) -> str:
    if scheme_of(result) is not claim:
        return OTHER_SCHEME
    verdict, nums = judge_claim(m, T, claim)
    return f"{verdict}: {nums}" if verdict == "n/a" else f"{verdict} ({nums})"


_UNIT_SLOTS = {"{x1}": 0, "{x2}": 1, "{x3}": 2, "{x4}": 3, "{u}": None}
"""Unit placeholders of a ``report_rows`` unit: a system whose units come with its file
(``model: class1``: ``state_units``, ``effort_unit``, in each run's meta)."""


def _resolve_units(unit: str, runs: Sequence[tuple[str, SimResult]]) -> str:
    """``unit`` with each placeholder replaced by the runs' unit ("" when every run gives
    none), "unit of x3" (say) when the runs disagree."""
    for slot, index in _UNIT_SLOTS.items():
        if slot not in unit:
            continue
        found = set()
        for _, r in runs:
            units = r.meta.get("state_units") or ["", "", "", ""]
            found.add(str(r.meta.get("effort_unit") or "") if index is None else str(units[index]))
        name = slot.strip("{}")
        if len(found) == 1:  # "" for all: dimensionless (a normalised coordinate)
            one = found.pop()
            bare = unit.replace(f"{slot}·", "").replace(slot, "")
            unit = unit.replace(slot, one) if one else bare
        elif unit == slot:
            unit = f"unit of {name}"
        else:
            unit = unit.replace(slot, f"({name})")
    return unit


def _table(
    model: str, runs: Sequence[tuple[str, SimResult]], metrics: Mapping[str, Mapping[str, Any]]
) -> list[str]:
    header = ["metric", "unit", *(_md(lb) for lb, _ in runs)]
    lines = [
        "| " + " | ".join(header) + " |",
        "|" + "|".join(["---", "---", *(["---:"] * len(runs))]) + "|",
    ]
    rows = _settings_rows(runs)
    system = system_for(model)
    for key, name, unit, kind in system.report_rows:
        unit = _resolve_units(unit, runs)
        rows.append([name, unit, *(_cell(_value(metrics[lb], key), kind) for lb, _ in runs)])
    if system.paper_table2:
        ends = [float(r["t"][-1]) for _, r in runs]
        for claim in CLAIMS:
            cells = (_claim_cell(metrics[lb], T, claim, r) for (lb, r), T in zip(runs, ends))
            rows.append(
                [f"Table 2 claim, {claim.role} ({claim.name}): {claim.text}", "yes/no", *cells]
            )
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return lines


def _notes(model: str) -> list[str]:
    system = system_for(model)
    if system.paper_table2:
        return [
            f"Metrics: e3 = q_l − x3d with the true link angle; steady window "
            f"[{FJM_WINDOW_START:g} s, T]; a settling time later than T − "
            f"{SETTLING_MARGIN:g} s counts as not settled. Observer errors are true − "
            "estimate. "
            "Each Table 2 claim is the paper's claim for one scheme and is judged only "
            "for the runs of that scheme (by their observer and controller), as "
            + "; ".join(f"{c.role}: {c.reading}" for c in CLAIMS)
            + f' (overshoot in % of max|x3d|); the other runs show "{OTHER_SCHEME}".',
        ]
    return list(system.report_notes)


def table_markdown(
    runs: Sequence[tuple[str, SimResult]],
    metrics: Mapping[str, Mapping[str, Any]],
    heading_level: int = 1,
) -> str:
    """The Markdown of ``table.md``: one table per model present, one column per run."""
    h = "#" * heading_level
    out = [f"{h} Performance comparison (cf. paper Table 2)", ""]
    for model, title in ((s.name, s.title) for s in SYSTEMS.values()):
        group = [(lb, r) for lb, r in runs if r.model == model]
        if not group:
            continue
        out += [f"{h}# {title} ({model.upper()})", ""]
        out += _table(model, group, metrics)
        out += ["", *_notes(model), ""]
        for lb, r in group:
            if incomplete(r):
                out += [f"**Incomplete: {_md(lb)}**: {_md('; '.join(incomplete(r)))}.", ""]
    return "\n".join(out)
