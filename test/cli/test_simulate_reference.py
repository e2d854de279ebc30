"""``ums-control simulate FILE --reference REF.yaml`` (issue 26; docs/robots.md, "Commanding
the controller"): the run follows the file's trajectories or setpoints; bad files are one
line and exit 2; the paper's sinusoid written as points is refused (its end is not at rest)."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml
from _repo import REPO

from ums_control import cli
from ums_control.config import load_scenario
from ums_control.core.fjm import link_reference
from ums_control.core.sim_result import SimResult

REFS = REPO / "config" / "references"


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    code = cli.main(["simulate", *argv, "-q"])
    return code, capsys.readouterr().err


def _limited_scenario(tmp_path: Path, limit: float, v_max: float) -> Path:
    """fjm_pbsmo_pbhsmc with an effort limit and a reference velocity limit."""
    raw = copy.deepcopy(load_scenario("fjm_pbsmo_pbhsmc").raw)
    raw["/**/controller"]["ros__parameters"]["effort_limit"] = limit
    raw["/**/controller"]["ros__parameters"]["reference_bandwidth"] = 3.0
    raw["/**/controller"]["ros__parameters"]["reference_max_velocity"] = v_max
    path = tmp_path / "limited.yaml"
    path.write_text(yaml.safe_dump(raw), encoding="utf-8")
    return path


def test_trajectory_file_is_followed_within_the_effort_limit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The shipped trajectory (0 → 0.3 rad in 2 s, at 5 s → −0.2 rad): |e3| < 1e-3 rad
    after 1 s, within 2 % of each final value, the 8 N·m limit never engaged."""
    scn, out = _limited_scenario(tmp_path, 8.0, 0.8), tmp_path / "run.npz"
    code, err = _run(
        capsys, str(scn), "--duration", "10", "--reference", str(REFS / "link_trajectory.yaml"),
        "--out", str(out),
    )  # fmt: skip
    assert code == 0, err
    r = SimResult.load_npz(out)
    t, e3 = r["t"], r["q_l"] - r["q_l_ref"]
    assert np.max(np.abs(e3[t >= 1.0])) < 1e-3
    assert abs(r["q_l"][4999] - 0.3) < 0.006 and abs(r["q_l"][-1] + 0.2) < 0.004
    assert np.max(np.abs(r["u_raw"])) < 8.0
    assert r["q_l_ref"][2000] == pytest.approx(0.3, abs=1e-12)
    assert r.meta["reference_source"] == "trajectory"
    scn = _limited_scenario(tmp_path, 8.0, 0.5)  # the second trajectory peaks at 0.62 rad/s
    code, err = _run(capsys, str(scn), "--reference", str(REFS / "link_trajectory.yaml"))
    assert code == 2 and "link_trajectory.yaml: trajectory for t = 5 s refused" in err


def test_setpoint_file_settles_through_the_reference_model(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Setpoints 0.3 then −0.2 rad (ω = 3 rad/s: 98 % in 3.5 s; v_max = 0.5 rad/s): the link
    within 2 % of 0.3 rad before the second setpoint, |e3| < 1e-3 rad after 1 s."""
    scn, out = _limited_scenario(tmp_path, 8.0, 0.5), tmp_path / "run.npz"
    code, err = _run(
        capsys, str(scn), "--duration", "12", "--reference", str(REFS / "link_setpoints.yaml"),
        "--out", str(out),
    )  # fmt: skip
    assert code == 0, err
    r = SimResult.load_npz(out)
    t, e3 = r["t"], r["q_l"] - r["q_l_ref"]
    assert np.max(np.abs(e3[t >= 1.0])) < 1e-3
    assert abs(r["q_l"][5999] - 0.3) < 0.006 and abs(r["q_l"][-1] + 0.2) < 0.004
    assert np.max(np.abs(r["dq_l_ref"])) <= 0.5
    assert np.max(np.abs(r["u_raw"])) < 8.0


def test_the_papers_sinusoid_written_as_points_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Sampled every 0.1 s with its velocities and accelerations, the sinusoid's last point
    is not at rest: refused, one line, exit 2 (``reference_source: paper`` runs the sinusoid)."""
    times = np.arange(1, 101) * 0.1
    x, v, a, _, _ = link_reference(times)
    pts = [
        {"time_from_start": float(t), "positions": [float(p)], "velocities": [float(q)],
         "accelerations": [float(w)]}
        for t, p, q, w in zip(times, x, v, a, strict=True)
    ]  # fmt: skip
    ref = tmp_path / "paper.yaml"
    ref.write_text(yaml.safe_dump({"points": pts}), encoding="utf-8")
    code, err = _run(capsys, "fjm_pbsmo_pbhsmc", "--duration", "1", "--reference", str(ref))
    assert code == 2
    lines = [ln for ln in err.splitlines() if not ln.startswith("warning:")]
    assert len(lines) == 1 and "must be at rest" in lines[0], err


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ("points: [{time_from_start: 1.0, position: [0.3]}]", "unknown key 'position'"),
        ("points: [{time_from_start: .nan, positions: [0.3]}]", "must be finite"),
        ("joint_names: [motor]\npoints: [{time_from_start: 1, positions: [0.3]}]", "'link'"),
        ("points: [{time_from_start: 1, positions: [0.3, 0.1]}]", "2 values for 1 joints"),
        ("points: [{time_from_start: 1, positions: [0.3]}, {time_from_start: 0.5, "
         "positions: [0.1]}]", "strictly increasing"),
        ("setpoints: [{time: 0, value: 0.3}]\npoints: []", "setpoints and trajectories"),
        ("setpoints: [{time: 1, value: 0.3}, {time: 0.5, value: 0.1}]", "before the previous"),
        ("points: [{time_from_start: 1, positions: [0.3]}", "not valid YAML"),
        ("[1, 2]", "expected a mapping"),
    ],
)  # fmt: skip
def test_bad_reference_files_are_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, says: str
) -> None:
    ref = tmp_path / "ref.yaml"
    ref.write_text(text, encoding="utf-8")
    code, err = _run(capsys, "fjm_pbsmo_pbhsmc", "--duration", "0.5", "--reference", str(ref))
    lines = [ln for ln in err.splitlines() if not ln.startswith("warning:")]
    assert code == 2 and len(lines) == 1 and says in lines[0], err
    assert "Traceback" not in err


def test_a_reference_the_system_cannot_take_is_refused(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, err = _run(
        capsys, "usv_pbhsmc", "--duration", "0.1", "--reference", str(REFS / "link_setpoints.yaml")
    )
    assert code == 2 and "setpoints: the vessel follows paths" in err, err
    code, err = _run(
        capsys,
        "fjm_pbsmo_pbhsmc",
        "--duration",
        "0.1",
        "--reference",
        str(REFS / "vessel_path.yaml"),
    )
    assert code == 2 and "unknown key 'paths'" in err, err
    code = cli.main(["check-gains", "usv_pbhsmc", "--reference", str(REFS / "vessel_path.yaml")])
    err = capsys.readouterr().err
    assert code == 2 and "a vessel's path has none to report" in err and "Traceback" not in err
    missing = str(REFS / "no_such.yaml")
    code, err = _run(capsys, "fjm_pbsmo_pbhsmc", "--duration", "0.1", "--reference", missing)
    assert code == 2 and "cannot read" in err


def test_check_gains_gives_the_peak_feedforward_effort_of_a_reference_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The shipped trajectory's peak |u_ff| over 30 s equals peak_feedforward_effort of the
    same Trajectory built by hand (hold at 0, replaced at 0 s and 5 s), to the last digit."""
    import json

    from ums_control.core.references import peak_feedforward_effort, reference_peaks
    from ums_control.core.trajectory import Trajectory, TrajectoryPoint

    out = tmp_path / "gains.json"
    cli.main(["check-gains", "fjm_pbsmo_pbhsmc", "--reference",
              str(REFS / "link_trajectory.yaml"), "--json", str(out)])  # fmt: skip
    assert "peak feed-forward effort" in capsys.readouterr().out
    got = json.loads(out.read_text())["reference"]
    traj = Trajectory.hold(0.0).replace(0.0, [TrajectoryPoint(2.0, 0.3)])
    traj = traj.replace(5.0, [TrajectoryPoint(2.0, -0.2)])
    p = load_scenario("fjm_pbsmo_pbhsmc").scenario.params
    want = peak_feedforward_effort(traj, p, 0.0, 30.0, 1e-3)
    assert got["peak_feedforward_effort"] == pytest.approx(want.effort, rel=1e-12)
    assert got["peak_feedforward_effort_time"] == pytest.approx(want.time)
    _, v, a, _, _ = reference_peaks(traj, 0.0, 30.0, 1e-3)
    assert got["peak_velocity"] == pytest.approx(v, rel=1e-12)
    assert got["peak_acceleration"] == pytest.approx(a, rel=1e-12)
    assert got["within_effort_limit"] is None  # the paper's file has no limit


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ("poses: [[0, 0]]", "two waypoints or more"),
        ("poses: [[0, 0], [0, 0]]", "coincide"),
        ("poses: [[0, 0], [1, .nan]]", "must be finite"),
        ("poses: [[0, 0, 0], [1, 0]]", "expected [x, y]"),
        ("poses: [[0, 0], [1, 0]]\npaths: []", "paths or poses, not both"),
        ("paths: [{stamp: -1, poses: [[0, 0], [1, 0]]}]", "must be >= 0 s"),
        ("paths: [{stamp: 0, pose: [[0, 0], [1, 0]]}]", "unknown key 'pose'"),
        ("waypoints: [[0, 0], [1, 0]]", "unknown key 'waypoints'"),
        ("{}", "expected paths or poses"),
    ],
)  # fmt: skip
def test_bad_path_files_are_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, says: str
) -> None:
    ref = tmp_path / "path.yaml"
    ref.write_text(text, encoding="utf-8")
    code, err = _run(capsys, "usv_pbhsmc", "--duration", "0.1", "--reference", str(ref))
    assert code == 2 and len(err.splitlines()) == 1 and says in err, err


def test_simulate_reference_of_a_path_follows_it_from_its_stamp(tmp_path: Path) -> None:
    """The file's path, stamped 0.25 s: held until then (zero surge: S2 = u), then the
    first segment from the vessel's projection; ``x_d``, ``y_d`` the desired point."""
    from ums_control.core.sim_result import SimResult

    ref = tmp_path / "path.yaml"
    ref.write_text("paths: [{stamp: 0.25, poses: [[0, 0], [40, 0], [40, 40]]}]")
    out = tmp_path / "p.npz"
    code = cli.main(["simulate", "usv_pbhsmc", "--duration", "1", "--reference", str(ref),
                     "--out", str(out), "-q"])  # fmt: skip
    assert code == 0
    sig = SimResult.load_npz(out).signals
    np.testing.assert_array_equal(sig["S2"][:250], sig["surge"][:250])
    assert np.all(sig["x_d"][:250] == 2.0) and sig["x_d"][250] == sig["x"][250]
    assert sig["x_d"][-1] == pytest.approx(sig["x"][250] + 0.75)  # V = 1 m/s
    assert np.all(sig["y_d"][250:] == 0.0)
