"""Figures of the paper's simulation section, redrawn from recorded runs.

Every function takes labelled runs ``(label, SimResult)`` and writes one PNG into
``out_dir``; it returns the path written. Matplotlib is used through
:class:`matplotlib.figure.Figure` only (Agg rendering, no pyplot global state), so
these functions are safe in scripts, tests and threads, and never need a display.

FJM (paper Sec. 5.1):

- ``fig03_link_angle.png`` — link angle q_l of each run against the reference x3d;
- ``fig04_tracking_error.png`` — e3 = q_l − x3d of each run;
- ``fig05_06_estimation_errors_<label>.png`` — x̃1..x̃4 (true − estimate), one per run:
  the chattering band (min to max of each of :data:`BAND_BUCKETS` buckets) and the
  buckets' mean, named in a legend, and each panel's median band width for t ≥ 5 s;
- ``fig07_08_torque_<label>.png`` — applied torque u, full run and the first 2 s; the
  legend names the grey box (the span of the zoom panel) and the reaching time
  (first |S| ≤ φ, dotted), or says that S never reaches the boundary layer.

USV (paper Sec. 5.2):

- ``fig10_path.png`` — (x, y) path against the desired line, full and the start;
- ``fig11_velocities.png`` — surge u, sway v, yaw rate r;
- ``fig12_wrench.png`` — τu and τr, full run on a symlog axis and after the transient
  (every sample, faint, and a moving average, both in the legend).

Long signals are decimated for plotting (min/max preserving, at most
:data:`MAX_POINTS` points per line), so a 100 s run at 1 kHz draws quickly while
peaks and chattering envelopes stay visible.
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..core.metrics import FJM_WINDOW_START
from ..core.sim_result import SimResult
from ..systems import SYSTEMS
from ..systems.fjm import FJM

Array = npt.NDArray[np.float64]
Run = tuple[str, SimResult]

DPI = 120
MAX_POINTS = 5000
"""At most this many points per plotted line."""
BAND_BUCKETS = 1000
"""Figs. 5–6: the estimation errors are drawn as this many min–max buckets (the
chattering band) and their means, when a run has more samples than that."""
TORQUE_ZOOM = 2.0
"""Length [s] of the FJM torque zoom panel (the initial peaking)."""
WRENCH_ZOOM_START = 2.0
"""Start [s] of the USV "after the transient" panels (clamped to half the run)."""
WRENCH_MEAN_WINDOW = 1.0
"""Moving-average window [s] drawn over the (noisy) steady wrench."""

FJM_FIGURES = ("fig03_link_angle.png", "fig04_tracking_error.png")
USV_FIGURES = ("fig10_path.png", "fig11_velocities.png", "fig12_wrench.png")

_OBSERVER_FIG = {"smo": ("5", "SMO"), "pbsmo": ("6", "PBSMO")}
_CONTROLLER_FIG = {"hsmc": ("7", "HSMC"), "pbhsmc": ("8", "PBHSMC")}
_REF_STYLE: dict[str, Any] = {"color": "black", "linestyle": "--", "linewidth": 1.2}


# --------------------------------------------------------------------------- helpers


def safe_label(label: str) -> str:
    """``label`` reduced to characters safe in a file name (``[A-Za-z0-9._-]``)."""
    s = re.sub(r"[^A-Za-z0-9._-]+", "_", str(label)).strip("._")
    return s or "run"


def decimate(t: Array, y: Array, max_points: int = MAX_POINTS) -> tuple[Array, Array]:
    """Min/max-preserving decimation of one line to at most ``max_points`` points.

    The samples are split into ``max_points // 2`` consecutive buckets; the minimum
    and the maximum of each bucket are kept in time order (plus the last sample),
    so peaks and the chattering envelope survive. Lines with non-finite values
    are decimated by plain stride instead.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    n = t.shape[0]
    if n <= max_points:
        return t, y
    if not np.all(np.isfinite(y)):
        idx = np.unique(np.r_[np.arange(0, n, int(np.ceil(n / max_points))), n - 1])
        return t[idx], y[idx]
    nb = max(1, (max_points - 1) // 2)
    chunk = int(np.ceil(n / nb))
    padded = np.concatenate([y, np.full(nb * chunk - n, y[-1])]).reshape(nb, chunk)
    base = np.arange(nb) * chunk
    lo = base + np.argmin(padded, axis=1)
    hi = base + np.argmax(padded, axis=1)
    idx = np.unique(np.clip(np.concatenate([lo, hi, [0, n - 1]]), 0, n - 1))
    return t[idx], y[idx]


def moving_average(t: Array, y: Array, window: float) -> tuple[Array, Array]:
    """Centred moving average of ``y`` over ``window`` seconds (valid part only)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.shape[0] < 2:
        return t, y
    w = int(round(window / float(t[1] - t[0])))
    if w < 2 or w > t.shape[0]:
        return t, y
    c = np.cumsum(np.r_[0.0, y])
    mean = (c[w:] - c[:-w]) / w
    return t[(w - 1) // 2 : (w - 1) // 2 + mean.shape[0]], mean


def envelope(
    t: Array, y: Array, buckets: int = BAND_BUCKETS
) -> tuple[Array, Array, Array, Array, int]:
    """``(t_b, lo, hi, mean, size)``: ``y`` cut into ``buckets`` runs of ``size`` samples.

    ``t_b`` is each bucket's first time, ``lo``/``hi`` its minimum/maximum (the
    chattering band of Figs. 5–6) and ``mean`` its mean. The last bucket may be
    shorter. With no more samples than ``buckets``, every sample is its own bucket.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    n = t.shape[0]
    size = max(1, int(np.ceil(n / max(1, buckets))))
    starts = np.arange(0, n, size)
    lo = np.minimum.reduceat(y, starts)
    hi = np.maximum.reduceat(y, starts)
    mean = np.add.reduceat(y, starts) / np.diff(np.r_[starts, n])
    return t[starts], lo, hi, mean, size


def _stride(n: int, max_points: int = MAX_POINTS) -> npt.NDArray[np.intp]:
    """Indices of a plain stride decimation that keeps the last sample."""
    step = max(1, int(np.ceil(n / max_points)))
    return np.unique(np.r_[np.arange(0, n, step), n - 1])


def _plot(ax: Axes, t: Array, y: Array, **kw: Any) -> None:
    td, yd = decimate(t, y)
    ax.plot(td, yd, **kw)


def _color(i: int) -> str:
    return f"C{i % 10}"


def _new_figure(width: float, height: float) -> Figure:
    return Figure(figsize=(width, height), dpi=DPI, layout="constrained")


def _save(fig: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, format="png")
    return path


def _kind(result: SimResult, section: str) -> str:
    sec = result.meta.get(section)
    return str(sec.get("kind", "")) if isinstance(sec, dict) else ""


def _check_model(runs: Sequence[Run], model: str, what: str) -> None:
    if not runs:
        raise ValueError(f"{what}: no runs given")
    bad = [label for label, r in runs if r.model != model]
    if bad:
        raise ValueError(f"{what}: runs {bad} are not {model.upper()} runs")


def _longest(runs: Sequence[Run]) -> SimResult:
    return max((r for _, r in runs), key=lambda r: float(r.signals["t"][-1]))


def _finish(ax: Axes, xlabel: str | None, ylabel: str, legend: bool = True) -> None:
    if xlabel:
        ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if legend:
        ax.legend(loc="best", fontsize="small")


def _zoom(t: Array, y: Array, t0: float, t1: float) -> tuple[Array, Array]:
    m = (t >= t0 - 1e-12) & (t <= t1 + 1e-12)
    return t[m], y[m]


# --------------------------------------------------------------------------- FJM


def fig03_link_angle(runs: Sequence[Run], out_dir: Path) -> Path:
    """Paper Fig. 3: link angle q_l of every run against the reference x3d."""
    _check_model(runs, "fjm", "Fig. 3")
    fig = _new_figure(9.0, 4.5)
    ax = fig.add_subplot()
    ref = _longest(runs)
    _plot(ax, ref["t"], ref["q_l_ref"], label=r"reference $x_{3d}$", **_REF_STYLE)
    for i, (label, r) in enumerate(runs):
        _plot(ax, r["t"], r["q_l"], color=_color(i), linewidth=1.2, label=f"$q_l$, {label}")
    ax.set_title("Link angle $q_l$ vs. reference (cf. paper Fig. 3)")
    _finish(ax, "time t [s]", "link angle $q_l$ [rad]")
    return _save(fig, Path(out_dir) / "fig03_link_angle.png")


def fig04_tracking_error(runs: Sequence[Run], out_dir: Path) -> Path:
    """Paper Fig. 4: tracking error e3 = q_l − x3d of every run."""
    _check_model(runs, "fjm", "Fig. 4")
    fig = _new_figure(9.0, 4.5)
    ax = fig.add_subplot()
    for i, (label, r) in enumerate(runs):
        _plot(ax, r["t"], r["q_l"] - r["q_l_ref"], color=_color(i), linewidth=1.0, label=label)
    ax.axhline(0.0, color="black", linewidth=0.6)
    ax.set_title(r"Tracking error $e_3 = q_l - x_{3d}$ (cf. paper Fig. 4)")
    _finish(ax, "time t [s]", "$e_3$ [rad]")
    return _save(fig, Path(out_dir) / "fig04_tracking_error.png")


def fig05_06_estimation_errors(label: str, result: SimResult, out_dir: Path) -> Path:
    """Paper Figs. 5–6: observer errors x̃i = xi − x̂i of one run, in four panels."""
    _check_model([(label, result)], "fjm", "Figs. 5-6")
    num, name = _OBSERVER_FIG.get(_kind(result, "observer"), ("5–6", "observer"))
    fig = _new_figure(9.0, 7.5)
    axes = fig.subplots(4, 1, sharex=True)
    names = (
        ("q_m", r"$\tilde{x}_1$ ($q_m$) [rad]"),
        ("dq_m", r"$\tilde{x}_2$ ($\dot{q}_m$) [rad/s]"),
        ("q_l", r"$\tilde{x}_3$ ($q_l$) [rad]"),
        ("dq_l", r"$\tilde{x}_4$ ($\dot{q}_l$) [rad/s]"),
    )
    t = result["t"]
    units = ("rad", "rad/s", "rad", "rad/s")
    dt = float(t[1] - t[0])
    for ax, (sig, ylabel), unit in zip(axes, names, units):
        err = result[sig] - result[f"{sig}_hat"]
        tb, lo, hi, mean, size = envelope(t, err)
        if size > 1:
            span = f"{1e3 * size * dt:.3g} ms"
            ax.fill_between(
                tb, lo, hi, step="post", color="C0", alpha=0.35, linewidth=0,
                label=f"chattering band: min to max of each {span}",
            )  # fmt: skip
            ax.plot(tb, mean, color="C0", linewidth=0.9, label=f"mean of each {span}")
            steady = tb >= FJM_WINDOW_START - 1e-12
            if steady.any():
                width = float(np.median((hi - lo)[steady]))
                ax.text(
                    0.995, 0.96, f"median band width for t ≥ {FJM_WINDOW_START:g} s: "
                    f"{width:.2g} {unit}", transform=ax.transAxes, ha="right", va="top",
                    fontsize="x-small", bbox={"facecolor": "white", "edgecolor": "0.7",
                    "alpha": 0.85, "boxstyle": "round"},
                )  # fmt: skip
        else:
            ax.plot(t, err, color="C0", linewidth=0.8, label="every sample")
        ax.axhline(0.0, color="black", linewidth=0.5)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
        _finish(ax, None, ylabel, legend=False)
    handles, texts = axes[0].get_legend_handles_labels()
    fig.legend(handles, texts, loc="outside lower center", ncols=len(texts), fontsize="small")
    axes[-1].set_xlabel("time t [s]")
    fig.suptitle(f"{name} estimation errors (true − estimate), {label} (cf. paper Fig. {num})")
    return _save(fig, Path(out_dir) / f"fig05_06_estimation_errors_{safe_label(label)}.png")


def fig07_08_torque(label: str, result: SimResult, out_dir: Path) -> Path:
    """Paper Figs. 7–8: applied torque u of one run, whole run and the first 2 s."""
    _check_model([(label, result)], "fjm", "Figs. 7-8")
    num, name = _CONTROLLER_FIG.get(_kind(result, "controller"), ("7–8", "controller"))
    fig = _new_figure(9.0, 6.0)
    ax_full, ax_zoom = fig.subplots(2, 1)
    t, u = result["t"], result["u"]
    _plot(ax_full, t, u, color="C3", linewidth=0.8, label="u")
    raw = result.signals.get("u_raw")
    limited = raw is not None and not np.allclose(raw, u)
    if raw is not None and limited:
        _plot(ax_full, t, raw, color="C7", linewidth=0.6, label="u before the limit")
    ax_full.set_title("whole run", fontsize="medium")
    t1 = min(TORQUE_ZOOM, float(t[-1]))
    ax_full.axvspan(0.0, t1, color="0.85", zorder=0, label=f"grey: first {t1:g} s, shown below")
    reach = FJM.metrics(result.signals, result.meta)["reaching_time"]
    if reach is None:
        ax_full.plot([], [], " ", label="S never reaches |S| ≤ φ (no reaching time)")
    else:
        for ax in (ax_full, ax_zoom):
            ax.axvline(
                reach, color="black", linestyle=":", linewidth=1.2,
                label=f"reaching time {reach:.3f} s (first |S| ≤ φ)",
            )  # fmt: skip
    _finish(ax_full, "time t [s]", "torque u [N·m]")
    tz, uz = _zoom(t, u, 0.0, t1)
    _plot(ax_zoom, tz, uz, color="C3", linewidth=1.0, marker=None, label="u")
    if raw is not None and limited:
        _plot(ax_zoom, *_zoom(t, raw, 0.0, t1), color="C7", linewidth=0.6)
    ax_zoom.set_xlim(0.0, t1)
    ax_zoom.set_title(f"first {t1:g} s (initial peaking)", fontsize="medium")
    _finish(ax_zoom, "time t [s]", "torque u [N·m]", legend=False)
    fig.suptitle(f"Applied torque u with {name}, {label} (cf. paper Fig. {num})")
    return _save(fig, Path(out_dir) / f"fig07_08_torque_{safe_label(label)}.png")


def fjm_figures(runs: Sequence[Run], out_dir: Path) -> list[Path]:
    """All FJM figures (3, 4, and 5–6 and 7–8 per run) for ``runs``."""
    out = [fig03_link_angle(runs, out_dir), fig04_tracking_error(runs, out_dir)]
    for label, r in runs:
        out.append(fig05_06_estimation_errors(label, r, out_dir))
    for label, r in runs:
        out.append(fig07_08_torque(label, r, out_dir))
    return out


def fjm_figure_names(labels: Iterable[str]) -> list[str]:
    """File names :func:`fjm_figures` writes for runs with these labels."""
    labels = list(labels)
    return [
        *FJM_FIGURES,
        *(f"fig05_06_estimation_errors_{safe_label(lb)}.png" for lb in labels),
        *(f"fig07_08_torque_{safe_label(lb)}.png" for lb in labels),
    ]


# --------------------------------------------------------------------------- USV


def _path_lines(ax: Axes, runs: Sequence[Run], ref: SimResult, upto: float | None) -> None:
    t = ref["t"]
    m = np.ones(t.shape, bool) if upto is None else t <= upto + 1e-12
    xd, yd = ref["x_d"][m], ref["y_d"][m]
    idx = _stride(xd.shape[0])
    ax.plot(xd[idx], yd[idx], label="desired path $y_d = x_d$", **_REF_STYLE)
    for i, (label, r) in enumerate(runs):
        tr = r["t"]
        mr = np.ones(tr.shape, bool) if upto is None else tr <= upto + 1e-12
        x, y = r["x"][mr], r["y"][mr]
        idx = _stride(x.shape[0])
        ax.plot(x[idx], y[idx], color=_color(i), linewidth=1.2, label=label)
        ax.plot(x[0], y[0], marker="o", color=_color(i), markersize=5, linestyle="none")
    ax.set_aspect("equal", adjustable="datalim")


def fig10_path(runs: Sequence[Run], out_dir: Path) -> Path:
    """Paper Fig. 10: (x, y) path of every run and the desired straight line."""
    _check_model(runs, "usv", "Fig. 10")
    fig = _new_figure(11.0, 5.2)
    ax_full, ax_zoom = fig.subplots(1, 2)
    ref = _longest(runs)
    _path_lines(ax_full, runs, ref, None)
    ax_full.set_title("whole run (o: start)", fontsize="medium")
    _finish(ax_full, "x [m]", "y [m]")
    t_end = float(ref["t"][-1])
    upto = min(10.0, t_end)
    _path_lines(ax_zoom, runs, ref, upto)
    ax_zoom.set_title(f"first {upto:g} s", fontsize="medium")
    _finish(ax_zoom, "x [m]", "y [m]", legend=False)
    fig.suptitle("USV path tracking in the (x, y) plane (cf. paper Fig. 10)")
    return _save(fig, Path(out_dir) / "fig10_path.png")


def fig11_velocities(runs: Sequence[Run], out_dir: Path) -> Path:
    """Paper Fig. 11: surge u, sway v and yaw rate r of every run."""
    _check_model(runs, "usv", "Fig. 11")
    fig = _new_figure(11.0, 7.5)
    axes = fig.subplots(3, 2, sharex="col")
    rows = (
        ("surge", "surge u [m/s]"),
        ("sway", "sway v [m/s]"),
        ("yaw_rate", "yaw rate r [rad/s]"),
    )
    t0 = min(WRENCH_ZOOM_START, 0.5 * float(_longest(runs)["t"][-1]))
    for (sig, ylabel), (ax_full, ax_zoom) in zip(rows, axes):
        for i, (label, r) in enumerate(runs):
            _plot(ax_full, r["t"], r[sig], color=_color(i), linewidth=0.9, label=label)
            tz, yz = _zoom(r["t"], r[sig], t0, float(r["t"][-1]))
            _plot(ax_zoom, tz, yz, color=_color(i), linewidth=0.9, label=label)
        _finish(ax_full, None, ylabel, legend=sig == "surge")
        _finish(ax_zoom, None, ylabel, legend=False)
    axes[0, 0].set_title("whole run", fontsize="medium")
    axes[0, 1].set_title(f"t ≥ {t0:g} s (after the transient)", fontsize="medium")
    axes[-1, 0].set_xlabel("time t [s]")
    axes[-1, 1].set_xlabel("time t [s]")
    fig.suptitle("USV surge, sway and yaw velocities (cf. paper Fig. 11)")
    return _save(fig, Path(out_dir) / "fig11_velocities.png")


def _linthresh(values: Iterable[Array]) -> float:
    """Linear range of a symlog axis: about the steady-state magnitude."""
    mags = [np.percentile(np.abs(v[np.isfinite(v)]), 90) for v in values if np.isfinite(v).any()]
    m = float(max(mags)) if mags else 1.0
    return float(10.0 ** np.floor(np.log10(m))) if m > 0 else 1.0


def fig12_wrench(runs: Sequence[Run], out_dir: Path) -> Path:
    """Paper Fig. 12: surge force τu and yaw moment τr of every run.

    The initial values can be five orders of magnitude above the steady part, so
    the left column uses a symlog axis and the right column shows the run after
    :data:`WRENCH_ZOOM_START` on a linear axis.
    """
    _check_model(runs, "usv", "Fig. 12")
    fig = _new_figure(11.0, 6.5)
    axes = fig.subplots(2, 2, sharex="col")
    rows = (("tau_u", r"surge force $\tau_u$ [N]"), ("tau_r", r"yaw moment $\tau_r$ [N·m]"))
    t0 = min(WRENCH_ZOOM_START, 0.5 * float(_longest(runs)["t"][-1]))
    for (sig, ylabel), (ax_full, ax_zoom) in zip(rows, axes):
        alpha = 1.0 if len(runs) == 1 else 0.7
        for i, (label, r) in enumerate(runs):
            _plot(ax_full, r["t"], r[sig], color=_color(i), lw=0.9, alpha=alpha, label=label)
            tz, yz = _zoom(r["t"], r[sig], t0, float(r["t"][-1]))
            _plot(
                ax_zoom,
                tz,
                yz,
                color=_color(i),
                lw=0.8,
                alpha=0.45,
                label=f"{label}, every sample",
            )
            tm, ym = moving_average(tz, yz, WRENCH_MEAN_WINDOW)
            _plot(ax_zoom, tm, ym, color=_color(i), linewidth=1.8, label=f"{label}, mean")
        ax_full.set_yscale("symlog", linthresh=_linthresh(r[sig] for _, r in runs))
        _finish(ax_full, None, ylabel + " (symlog)", legend=sig == "tau_u")
        _finish(ax_zoom, None, ylabel, legend=sig == "tau_u")
    axes[0, 0].set_title("whole run (symlog axis)", fontsize="medium")
    axes[0, 1].set_title(
        f"t ≥ {t0:g} s, linear axis; bold: {WRENCH_MEAN_WINDOW:g} s moving average",
        fontsize="medium",
    )
    axes[-1, 0].set_xlabel("time t [s]")
    axes[-1, 1].set_xlabel("time t [s]")
    fig.suptitle(r"USV surge force $\tau_u$ and yaw moment $\tau_r$ (cf. paper Fig. 12)")
    return _save(fig, Path(out_dir) / "fig12_wrench.png")


def usv_figures(runs: Sequence[Run], out_dir: Path) -> list[Path]:
    """All USV figures (10, 11, 12) for ``runs``."""
    return [
        fig10_path(runs, out_dir),
        fig11_velocities(runs, out_dir),
        fig12_wrench(runs, out_dir),
    ]


def figures_for(runs: Sequence[Run], out_dir: Path) -> list[Path]:
    """Every figure for the model(s) present in ``runs`` (FJM first, then USV)."""
    out: list[Path] = []
    for system in SYSTEMS.values():  # registry order: FJM first, then USV
        group = [(lb, r) for lb, r in runs if r.model == system.name]
        if group and system.figures:
            out += _figure_set(system.figures)(group, out_dir)
    return out


def _figure_set(ref: str) -> Any:
    """The function ``module:name`` of a system's ``figures`` (e.g. this module's
    :func:`fjm_figures`)."""
    module, _, name = ref.partition(":")
    return getattr(importlib.import_module(module), name)
