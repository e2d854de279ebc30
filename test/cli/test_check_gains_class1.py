"""``ums-control check-gains`` of ``model: class1`` files (docs/design.md §5, docs/systems.md).

* ``config/fjm_class1.yaml`` (the FJM as expressions) gives the sliding roots, the slowest
  decay and every verdict of ``config/fjm_pbsmo_pbhsmc.yaml``: the Jacobian form with
  κ = ∂f2/∂x1 = K/I, w = −∂f2/∂x3 = K/I + (m g L/I) cos x3d is the FJM's closed form;
* a ball-and-beam-like f2 = B(x3·x2² − G sin x1) has κ = −B G cos x1 < 0 along the
  reference: β > 0 FAILS (exit 1, the reason on the sliding-dynamics lines), β < 0 passes;
* κ that changes sign along the reference: no β sign works, FAIL with that reason;
* one period of x3d and a given x1d together is sampled; a reference SymPy finds no period
  for, at the run's own times;
* the FJM-only estimates say "not available for class1" in one line (exit 2 for the
  ``--model-error-region`` option).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from _repo import REPO

from ums_control import cli

FJM_CLASS1 = REPO / "config" / "fjm_class1.yaml"
FJM = REPO / "config" / "fjm_pbsmo_pbhsmc.yaml"
SPR_OBSERVER = {"mu": [0.2, 0.055, 0.12, 0.0264]}
"""config/fjm_pbsmo_pbhsmc_spr.yaml's μ (Lemma 3 holds), so only the sliding check decides."""

BALL_BEAM = {
    "name": "ball_beam_like",
    "constants": ["B", "G"],
    "values": [0.7143, 9.81],
    "f1": "0",
    "g": "1",
    "f2": "B*(x3*x2**2 - G*sin(x1))",
    "x3d": "0.2*sin(0.5*t)",
    # the approximate inversion that drops the centripetal term: -B G sin x1d = x3d''
    "x1d": "asin(0.05*sin(0.5*t)/(B*G))",
    "state_units": ["rad", "rad/s", "m", "m/s"],
    "effort_unit": "rad/s^2",
}
"""docs/design.md §9's ball and beam (Hauser, Sastry & Kokotović 1992): κ = −B G cos x1."""


def _write(tmp_path: Path, system: dict[str, Any], beta: float, **plant: Any) -> Path:
    """fjm_class1.yaml with another system, β and plant keys, and an SPR observer."""
    doc = yaml.safe_load(FJM_CLASS1.read_text(encoding="utf-8"))
    doc["/**"]["ros__parameters"]["system"] = system
    p = doc["/**/plant"]["ros__parameters"]
    p["true_values"] = list(system["values"])
    p.update({"d1": "0", "d2": "0", **plant})
    doc["/**/observer"]["ros__parameters"].update(SPR_OBSERVER)
    c = doc["/**/controller"]["ros__parameters"]
    c.update({"c": [3.0, 1.0], "lambda": [1.0, 1.0], "alpha": 1.0, "beta": beta})
    path = tmp_path / f"{system['name']}_{beta:+g}.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


def _json(path: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, dict[str, Any]]:
    status = cli.main(["check-gains", str(path), "--json", "-"])
    return status, json.loads(capsys.readouterr().out)


def _text(path: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    """The status and the printed text, its wrapped lines joined (single spaces)."""
    status = cli.main(["check-gains", str(path)])
    return status, " ".join(capsys.readouterr().out.split())


def test_fjm_class1_gives_the_fjms_roots_and_verdicts(capsys: pytest.CaptureFixture[str]) -> None:
    s1, c1 = _json(FJM_CLASS1, capsys)
    s0, f0 = _json(FJM, capsys)
    assert (s1, s0) == (1, 1)  # both: the paper's observer gains fail Lemma 3
    sd1, sd0 = c1["sliding_dynamics"], f0["sliding_dynamics"]
    assert sd1["window"] == "one period" and sd1["t_range"][1] == pytest.approx(4 * np.pi)
    assert sd1["kappa_range"] == pytest.approx([5.0, 5.0], abs=1e-12)  # K/I
    g0 = np.asarray(sd0["G_range"])
    assert np.asarray(sd1["w_range"]) == pytest.approx(5.0 + g0, abs=1e-9)  # K/I + G
    for mine, fjm in (("w_min", "G_min"), ("w_max", "G_max")):
        assert np.asarray(sd1["roots"][mine]) == pytest.approx(
            np.asarray(sd0["roots"][fjm]), abs=1e-9
        )
    assert sd1["max_real_part"] == pytest.approx(sd0["max_real_part"], abs=1e-9)
    assert sd1["slowest_decay_rate"] > 0.0
    assert sd1["stable"] == sd0["stable"] and sd1["routh_stable"] == sd0["routh_stable"]
    assert (sd1["kappa_sign"], sd1["beta_sign_needed"], sd1["beta_sign_ok"]) == (
        "positive",
        "positive",
        True,
    )
    assert c1["spr"] == f0["spr"] and c1["boundary_layer"] == f0["boundary_layer"]
    assert c1["ok"] is f0["ok"] is False
    status, text = _text(FJM_CLASS1, capsys)
    assert status == 1 and text.rstrip().endswith("overall: FAIL")
    assert "[WARNING] linearised sliding dynamics on S = 0" in text  # slow, as the FJM's
    assert "kappa in [5, 5] (positive)" in text


def test_the_wrong_sign_of_beta_fails_and_says_why(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    wrong = _write(tmp_path, BALL_BEAM, beta=1.0)
    status, report = _json(wrong, capsys)
    sd = report["sliding_dynamics"]
    assert status == 1 and report["ok"] is False and report["spr"]["satisfied"] is True
    assert sd["kappa_sign"] == "negative" and sd["kappa_range"][1] < 0.0
    assert sd["kappa_range"][0] == pytest.approx(-0.7143 * 9.81, rel=1e-3)  # −B G cos x1d
    assert sd["stable"] is False and sd["routh_coupling"] is False
    assert (sd["beta_sign_needed"], sd["beta_sign_ok"]) == ("negative", False)
    status, text = _text(wrong, capsys)
    assert status == 1 and text.rstrip().endswith("overall: FAIL")
    assert "[FAIL] linearised sliding dynamics on S = 0" in text
    assert "-> kappa < 0 along the reference: beta must be negative" in text
    # f2 depends on x2: the dropped velocity term is reported, for information
    assert sd["velocity_terms"]["df2_dx2"] > 0.0 and "f2 also depends on the velocities" in text

    right = _write(tmp_path, BALL_BEAM, beta=-1.0)
    status, report = _json(right, capsys)
    sd = report["sliding_dynamics"]
    assert status == 0 and report["ok"] is True
    assert sd["stable"] and sd["routh_stable"] and sd["beta_sign_ok"]
    assert sd["full_jacobian_max_real_part"] < 0.0
    status, text = _text(right, capsys)
    assert status == 0 and text.rstrip().endswith("overall: PASS")
    assert "so beta must be negative: beta/alpha = -1 is right." in text


def test_a_coupling_that_changes_sign_fails_for_either_beta(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    system = {
        **BALL_BEAM,
        "name": "sign_change",
        "f2": "x3*x1 - B*x3",  # κ = x3d: positive half the time, negative the other half
        "x3d": "0.5*sin(t)",
        "x1d": "0",
    }
    for beta in (1.0, -1.0):
        status, report = _json(_write(tmp_path, system, beta), capsys)
        sd = report["sliding_dynamics"]
        assert status == 1 and sd["kappa_sign"] == "changes sign", beta
        assert sd["beta_sign_needed"] is None and sd["routh_coupling"] is False
        status, text = _text(_write(tmp_path, system, beta), capsys)
        assert "-> kappa = df2/dx1 changes sign (or is 0) along the reference" in text


def test_a_reference_without_a_period_is_sampled_over_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    system = {**BALL_BEAM, "x3d": "0.1*sin(0.5*t) + 0.1*sin(sqrt(2)*0.5*t)", "x1d": "0"}
    status, report = _json(_write(tmp_path, system, -1.0, duration=2.0), capsys)
    sd = report["sliding_dynamics"]
    assert sd["window"] == "the run" and sd["t_range"] == [0.0, 2.0]
    assert sd["samples"] == 2001  # t = k·dt, dt = 1 ms


def test_fjm_only_parts_say_so_in_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    cli.main(["check-gains", str(FJM_CLASS1)])
    lines = capsys.readouterr().out.splitlines()
    info = [i for i, ln in enumerate(lines) if ln.startswith("[INFO] model-error")]
    assert len(info) == 1 and "not available for class1" in lines[info[0]]
    assert lines[info[0] + 1] == ""  # one line
    assert cli.main(["check-gains", str(FJM_CLASS1), "--model-error-region", "25"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not available for class1" in err


def test_the_period_is_that_of_x3d_and_a_given_x1d_together(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """x3d repeats every 4π s, the file's x1d every 6π s: one period of both is 12π s."""
    system = {**BALL_BEAM, "x1d": "0.01*sin(t/3)"}
    status, report = _json(_write(tmp_path, system, -1.0, duration=40.0), capsys)
    sd = report["sliding_dynamics"]
    assert sd["window"] == "one period" and sd["t_range"][1] == pytest.approx(12 * np.pi)


def test_check_gains_reference_of_a_class1_file_is_the_fjms_peak(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``check-gains fjm_class1 --reference`` gives the FJM's peak feed-forward effort of the
    same trajectory (u_ff = (ẋ2d − f1)/g of the file's expressions, design §1.4) to 1e-9, in
    the file's effort unit; the ball and beam (x1d given) refuses in one line, exit 2."""
    import json

    from ums_control import cli

    ref = REPO / "config" / "references" / "link_trajectory.yaml"
    got = {}
    for name in ("fjm_class1", "fjm_pbsmo_pbhsmc"):
        out = tmp_path / f"{name}.json"
        cli.main(["check-gains", name, "--reference", str(ref), "--json", str(out)])
        got[name] = json.loads(out.read_text())["reference"]
    assert "N m at t = " in capsys.readouterr().out
    a, b = got["fjm_class1"], got["fjm_pbsmo_pbhsmc"]
    assert a["peak_feedforward_effort"] == pytest.approx(b["peak_feedforward_effort"], abs=1e-9)
    assert a["peak_feedforward_effort_time"] == b["peak_feedforward_effort_time"]
    assert a["peak_velocity"] == b["peak_velocity"]
    plain = tmp_path / "plain.yaml"
    plain.write_text("points: [{time_from_start: 2.0, positions: [0.1]}]\n", encoding="utf-8")
    code = cli.main(["check-gains", "ballbeam_pbsmo_pbhsmc", "--reference", str(plain)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "needs x1d solved from f2" in err[0]
