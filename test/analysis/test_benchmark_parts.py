"""Every benchmark part reports its rows and its failure; a failed part fails the run."""

from __future__ import annotations

from typing import Any

import pytest

from ums_control.bench import harness
from ums_control.bench.parts import PartStatus, run_part, status_lines


def test_a_part_that_raises_is_an_error_row_not_a_crash() -> None:
    out: dict[str, Any] = {"before": 1}
    status: dict[str, PartStatus] = {}

    def boom() -> None:
        out["half_done"] = 2.0
        raise RuntimeError("the ring never closed\nsecond line")

    run_part("ring", out, status, boom)
    run_part("fjm_run", out, status, lambda: {"fjm_1s_s": 0.1})
    run_part("empty", out, status, lambda: None)
    assert out["ring_error"] == "RuntimeError: the ring never closed"
    assert status["ring"].rows == 1 and not status["ring"].ok
    assert status["ring"].errors == {"ring_error": "RuntimeError: the ring never closed"}
    assert status["fjm_run"].ok and status["fjm_run"].rows == 1 and out["fjm_1s_s"] == 0.1
    assert not status["empty"].ok  # no rows: a part that measured nothing failed too
    lines = status_lines(status)
    assert "FAILED" in lines[0] and "the ring never closed" in lines[0]
    assert " ok " in lines[1] and "no rows" in lines[2]


def test_a_failed_part_makes_the_benchmark_exit_1(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def offline(quick: bool, progress: bool, status: dict[str, PartStatus]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        run_part("bag_writing", out, status, lambda: {"bag_write_s": 0.1})
        run_part("montecarlo", out, status, lambda: 1 / 0)
        return out

    monkeypatch.setattr(harness, "offline", offline)
    assert harness.run(quick=True, ros=False) == 1
    captured = capsys.readouterr()
    assert "part montecarlo" in captured.out and "ZeroDivisionError" in captured.out
    assert "1 part(s) failed: montecarlo" in captured.err

    def fine(quick: bool, progress: bool, status: dict[str, PartStatus]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        run_part("bag_writing", out, status, lambda: {"bag_write_s": 0.1})
        return out

    monkeypatch.setattr(harness, "offline", fine)
    assert harness.run(quick=True, ros=False) == 0
