"""The CLI on the vessel's ILOS guidance (extension, docs/design.md §2.1): a study runs it,
a study cannot vary its scenario-wide rows (one line, exit 2), ``simulate`` labels it."""

from __future__ import annotations

from pathlib import Path

import pytest

from ums_control import cli


def test_a_sweep_refuses_to_vary_the_guidance_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for key in ("controller.ilos_kappa=[0,0.3]", "controller.path_speed=[1,2]"):
        code = cli.main(
            ["sweep", "usv_robust", "--duration", "0.01", "--vary", key]
            + ["--workers", "0", "--out", str(tmp_path / "s"), "--no-figures", "-q"]
        )
        err = capsys.readouterr().err.strip()
        assert code == 2, err
        assert "not a per-run number of a study" in err and "\n" not in err


def test_simulate_names_the_extension(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["simulate", "usv_robust", "--duration", "0.05"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith("usv_robust (ILOS guidance, extension (not in the paper))"), first
