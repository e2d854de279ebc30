"""A study's files: ``runs.csv``, ``summary.json``, figures, kept time series.

* ``runs.csv`` — one row per run: ``run``, (``point``), ``seed``, the drawn value of every
  ``--vary`` key, ``finished`` and every metric (``nan``: not settled, diverged, or not
  run because the study was interrupted); floats with 17 significant digits, so the
  file holds exactly the computed numbers.
* ``summary.json`` — the command, the settings, and per metric over the finished runs:
  ``mean, p5, p50, p95, worst, count, not_finite`` (``not_settled`` for settling
  times); for a sweep also every point's mean and worst.
* ``histograms.png`` (Monte Carlo) — one histogram per main metric, its axis named in
  words and units (:data:`METRIC_AXES`: "e3 RMS [rad]", not ``e3_rms``);
  ``heatmap_<metric>.png`` (sweep over two keys) — the metric's mean over the seeds at
  each point of the two varied keys (a curve for one key). A point with no value (NaN)
  is drawn blank and hatched, never in a colour of the scale, with a legend entry
  saying how many points have none and why.
* ``runs/run<index>_seed<seed>.npz`` — the time series of the runs kept with
  ``--keep-runs`` (readable by ``ums-control report``).

Matplotlib through :class:`matplotlib.figure.Figure` only (Agg, no display).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ..analysis.run_json import dumps
from ..systems import SYSTEMS, system_for
from .metric_names import METRIC_AXES
from .study import StudyResult, summarize, worst_value

FIGURE_METRICS: dict[str, tuple[str, ...]] = {s.name: s.figure_metrics for s in SYSTEMS.values()}
"""System → the metrics a study's figures show (each description's ``figure_metrics``)."""

NO_VALUE_HATCH = "///"
"""Hatching of a heat-map cell (or the marker of a point) with no value (NaN)."""


def _cell(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "1" if v else "0"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return format(float(v), ".17g")


def write_csv(result: StudyResult, path: Path) -> None:
    """``runs.csv`` (module doc)."""
    head = ["run"] + [c for c in ("point", "seed") if c in result.columns]
    head += [v.key for v in result.variations] + ["finished", *result.metric_keys]
    cols = {**result.columns, "finished": result.finished}
    lines = [",".join(head)]
    for i in range(result.finished.size):
        lines.append(",".join(_cell(cols[h][i]) for h in head))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def read_csv(path: Path) -> dict[str, npt.NDArray[np.float64]]:
    """Columns of a ``runs.csv`` as float arrays (for tests and notebooks)."""
    lines = path.read_text(encoding="utf-8").splitlines()
    head = lines[0].split(",")
    data = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]], dtype=float)
    data = data.reshape(len(lines) - 1, len(head))
    return {h: data[:, j] for j, h in enumerate(head)}


def _by_point(result: StudyResult) -> list[dict[str, Any]]:
    point = result.columns["point"]
    out = []
    for p in np.unique(point):
        sel = (point == p) & result.finished
        first = int(np.argmax(point == p))
        row: dict[str, Any] = {"point": int(p)}
        row["values"] = {v.key: float(result.columns[v.key][first]) for v in result.variations}
        row["runs"] = int(sel.sum())
        for k in result.metric_keys:
            s = summarize(result.columns[k][sel], k)
            row[k] = {"mean": s["mean"], "worst": s["worst"], "not_finite": s["not_finite"]}
        out.append(row)
    return out


def summary_json(result: StudyResult, command: str = "") -> dict[str, Any]:
    """The content of ``summary.json`` (module doc)."""
    out: dict[str, Any] = {
        "study": result.kind,
        "scenario": result.scenario,
        "model": result.model,
        "command": command,
        "interrupted": result.interrupted,
        **result.meta,
        "summary": result.summary(),
    }
    if result.kind == "sweep":
        out["by_point"] = _by_point(result)
    if result.kept:
        out["kept_runs"] = [int(i) for i, _ in result.kept]
    return out


def axis_label(key: str, axes: Mapping[str, Sequence[str]] | None = None) -> str:
    """``"e3 RMS [rad]"``: a metric's name and unit for an axis (the key if unknown).

    ``axes``: a study's own (``meta["metric_axes"]``, :func:`~ums_control.studies.
    metric_names.metric_axes`: a class-(1) file's units); default :data:`METRIC_AXES`.
    """
    name, unit = (axes or METRIC_AXES).get(key, (key, ""))
    return f"{name} [{unit}]" if unit else name


def _no_value(key: str) -> str:
    """What a missing (NaN) value of ``key`` means."""
    return "not settled" if "settling" in key else "not finite"


def _histogram(ax: Any, finite: npt.NDArray[np.float64], worst: float | None) -> None:
    """One metric's histogram, median and worst on ``ax``. Values are shown in full on the
    axis, without an offset, and a metric that is the same in every run (a vessel's first
    wrench, say) is one bar on its value, written out, instead of a lone bar beside
    "+2.3e5"."""
    median = float(np.median(finite))
    same = bool(np.ptp(finite) <= 1e-9 * max(1.0, abs(median)))
    if same:
        width = 1e-3 * max(1.0, abs(median))
        ax.bar([median], [finite.size], width=width, color="#4477aa")
        ax.set_xlim(median - 5.0 * width, median + 5.0 * width)
        ax.set_xticks([median])
    else:
        ax.hist(finite, bins=min(40, max(5, finite.size // 5)), color="#4477aa")
    ax.axvline(median, color="k", lw=1, ls="--", label="median")
    if worst is not None:
        ax.axvline(worst, color="#cc3311", lw=1, label="worst")
    ax.ticklabel_format(axis="x", useOffset=False)
    if same:
        box = {"facecolor": "white", "edgecolor": "0.6", "boxstyle": "round"}
        ax.text(
            0.5, 0.8, f"every run: {median:.7g}", transform=ax.transAxes, ha="center", bbox=box
        )


def histograms(result: StudyResult, path: Path) -> Path:
    """``histograms.png``: one histogram per main metric over the finished runs."""
    from matplotlib.figure import Figure

    keys = system_for(result.model).figure_metrics
    fig = Figure(figsize=(12, 6.5), layout="constrained")
    axes = fig.subplots(2, 3).ravel()
    n = int(result.finished.sum())
    for ax, key in zip(axes, keys):
        v = result.columns[key][result.finished]
        finite = v[np.isfinite(v)]
        missing = v.size - finite.size
        if finite.size:
            _histogram(ax, finite, worst_value(v, key))
        else:  # no bar to draw: say so instead of an empty 0-1 frame
            ax.set_xticks([])
            ax.set_yticks([])
            ax.text(0.5, 0.5, f"no value: {missing} of {v.size} runs {_no_value(key)}",
                    transform=ax.transAxes, ha="center", va="center", fontsize=9)  # fmt: skip
        name = (result.meta.get("metric_axes") or METRIC_AXES).get(key, (key, ""))[0]
        ax.set_title(name + (f" ({missing} {_no_value(key)})" if missing else ""), fontsize=10)
        ax.set_xlabel(axis_label(key, result.meta.get("metric_axes")))
        ax.set_ylabel("runs")
    if axes[0].get_legend_handles_labels()[0]:
        axes[0].legend(fontsize=8)
    vary = ", ".join(f"{v.key}={v.spec}" for v in result.variations) or "disturbance seeds only"
    fig.suptitle(f"Monte Carlo {result.scenario}: {n} runs; {vary}", fontsize=11)
    fig.savefig(path, dpi=110)
    return path


def _blank_note(key: str, n: int, total: int, interrupted: bool) -> str:
    """The legend entry of ``n`` of ``total`` sweep points without a value."""
    why = _no_value(key) + (", or not run" if interrupted else "")
    return f"no value: {n} of {total} points (every seed {why})"


def _no_value_handle(note: str) -> Any:
    from matplotlib.patches import Patch

    return Patch(facecolor="white", edgecolor="0.45", hatch=NO_VALUE_HATCH, label=note)


def heatmap(result: StudyResult, key: str, path: Path) -> Path | None:
    """``heatmap_<key>.png`` of a sweep: mean of ``key`` per point over the varied keys.

    Two keys: a colour map over the grid (a scatter for random/lhs designs); one key:
    the mean over the seeds against the value; more keys: nothing (None). A point with
    no value (NaN: not settled, or diverged, in every seed) is no colour of the scale:
    a hatched blank cell (a hatched ring in a scatter, a cross on the axis of a curve)
    with a legend entry that says so and how many points; with no value at all there
    is no colour bar.
    """
    from matplotlib.figure import Figure

    var = result.variations
    if len(var) not in (1, 2):
        return None
    rows = _by_point(result)
    xs = np.array([r["values"][var[0].key] for r in rows])
    mean = np.array([np.nan if r[key]["mean"] is None else r[key]["mean"] for r in rows])
    blank = ~np.isfinite(mean)
    note = _blank_note(key, int(blank.sum()), len(rows), result.interrupted)
    fig = Figure(figsize=(7, 5.2), layout="constrained")
    ax = fig.subplots()
    mesh: Any = None
    title = (
        f"sweep {result.scenario}: mean {axis_label(key, result.meta.get('metric_axes'))} over "
        f"{result.meta.get('seeds_per_point', 1)} seed(s)"
    )
    if len(var) == 1:
        order = np.argsort(xs)
        ax.plot(xs[order], mean[order], "o-", color="#4477aa", label="mean over the seeds")
        if blank.any():
            ax.plot(
                xs[blank], np.zeros(int(blank.sum())), "x", color="#cc3311", markersize=9,
                clip_on=False, transform=ax.get_xaxis_transform(), label=note,
            )  # fmt: skip
            ax.legend(fontsize=8, loc="best")
        ax.set_xlabel(var[0].key)
        ax.set_ylabel(axis_label(key, result.meta.get("metric_axes")))
    else:
        ys = np.array([r["values"][var[1].key] for r in rows])
        ux, uy = np.unique(xs), np.unique(ys)
        if result.meta.get("design") == "grid" and ux.size * uy.size == len(rows):
            mesh = _grid(ax, xs, ys, mean, ux, uy)
        else:
            if (~blank).any():
                mesh = ax.scatter(xs[~blank], ys[~blank], c=mean[~blank], cmap="viridis", s=40)
            if blank.any():
                ax.scatter(
                    xs[blank], ys[blank], s=60, facecolors="white", edgecolors="0.45",
                    hatch=NO_VALUE_HATCH, linewidths=0.8,
                )  # fmt: skip
        if mesh is not None:
            fig.colorbar(mesh, ax=ax, label=axis_label(key, result.meta.get("metric_axes")))
        if blank.any():
            fig.legend(
                handles=[_no_value_handle(note)],
                loc="outside lower center", fontsize=8,
            )  # fmt: skip
        ax.set_xlabel(var[0].key)
        ax.set_ylabel(var[1].key)
    ax.set_title(title, fontsize=10)
    fig.savefig(path, dpi=110)
    return path


def _grid(
    ax: Any,
    xs: npt.NDArray[np.float64],
    ys: npt.NDArray[np.float64],
    mean: npt.NDArray[np.float64],
    ux: npt.NDArray[np.float64],
    uy: npt.NDArray[np.float64],
) -> Any:
    """A grid's colour map on ``ax``; NaN cells hatched blank. Returns the mesh or None."""
    from matplotlib.patches import Rectangle

    grid = np.full((uy.size, ux.size), np.nan)
    for x, y, m in zip(xs, ys, mean):
        grid[np.searchsorted(uy, y), np.searchsorted(ux, x)] = m
    ex, ey = _edges(ux), _edges(uy)
    for j, i in zip(*np.nonzero(~np.isfinite(grid))):
        ax.add_patch(
            Rectangle(
                (ex[i], ey[j]), ex[i + 1] - ex[i], ey[j + 1] - ey[j], facecolor="white",
                edgecolor="0.45", hatch=NO_VALUE_HATCH, linewidth=0.0, zorder=0.5,
            )
        )  # fmt: skip
    ax.set_xlim(ex[0], ex[-1])
    ax.set_ylim(ey[0], ey[-1])
    mesh: Any = None
    if np.isfinite(grid).any():
        mesh = ax.pcolormesh(ex, ey, np.ma.masked_invalid(grid), cmap="viridis", zorder=1)
    if ux.size * uy.size <= 64:
        for x, y, m in zip(xs, ys, mean):
            if not np.isfinite(m):
                ax.text(x, y, "no value", ha="center", va="center", fontsize=7, zorder=2,
                        bbox={"facecolor": "white", "edgecolor": "none", "pad": 1})  # fmt: skip
                continue
            r, g, b, _ = mesh.cmap(mesh.norm(m))
            ink = "black" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "white"
            ax.text(x, y, f"{m:.3g}", ha="center", va="center", fontsize=7, color=ink, zorder=2)
    return mesh


def _edges(levels: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    if levels.size == 1:
        return np.array([levels[0] - 0.5, levels[0] + 0.5])
    mid = 0.5 * (levels[1:] + levels[:-1])
    return np.concatenate([[2 * levels[0] - mid[0]], mid, [2 * levels[-1] - mid[-1]]])


def write_study(
    result: StudyResult,
    out_dir: str | Path,
    *,
    command: str = "",
    figures: bool = True,
    metrics: Sequence[str] = (),
) -> list[Path]:
    """Write every file of the module doc into ``out_dir``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "runs.csv", out / "summary.json"]
    write_csv(result, paths[0])
    paths[1].write_text(dumps(summary_json(result, command)), encoding="utf-8")
    if figures and result.finished.any():
        if result.kind == "montecarlo":
            paths.append(histograms(result, out / "histograms.png"))
        else:
            from .study import main_metric

            for key in metrics or (main_metric(result.model),):
                p = heatmap(result, key, out / f"heatmap_{key}.png")
                if p is not None:
                    paths.append(p)
    if result.kept:
        runs = out / "runs"
        runs.mkdir(exist_ok=True)
        for i, sim in result.kept:
            p = runs / f"run{i:05d}_seed{int(result.columns['seed'][i])}.npz"
            sim.save_npz(p)
            paths.append(p)
    return paths
