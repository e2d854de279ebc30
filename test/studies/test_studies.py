"""Studies: streamed metrics, model error, --vary, designs, outputs, Dask backends.

The properties a study rests on:

* the metrics streamed while a batch runs equal docs/design.md §4's metrics of the stored series
  (``metrics_for``) to 1e-12, and the batch's series equal ``simulate_batch``'s bit for bit;
* a plant-only parameter change is a model error: the plant integrates the drawn
  parameters, observer and controller the nominal ones;
* a run's numbers do not depend on the batch it shares, so in-process and a 2-worker
  LocalCluster give bit-identical tables whatever the chunking.
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _repo import REPO

from ums_control.config import ConfigError, load_scenario
from ums_control.core.montecarlo import RunSpec, run_batch
from ums_control.core.scenario import FJMScenario, USVScenario
from ums_control.core.simulate import simulate_batch
from ums_control.studies import Backend, montecarlo, parse_variation, parse_variations, sweep
from ums_control.studies.outputs import read_csv, write_study
from ums_control.studies.vary import design
from ums_control.systems import metrics_for

TOL = 1e-12
OBS = ("q_m", "dq_m", "q_l", "dq_l")


def _stored_metrics(sim) -> dict[str, float]:
    m = metrics_for(sim.model, sim.signals, sim.meta)
    if sim.model == "fjm":
        for name, v in zip(OBS, m.pop("observer_rms")):
            m[f"observer_rms_{name}"] = v
    return {k: (np.nan if v is None else float(v)) for k, v in m.items()}


def _assert_streamed_equal_stored(outcome) -> None:
    assert outcome.runs
    for j, sim in enumerate(outcome.runs):
        stored = _stored_metrics(sim)
        assert set(stored) == set(outcome.metrics)
        for key, ref in stored.items():
            got = float(outcome.metrics[key][j])
            if np.isnan(ref):
                assert np.isnan(got), (key, got)
            else:
                assert abs(got - ref) <= TOL * max(1.0, abs(ref)), (key, got, ref)


@pytest.fixture(scope="module")
def fjm() -> FJMScenario:
    sc = load_scenario("fjm_pbsmo_pbhsmc").scenario
    assert isinstance(sc, FJMScenario)
    return sc


@pytest.fixture(scope="module")
def usv() -> USVScenario:
    sc = load_scenario("usv_pbhsmc").scenario
    assert isinstance(sc, USVScenario)
    return sc


# --------------------------------------------------------------------------- streamed metrics


def test_fjm_streamed_metrics_equal_the_stored_series(fjm: FJMScenario) -> None:
    """7 s runs: window metrics, a run that settles and one that does not, reaching time."""
    tuned = load_scenario("fjm_tuned").scenario
    runs = [
        RunSpec(controller=tuned.controller),  # settles within 7 - 5 s
        RunSpec(),
        RunSpec(controller=dataclasses.replace(fjm.controller, k1=4.0, phi=0.3)),
    ]
    out = run_batch(fjm, runs, duration=7.0, disturbance="nominal", record=True)
    _assert_streamed_equal_stored(out)
    ts = out.metrics["settling_time"]
    assert np.isfinite(ts[0]) and ts[0] < 3.0 and np.isnan(ts[1])
    # the batch is the reference simulator's batch, bit for bit
    ref = simulate_batch(
        fjm, controllers=[r.controller or fjm.controller for r in runs], duration=7.0,
        disturbance="nominal",
    )  # fmt: skip
    for name, arr in ref.signals.items():
        got = np.stack([r.signals[name] for r in out.runs], axis=1) if arr.ndim == 2 else None
        np.testing.assert_array_equal(arr if got is None else got, arr, err_msg=name)


def test_usv_streamed_metrics_equal_the_stored_series(usv: USVScenario) -> None:
    out = run_batch(usv, [RunSpec(seed=s) for s in (0, 9)], duration=20.5, record=True)
    _assert_streamed_equal_stored(out)
    assert np.all(np.isfinite(out.metrics["z2e_rms"]))  # the window [20 s, 20.5 s] exists
    assert np.all(np.isfinite(out.metrics["heading_settling_time"]))
    ref = simulate_batch(usv, seeds=[0, 9], duration=20.5)
    for name in ("x", "y", "psi", "tau_u", "tau_r", "d_u", "S1"):
        np.testing.assert_array_equal(
            np.stack([r.signals[name] for r in out.runs], axis=1), ref[name], err_msg=name
        )


def test_a_run_does_not_depend_on_its_batch(usv: USVScenario) -> None:
    alone = run_batch(usv, [RunSpec(seed=7)], duration=3.0)
    mixed = run_batch(usv, [RunSpec(seed=s) for s in (3, 7, 11, 12)], duration=3.0)
    for key, v in alone.metrics.items():
        np.testing.assert_array_equal(v[0], mixed.metrics[key][1], err_msg=key)


# --------------------------------------------------------------------------- model error


def test_plant_parameters_are_a_model_error(fjm: FJMScenario) -> None:
    heavy = dataclasses.replace(fjm.params, m=2.4)
    everyone = RunSpec(plant=heavy, observer_model=heavy, controller_model=heavy)
    plant_only = RunSpec(plant=heavy)
    out = run_batch(fjm, [RunSpec(), everyone, plant_only], duration=2.0, record=True)
    nominal_run, all_heavy, mismatch = out.runs
    # with every node on m = 2.4 it is simply the scenario with m = 2.4
    ref = simulate_batch(
        dataclasses.replace(fjm, params=heavy), controllers=[fjm.controller], duration=2.0
    )
    for name in ("q_l", "q_l_hat", "u", "q_m_ref"):
        np.testing.assert_array_equal(all_heavy[name], ref[name][:, 0], err_msg=name)
    # plant only: the reference and the observer's model stay nominal, the link is heavier
    np.testing.assert_array_equal(mismatch["q_m_ref"], nominal_run["q_m_ref"])
    assert np.abs(mismatch["q_l"] - nominal_run["q_l"]).max() > 1e-3
    assert np.abs(mismatch["q_l"] - all_heavy["q_l"]).max() > 1e-4


def test_per_run_disturbance_scale(usv: USVScenario) -> None:
    out = run_batch(
        usv, [RunSpec(seed=2, disturbance_scale=s) for s in (0.0, 0.5, 1.0)], duration=0.5,
        record=True,
    )  # fmt: skip
    d = [r["d_u"] for r in out.runs]
    assert np.all(d[0] == 0.0)
    np.testing.assert_array_equal(d[1], 0.5 * d[2])
    ref = simulate_batch(usv, seeds=[2], duration=0.5)["x"][:, 0]
    np.testing.assert_array_equal(out.runs[2]["x"], ref)


# --------------------------------------------------------------------------- --vary


def test_vary_forms() -> None:
    sf = load_scenario("fjm_pbsmo_pbhsmc")
    k = parse_variation(sf, "plant.K=±20%")
    assert (k.section, k.name, k.nominal) == ("plant", "K", 10.0)
    assert k.low == pytest.approx(8.0) and k.high == pytest.approx(12.0) and not k.discrete
    m = parse_variation(sf, "plant.m=uniform(1.6,2.4)")
    assert (m.low, m.high) == (1.6, 2.4)
    s = parse_variation(sf, "disturbance.scale=0:2")
    assert (s.section, s.name, s.low, s.high, s.levels) == (
        "plant",
        "disturbance_scale",
        0,
        2,
        None,
    )
    g = parse_variation(sf, "controller.c[1]=1:3:3")
    assert g.index == 1 and g.levels == (1.0, 2.0, 3.0) and g.grid(7) == (1.0, 2.0, 3.0)
    lv = parse_variation(sf, "observer.mu[3]=[0.3, 1, 2]")
    assert lv.discrete and lv.levels == (0.3, 1.0, 2.0)
    assert parse_variation(sf, "controller.k1=2").levels == (2.0,)
    usv = load_scenario("usv_pbhsmc")
    assert parse_variation(usv, "plant.m22=+-10%").high == pytest.approx(275.0)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("plant.K=±120%", "plant.K: must be > 0"),
        ("plant.Q=±20%", "unknown parameter"),
        ("plant.rate=±20%", "not a per-run number"),
        ("controller.sigma=1", "not a per-run number"),
        ("controller.c=1:2", "name one element"),
        ("controller.c[2]=1:2", "out of range"),
        ("plant.K=lots", "cannot read"),
        ("plant.K=uniform(3,1)", "a <= b"),
        ("K=±20%", "not SECTION.NAME"),
        ("disturbance.scale=-1:1", "must be >= 0"),
        ("plant.K", "expected KEY=SPEC"),
    ],
)
def test_vary_errors_name_the_key(text: str, message: str) -> None:
    sf = load_scenario("fjm_pbsmo_pbhsmc")
    with pytest.raises(ConfigError) as exc:
        parse_variation(sf, text)
    assert message in str(exc.value) and str(exc.value).startswith("--vary ")


def test_vary_usv_has_no_observer_and_keys_are_unique() -> None:
    with pytest.raises(ConfigError, match="no observer node"):
        parse_variation(load_scenario("usv_pbhsmc"), "observer.K=1")
    with pytest.raises(ConfigError, match="given twice"):
        parse_variations(load_scenario("fjm_pbsmo_pbhsmc"), ["plant.K=1", "plant.K=2"])


def test_designs() -> None:
    sf = load_scenario("fjm_pbsmo_pbhsmc")
    var = parse_variations(sf, ["plant.K=±20%", "controller.k1=[1,2]"])
    grid = design(var, "grid", points=3)
    assert grid.shape == (6, 2)
    assert sorted(map(tuple, grid)) == sorted(
        (k, g) for k in (8.0, 10.0, 12.0) for g in (1.0, 2.0)
    )
    r1, r2 = design(var, "random", n=50, seed=3), design(var, "random", n=50, seed=3)
    np.testing.assert_array_equal(r1, r2)
    assert not np.array_equal(r1, design(var, "random", n=50, seed=4))
    assert np.all((r1[:, 0] >= 8.0) & (r1[:, 0] <= 12.0)) and set(r1[:, 1]) == {1.0, 2.0}
    lhs = design(var[:1], "lhs", n=20, seed=1)
    strata = np.floor((lhs[:, 0] - 8.0) / 4.0 * 20).astype(int)
    assert sorted(strata) == list(range(20))  # one point in each of the 20 strata


# --------------------------------------------------------------------------- backends


@pytest.fixture(scope="module")
def cluster():
    with Backend(workers=2) as backend:
        assert backend.n_workers == 2
        yield backend


def _table(result) -> dict[str, np.ndarray]:
    return {k: np.asarray(v) for k, v in result.columns.items()}


def _assert_identical(a, b) -> None:
    ta, tb = _table(a), _table(b)
    assert ta.keys() == tb.keys()
    for k in ta:
        np.testing.assert_array_equal(ta[k], tb[k], err_msg=k)
    np.testing.assert_array_equal(a.finished, b.finished)


def test_montecarlo_in_process_equals_local_cluster(cluster: Backend) -> None:
    sf = load_scenario("usv_pbhsmc")
    var = parse_variations(sf, ["plant.m11=±20%", "disturbance.scale=0:2"])
    kw = dict(variations=var, design_seed=5, duration=2.0)
    here = montecarlo(sf, range(7), backend=Backend(workers=0), chunk=7, **kw)
    there = montecarlo(sf, range(7), backend=cluster, chunk=2, **kw)
    assert there.meta["tasks"] == 4 and here.meta["tasks"] == 1
    _assert_identical(here, there)
    assert here.finished.all() and np.unique(here.columns["plant.m11"]).size == 7
    assert np.unique(here.columns["position_error_final"]).size == 7


def test_scheduler_address_backend(cluster: Backend) -> None:
    """--scheduler ADDRESS: a second client on the running cluster sees its workers."""
    address = cluster.client.scheduler.address
    with Backend(scheduler=address) as remote:
        assert remote.n_workers == 2 and address in remote.describe()
        assert remote.map(abs, [-3, 4, -5]).results == [3, 4, 5]
        assert len(set(remote.pids())) == 2


def _on_the_heap(nbytes: int) -> bool:
    """Whether a fresh array of ``nbytes`` lies in this process's brk heap (not a mapping
    of its own, as glibc gives an allocation above its mmap threshold)."""
    a = np.empty(nbytes, dtype=np.uint8)
    with open("/proc/self/maps", encoding="ascii") as maps:
        for line in maps:
            if line.rstrip().endswith("[heap]"):
                lo, hi = (int(v, 16) for v in line.split()[0].split("-"))
                return lo <= a.ctypes.data < hi
    return False


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs Linux /proc")
def test_local_workers_place_large_arrays_on_the_heap() -> None:
    """Dask's MALLOC_TRIM_THRESHOLD_ freezes glibc's mmap threshold at 128 KiB, so a batch
    state above it was mapped and unmapped on every step (a 6,500-run FJM task 3x slower
    in a worker); the local cluster's workers get MALLOC_MMAP_THRESHOLD_ (engine.WORKER_ENVIRON),
    and the nannies' writes to this process's environment are undone."""
    before = dict(os.environ)
    with Backend(workers=1) as backend:
        assert dict(os.environ) == before
        placed = backend.client.run(_on_the_heap, 1 << 20)
        env = backend.client.run(lambda: dict(os.environ))
    assert list(placed.values()) == [True]
    for worker_env in env.values():
        assert worker_env["MALLOC_MMAP_THRESHOLD_"] == str(32 << 20)
        assert worker_env["MALLOC_TRIM_THRESHOLD_"] == "65536"  # Dask's own, kept
    assert dict(os.environ) == before


def test_sweep_in_process_equals_local_cluster(cluster: Backend) -> None:
    """Every row identical on both backends, with a disturbance drawn from the run's seed.

    (With the seed-free ``nominal`` disturbance, a backend that ran every seed shifted
    by one gave the same table.)
    """
    sf = load_scenario("fjm_pbsmo_pbhsmc")
    var = parse_variations(sf, ["plant.J=±20%", "controller.k1=[1,3]"])
    kw = dict(kind="grid", points=2, seeds=(0, 1), duration=1.5, disturbance="uniform")
    here = sweep(sf, var, backend=Backend(workers=0), chunk=3, **kw)
    there = sweep(sf, var, backend=cluster, **kw)
    _assert_identical(here, there)
    assert here.columns["point"].tolist() == [0, 0, 1, 1, 2, 2, 3, 3]
    # the seed matters: at every point the two seeds' runs differ in every error metric
    for key in ("e3_rms", "e3_max", "observer_rms_dq_l"):
        by_seed = np.asarray(here.columns[key]).reshape(4, 2)
        assert (by_seed[:, 0] != by_seed[:, 1]).all(), key


# --------------------------------------------------------------------------- outputs


def test_outputs_and_kept_runs(tmp_path: Path) -> None:
    from ums_control.analysis.run_files import load_run

    sf = load_scenario("fjm_pbsmo_pbhsmc")
    var = parse_variations(sf, ["plant.m=uniform(1.6,2.4)"])
    res = montecarlo(
        sf, range(5), variations=var, duration=6.0, disturbance="nominal",
        backend=Backend(workers=0), keep_runs=2, worst_by="e3_rms",
    )  # fmt: skip
    paths = write_study(res, tmp_path, command="ums-control montecarlo ...")
    names = {p.name for p in paths}
    assert {"runs.csv", "summary.json", "histograms.png"} <= names
    table = read_csv(tmp_path / "runs.csv")
    np.testing.assert_array_equal(table["plant.m"], res.columns["plant.m"])  # 17 digits: exact
    np.testing.assert_array_equal(table["e3_rms"], res.columns["e3_rms"])
    summary = json.loads((tmp_path / "summary.json").read_text())
    e3 = summary["summary"]["e3_rms"]
    assert e3["worst"] == pytest.approx(res.columns["e3_rms"].max(), rel=1e-15)
    assert e3["p50"] == pytest.approx(float(np.median(res.columns["e3_rms"])), rel=1e-12)
    assert summary["summary"]["settling_time"]["not_settled"] == 5
    # the two kept runs are the two worst, and their files reproduce their rows
    worst = np.argsort(-res.columns["e3_rms"])[:2]
    assert summary["kept_runs"] == [int(i) for i in worst]
    for i in worst:
        sim = load_run(tmp_path / "runs" / f"run{i:05d}_seed{i}.npz")
        assert sim.meta["plant_params"]["m"] == res.columns["plant.m"][i]
        assert _stored_metrics(sim)["e3_rms"] == pytest.approx(res.columns["e3_rms"][i], rel=TOL)


def test_a_histogram_writes_out_a_metric_that_every_run_shares() -> None:
    """A constant metric (the vessel's first wrench, 229,724.5 N in every run) was one bar
    at "4.5" under an axis offset of "+2.2972e5"; it is now written out, and no axis shows
    an offset."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ums_control.studies.outputs import _histogram

    fig = Figure()
    FigureCanvasAgg(fig)  # draw() formats the ticks
    same, spread = fig.subplots(1, 2)
    _histogram(same, np.full(1000, 229724.5), 229724.5)
    _histogram(spread, np.linspace(229700.0, 229750.0, 1000), 229750.0)
    fig.canvas.draw()
    assert [x.get_text() for x in same.texts] == ["every run: 229724.5"]
    assert list(same.get_xticks()) == [229724.5]
    assert len(spread.texts) == 0 and len(spread.get_xticks()) > 2
    for ax in (same, spread):
        assert ax.xaxis.get_major_formatter().get_offset() == ""


def test_sweep_heatmap(tmp_path: Path) -> None:
    sf = load_scenario("fjm_pbsmo_pbhsmc")
    var = parse_variations(sf, ["controller.k1=1:3:3", "controller.phi=[0.05,0.2]"])
    res = sweep(sf, var, kind="grid", duration=1.0, backend=Backend(workers=0))
    paths = write_study(res, tmp_path, metrics=("peak_effort",))
    assert (tmp_path / "heatmap_peak_effort.png") in paths
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert len(summary["by_point"]) == 6
    first = summary["by_point"][0]
    assert first["values"] == {"controller.k1": 1.0, "controller.phi": 0.05}
    assert first["peak_effort"]["mean"] == pytest.approx(res.columns["peak_effort"][0])


# --------------------------------------------------------------------------- command line


def _cli(*args: str, **kw) -> subprocess.Popen:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.Popen(
        [sys.executable, "-m", "ums_control.cli", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, **kw,
    )  # fmt: skip


def test_cli_montecarlo_writes_the_study(tmp_path: Path) -> None:
    p = _cli(
        "montecarlo", "usv_pbhsmc", "--seeds", "3", "--duration", "1", "--workers", "0",
        "--vary", "plant.m22=±20%", "--out", str(tmp_path), "--no-figures",
    )  # fmt: skip
    out, err = p.communicate(timeout=120)
    assert p.returncode == 0, err
    assert "montecarlo usv_pbhsmc: 3/3 runs" in out
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["command"].startswith("ums-control montecarlo usv_pbhsmc")
    assert summary["vary"] == {"plant.m22": "±20%"} and summary["runs_finished"] == 3
    bad = _cli("montecarlo", "usv_pbhsmc", "--seeds", "3", "--out", str(tmp_path),
               "--vary", "plant.m22=-5:1")  # fmt: skip
    _, err = bad.communicate(timeout=60)
    assert bad.returncode == 2 and err.startswith("error: --vary plant.m22=-5:1: plant.m22")


def test_ctrl_c_cancels_and_writes_what_finished(tmp_path: Path) -> None:
    p = _cli(
        "montecarlo", "fjm_pbsmo_pbhsmc", "--seeds", "40", "--chunk", "1", "--duration", "1",
        "--workers", "0", "--out", str(tmp_path), "--no-figures",
    )  # fmt: skip
    assert p.stderr is not None
    seen = ""
    deadline = time.monotonic() + 120
    while "2/40" not in seen and time.monotonic() < deadline:  # tqdm: 2 tasks finished
        ch = p.stderr.read(1)
        if not ch:
            break
        seen += ch
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, seen + err
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["interrupted"] is True
    done = summary["runs_finished"]
    assert 2 <= done < 40
    table = read_csv(tmp_path / "runs.csv")
    assert (
        table["finished"].sum() == done and np.isnan(table["e3_rms"][table["finished"] == 0]).all()
    )


def _feasible_fjm(tmp_path: Path) -> Path:
    """The SPR observer file with controller gains that pass every docs/design.md §5 check."""
    import yaml

    raw = yaml.safe_load((REPO / "config/fjm_pbsmo_pbhsmc_spr.yaml").read_text())
    key = "/**/controller" if "/**/controller" in raw else "controller"
    raw[key]["ros__parameters"].update(
        c=[2.786, 0.6461], **{"lambda": [2.002, 0.1085]}, alpha=0.6475, beta=1.108, k1=2.984
    )
    path = tmp_path / "start.yaml"
    path.write_text(yaml.safe_dump(raw), encoding="utf-8")
    return path


def test_tune_in_process_equals_local_cluster(cluster: Backend, tmp_path: Path) -> None:
    from ums_control.studies.tune import tune
    from ums_control.studies.tune_outputs import write_outputs

    sf = load_scenario(_feasible_fjm(tmp_path))
    kw = dict(
        generations=2, popsize=3, seed=3, sigma0=0.05, screen_duration=5.2, duration=5.3,
        confirm=1, hard=("peak_effort",),
    )  # fmt: skip
    here = tune(sf, backend=Backend(workers=0), **kw)
    there = tune(sf, backend=cluster, chunk=5, **kw)
    assert here.history == there.history and here.gains == there.gains
    assert here.confirmed == there.confirmed
    assert here.evaluated + here.pruned == 6 and len(here.confirmed.per_condition) == 8
    # the written file loads, carries the evaluated gains exactly and records the command
    (path,) = write_outputs(sf, here, out=None, write=str(tmp_path / "t.yaml"), command="CMD")
    text = path.read_text()
    assert "#   CMD" in text and "worst settling time =" in text
    assert "# Hard targets (met first; " in text and here.settings["hard"] == ["peak_effort"]
    met = here.confirmed.hard <= 1.0
    assert ("Hard targets (peak_effort): met." in text) == met
    tuned = load_scenario(path).scenario
    assert tuned.controller == here.controller and tuned.observer == here.observer
    assert tuned.params == sf.scenario.params and tuned.run == sf.scenario.run


def test_tune_on_one_condition_evaluates_only_it(tmp_path: Path) -> None:
    from ums_control.studies.tune import tune

    sf = load_scenario(_feasible_fjm(tmp_path))
    res = tune(
        sf, backend=Backend(workers=0), generations=1, popsize=2, seed=3, sigma0=0.05,
        screen_duration=5.2, duration=5.3, confirm=1, conditions=("no disturbance",),
    )  # fmt: skip
    assert res.settings["conditions"] == res.settings["screen_conditions"] == ["no disturbance"]
    assert len(res.confirmed.per_condition) == 1


def test_robustness_table_cells_and_markers(tmp_path: Path) -> None:
    from ums_control.studies import robustness as rb

    cell = rb._cell(np.array([3.0, 1.0, 2.0]), "e3_rms", "{:.3g}")
    assert cell == "2 / 3"
    assert rb._cell(np.array([1.0, np.nan, 2.0]), "settling_time", "{:.2f}") == (
        "2.00 / not settled (1 not settled)"
    )
    assert rb._cell(np.array([np.nan, np.nan, 2.0]), "e3_rms", "{:.3g}").startswith("diverged")
    sf = load_scenario("fjm_pbsmo_pbhsmc")
    res = montecarlo(sf, range(3), duration=1.0, backend=Backend(workers=0))
    text = rb.table("fjm", [(rb.FJM_ROWS[0], "paper's gains", res)])
    assert text.splitlines()[2].startswith("| nominal disturbance × U(0, 2) | paper's gains | ")
    from ums_control.analysis.sections import update_section

    doc = tmp_path / "studies.md"
    doc.write_text(f"a\n{rb.BEGIN}\nold\n{rb.END}\nb\n", encoding="utf-8")
    update_section(doc, f"{rb.BEGIN}\nnew\n{rb.END}", rb.BEGIN, rb.END)
    assert doc.read_text() == f"a\n{rb.BEGIN}\nnew\n{rb.END}\nb\n"
