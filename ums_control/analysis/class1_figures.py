"""Figures of runs of a class-(1) file (``model: class1``), labelled by the file.

The axes carry the file's ``system.name``, ``state_units`` and ``effort_unit`` (the run's
``meta``: :func:`~ums_control.core.class1_sim.class1_labels`, recorded in its bag too),
not the FJM's "link angle [rad]":

- ``class1_tracking.png`` — the unactuated coordinate x3 of each run against x3d, and the
  tracking error e3 = x3 − x3d;
- ``class1_effort.png`` — the effort u of each run.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .figures import _REF_STYLE, Run, _color, _finish, _new_figure, _plot, _save

__all__ = ["CLASS1_FIGURES", "class1_figures", "class1_labels_of"]

CLASS1_FIGURES = ("class1_tracking.png", "class1_effort.png")


def _unit(text: str) -> str:
    return f" [{text}]" if text else ""


def class1_labels_of(runs: Sequence[Run]) -> tuple[str, str, str]:
    """(system name(s), unit of x3, unit of u) of ``runs`` (names joined when they differ)."""
    names: list[str] = []
    x3_unit, u_unit = "", ""
    for _, r in runs:
        name = str(r.meta.get("system") or r.meta.get("scenario") or "class1")
        if name not in names:
            names.append(name)
        units = r.meta.get("state_units") or ["", "", "", ""]
        x3_unit = x3_unit or str(units[2])
        u_unit = u_unit or str(r.meta.get("effort_unit") or "")
    return ", ".join(names), x3_unit, u_unit


def class1_figures(runs: Sequence[Run], out_dir: Path) -> list[Path]:
    """:data:`CLASS1_FIGURES` of ``runs`` into ``out_dir``."""
    if not runs:
        raise ValueError("class1 figures: no runs given")
    name, x3_unit, u_unit = class1_labels_of(runs)
    fig = _new_figure(8.0, 6.0)
    ax, ax_e = fig.subplots(2, 1, sharex=True)
    ref = max((r for _, r in runs), key=lambda r: float(r.signals["t"][-1]))
    _plot(ax, ref["t"], ref["x3d"], label=r"reference $x_{3d}$", **_REF_STYLE)
    for i, (label, r) in enumerate(runs):
        _plot(ax, r["t"], r["x3"], color=_color(i), linewidth=1.2, label=f"$x_3$, {label}")
        _plot(ax_e, r["t"], r["x3"] - r["x3d"], color=_color(i), linewidth=1.0, label=label)
    ax.set_title(f"{name}: unactuated coordinate $x_3$ vs. reference")
    _finish(ax, None, f"$x_3${_unit(x3_unit)}")
    _finish(ax_e, "time t [s]", f"$e_3 = x_3 - x_{{3d}}${_unit(x3_unit)}")
    tracking = _save(fig, out_dir / CLASS1_FIGURES[0])
    fig = _new_figure(8.0, 3.5)
    ax = fig.subplots()
    for i, (label, r) in enumerate(runs):
        _plot(ax, r["t"], r["u"], color=_color(i), linewidth=0.8, label=label)
    ax.set_title(f"{name}: effort $u$")
    _finish(ax, "time t [s]", f"$u${_unit(u_unit)}")
    return [tracking, _save(fig, out_dir / CLASS1_FIGURES[1])]
