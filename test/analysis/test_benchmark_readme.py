"""The benchmark sections of docs/ are rendered from measured figures, not typed."""

from __future__ import annotations

from pathlib import Path

import pytest

from ums_control.analysis.sections import update_section
from ums_control.bench.tables import BEGIN, END, readme_table


def test_readme_section_is_replaced_with_the_measured_figures(tmp_path: Path) -> None:
    results = {
        "machine": {"cores": 2, "cpu": "CPU", "python": "3.11", "numpy": "2", "platform": "p"},
        "offline": {"fjm_30s_1kHz_fjm_pbsmo_pbhsmc_s": 0.917},
        "ros": {"composed_sim_s_per_wall_s": 1.61},
    }
    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n{BEGIN}\nold | 9.99\n{END}\noutro\n", encoding="utf-8")
    update_section(readme, readme_table(results), BEGIN, END)
    text = readme.read_text(encoding="utf-8")
    assert text.startswith("intro\n") and text.endswith("\noutro\n")
    assert "9.99" not in text
    assert "| 30 s FJM run at 1 kHz, one core, best of 5 | 0.917 | s |" in text
    assert "| 1.61 | × | ≥ 5 |" in text
    assert "Monte Carlo" not in text  # figures that were not measured are left out


def test_load_section_is_rendered_from_the_load_figures(tmp_path: Path) -> None:
    from ums_control.bench.tables import LOAD_BEGIN, LOAD_END, load_table

    results = {
        "machine": {"cores": 2, "cpu": "CPU", "python": "3.11", "numpy": "2", "platform": "p"},
        "date": "2026-12-13",
        "load": {"rt2kHz_plant_samples_per_s_diag_samples_over_stamps": 1234.5,
                 "soak_samples_lost": 0, "soak_figure": "resource/figures/soak.png"},
    }  # fmt: skip
    readme = tmp_path / "README.md"
    readme.write_text(
        f"a\n{BEGIN}\nkeep\n{END}\n{LOAD_BEGIN}\nold 77.7\n{LOAD_END}\nb\n", encoding="utf-8"
    )
    update_section(readme, load_table(results), LOAD_BEGIN, LOAD_END)
    text = readme.read_text(encoding="utf-8")
    assert "\nkeep\n" in text and "77.7" not in text  # only the load section changed
    assert "| 2 kHz for 60 s, FIFO: achieved plant rate | 1,234.5 | Hz | 2000 |" in text
    assert "|   of them not in the bag | 0 |  | 0 |" in text
    assert "![soak at 1 kHz](resource/figures/soak.png)" in text


def test_a_block_keeps_its_label_when_its_plant_rate_is_missing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The two-systems FIFO block once lost ``robot2``: its rows read as robot1's."""
    from ums_control.bench.tables import LOAD_BEGIN, LOAD_END, load_table

    results = {
        "machine": {"cores": 2, "cpu": "CPU", "python": "3.11", "numpy": "2", "platform": "p"},
        "load": {
            "two_robot1_plant_samples_per_s_diag_samples_over_stamps": 885.4,
            "two_robot1_bag_samples": 4863,
            "two_robot2_bag_samples": 1354,  # robot2's plant rate was not measured
            "soak_figure": "resource/figures/soak.png",
        },
    }
    monkeypatch.chdir(tmp_path)  # the commands run in the repository
    doc = Path("docs") / "load.md"
    doc.parent.mkdir()
    doc.write_text(f"{LOAD_BEGIN}\n{LOAD_END}\n", encoding="utf-8")
    update_section(doc, load_table(results, doc), LOAD_BEGIN, LOAD_END)
    rows = [r for r in doc.read_text(encoding="utf-8").splitlines() if r.startswith("|")]
    assert rows[2:6] == [
        "| two systems at 1 kHz for 60 s, FIFO, robot1: plant rate | 885.4 | Hz | 1000 |",
        "|   samples in the bag | 4,863 |  |  |",
        "|   robot2: plant rate | — | Hz | 1000 |",
        "|   samples in the bag | 1,354 |  |  |",
    ]
    assert "default scheduler" not in "".join(rows)  # blocks without figures stay out
    # the figure's link is relative to the document (the JSON keeps the repository path)
    assert doc.read_text(encoding="utf-8").count("](../resource/figures/soak.png)") == 1


def test_the_probe_pairs_only_answers() -> None:
    """Zero commands and a stall of the probe itself are not latencies (the 110 s row)."""
    from ums_control.bench.probe import LatencyPairing

    ms = 1_000_000
    p = LatencyPairing(0, stall_ns=500 * ms)
    p.tick(0)
    p.measurement(1 * ms)
    p.command(2 * ms, 1.5)  # an answer: 1 ms
    p.command(3 * ms, 1.5)  # no new measurement: unpaired
    p.measurement(4 * ms)
    p.command(104 * ms, 0.0)  # the watchdog's zero: not the answer
    p.command(105 * ms, -2.0)  # the answer, 101 ms after its measurement
    p.tick(200 * ms)
    p.measurement(201 * ms)
    p.tick(110_000 * ms)  # the probe itself did not run for 110 s
    p.command(110_001 * ms, 3.0)
    p.measurement(110_002 * ms)
    p.command(110_003 * ms, 3.0)
    assert p.latency_ns == [1 * ms, 101 * ms, 1 * ms]
    assert p.when_ns == [2 * ms, 105 * ms, 110_003 * ms]
    assert p.counts == {
        "meas": 4,
        "cmd": 6,
        "cmd_unpaired": 2,
        "cmd_zero": 1,
        "meas_stalled": 1,
    }


def test_update_section_replaces_only_its_section(tmp_path: Path) -> None:
    """An older marker (naming README.md) is found by its name and rewritten; a file
    without the markers is an error, not a silent no-op."""
    old = "<!-- BEGIN benchmark (generated by `ums-control benchmark --readme README.md`) -->"
    doc = tmp_path / "benchmarks.md"
    doc.write_text(f"a\n{old}\n1\n{END}\nb\n", encoding="utf-8")
    update_section(doc, f"{BEGIN}\n2\n{END}", BEGIN, END)
    assert doc.read_text(encoding="utf-8") == f"a\n{BEGIN}\n2\n{END}\nb\n"
    assert "docs/benchmarks.md" in BEGIN
    doc.write_text("no markers\n", encoding="utf-8")
    with pytest.raises(ValueError, match="markers '<!-- BEGIN benchmark' .* not found"):
        update_section(doc, "x", BEGIN, END)


def test_soak_drift_is_the_slope_after_the_first_minute() -> None:
    import numpy as np

    from ums_control.bench.load import drift
    from ums_control.bench.ros import RealtimeRun

    t = np.arange(0.0, 600.0, 1.0)
    run = RealtimeRun(
        rss={
            "plant": [(x, 70.0) for x in t],
            "recorder": [(x, 80.0 + (5.0 if x < 60 else 0.0) + 0.5 * x / 60.0) for x in t],
        },
        latency=(np.repeat(t, 10), np.tile(np.linspace(100.0, 1100.0, 10), t.size)),
    )
    d = drift(run)
    assert abs(d["rss_slope_MiB_per_min_plant"]) < 1e-9
    assert abs(d["rss_slope_MiB_per_min_recorder"] - 0.5) < 1e-6  # start-up step excluded
    assert abs(d["latency_p99_slope_us_per_min"]) < 1e-6
    assert d["latency_window_p50_first_us"] == d["latency_window_p50_last_us"] == 600.0


def test_the_reference_loop_is_the_same_closed_loop_as_simulate() -> None:
    """bench/reference.py writes docs/design.md §3 out in plain numpy: it must compute what
    ``simulate`` computes (to rounding: numpy's and math's sin/tanh may differ in the
    last bit), or the speed ratio compares different work."""
    import numpy as np

    from ums_control.bench.reference import reference_fjm
    from ums_control.config import load_scenario
    from ums_control.core.simulate import simulate

    scn = load_scenario("fjm_pbsmo_pbhsmc").scenario
    ref = reference_fjm(scn, 3.0)
    run = simulate(scn, duration=3.0)
    names = ["q_m", "dq_m", "q_l", "dq_l", "q_m_hat", "dq_m_hat", "q_l_hat", "dq_l_hat", "u"]
    ours = np.column_stack([run.signals[n] for n in names])
    assert ref.shape == ours.shape == (3001, 9)
    assert np.max(np.abs(ref - ours)) < 1e-9
    assert np.max(np.abs(ours[:, 8])) > 1.0  # a closed loop that does something
    with pytest.raises(ValueError, match="PBSMO \\+ PBHSMC"):
        reference_fjm(load_scenario("fjm_smo_hsmc").scenario, 0.1)


def test_the_benchmark_runs_without_dask(monkeypatch: pytest.MonkeyPatch) -> None:
    """A plain ``pip install`` has no ``dask.distributed``: that half is skipped, said so."""
    import sys

    from ums_control.bench.montecarlo import dask_missing

    monkeypatch.setitem(sys.modules, "distributed", None)  # import fails
    assert "pip install 'ums_control[studies]'" in (dask_missing() or "")
