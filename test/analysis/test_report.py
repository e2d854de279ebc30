"""Reports of recorded runs: metrics.json, table.md, report.md and the paper's figures."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import types
from pathlib import Path
from typing import Any

import matplotlib.image as mpimg
import numpy as np
import pytest

from ums_control.analysis import figures, report, report_table, report_verdict, run_files, run_json
from ums_control.config import load_scenario
from ums_control.core.sim_result import SimResult
from ums_control.core.simulate import simulate, simulate_batch
from ums_control.systems import metrics_for

FJM_KEYS = {
    "e3_rms",
    "e3_max",
    "iae",
    "settling_time",
    "overshoot_pct",
    "peak_effort",
    "effort_tv",
    "effort_tv_ss",
    "observer_rms",
    "reaching_time",
}
USV_KEYS = {
    "position_error_final",
    "z1e_rms",
    "z2e_rms",
    "z3e_rms",
    "heading_settling_time",
    "along_track_settling_time",
    "tau_u_initial",
    "tau_r_initial",
    "peak_tau_u",
    "peak_tau_r",
    "tau_u_tv",
    "tau_r_tv",
}
META = {"scenario", "dt", "duration", "disturbance", "seed"}
FJM_LABELS = ("fjm_smo_hsmc", "fjm_pbsmo_pbhsmc")
PROPOSED_ROW = "settles in ≤ 2.5 s without overshoot"
BASELINE_ROW = "settles in 12 s with overshoot ≤ 20 %"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def to_json_values(obj: Any) -> Any:
    """Independent NaN → None / numpy → Python conversion for the comparison."""
    if isinstance(obj, dict):
        return {k: to_json_values(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [to_json_values(v) for v in obj]
    if obj is None:
        return None
    f = float(obj)
    return None if math.isnan(f) else f


def check_png(path: Path) -> np.ndarray:
    assert path.is_file(), f"{path.name} missing"
    data = path.read_bytes()
    assert len(data) > 1000, f"{path.name} is (nearly) empty"
    assert data[:8] == PNG_MAGIC, f"{path.name} is not a PNG"
    img = mpimg.imread(path)
    assert img.ndim == 3 and img.shape[0] >= 300 and img.shape[1] >= 500, img.shape
    assert img.shape[0] <= 2000 and img.shape[1] <= 2000, img.shape
    assert float(np.std(img[..., :3])) > 0.0, f"{path.name} is blank"
    # Something besides the white background and black text: the data lines.
    rgb = img[..., :3]
    coloured = (rgb.max(axis=2) - rgb.min(axis=2)) > 0.2
    assert coloured.mean() > 1e-3, f"{path.name} has no coloured lines"
    return img


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("runs")
    out: dict[str, Path] = {}
    for name in FJM_LABELS:
        r = simulate(load_scenario(name).scenario, duration=6.0)
        out[name] = d / f"{name}.npz"
        r.save_npz(out[name])
    u = simulate(load_scenario("usv_pbhsmc").scenario, duration=25.0, dt=0.005)
    out["usv_pbhsmc"] = d / "usv_pbhsmc.npz"
    u.save_npz(out["usv_pbhsmc"])
    return out


@pytest.fixture(scope="module")
def fjm_report(
    runs: dict[str, Path], tmp_path_factory: pytest.TempPathFactory
) -> report.ReportResult:
    out = tmp_path_factory.mktemp("fjm_report")
    return report.report([runs[n] for n in FJM_LABELS], out)


# --------------------------------------------------------------------------- FJM


def test_fjm_metrics_json_equals_core_metrics(
    fjm_report: report.ReportResult, runs: dict[str, Path]
) -> None:
    data = json.loads(fjm_report.metrics_json.read_text(encoding="utf-8"))
    assert list(data) == list(FJM_LABELS)
    for name in FJM_LABELS:
        r = SimResult.load_npz(runs[name])
        expected = to_json_values(metrics_for("fjm", r.signals, r.meta))
        got = data[name]
        assert set(got) == FJM_KEYS | META
        for k in FJM_KEYS:
            assert got[k] == expected[k], k
        assert len(got["observer_rms"]) == 4
        assert got["scenario"] == name
        assert got["dt"] == pytest.approx(0.001)
        assert got["duration"] == pytest.approx(6.0)
        assert got["disturbance"] == r.meta["disturbance"]
        assert got["seed"] == r.meta["seed"]
        # A 6 s run cannot settle (T − 5 s = 1 s): JSON null, not NaN.
        assert got["settling_time"] is None
    assert "NaN" not in fjm_report.metrics_json.read_text(encoding="utf-8")
    assert fjm_report.metrics == data


def test_metrics_json_is_the_simulate_json(runs: dict[str, Path]) -> None:
    r = SimResult.load_npz(runs["fjm_smo_hsmc"])
    m = run_json.metrics_json(r)
    assert list(m)[: len(FJM_KEYS)] == list(run_json.METRIC_KEYS["fjm"])
    assert set(m) == FJM_KEYS | META
    json.dumps(m, allow_nan=False)
    assert all(type(v) in (float, int, str, list, type(None)) for v in m.values())


def test_fjm_table_has_labels_metrics_and_claims(fjm_report: report.ReportResult) -> None:
    table = fjm_report.table_md.read_text(encoding="utf-8")
    for name in FJM_LABELS:
        assert name in table
    rows = [ln for ln in table.splitlines() if ln.startswith("| ")]
    # metric, unit, then one column per run in every row
    for ln in rows:
        cells = [c for c in ln.replace("\\|", "").split("|")[1:-1]]
        assert len(cells) == 2 + len(FJM_LABELS), ln
    proposed = [ln for ln in rows if PROPOSED_ROW in ln]
    baseline = [ln for ln in rows if BASELINE_ROW in ln]
    assert len(proposed) == 1 and len(baseline) == 1
    # Each claim is judged for its own scheme only (columns: smo_hsmc, pbsmo_pbhsmc), and
    # 6 s runs are too short to decide it.
    assert proposed[0].count("n/a") == 1 and baseline[0].count("n/a") == 1
    assert proposed[0].split(" | ")[2] == report_table.OTHER_SCHEME
    assert baseline[0].split(" | ")[3].rstrip(" |") == report_table.OTHER_SCHEME
    for unit in ("| rad |", "| N·m |", "| s |", "| % |", "| rad/s |"):
        assert unit in table
    assert "e3 RMS" in table and "reaching time" in table


def test_fjm_figures_exist_and_are_drawn(fjm_report: report.ReportResult) -> None:
    expected = [
        "fig03_link_angle.png",
        "fig04_tracking_error.png",
        *(f"fig05_06_estimation_errors_{n}.png" for n in FJM_LABELS),
        *(f"fig07_08_torque_{n}.png" for n in FJM_LABELS),
    ]
    assert sorted(p.name for p in fjm_report.figures) == sorted(expected)
    for name in expected:
        check_png(fjm_report.out_dir / name)
    assert not (fjm_report.out_dir / "fig10_path.png").exists()


def test_report_md_embeds_table_and_every_figure(fjm_report: report.ReportResult) -> None:
    md = fjm_report.report_md.read_text(encoding="utf-8")
    for p in fjm_report.figures:
        assert f"]({p.name})" in md
    assert PROPOSED_ROW in md and BASELINE_ROW in md
    assert set(fjm_report.paths) == {
        fjm_report.metrics_json,
        fjm_report.table_md,
        fjm_report.report_md,
        *fjm_report.figures,
    }
    assert all(p.is_file() for p in fjm_report.paths)


def _as_scheme(r: SimResult, observer: str, controller: str, T: float = 30.0) -> SimResult:
    """``r`` relabelled as a run of (observer, controller), its time axis stretched to T."""
    meta = {
        **r.meta,
        "observer": {**r.meta["observer"], "kind": observer},
        "controller": {**r.meta["controller"], "kind": controller},
    }
    return SimResult(r.model, {**r.signals, "t": r["t"] * (T / float(r["t"][-1]))}, meta)


CASES = {
    "good": {"settling_time": 2.0, "overshoot_pct": 0.0},
    "slow": {"settling_time": 3.0, "overshoot_pct": 0.0},
    "over": {"settling_time": 2.0, "overshoot_pct": 15.0},
    "bad": {"settling_time": 11.0, "overshoot_pct": 25.0},
    "never": {"settling_time": None, "overshoot_pct": 5.0},
    "twelve": {"settling_time": 12.0, "overshoot_pct": 10.0},
    "flat": {"settling_time": 12.0, "overshoot_pct": 0.0},
    "late": {"settling_time": 16.0, "overshoot_pct": 10.0},
}
"""Metrics against the two readings (analysis/claims.py): the proposed claim is a bound
(≤ 2.5 s, ≤ 0.5 %), the baseline's describes a run that settles near 12 s (9-15 s) with
an overshoot of more than 0.5 % and at most 20 %."""


def _claim_rows(table: str) -> dict[str, list[str]]:
    return {
        key: [c.strip() for c in ln.split("|")[3:-1]]
        for key in (PROPOSED_ROW, BASELINE_ROW)
        for ln in table.splitlines()
        if key in ln
    }


def test_claims_are_evaluated_from_the_numbers(runs: dict[str, Path]) -> None:
    r = SimResult.load_npz(runs["fjm_smo_hsmc"])
    base = run_json.metrics_json(r)
    for obs, ctl, row, expected in (
        ("pbsmo", "pbhsmc", PROPOSED_ROW, ["yes", "no", "no", "no", "no", "no", "no", "no"]),
        ("smo", "hsmc", BASELINE_ROW, ["no", "no", "no", "no", "no", "yes", "no", "no"]),
    ):
        run = _as_scheme(r, obs, ctl)
        cases = {k: {**base, **v} for k, v in CASES.items()}
        rows = _claim_rows(report_table.table_markdown([(k, run) for k in cases], cases))
        assert [c.split(" ")[0] for c in rows[row]] == expected
        other = BASELINE_ROW if row == PROPOSED_ROW else PROPOSED_ROW
        assert rows[other] == [report_table.OTHER_SCHEME] * len(cases)
        assert "settles at 2.000 s, overshoot 0.00 %" in rows[row][0]
        assert "not settled" in rows[row][4]


def test_each_claim_is_judged_only_for_its_own_scheme(runs: dict[str, Path]) -> None:
    """A baseline run that meets the proposed claim is not judged against it, and the
    other way round; a run of neither scheme is judged against no claim."""
    r = SimResult.load_npz(runs["fjm_smo_hsmc"])
    m = run_json.metrics_json(r)
    group = [
        ("base", _as_scheme(r, "smo", "hsmc")),
        ("prop", _as_scheme(r, "pbsmo", "pbhsmc")),
        ("mixed", _as_scheme(r, "smo", "pbhsmc")),
    ]
    metrics = {
        "base": {**m, "settling_time": 2.0, "overshoot_pct": 0.0, "e3_rms": 0.3},
        "prop": {**m, "settling_time": 12.0, "overshoot_pct": 10.0, "e3_rms": 0.02},
        "mixed": {**m, "settling_time": 2.0, "overshoot_pct": 0.0},
    }
    metrics["base"]["effort_tv_ss"], metrics["prop"]["effort_tv_ss"] = 300.0, 900.0
    rows = _claim_rows(report_table.table_markdown(group, metrics))
    assert rows[PROPOSED_ROW][0] == report_table.OTHER_SCHEME  # base would meet it: not asked
    assert rows[PROPOSED_ROW][1].startswith("no (settles at 12.000 s")
    assert rows[BASELINE_ROW][0].startswith("no (settles at 2.000 s")
    assert rows[BASELINE_ROW][1] == report_table.OTHER_SCHEME  # prop would meet it: not asked
    assert rows[PROPOSED_ROW][2] == rows[BASELINE_ROW][2] == report_table.OTHER_SCHEME

    verdict = report_verdict.verdict_markdown(group, metrics)
    assert verdict.startswith("**Verdict.** ")
    prop, base, comp, other = _sentences(verdict.removeprefix("**Verdict.** "))
    assert PROPOSED_ROW in prop and "does not hold in prop (settles at 12.000 s" in prop
    assert "base" not in prop.replace("baseline", "") and "mixed" not in prop
    assert BASELINE_ROW in base and "does not hold in base (settles at 2.000 s" in base
    assert "prop" not in base.replace("proposed", "") and "mixed" not in base
    assert "tracking (proposed 'very good', baseline 'good') holds" in comp
    assert "0.02 rad against 0.3 rad" in comp
    assert "chattering (proposed 'approximately none', baseline 'yes') does not hold" in comp
    assert "900 N·m against 300 N·m" in comp
    assert "mixed" in other and "neither scheme" in other


def _sentences(text: str) -> list[str]:
    """Sentences of a verdict (a full stop followed by a space and a capital letter)."""
    import re

    return [s for s in re.split(r"(?<=\.)\s+(?=[A-Z])", text.strip()) if s]


def test_verdict_without_fjm_runs(runs: dict[str, Path]) -> None:
    u = SimResult.load_npz(runs["usv_pbhsmc"])
    verdict = report_verdict.verdict_markdown([("usv", u)], {"usv": run_json.metrics_json(u)})
    assert verdict.startswith("**Verdict.** ") and "no Table 2 claim is judged" in verdict


def test_report_from_bags_opens_with_a_verdict_per_scheme(tmp_path: Path) -> None:
    """``ums-control report`` of the two demo bags (1 and 2 s lock-step runs through the nodes):
    report.md opens with a two- or three-sentence verdict, each claim for its scheme."""
    from _demo_bags import demo_bag

    bags = [demo_bag(name) for name in FJM_LABELS]
    res = report.report(bags, tmp_path)
    md = res.report_md.read_text(encoding="utf-8").splitlines()
    assert md[0] == "# ums_control run report" and md[1] == ""
    verdict = md[2]
    assert verdict.startswith("**Verdict.** ")
    sentences = _sentences(verdict.removeprefix("**Verdict.** "))
    assert 2 <= len(sentences) <= 3, sentences
    base, prop = FJM_LABELS
    (prop_s,) = [s for s in sentences if PROPOSED_ROW in s]
    (base_s,) = [s for s in sentences if BASELINE_ROW in s]
    assert f"cannot be judged in {prop} (run too short" in prop_s and base not in prop_s
    assert f"cannot be judged in {base} (run too short" in base_s and prop not in base_s
    # The 1 and 2 s runs have no steady window [5 s, T]: the comparisons cannot be judged.
    assert "tracking (proposed 'very good', baseline 'good') cannot be judged" in sentences[2]
    rows = _claim_rows(res.table_md.read_text(encoding="utf-8"))
    other = report_table.OTHER_SCHEME
    assert rows[PROPOSED_ROW][0] == other and rows[PROPOSED_ROW][1].startswith("n/a")
    assert rows[BASELINE_ROW][0].startswith("n/a") and rows[BASELINE_ROW][1] == other


def test_report_prints_nothing_and_labels(
    runs: dict[str, Path], tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    res = report.report(
        [runs["fjm_smo_hsmc"], runs["fjm_smo_hsmc"]], tmp_path, labels=["a b", "a b"]
    )
    cap = capfd.readouterr()
    assert cap.out == "" and cap.err == ""
    assert res.labels == ("a b", "a b-2")
    assert (tmp_path / "fig05_06_estimation_errors_a_b.png").is_file()
    assert (tmp_path / "fig05_06_estimation_errors_a_b-2.png").is_file()
    with pytest.raises(ValueError, match="labels"):
        report.report([runs["fjm_smo_hsmc"]], tmp_path, labels=["x", "y"])
    with pytest.raises(ValueError, match="no runs"):
        report.report([], tmp_path)


# --------------------------------------------------------------------------- USV


def test_usv_report(runs: dict[str, Path], tmp_path: Path) -> None:
    res = report.report([runs["usv_pbhsmc"]], tmp_path)
    names = sorted(p.name for p in res.figures)
    assert names == ["fig10_path.png", "fig11_velocities.png", "fig12_wrench.png"]
    for n in names:
        check_png(tmp_path / n)
    data = json.loads(res.metrics_json.read_text(encoding="utf-8"))
    got = data["usv_pbhsmc"]
    assert set(got) == USV_KEYS | META
    r = SimResult.load_npz(runs["usv_pbhsmc"])
    expected = to_json_values(metrics_for("usv", r.signals, r.meta))
    for k in USV_KEYS:
        assert got[k] == expected[k], k
    assert got["dt"] == pytest.approx(0.005)
    table = res.table_md.read_text(encoding="utf-8")
    assert "usv_pbhsmc" in table and "τu(0)" in table and "| N |" in table
    assert PROPOSED_ROW not in table
    assert not list(tmp_path.glob("fig0*"))


def test_mixed_models_are_grouped(runs: dict[str, Path], tmp_path: Path) -> None:
    res = report.report([runs["usv_pbhsmc"], runs["fjm_pbsmo_pbhsmc"]], tmp_path)
    data = res.metrics
    assert set(data["usv_pbhsmc"]) == USV_KEYS | META
    assert set(data["fjm_pbsmo_pbhsmc"]) == FJM_KEYS | META
    table = res.table_md.read_text(encoding="utf-8")
    fjm_at, usv_at = table.index("(FJM)"), table.index("(USV)")
    assert fjm_at < usv_at
    assert "usv_pbhsmc" not in table[fjm_at:usv_at]
    assert "fjm_pbsmo_pbhsmc" not in table[usv_at:]
    names = {p.name for p in res.figures}
    assert {"fig03_link_angle.png", "fig10_path.png", "fig12_wrench.png"} <= names
    assert "fig07_08_torque_fjm_pbsmo_pbhsmc.png" in names


@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_batch_result_becomes_one_column_per_member(tmp_path: Path) -> None:
    scn = load_scenario("usv_pbhsmc").scenario
    batch = simulate_batch(scn, seeds=[3, 4], duration=3.0, dt=0.01)
    res = report.report([batch], tmp_path, labels=["usv"])
    assert res.labels == ("usv[0]", "usv[1]")
    assert res.metrics["usv[0]"]["seed"] == 3 and res.metrics["usv[1]"]["seed"] == 4
    single = run_json.metrics_json(simulate(scn, duration=3.0, dt=0.01, seed=4))
    member = res.metrics["usv[1]"]
    assert set(member) == set(single) == USV_KEYS | META
    for k, v in single.items():
        if isinstance(v, float):
            assert member[k] == pytest.approx(v, rel=1e-12), k
        else:
            assert member[k] == v, k
    # T = 3 s < 20 s: the steady-window RMS values are null, quietly.
    assert member["z1e_rms"] is None


def test_short_fjm_run_has_null_window_metrics(tmp_path: Path) -> None:
    r = simulate(load_scenario("fjm_smo_hsmc").scenario, duration=1.0)
    m = run_json.metrics_json(r)
    # Nothing lies in the steady window [5 s, T]: those metrics are undefined (null) ...
    assert m["e3_rms"] is None and m["e3_max"] is None
    assert m["observer_rms"] == [None, None, None, None]
    # ... while whole-run metrics are still measured.
    assert m["peak_effort"] == pytest.approx(float(np.max(np.abs(r["u"]))))


# --------------------------------------------------------------------------- load_run


def test_load_run_npz_round_trip(runs: dict[str, Path]) -> None:
    r = run_files.load_run(runs["fjm_smo_hsmc"])
    ref = SimResult.load_npz(runs["fjm_smo_hsmc"])
    assert r.model == "fjm"
    assert set(r.signals) == set(ref.signals)
    np.testing.assert_array_equal(r["u"], ref["u"])


def test_load_run_missing_path(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="nope.npz"):
        run_files.load_run(tmp_path / "nope.npz")


def test_load_run_rejects_non_npz(tmp_path: Path) -> None:
    p = tmp_path / "run.npz"
    p.write_text("hello\n", encoding="utf-8")
    with pytest.raises(ValueError, match="not an .npz"):
        run_files.load_run(p)
    q = tmp_path / "plain.npz"
    np.savez(q, t=np.arange(3.0))
    with pytest.raises(ValueError, match="meta"):
        run_files.load_run(q)
    with pytest.raises(ValueError, match="not a rosbag2 directory"):
        run_files.load_run(tmp_path)


def test_load_run_rejects_missing_signals(runs: dict[str, Path], tmp_path: Path) -> None:
    r = SimResult.load_npz(runs["fjm_smo_hsmc"])
    del r.signals["q_l_ref"]
    p = tmp_path / "broken.npz"
    r.save_npz(p)
    with pytest.raises(ValueError, match="q_l_ref"):
        run_files.load_run(p)


def test_load_run_bag_without_bag_support(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n", encoding="utf-8")
    monkeypatch.setitem(sys.modules, "ums_control.bag.signals", None)  # import fails
    with pytest.raises(ValueError, match=r"bag\.signals"):
        run_files.load_run(bag)


def test_load_run_bag_delegates_to_bag_signals(
    runs: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n", encoding="utf-8")
    seen: list[Path] = []
    ref = SimResult.load_npz(runs["fjm_pbsmo_pbhsmc"])

    def signals_from_bag(path: Path) -> SimResult:
        seen.append(Path(path))
        return ref

    mod = types.ModuleType("ums_control.bag.signals")
    mod.signals_from_bag = signals_from_bag  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "ums_control.bag.signals", mod)
    assert run_files.load_run(bag) is ref
    assert seen == [bag]
    res = report.report([bag], tmp_path / "out")
    assert res.labels == ("bag",)
    assert res.metrics["bag"] == run_json.metrics_json(ref)


# --------------------------------------------------------------------------- helpers


def test_jsonable_nan_and_numpy() -> None:
    out = run_json.jsonable(
        {"a": np.float64("nan"), "b": np.array([1.0, np.inf]), "c": np.int64(3), "d": None}
    )
    assert out == {"a": None, "b": [1.0, None], "c": 3, "d": None}
    assert type(out["c"]) is int
    json.dumps(out, allow_nan=False)


def test_decimate_keeps_extremes_and_limits_points() -> None:
    t = np.linspace(0.0, 10.0, 100_001)
    y = np.sin(7 * t) + np.where(np.arange(t.size) == 43_210, 5.0, 0.0)
    td, yd = figures.decimate(t, y, max_points=2000)
    assert td.size <= 2000
    assert yd.max() == y.max() and yd.min() == y.min()
    assert td[0] == t[0] and td[-1] == t[-1]
    assert np.all(np.diff(td) > 0)
    short = np.arange(10.0)
    assert figures.decimate(short, short)[0] is not None
    assert figures.decimate(short, short)[0].size == 10


def test_no_rclpy_and_no_pyplot_imported(runs: dict[str, Path], tmp_path: Path) -> None:
    code = (
        "import sys\n"
        "from ums_control.analysis import report\n"
        f"report.report([{str(runs['fjm_smo_hsmc'])!r}], {str(tmp_path)!r})\n"
        "bad = [m for m in ('rclpy', 'matplotlib.pyplot') if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == ""


# --------------------------------------------------------------------------- figure labels


def _drawn(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    """The Figure objects the figure functions save, in order (the PNGs are still written)."""
    drawn: list[Any] = []
    save = figures._save

    def capture(fig: Any, path: Path) -> Path:
        drawn.append(fig)
        return save(fig, path)

    monkeypatch.setattr(figures, "_save", capture)
    return drawn


def _legend_texts(fig: Any) -> list[str]:
    legends = [*fig.legends, *(ax.get_legend() for ax in fig.axes)]
    return [t.get_text() for lg in legends if lg is not None for t in lg.get_texts()]


def test_fig05_06_names_the_chattering_band(
    runs: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    drawn = _drawn(monkeypatch)
    r = SimResult.load_npz(runs["fjm_pbsmo_pbhsmc"])  # 6 s at 1 kHz: 6001 samples
    figures.fig05_06_estimation_errors("p", r, tmp_path)
    (fig,) = drawn
    texts = _legend_texts(fig)
    size = int(np.ceil(r["t"].size / figures.BAND_BUCKETS))
    assert f"chattering band: min to max of each {size:g} ms" in texts
    assert f"mean of each {size:g} ms" in texts
    # Each panel says how wide its band is after the transient, in the panel's unit.
    notes = [t.get_text() for ax in fig.axes[:4] for t in ax.texts]
    assert len(notes) == 4
    for note, unit in zip(notes, ("rad", "rad/s", "rad", "rad/s")):
        assert note.startswith("median band width for t ≥ 5 s: ") and note.endswith(f" {unit}")
    t_b, lo, hi, mean, n = figures.envelope(r["t"], r["q_m"] - r["q_m_hat"])
    width = float(np.median((hi - lo)[t_b >= 5.0]))
    assert notes[0] == f"median band width for t ≥ 5 s: {width:.2g} rad"


def test_envelope_buckets() -> None:
    t = np.arange(10.0)
    y = np.array([0.0, 2.0, 1.0, 5.0, -1.0, 3.0, 4.0, 4.0, 0.0, 9.0])
    tb, lo, hi, mean, size = figures.envelope(t, y, buckets=4)
    assert size == 3
    np.testing.assert_array_equal(tb, [0.0, 3.0, 6.0, 9.0])
    np.testing.assert_array_equal(lo, [0.0, -1.0, 0.0, 9.0])
    np.testing.assert_array_equal(hi, [2.0, 5.0, 4.0, 9.0])
    np.testing.assert_allclose(mean, [1.0, 7.0 / 3.0, 8.0 / 3.0, 9.0])


def test_fig07_08_names_the_grey_box_and_the_reaching_time(
    runs: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    drawn = _drawn(monkeypatch)
    r = SimResult.load_npz(runs["fjm_smo_hsmc"])
    reach = run_json.metrics_json(r)["reaching_time"]
    assert reach is not None
    figures.fig07_08_torque("b", r, tmp_path)
    never = SimResult(r.model, {**r.signals, "S": np.full_like(r["S"], 1e3)}, r.meta)
    figures.fig07_08_torque("never", never, tmp_path)
    reached, unreached = (_legend_texts(f) for f in drawn)
    assert "grey: first 2 s, shown below" in reached
    assert f"reaching time {reach:.3f} s (first |S| ≤ φ)" in reached
    lines = [ln for ln in drawn[0].axes[0].lines if ln.get_linestyle() == ":"]
    assert len(lines) == 1 and lines[0].get_xdata()[0] == pytest.approx(reach)
    assert "S never reaches |S| ≤ φ (no reaching time)" in unreached
    assert not any(t.startswith("reaching time") for t in unreached)


def test_fig12_names_the_faint_samples(
    runs: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    drawn = _drawn(monkeypatch)
    figures.fig12_wrench([("v", SimResult.load_npz(runs["usv_pbhsmc"]))], tmp_path)
    assert {"v, every sample", "v, mean"} <= set(_legend_texts(drawn[0]))


def _rows(table: str) -> dict[str, list[str]]:
    cells = [[c.strip() for c in ln.strip("|").split(" | ")] for ln in table.splitlines()]
    return {c[0]: c[1:] for c in cells if len(c) > 2}


def test_a_class1_table_has_its_metrics_in_the_files_units(tmp_path: Path) -> None:
    """A file-defined system's rows carry the units its file gives (``state_units``,
    ``effort_unit``), the same unit across runs that agree and "unit of u" where they
    differ; the values are the run's metrics."""
    paths = {}
    for name in ("twomass_pbsmo_pbhsmc", "ballbeam_pbsmo_pbhsmc"):
        r = simulate(load_scenario(name).scenario, duration=6.0)
        paths[name] = tmp_path / f"{name}.npz"
        r.save_npz(paths[name])
    one = report.report([paths["twomass_pbsmo_pbhsmc"]], tmp_path / "one")
    rows = _rows(one.table_md.read_text(encoding="utf-8"))
    e3 = rows["e3 = x3 − x3d, RMS over [5 s, T]"]
    assert e3[0] == "m" and float(e3[1]) == pytest.approx(
        one.metrics["twomass_pbsmo_pbhsmc"]["e3_rms"], rel=1e-3
    )
    assert rows["peak \\|u\\|"][0] == "N"
    assert rows["IAE = Σ\\|e3\\|·dt over [0, T]"][0] == "m·s"
    both = report.report(list(paths.values()), tmp_path / "both")
    rows = _rows(both.table_md.read_text(encoding="utf-8"))
    assert rows["e3 = x3 − x3d, RMS over [5 s, T]"][0] == "m"  # both files: x3 in m
    assert rows["peak \\|u\\|"][0] == "unit of u"  # N against rad/s^2
    assert rows["observer RMS x̃1 over [5 s, T]"][0] == "unit of x1"  # m against rad
