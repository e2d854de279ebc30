"""Reports of recorded runs: metrics (design.md §4), a Table-2-style table, the paper's figures.

A *run* is an ``.npz`` written by :meth:`SimResult.save_npz` (the offline simulator)
or a rosbag2 directory (design.md §8), read by :func:`.run_files.load_run`.
:func:`report` writes into one output directory:

- ``metrics.json`` — ``{label: metrics_json(run)}`` (see :func:`.run_json.metrics_json`);
- ``table.md`` — one column per run, one row per metric with its unit, plus for
  FJM runs the two settling/overshoot claims of the paper's Table 2, each judged yes/no
  with the numbers for the runs of its own scheme only (:mod:`.report_table`);
- the figures of :mod:`ums_control.analysis.figures` for the model(s) present;
- ``report.md`` — a verdict of two or three sentences (:mod:`.report_verdict`), then
  the table and the figures, embedded with relative links.

:func:`.run_json.metrics_json` is the single place that shapes the JSON of one run; the
CLI's ``ums-control simulate --json`` uses it too. Nothing here imports rclpy, and
matplotlib (:mod:`.figures`) and the bag readers are imported only by the functions that
draw figures or read bags, so ``simulate --json`` loads neither.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..core.sim_result import SimResult
from ..systems import SYSTEMS, system_for
from .report_table import _md, table_markdown
from .report_verdict import verdict_markdown
from .run_files import check_run, incomplete, load_run
from .run_json import dumps, metrics_json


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
