"""Exit codes and output a script can use (issue 23, finding 4; docs/offline.md, "Exit codes").

* each row of the documented table: its example command exits with the row's status;
* ``check-gains``' status is its verdict (1 on ``overall: FAIL``) for every file in config/;
* ``--json -``: stdout is the JSON alone;
* every numeric option of every sub-command has a checked type: a bad number is one line
  on stderr and exit 2, before anything starts (no ``float``/``int`` left unchecked);
* an unknown scenario name suggests the closest one and lists the others.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _procs import child_env
from _repo import REPO

from ums_control import cli
from ums_control.cli import args as num
from ums_control.config import ConfigError, available_scenarios, load_scenario, resolve_scenario
from ums_control.core.gain_analysis import check_gains

DOC = REPO / "docs" / "offline.md"
CLI = [sys.executable, "-m", "ums_control.cli"]


# --------------------------------------------------------------------------- the table


def _table() -> list[dict[str, str]]:
    """The rows of docs/offline.md's "Exit codes" table."""
    text = DOC.read_text(encoding="utf-8")
    section = text[text.index("## Exit codes") :]
    rows = []
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 4 and cells[0].isdigit():
            rows.append(dict(zip(("status", "when", "commands", "example"), cells)))
    return rows


def _argv(example: str) -> list[str]:
    words = shlex.split(example.strip("`"))
    assert words[0] == ".venv/bin/ums-control", example  # as written from the root
    return [*CLI, *words[1:]]


def _row_id(row: dict[str, str]) -> str:
    return f"{row['status']}-{_argv(row['example'])[3]}"


ROWS = _table()


def test_the_table_names_every_status_and_only_real_commands() -> None:
    sub = next(a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    named = {c for row in ROWS for c in re.findall(r"`([a-z-]+)`", row["commands"])}
    assert named <= set(sub.choices), named - set(sub.choices)
    statuses = {row["status"] for row in ROWS}
    assert statuses == {"0", "1", "2", "130", "141"}, statuses
    for status in ("0", "2", "130", "141"):  # what every command may exit with
        assert any(r["commands"] == "every command" for r in ROWS if r["status"] == status)


def _run(argv: list[str], tmp: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        argv, capture_output=True, text=True, cwd=tmp, env=child_env(tmp), timeout=300
    )


def _interrupted(argv: list[str], tmp: Path) -> subprocess.CompletedProcess[str]:
    """Start ``argv``, Ctrl-C it once its progress bar shows, wait for it."""
    p = subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp,
        env=child_env(tmp),
    )  # fmt: skip
    assert p.stderr is not None
    seen, deadline = "", time.monotonic() + 120
    while not re.search(r"\b[1-9]\d*/\d+", seen) and time.monotonic() < deadline:
        ch = p.stderr.read(1)
        if not ch:
            break
        seen += ch
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=120)
    return subprocess.CompletedProcess(argv, p.returncode, out, seen + err)


def _into_a_closed_pipe(argv: list[str], tmp: Path) -> subprocess.CompletedProcess[str]:
    p = subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp,
        env=child_env(tmp),
    )  # fmt: skip
    assert p.stdout is not None and p.stderr is not None
    p.stdout.close()
    err = p.stderr.read()
    return subprocess.CompletedProcess(argv, p.wait(timeout=120), "", err)


@pytest.mark.parametrize(
    "row",
    [
        pytest.param(r, id=_row_id(r), marks=[pytest.mark.ros] if " run " in r["example"] else [])
        for r in ROWS
    ],
)
def test_each_row_exits_as_documented(row: dict[str, str], tmp_path: Path) -> None:
    argv = _argv(row["example"])
    if row["status"] == "130":
        res = _interrupted(argv, tmp_path)
    elif row["status"] == "141":
        res = _into_a_closed_pipe(argv, tmp_path)
    else:
        res = _run(argv, tmp_path)
    kept = re.search(r"node logs: (\S+)", res.stderr)  # a failed run keeps its logs
    if kept:
        shutil.rmtree(kept.group(1), ignore_errors=True)
    assert res.returncode == int(row["status"]), (row, res.stdout[-2000:], res.stderr[-2000:])
    assert "Traceback" not in res.stderr, res.stderr
    if row["status"] == "2":
        errors = [ln for ln in res.stderr.splitlines() if "error:" in ln]
        assert len(errors) == 1, res.stderr  # one line saying what and where
    if "tune" in argv and row["status"] == "1":  # refused: not written, stderr says why
        assert not (tmp_path / "out" / "worse.yaml").exists()
        assert "worse than the start's" in res.stderr and "--force" in res.stderr
        forced = _run([*argv, "--force"], tmp_path)
        assert forced.returncode == 0, forced.stderr
        header = (tmp_path / "out" / "worse.yaml").read_text(encoding="utf-8")
        assert "# WORSE THAN THE START: " in header and "warning:" in forced.stderr


# --------------------------------------------------------------------------- check-gains


INTEGRAL = ["fjm_integral", "fjm_robust"]
"""Shipped files with an extension that has no closed form (the integral surface, the
disturbance observer's compensation): check-gains refuses them (exit 2,
test/cli/test_integral_refusals.py, test/cli/test_disturbance_refusals.py)."""
CHECKED = [n for n in available_scenarios() if n not in INTEGRAL]
"""Scenarios check-gains analyses: every file in config/, ``model: class1`` included."""


@pytest.mark.parametrize("name", INTEGRAL)
def test_check_gains_refuses_the_shipped_integral_file(name: str) -> None:
    ctl = load_scenario(name).scenario.controller
    assert ctl.integral or ctl.disturbance_compensation  # type: ignore[union-attr]
    assert cli.main(["check-gains", name]) == 2


@pytest.mark.parametrize("name", CHECKED)
def test_check_gains_status_is_its_verdict(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    ok = check_gains(load_scenario(name).scenario)["ok"]
    assert cli.main(["check-gains", name]) == (0 if ok else 1)
    last = capsys.readouterr().out.rstrip().splitlines()[-1]
    assert last == f"overall: {'PASS' if ok else 'FAIL'}"
    assert cli.main(["check-gains", name, "--json", "-"]) == (0 if ok else 1)
    assert json.loads(capsys.readouterr().out)["ok"] is ok


def test_the_papers_fjm_files_fail_on_purpose() -> None:
    """Lemma 3 (docs/reproduction.md): the paper's observer gains fail it, so exit 1."""
    for name in ("fjm_pbsmo_pbhsmc", "fjm_smo_hsmc"):
        assert cli.main(["check-gains", name, "--json", os.devnull]) == 1, name
    assert cli.main(["check-gains", "fjm_pbsmo_pbhsmc_spr", "--json", os.devnull]) == 0


@pytest.mark.parametrize(
    "name", ["twomass_pbsmo_pbhsmc", "tora_pbsmo_pbhsmc", "ballbeam_pbsmo_pbhsmc"]
)
def test_the_shipped_class1_systems_pass_check_gains(name: str) -> None:
    """Our gains for the shipped systems of class (1) (docs/systems.md) pass every check:
    Lemma 3, the sliding dynamics with the sign of beta, the boundary layer."""
    assert cli.main(["check-gains", name, "--json", os.devnull]) == 0, name


# --------------------------------------------------------------------------- --json -


def test_simulate_json_to_stdout_is_only_json(capsys: pytest.CaptureFixture[str]) -> None:
    """The README's ``simulate … --json -``: json.load reads stdout (no table after it)."""
    assert cli.main(["simulate", "fjm_pbsmo_pbhsmc", "--duration", "0.05", "--json", "-"]) == 0
    out, err = capsys.readouterr()
    metrics = json.loads(out)
    assert metrics["scenario"] == "fjm_pbsmo_pbhsmc" and metrics["duration"] == 0.05
    assert "simulated in" in err and "e3_rms" in err  # the table went to stderr


# --------------------------------------------------------------------------- numbers


def _numeric_options() -> list[tuple[str, str, object]]:
    """(command, option, type) of every option of every sub-command that takes a number."""
    sub = next(a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    ours = {getattr(num, n) for n in num.__all__ if n != "at_least_one_sample"}
    out = []
    for command, parser in sub.choices.items():
        for action in parser._actions:
            if action.option_strings and (action.type in (int, float) or action.type in ours):
                out.append((command, action.option_strings[-1], action.type))
    return out


def test_no_numeric_option_is_left_unchecked() -> None:
    opts = _numeric_options()
    assert len(opts) > 40, opts  # the walk found them
    plain = [(c, o) for c, o, t in opts if t in (int, float)]
    assert plain == [], plain


@pytest.mark.parametrize("command,option,kind", _numeric_options())
def test_a_bad_number_is_one_line_and_exit_2(
    command: str, option: str, kind: object, capsys: pytest.CaptureFixture[str]
) -> None:
    """Parsed only (a number let through would start the command: a tune, a benchmark).

    A niceness may be negative (``run --nice -10``): below -20 is its bad value."""
    parser = cli.build_parser()
    for bad in ("-21" if kind is num.niceness else "-5", "nan", "ten"):
        with pytest.raises(SystemExit) as exc:
            parser.parse_args([command, option, bad])
        assert exc.value.code == 2, (command, option, bad)
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"argument {option}: " in err, err


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "fjm_pbsmo_pbhsmc", "--duration", "-5"],
        ["simulate", "fjm_pbsmo_pbhsmc", "--duration", "0"],
        ["montecarlo", "fjm_pbsmo_pbhsmc", "--duration", "-1", "--seeds", "2", "--out", "x"],
        ["tune", "--generations", "0", "--workers", "0"],
        ["sweep", "usv_pbhsmc", "--seeds", "0", "--out", "x"],
        ["check-gains", "fjm_tuned", "--rate", "inf"],
    ],
    ids=["simulate-negative", "simulate-zero", "montecarlo", "tune", "sweep", "check-gains"],
)
def test_the_reported_bad_numbers(
    argv: list[str],
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)  # where "--out x" would go
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "must be" in err, err


def test_a_duration_shorter_than_one_sample(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out = str(tmp_path / "mc")
    for argv in (
        ["simulate", "fjm_pbsmo_pbhsmc", "--duration", "0.0004"],
        ["simulate", "usv_pbhsmc", "--duration", "0.01", "--dt", "0.02"],
        ["montecarlo", "usv_pbhsmc", "--duration", "1e-5", "--seeds", "1", "--out", out,
         "--workers", "0"],
        ["run", "fjm_pbsmo_pbhsmc", "--duration", "1e-4", "--timeout", "5", "-q"],
        ["tune", "--screen-duration", "1e-4", "--generations", "1", "--popsize", "2",
         "--condition", "no disturbance", "--workers", "0", "-q"],
    ):  # fmt: skip
        assert cli.main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "shorter than one sample period" in err, err


# --------------------------------------------------------------------------- scenario names


def test_an_unknown_scenario_suggests_the_closest() -> None:
    with pytest.raises(ConfigError) as exc:
        resolve_scenario("fjm_pbsmo_pbhsm")
    msg = str(exc.value)
    assert "did you mean fjm_pbsmo_pbhsmc?" in msg and "\n" not in msg
    assert all(name in msg for name in available_scenarios())
    with pytest.raises(ConfigError) as exc:
        resolve_scenario("qqqq")
    assert "did you mean" not in str(exc.value) and "usv_tuned" in str(exc.value)
