"""The README's benchmark section is rendered from measured figures, not typed."""

from __future__ import annotations

from pathlib import Path

from ums_control.bench.harness import BEGIN, END, readme_table, update_readme


def test_readme_section_is_replaced_with_the_measured_figures(tmp_path: Path) -> None:
    results = {
        "machine": {"cores": 2, "cpu": "CPU", "python": "3.11", "numpy": "2", "platform": "p"},
        "offline": {"fjm_30s_1kHz_fjm_pbsmo_pbhsmc_s": 0.917},
        "ros": {"composed_sim_s_per_wall_s": 1.61},
    }
    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n{BEGIN}\nold | 9.99\n{END}\noutro\n", encoding="utf-8")
    update_readme(readme, readme_table(results))
    text = readme.read_text(encoding="utf-8")
    assert text.startswith("intro\n") and text.endswith("\noutro\n")
    assert "9.99" not in text
    assert "| 30 s FJM run at 1 kHz, one core, best of 5 | 0.917 | s |" in text
    assert "| 1.61 | × | ≥ 5 |" in text
    assert "Monte Carlo" not in text  # figures that were not measured are left out


def test_load_section_is_rendered_from_the_load_figures(tmp_path: Path) -> None:
    from ums_control.bench.harness import LOAD_BEGIN, LOAD_END, load_table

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
    update_readme(readme, load_table(results), LOAD_BEGIN, LOAD_END)
    text = readme.read_text(encoding="utf-8")
    assert "\nkeep\n" in text and "77.7" not in text  # only the load section changed
    assert "| 2 kHz for 60 s, FIFO: achieved plant rate | 1,234.5 | Hz | 2000 |" in text
    assert "|   of them not in the bag | 0 |  | 0 |" in text
    assert "![soak at 1 kHz](resource/figures/soak.png)" in text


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
