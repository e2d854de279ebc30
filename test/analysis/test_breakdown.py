"""The per-sample breakdown of the loop profiles (bench/breakdown.py) on made-up profiles."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from ums_control.bench.breakdown import breakdown, breakdown_text

N = 1000


def _profile(nodes: list[str], callbacks: dict[str, list[int]], publishes: dict[str, list[int]],
             span_ns: int, thread_rate: float, process_rate: float) -> dict[str, Any]:  # fmt: skip
    return {
        "nodes": nodes,
        "span_wall_ns": span_ns,
        "cpu_window_wall_ns": 1_000_000,
        "cpu_window_thread_ns": int(thread_rate * 1_000_000),
        "cpu_window_process_ns": int(process_rate * 1_000_000),
        "callbacks": callbacks,
        "publishes": publishes,
    }


def _run() -> list[dict[str, Any]]:
    # per sample: plant callback 300 µs wall of which 100 µs publish; CPU sampled 1 in 10
    plant = _profile(
        ["plant"],
        {"plant effort_controller/commands": [N, N * 300_000, N * 100_000, 100, 100 * 250_000]},
        {"plant joint_states": [N + 5, 0, 100, 100 * 60_000, N]},
        span_ns=N * 1_000_000,  # 1000 µs per sample
        thread_rate=0.5,
        process_rate=0.6,
    )
    observer = _profile(
        ["observer"],
        {
            "observer joint_states": [N, N * 200_000, N * 50_000, 10, 10 * 120_000],
            "observer /clock": [N, N * 20_000, 0, 10, 10 * 15_000],
        },
        {"observer joint_states/estimate": [N, 0, 10, 10 * 40_000, N]},
        span_ns=N * 990_000,
        thread_rate=0.4,
        process_rate=0.5,
    )
    return [plant, observer]


def test_per_sample_figures() -> None:
    f = breakdown(_run(), "pipeline", {"recorder": 0.2})
    assert f["pipeline_samples"] == N
    assert f["pipeline_wall_us"] == 1000.0
    assert (
        f["pipeline_plant_code_wall_us"] == 200.0 and f["pipeline_plant_publish_wall_us"] == 100.0
    )
    # CPU: sampled mean x count, the publishes' CPU taken from the callbacks' own
    assert f["pipeline_plant_publish_cpu_us"] == 60.0
    assert f["pipeline_plant_code_cpu_us"] == 250.0 - 60.0
    assert (
        f["pipeline_observer_clock_wall_us"] == 20.0
        and f["pipeline_observer_clock_cpu_us"] == 15.0
    )
    # what the callbacks (300 + 200 + 20 µs) do not account for
    assert f["pipeline_transport_wall_us"] == 1000.0 - 520.0
    # process CPU: rate x span; executor = thread - callbacks; DDS threads = process - thread
    assert f["pipeline_proc_plant_cpu_us"] == 600.0
    assert f["pipeline_proc_plant_executor_cpu_us"] == 500.0 - 250.0
    assert f["pipeline_proc_plant_dds_threads_cpu_us"] == 100.0
    assert f["pipeline_proc_observer_cpu_us"] == pytest.approx(0.5 * 990.0)
    assert f["pipeline_cpu_recorder_us"] == 200.0
    assert f["pipeline_cpu_total_us"] == pytest.approx(600.0 + 495.0 + 200.0)
    assert f["pipeline_cores_busy"] == pytest.approx(1.295, abs=0.01)  # 1295 µs of CPU in 1000 µs
    text = breakdown_text(f, "pipeline")
    assert "1000.0 µs wall per sample" in text and "transport" in text


def test_no_plant_profile_is_an_error() -> None:
    with pytest.raises(ValueError, match="no profile of the plant"):
        breakdown(_run()[1:], "pipeline")
    assert breakdown_text({}, "composed") == "composed: no breakdown"


def test_the_command_prints_the_table_or_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from ums_control.bench.breakdown import main

    for i, prof in enumerate(_run()):
        (tmp_path / f"{i}.json").write_text(json.dumps(prof))
    assert main([str(tmp_path), "pipeline"]) == 0
    assert "pipeline: 1000 samples, 1000.0 µs wall per sample" in capsys.readouterr().out
    assert main([str(tmp_path / "empty")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no profile of the plant" in err
