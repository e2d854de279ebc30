"""Reports of recorded runs: metrics (design.md §4), a Table-2-style table, the paper's figures.

A *run* is an ``.npz`` written by :meth:`SimResult.save_npz` (the offline simulator)
or a rosbag2 directory (design.md §8; read by :func:`ums_control.bag.signals.signals_from_bag`).
:func:`report` writes into one output directory:

- ``metrics.json`` — ``{label: metrics_json(run)}`` (see :func:`metrics_json`);
- ``table.md`` — one column per run, one row per metric with its unit, plus for
  FJM runs the two settling/overshoot claims of the paper's Table 2, each judged yes/no
  with the numbers for the runs of its own scheme only (:data:`CLAIMS`, :func:`scheme_of`);
- the figures of :mod:`ums_control.analysis.figures` for the model(s) present;
- ``report.md`` — a verdict of two or three sentences (:func:`verdict_markdown`), then
  the table and the figures, embedded with relative links.

:func:`metrics_json` is the single place that shapes the JSON of one run; the
CLI's ``ums-control simulate --json`` uses it too. Nothing here imports rclpy, and
matplotlib (:mod:`.figures`) and the bag readers are imported only by the functions that
draw figures or read bags, so ``simulate --json`` loads neither.
"""

from __future__ import annotations

import json
import math
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..core.metrics import FJM_WINDOW_START, SETTLING_MARGIN
from ..core.simulate import SimResult
from ..systems import SYSTEMS, ConfigError, system_for
from .claims import CLAIMS, SchemeClaim

META_KEYS = ("scenario", "dt", "duration", "disturbance", "seed")
"""Run settings copied from a run's meta into its JSON (``None`` when absent)."""

METRIC_KEYS = {s.name: s.metric_keys for s in SYSTEMS.values()}
"""System → the metrics of its JSON (each description's ``metric_keys``)."""

REQUIRED_SIGNALS = {s.name: s.required_signals for s in SYSTEMS.values()}
"""Signals a run needs for its metrics and figures."""


class RunLoadError(ValueError):
    """A run file or directory cannot be read (one line naming the path)."""


# --------------------------------------------------------------------------- loading


def load_run(path: str | Path) -> SimResult:
    """Read one run: an ``.npz`` from :meth:`SimResult.save_npz` or a rosbag2 directory.

    Raises
    ------
    FileNotFoundError
        ``path`` does not exist.
    RunLoadError (a ValueError)
        Not an ``.npz`` written by ``save_npz``, not a rosbag2 directory, bag
        support (:mod:`ums_control.bag.signals`) unavailable, or signals missing.
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{p}: no such file or directory")
    if p.is_dir() or p.suffix == ".mcap":
        result = _load_bag(p)
    else:
        result = _load_npz(p)
    check_run(result, str(p))
    return result


def _load_npz(p: Path) -> SimResult:
    try:
        with p.open("rb") as fh:
            magic = fh.read(4)
    except OSError as exc:
        raise RunLoadError(f"{p}: cannot read: {exc.strerror}") from None
    if magic != b"PK\x03\x04":
        raise RunLoadError(
            f"{p}: not an .npz archive (expected a file written by SimResult.save_npz "
            "or a rosbag2 directory)"
        )
    try:
        return SimResult.load_npz(p)
    except KeyError as exc:
        raise RunLoadError(
            f"{p}: .npz without the {exc.args[0]!r} entry: not written by SimResult.save_npz"
        ) from None
    except (ValueError, OSError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        raise RunLoadError(f"{p}: cannot read as a SimResult .npz: {exc}") from None


def _load_bag(p: Path) -> SimResult:
    bag = p
    if p.is_file():  # an .mcap file inside a rosbag2 directory
        bag = p.parent
    if not (bag / "metadata.yaml").is_file() and not any(bag.glob("*.mcap")):
        raise RunLoadError(f"{bag}: not a rosbag2 directory (no metadata.yaml or .mcap file)")
    try:
        from ..bag.signals import signals_from_bag
    except ImportError as exc:
        raise RunLoadError(
            f"{bag}: reading rosbag2 directories needs ums_control.bag.signals "
            f"(signals_from_bag), which is not available: {exc}"
        ) from exc
    result = signals_from_bag(bag)
    if not isinstance(result, SimResult):
        raise RunLoadError(
            f"{bag}: signals_from_bag returned {type(result).__name__}, not a SimResult"
        )
    return result


def check_run(result: SimResult, source: str = "<run>") -> None:
    """Raise :class:`RunLoadError` unless ``result`` has a known model and its signals."""
    try:
        required = system_for(result.model).required_signals
    except ConfigError as exc:
        raise RunLoadError(f"{source}: {exc}") from None
    missing = [k for k in required if k not in result.signals]
    if missing:
        raise RunLoadError(
            f"{source}: {result.model.upper()} run lacks the signals {', '.join(missing)}"
        )
    n = np.asarray(result.signals["t"]).shape[0]
    if n < 2:
        raise RunLoadError(f"{source}: a run needs at least two samples")
    short = [k for k in required if np.asarray(result.signals[k]).shape[0] != n]
    if short:
        raise RunLoadError(f"{source}: signals {', '.join(short)} do not match t ({n} samples)")


def incomplete(result: SimResult) -> list[str]:
    """Why a run is incomplete (``meta["incomplete"]`` of a bag's run), else ``[]``.

    A bag that loads but holds less than its run (salvaged, samples missing, ended
    before its planned duration) says so here; :func:`report` writes the reasons into
    ``metrics.json``, ``table.md`` and ``report.md``, and ``ums-control report``
    prints them as ``incomplete: ...`` lines.
    """
    reasons = result.meta.get("incomplete")
    if not reasons:
        return []
    if isinstance(reasons, str):
        return [reasons]
    return [str(r) for r in reasons]


# --------------------------------------------------------------------------- JSON


def jsonable(obj: Any) -> Any:
    """``obj`` with numpy types as Python types and NaN/±inf as ``None`` (JSON null)."""
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.generic):
        return jsonable(obj.item())
    return obj


def metrics_json(result: SimResult) -> dict[str, Any]:
    """The JSON object of one run: the docs/design.md §4 metrics of its model plus its settings.

    Keys: FJM ``e3_rms, e3_max, iae, settling_time, overshoot_pct, peak_effort,
    effort_tv, effort_tv_ss, observer_rms`` (list of 4), ``reaching_time``; USV
    ``position_error_final, z1e_rms, z2e_rms, z3e_rms, heading_settling_time,
    along_track_settling_time, tau_u_initial, tau_r_initial, peak_tau_u, peak_tau_r,
    tau_u_tv, tau_r_tv``; then ``scenario, dt, duration, disturbance, seed`` from
    the run's meta; for an incomplete run (a bag, see :func:`incomplete`) also
    ``incomplete``, the list of reasons. NaN and "not settled"/"never" are ``None``;
    values are plain Python numbers (lists for a batch), ready for :func:`json.dumps`.
    """
    system = system_for(result.model)
    # A run shorter than the steady window (docs/design.md §4) has NaN → null window metrics.
    m = system.metrics(result.signals, result.meta)
    out: dict[str, Any] = {k: m[k] for k in system.metric_keys}
    for k in META_KEYS:
        out[k] = result.meta.get(k)
    if incomplete(result):
        out["incomplete"] = incomplete(result)
    shaped: dict[str, Any] = jsonable(out)
    return shaped


def dumps(obj: Any) -> str:
    """Strict JSON text (no NaN) of ``obj`` as written to ``metrics.json``."""
    return json.dumps(jsonable(obj), indent=2, ensure_ascii=False, allow_nan=False) + "\n"


# --------------------------------------------------------------------------- table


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


# --------------------------------------------------------------------------- verdict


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


# --------------------------------------------------------------------------- report


@dataclass(frozen=True)
class ReportResult:
    """What :func:`report` wrote.

    Attributes
    ----------
    out_dir : Path
    metrics_json, table_md, report_md : Path
    figures : tuple of Path
        Every PNG written, in report order.
    labels : tuple of str
        The run labels (column names, JSON keys), in input order.
    metrics : dict
        The content of ``metrics.json``.
    incomplete : dict
        Label to the reasons why that run is incomplete (:func:`incomplete`), for the
        incomplete runs only.
    """

    out_dir: Path
    metrics_json: Path
    table_md: Path
    report_md: Path
    figures: tuple[Path, ...]
    labels: tuple[str, ...]
    metrics: dict[str, dict[str, Any]]
    incomplete: dict[str, list[str]] = field(default_factory=dict)

    @property
    def paths(self) -> list[Path]:
        """Every file written."""
        return [self.metrics_json, self.table_md, self.report_md, *self.figures]


def _default_label(run: str | Path | SimResult, i: int) -> str:
    if isinstance(run, SimResult):
        return str(run.meta.get("scenario") or f"run{i + 1}")
    p = Path(run)
    return p.stem if p.suffix in (".npz", ".mcap") else p.name or f"run{i + 1}"


EXTENSION_SUFFIX = " (extension, not in the paper)"
"""Appended to the label (legends, table columns, captions) of a run with an extension."""


def _labelled(label: str, result: SimResult) -> str:
    """``label`` + :data:`EXTENSION_SUFFIX` for a run with an extension on (its offline
    meta's ``extension``, or a bag's recorded ``controller.integral_gain`` > 0 or
    ``controller.disturbance_compensation``, docs/design.md §1.5, §1.6)."""
    ctl = result.meta.get("controller")
    k_i = ctl.get("integral_gain", 0.0) if isinstance(ctl, Mapping) else 0.0
    dob = ctl.get("disturbance_compensation", False) if isinstance(ctl, Mapping) else False
    try:
        on = bool(result.meta.get("extension")) or bool(np.any(np.asarray(k_i, float) > 0.0))
        on = on or bool(dob)
    except (TypeError, ValueError):
        on = False
    return label + EXTENSION_SUFFIX if on and EXTENSION_SUFFIX not in label else label


def _unique(labels: Sequence[str]) -> list[str]:
    """Labels made unique, also once reduced to file-name characters."""
    from . import figures

    out: list[str] = []
    seen: set[str] = set()
    for lb in labels:
        cand, n = lb, 1
        while cand in out or figures.safe_label(cand) in seen:
            n += 1
            cand = f"{lb}-{n}"
        out.append(cand)
        seen.add(figures.safe_label(cand))
    return out


def _expand(label: str, result: SimResult) -> list[tuple[str, SimResult]]:
    """A batch result (signals of shape (N+1, B)) as B single runs ``label[i]``."""
    width = next((v.shape[1] for k, v in result.signals.items() if np.ndim(v) == 2), None)
    if width is None:
        return [(label, result)]
    return [(f"{label}[{i}]", result.select(i)) for i in range(width)]


def _source(run: str | Path | SimResult) -> str:
    return "(in memory)" if isinstance(run, SimResult) else str(run)


_FIG_CAPTIONS = {
    "fig03": "Fig. 3 — link angle q_l of each run against the reference x3d.",
    "fig04": "Fig. 4 — tracking error e3 = q_l − x3d.",
    "fig05": "Figs. 5–6 — observer estimation errors x̃1..x̃4 (true − estimate)",
    "fig07": "Figs. 7–8 — applied torque u (whole run and the first 2 s)",
    "fig10": "Fig. 10 — path in the (x, y) plane against the desired line y = x.",
    "fig11": "Fig. 11 — surge, sway and yaw velocities.",
    "fig12": "Fig. 12 — surge force τu and yaw moment τr (symlog, and after the transient).",
    "class1_tracking": "Unactuated coordinate x3 of each run against x3d, and e3 = x3 − x3d.",
    "class1_effort": "Effort u of each run.",
}


def _caption(path: Path, label_of: Mapping[str, str]) -> str:
    key = path.name[:5]
    cap = _FIG_CAPTIONS.get(key, _FIG_CAPTIONS.get(path.stem, path.stem))
    if key in ("fig05", "fig07"):
        cap += f", {label_of.get(path.name, '')}."
    return cap


def _report_markdown(
    runs: Sequence[tuple[str, SimResult]],
    metrics: Mapping[str, Mapping[str, Any]],
    sources: Mapping[str, str],
    table: str,
    figs: Sequence[Path],
    label_of: Mapping[str, str],
) -> str:
    out = ["# ums_control run report", "", verdict_markdown(runs, metrics), "", "Runs:", ""]
    for lb, r in runs:
        scen = r.meta.get("scenario", "—")
        out.append(
            f"- **{_md(lb)}** — {r.model.upper()}, scenario `{scen}`, "
            f"T = {float(r['t'][-1]):g} s; source `{sources[lb]}`"
            + (f"; **incomplete**: {_md('; '.join(incomplete(r)))}" if incomplete(r) else "")
        )
    out += ["", "Metrics as JSON: [metrics.json](metrics.json); table: [table.md](table.md).", ""]
    out += [table, "", "# Figures", ""]
    for p in figs:
        cap = _caption(p, label_of)
        out += [f"![{_md(cap)}]({p.name})", "", f"*{cap}*", ""]
    return "\n".join(out)


def report(
    runs: Sequence[str | Path | SimResult],
    out_dir: str | Path,
    labels: Sequence[str] | None = None,
) -> ReportResult:
    """Metrics, table, figures and ``report.md`` of ``runs`` into ``out_dir``.

    Parameters
    ----------
    runs : sequence of paths (``.npz`` or rosbag2 directory) or SimResult
        FJM and USV runs may be mixed: tables and figures are grouped by model.
        A batch result becomes one run per batch member (``label[i]``).
    out_dir : path
        Created if needed; existing files of the same names are overwritten.
    labels : sequence of str, optional
        One per entry of ``runs``; default: the file stem (or the scenario name
        of an in-memory result), with :data:`EXTENSION_SUFFIX` for a run with an
        extension. Duplicates get a ``-2``, ``-3`` suffix.

    Returns
    -------
    ReportResult
        The paths written and the metrics. Prints nothing.

    Raises
    ------
    FileNotFoundError, RunLoadError (a ValueError)
        From :func:`load_run`.
    ValueError
        No runs, or ``labels`` of the wrong length.
    """
    from . import figures  # matplotlib: only when figures are drawn

    if not runs:
        raise ValueError("report: no runs given")
    if labels is not None and len(labels) != len(runs):
        raise ValueError(f"report: {len(labels)} labels for {len(runs)} runs")
    raw_labels = (
        [str(lb) for lb in labels]
        if labels is not None
        else [_default_label(r, i) for i, r in enumerate(runs)]
    )
    loaded: list[tuple[str, SimResult, str]] = []
    for lb, run in zip(raw_labels, runs):
        if isinstance(run, SimResult):
            check_run(run, f"run {lb!r}")
            result = run
        else:
            result = load_run(run)
        lb = lb if labels is not None else _labelled(lb, result)  # the user's labels as given
        loaded += [(sub, r, _source(run)) for sub, r in _expand(lb, result)]
    names = _unique([lb for lb, _, _ in loaded])
    items = [(name, r) for name, (_, r, _) in zip(names, loaded)]
    sources = {name: src for name, (_, _, src) in zip(names, loaded)}
    # Table and figures grouped by model (FJM first), keeping the input order inside.
    ordered = [it for m in SYSTEMS for it in items if it[1].model == m]

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    metrics = {name: metrics_json(r) for name, r in items}
    metrics_path = out / "metrics.json"
    metrics_path.write_text(dumps(metrics), encoding="utf-8")

    table = table_markdown(ordered, metrics)
    table_path = out / "table.md"
    table_path.write_text(table, encoding="utf-8")

    figs = figures.figures_for(ordered, out)
    label_of = {}
    for name, r in ordered:
        if system_for(r.model).paper_figures:
            for fname in figures.fjm_figure_names([name])[len(figures.FJM_FIGURES) :]:
                label_of[fname] = name
    report_path = out / "report.md"
    report_path.write_text(
        _report_markdown(
            ordered, metrics, sources, table_markdown(ordered, metrics, 2), figs, label_of
        ),
        encoding="utf-8",
    )
    return ReportResult(
        out_dir=out,
        metrics_json=metrics_path,
        table_md=table_path,
        report_md=report_path,
        figures=tuple(figs),
        labels=tuple(names),
        metrics=metrics,
        incomplete={name: incomplete(r) for name, r in items if incomplete(r)},
    )
