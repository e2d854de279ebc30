"""What the study figures say: histogram axes in words and units, blank heat-map cells.

The tests inspect the matplotlib Figure objects (axis labels, legend texts, patches),
not pixels.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from ums_control.config import load_scenario
from ums_control.studies import Backend, montecarlo, outputs, parse_variations, sweep
from ums_control.studies.outputs import FIGURE_METRICS, NO_VALUE_HATCH, write_study


@pytest.fixture
def saved(monkeypatch: pytest.MonkeyPatch) -> list[Figure]:
    """Every Figure saved while the test runs (the files are still written)."""
    figs: list[Figure] = []
    save = Figure.savefig

    def capture(self: Figure, *args: Any, **kw: Any) -> None:
        figs.append(self)
        save(self, *args, **kw)

    monkeypatch.setattr(Figure, "savefig", capture)
    return figs


@pytest.fixture(scope="module")
def grid() -> Any:
    sf = load_scenario("fjm_pbsmo_pbhsmc")
    var = parse_variations(sf, ["controller.k1=1:3:3", "controller.phi=[0.05,0.2]"])
    return sweep(sf, var, kind="grid", duration=1.0, backend=Backend(workers=0))


def _legend_texts(fig: Figure) -> list[str]:
    legends = [*fig.legends, *(ax.get_legend() for ax in fig.axes)]
    return [t.get_text() for lg in legends if lg is not None for t in lg.get_texts()]


def _hatched(ax: Any) -> list[Rectangle]:
    return [p for p in ax.patches if isinstance(p, Rectangle) and p.get_hatch() == NO_VALUE_HATCH]


def test_histogram_axes_have_names_and_units(tmp_path: Path, saved: list[Figure]) -> None:
    sf = load_scenario("fjm_pbsmo_pbhsmc")
    res = montecarlo(sf, range(3), duration=6.0, backend=Backend(workers=0))
    write_study(res, tmp_path)
    (fig,) = saved
    axes = fig.axes[:6]
    labels = [ax.get_xlabel() for ax in axes]
    assert labels == [
        "e3 RMS [rad]", "settling time [s]", "overshoot of q_l [%]", "peak |u| [N·m]",
        "TV(u), t ≥ 5 s [N·m]", "IAE of e3 [rad·s]",
    ]  # fmt: skip
    for key, label in zip(FIGURE_METRICS["fjm"], labels):
        assert key not in label
    assert [ax.get_title() for ax in axes][:2] == ["e3 RMS", "settling time (3 not settled)"]
    # A 6 s run cannot settle: no bar, no 0-1 frame that reads as a scale, a note instead.
    settle = axes[1]
    assert [t.get_text() for t in settle.texts] == ["no value: 3 of 3 runs not settled"]
    assert len(settle.get_xticks()) == 0 and len(settle.get_yticks()) == 0


def test_usv_histogram_labels() -> None:
    assert [outputs.axis_label(k) for k in FIGURE_METRICS["usv"]] == [
        "final |p − p_d| [m]", "z2e RMS [m]", "heading settling time [s]",
        "along-track settling time [s]", "peak |τu| [N]", "peak |τr| [N·m]",
    ]  # fmt: skip
    assert outputs.axis_label("not_a_metric") == "not_a_metric"


def test_heatmap_draws_cells_without_a_value_blank(
    grid: Any, tmp_path: Path, saved: list[Figure]
) -> None:
    peak = grid.columns["peak_effort"].copy()
    peak[[1, 4]] = np.nan  # points 1 and 4 "diverged"
    res = dataclasses.replace(grid, columns={**grid.columns, "peak_effort": peak})
    outputs.heatmap(res, "peak_effort", tmp_path / "h.png")
    (fig,) = saved
    ax = fig.axes[0]
    assert len(fig.axes) == 2  # the map and its colour bar
    assert fig.axes[1].get_ylabel() == "peak |u| [N·m]"
    mesh = ax.collections[0]
    data = mesh.get_array()
    assert int(np.ma.count_masked(data)) == 2  # no colour in those cells
    xs, ys = res.columns["controller.k1"], res.columns["controller.phi"]
    cells = sorted(
        (p.get_x() + p.get_width() / 2, p.get_y() + p.get_height() / 2) for p in _hatched(ax)
    )
    expected = sorted((float(xs[i]), float(ys[i])) for i in (1, 4))
    np.testing.assert_allclose(np.array(cells), np.array(expected))
    assert _legend_texts(fig) == ["no value: 2 of 6 points (every seed not finite)"]
    assert sorted(t.get_text() for t in ax.texts).count("no value") == 2


def test_heatmap_with_no_value_at_all_has_no_colour_bar(
    grid: Any, tmp_path: Path, saved: list[Figure]
) -> None:
    # 1 s runs never settle: every cell of settling_time is NaN.
    assert np.isnan(grid.columns["settling_time"]).all()
    outputs.heatmap(grid, "settling_time", tmp_path / "h.png")
    (fig,) = saved
    assert len(fig.axes) == 1  # a colour bar would read as a scale of values
    ax = fig.axes[0]
    assert len(_hatched(ax)) == 6 and not ax.collections
    assert _legend_texts(fig) == ["no value: 6 of 6 points (every seed not settled)"]
    assert "settling time [s]" in ax.get_title()


def test_scatter_and_curve_mark_points_without_a_value(
    tmp_path: Path, saved: list[Figure]
) -> None:
    sf = load_scenario("fjm_pbsmo_pbhsmc")
    two = parse_variations(sf, ["controller.k1=1:3", "controller.phi=0.05:0.2"])
    lhs = sweep(sf, two, kind="lhs", samples=4, duration=1.0, backend=Backend(workers=0))
    lhs.columns["peak_effort"][[2]] = np.nan
    outputs.heatmap(lhs, "peak_effort", tmp_path / "s.png")
    one = parse_variations(sf, ["controller.k1=1:3:3"])
    line = sweep(sf, one, kind="grid", duration=1.0, backend=Backend(workers=0))
    line.columns["peak_effort"][[0]] = np.nan
    outputs.heatmap(line, "peak_effort", tmp_path / "c.png")
    scatter, curve = saved
    assert _legend_texts(scatter) == ["no value: 1 of 4 points (every seed not finite)"]
    coloured, blank = scatter.axes[0].collections
    assert len(coloured.get_offsets()) == 3 and len(blank.get_offsets()) == 1
    assert blank.get_hatch() == NO_VALUE_HATCH
    assert "no value: 1 of 3 points (every seed not finite)" in _legend_texts(curve)
    assert curve.axes[0].get_ylabel() == "peak |u| [N·m]"
