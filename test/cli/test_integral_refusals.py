"""What cannot run the integral surface (extension, not in the paper; docs/design.md §1.5)
refuses a file with it on in one line, exit 2 — never ignores it.

* ``check-gains``: its sliding-dynamics and model-error closed forms are the paper's surface;
* ``tune`` (search): its candidate constraints are those closed forms;
* a ``model: class1`` file: the class-(1) laws do not carry z;
* ``tune --evaluate`` measures such a file all the same (what it is for).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml
from _cli import one_line_error
from _repo import REPO

from ums_control import cli

FJM = REPO / "config" / "fjm_pbsmo_pbhsmc.yaml"
TORA = REPO / "config" / "tora_pbsmo_pbhsmc.yaml"


def _with_integral(tmp_path: Path, source: Path, k_i: float = 1.0) -> Path:
    doc = yaml.safe_load(source.read_text(encoding="utf-8"))
    doc["/**/controller"]["ros__parameters"]["integral_gain"] = k_i
    path = tmp_path / f"{source.stem}_integral.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


def _run(argv: list[str], capsys: Any) -> tuple[int, str, str]:
    code = cli.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_check_gains_refuses_the_integral(tmp_path: Path, capsys: Any) -> None:
    path = _with_integral(tmp_path, FJM)
    code, _, err = _run(["check-gains", str(path)], capsys)
    assert code == 2
    one_line_error(err, str(path), "integral_gain", "docs/design.md §1.5")


def test_check_gains_runs_without_it(tmp_path: Path, capsys: Any) -> None:
    """The refusal is the extension's: k_i = 0 written out is the paper's file."""
    code, out, _ = _run(["check-gains", str(_with_integral(tmp_path, FJM, 0.0))], capsys)
    assert code in (0, 1) and "sliding" in out


def test_tune_search_refuses_the_integral(tmp_path: Path, capsys: Any) -> None:
    path = _with_integral(tmp_path, FJM)
    argv = ["tune", str(path), "--generations", "1", "--popsize", "2", "--workers", "0", "-q"]
    code, _, err = _run(argv, capsys)
    assert code == 2
    one_line_error(err, "integral_gain", "--evaluate")


def test_class1_file_refuses_the_integral(tmp_path: Path, capsys: Any) -> None:
    path = _with_integral(tmp_path, TORA)
    code, _, err = _run(["simulate", str(path), "--duration", "0.01"], capsys)
    assert code == 2
    one_line_error(err, str(path), "controller.integral_gain", "FJM only")


@pytest.mark.parametrize("k_i", [0.0, 1.0])
def test_tune_evaluate_measures_the_file(tmp_path: Path, capsys: Any, k_i: float) -> None:
    """The 'no disturbance' condition, 1 s: a row of figures; labelled when the extension is on."""
    path = _with_integral(tmp_path, FJM, k_i)
    argv = ["tune", str(path), "--evaluate", "--duration", "1", "--workers", "0", "-q",
            "--condition", "no disturbance"]  # fmt: skip
    code, out, _ = _run(argv, capsys)
    assert code == 0
    assert "| no disturbance |" in out
    assert ("extension (not in the paper)" in out.splitlines()[0]) == (k_i > 0)


def test_simulate_names_the_extension(tmp_path: Path, capsys: Any) -> None:
    """``simulate``'s first line says a run has the extension; the paper's does not."""
    for k_i in (0.0, 1.0):
        path = _with_integral(tmp_path, FJM, k_i)
        code, out, _ = _run(["simulate", str(path), "--duration", "0.01"], capsys)
        assert code == 0
        assert ("extension (not in the paper)" in out.splitlines()[0]) == (k_i > 0)
