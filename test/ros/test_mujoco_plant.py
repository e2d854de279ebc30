"""The MuJoCo plant engine (``engine: mujoco``): MuJoCo's RK4 of the shipped MJCF model
against our RK4 of Eq. 48, open and closed loop, offline and through the ROS nodes, and the
one-line error when ``mujoco`` is not installed.

``make test`` installs the ``mujoco`` extra; elsewhere the tests that need MuJoCo are
skipped, except under CI (``CI`` set), where a missing MuJoCo fails them.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from _procs import REPO, child_env, message_lines

from ums_control.config import ConfigError, build_scenario, load_scenario
from ums_control.core.disturbances import NominalFJM
from ums_control.core.fjm import FJMParams
from ums_control.core.mujoco_fjm import (
    INSTALL_HINT,
    OTHER_PARAMS,
    OTHER_X0,
    MuJoCoFJMPlant,
    MuJoCoUnavailableError,
    mjcf_path,
    open_loop_difference,
)
from ums_control.core.plants import FJMPlant
from ums_control.core.simulate import simulate, simulate_batch
from ums_control.core.steppers import make_fjm_plant
from ums_control.systems import system_for

HAVE_MUJOCO = importlib.util.find_spec("mujoco") is not None
needs_mujoco = pytest.mark.skipif(
    not HAVE_MUJOCO and not os.environ.get("CI"),
    reason="mujoco not installed (pip install 'ums_control[mujoco]')",
)
SCENARIO = "fjm_pbsmo_pbhsmc_mujoco"
BUILTIN = "fjm_pbsmo_pbhsmc"
TOL = 1e-9  # the agreement measured before this engine was written: 1.2e-9 over 5 s
DT = 0.001


def _params(name: str) -> FJMParams:
    return OTHER_PARAMS if name == "other" else load_scenario(SCENARIO).scenario.params


# --------------------------------------------------------------------------- model file


def test_mjcf_is_found_in_the_source_tree_and_in_an_installed_prefix(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "nowhere"))
    assert mjcf_path() == REPO / "resource" / "mjcf" / "fjm.xml"
    share = tmp_path / "prefix" / "share" / "ums_control" / "mjcf"
    share.mkdir(parents=True)
    (share / "fjm.xml").write_text("<mujoco/>")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "prefix"))
    assert mjcf_path() == share / "fjm.xml"  # an installed package's copy comes first
    with pytest.raises(FileNotFoundError, match="looked in"):
        mjcf_path("no_such_model.xml")


def test_make_setup_installs_the_mujoco_extra() -> None:
    """So that CI (``make test`` on a fresh clone) runs these tests (the share/ layout of
    the model file is checked by test_packaging)."""
    make = (REPO / "Makefile").read_text()
    line = next(ln for ln in make.splitlines() if "pip install" in ln and " -e " in ln)
    found = re.search(r"\.\[([^\]]*)\]", line)
    assert found is not None, line
    assert "mujoco" in found.group(1).split(","), line


def test_the_engine_module_imports_mujoco_lazily() -> None:
    code = (
        "import sys, ums_control.core.mujoco_fjm, ums_control.core.simulate, ums_control.config;"
        "print('mujoco' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=60
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"


# --------------------------------------------------------------------------- open loop


@needs_mujoco
@pytest.mark.parametrize("params", ["scenario", "other"])
@pytest.mark.parametrize("disturbance", ["none", "nominal", "uniform"])
def test_open_loop_matches_the_builtin_plant(params: str, disturbance: str) -> None:
    """u = 2 + 5 sin 1.3t, 5 s at 1 ms: MuJoCo's RK4 stays within 1e-9 of ours."""
    p = _params(params)
    x0 = OTHER_X0 if params == "other" else (0.0, 0.0, 0.0, 0.0)
    dist = system_for("fjm").make_disturbance(disturbance, scale=2.0, seed=3)
    assert open_loop_difference(p, dist, duration=5.0, dt=DT, x0=x0) < TOL


@needs_mujoco
@pytest.mark.parametrize(
    "field, factor",
    [("J", 1 + 1e-6), ("I", 1 + 1e-6), ("m", 1 + 1e-6), ("L", 1 + 1e-6), ("K", 1 + 1e-6),
     ("B_m", 1 + 1e-4), ("g", 1 + 1e-6)],
)  # fmt: skip
def test_the_comparison_sees_a_parameter_that_does_not_reach_the_model(
    field: str, factor: float
) -> None:
    """Each parameter matters at the tolerance: MuJoCo with one of them off by a relative
    1e-6 (B_m 1e-4) is far from our plant with the true ones."""
    p = OTHER_PARAMS
    wrong = dataclasses.replace(p, **{field: getattr(p, field) * factor})
    if wrong.I < wrong.m * wrong.L**2:
        wrong = dataclasses.replace(wrong, I=wrong.m * wrong.L**2)
    ours = FJMPlant(p, NominalFJM(), list(OTHER_X0), DT)
    theirs = MuJoCoFJMPlant(wrong, NominalFJM(), list(OTHER_X0), DT)
    worst = 0.0
    for k in range(3000):
        u = 2.0 + 5.0 * math.sin(1.3 * k * DT)
        ours.advance(u, k)
        theirs.advance(u, k)
        worst = max(worst, max(abs(a - b) for a, b in zip(ours.state, theirs.state)))
    assert worst > 100 * TOL, (field, worst)


@needs_mujoco
def test_the_disturbance_is_a_function_of_time_inside_the_step() -> None:
    """d(t) at every RK4 stage: holding d(t_k) over the step would be ~1e-5 off."""
    p = _params("scenario")
    ours = FJMPlant(p, NominalFJM(5.0), [0.0] * 4, DT)
    theirs = MuJoCoFJMPlant(p, NominalFJM(5.0), [0.0] * 4, DT)

    class Held:
        channels = 2

        def value(self, t: float, k: int) -> tuple[float, float]:
            return NominalFJM(5.0).value(k * DT, k)

    held = MuJoCoFJMPlant(p, Held(), [0.0] * 4, DT)
    for k in range(2000):
        for plant in (ours, theirs, held):
            plant.advance(1.0, k)
    gap = max(abs(a - b) for a, b in zip(ours.state, theirs.state))
    held_gap = max(abs(a - b) for a, b in zip(ours.state, held.state))
    assert gap < TOL < held_gap / 100, (gap, held_gap)


@needs_mujoco
def test_parameters_and_state_set_at_run_time_reach_mujoco() -> None:
    """``plant.params = ...`` (plant_node's on_config) and ``plant.state = ...`` (its
    rejected-command restore) act on the MuJoCo model and data at once."""
    p = _params("scenario")
    ours = FJMPlant(p, NominalFJM(), [0.0] * 4, DT)
    theirs = make_fjm_plant("mujoco", p, NominalFJM(), [0.0] * 4, DT)
    assert isinstance(theirs, MuJoCoFJMPlant)
    for k in range(3000):
        if k == 1000:
            ours.params = theirs.params = OTHER_PARAMS
        if k == 2000:
            ours.state = theirs.state = (0.1, 0.2, -0.3, 0.4)
        u = 2.0 + 5.0 * math.sin(1.3 * k * DT)
        ours.advance(u, k)
        theirs.advance(u, k)
        assert max(abs(a - b) for a, b in zip(ours.state, theirs.state)) < TOL, k
    assert theirs.measure() == (theirs.state[0], theirs.state[2])
    m = theirs.model
    assert m.dof_armature[0] == OTHER_PARAMS.J and m.tendon_stiffness[0] == OTHER_PARAMS.K


@needs_mujoco
def test_a_diverging_step_raises_and_the_state_can_be_restored() -> None:
    p = _params("scenario")
    plant = MuJoCoFJMPlant(p, NominalFJM(), [0.0] * 4, DT)
    plant.advance(1.0, 0)
    saved = plant.state
    with pytest.raises(FloatingPointError, match="torque 1e\\+300 is not finite or beyond"):
        plant.advance(1e300, 1)  # MuJoCo itself would silently apply 0 instead
    plant.state = (saved[0], 2e10, saved[2], saved[3])
    with pytest.raises(FloatingPointError, match="diverged"):
        plant.advance(1.0, 1)  # MuJoCo resets its data on a state beyond 1e10
    plant.state = saved  # what plant_node does with a rejected command
    ours = FJMPlant(p, NominalFJM(), list(saved), DT)
    for k in range(1, 100):
        plant.advance(1.0, k)
        ours.advance(1.0, k)
    assert max(abs(a - b) for a, b in zip(plant.state, ours.state)) < TOL


def test_a_link_lighter_than_its_point_mass_is_rejected() -> None:
    """I < m L² has no rigid link: the scenario loader refuses it for the MuJoCo engine."""
    raw = {
        "/**": {"ros__parameters": {"model": "fjm", "I": 1.0, "m": 2.0, "L": 1.0}},
        "/**/plant": {"ros__parameters": {"engine": "mujoco"}},
    }
    with pytest.raises(ConfigError, match=r"plant\.I: engine 'mujoco' needs I >= m L\^2 = 2"):
        build_scenario(raw, "bad.yaml", complete=False)
    raw["/**/plant"] = {"ros__parameters": {"engine": "builtin"}}
    assert build_scenario(raw, "ok.yaml", complete=False).scenario.engine == "builtin"


# --------------------------------------------------------------------------- offline runs


def test_the_scenario_selects_the_mujoco_engine() -> None:
    assert load_scenario(SCENARIO).scenario.engine == "mujoco"
    assert load_scenario(BUILTIN).scenario.engine == "builtin"
    a, b = load_scenario(SCENARIO), load_scenario(BUILTIN)
    strip = {"engine"}
    assert {k: v for k, v in a.sections["plant"].items() if k not in strip} == {
        k: v for k, v in b.sections["plant"].items() if k not in strip
    }
    assert a.sections["observer"] == b.sections["observer"]
    assert a.sections["controller"] == b.sections["controller"]


@needs_mujoco
def test_offline_closed_loop_on_mujoco_tracks_like_the_builtin_plant() -> None:
    mj = simulate(load_scenario(SCENARIO).scenario, duration=6.0, disturbance="nominal")
    ours = simulate(load_scenario(BUILTIN).scenario, duration=6.0, disturbance="nominal")
    assert mj.meta["engine"] == "mujoco" and ours.meta["engine"] == "builtin"
    for name in ("q_m", "dq_m", "q_l", "dq_l"):
        np.testing.assert_allclose(mj[name], ours[name], rtol=0, atol=1e-8, err_msg=name)
    assert not np.array_equal(mj["dq_l"], ours["dq_l"])  # really another integrator


@needs_mujoco
def test_batched_runs_stay_builtin_with_a_clear_error() -> None:
    with pytest.raises(ValueError, match="engine 'builtin'"):
        simulate_batch(load_scenario(SCENARIO).scenario, seeds=[1, 2], duration=0.01)


# --------------------------------------------------------------------------- without mujoco


def test_without_mujoco_the_engine_error_says_what_to_install(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco -> ImportError
    with pytest.raises(MuJoCoUnavailableError, match=re.escape(INSTALL_HINT)):
        make_fjm_plant("mujoco", FJMParams(), NominalFJM(), [0.0] * 4, DT)
    make_fjm_plant("builtin", FJMParams(), NominalFJM(), [0.0] * 4, DT)  # unaffected


def _blocked_env(tmp_path: Path) -> dict[str, str]:
    """A child environment in which ``import mujoco`` fails."""
    block = tmp_path / "block"
    block.mkdir()
    (block / "mujoco.py").write_text("raise ImportError('mujoco blocked by the test')\n")
    env = child_env(tmp_path)
    env["PYTHONPATH"] = os.pathsep.join([str(block), env["PYTHONPATH"]])
    return env


def test_without_mujoco_simulate_run_and_the_plant_node_exit_2_with_one_line(
    tmp_path: Path,
) -> None:
    env = _blocked_env(tmp_path)
    params = str(REPO / "config" / f"{SCENARIO}.yaml")
    cmds = {
        "cli": [sys.executable, "-m", "ums_control.cli", "simulate", SCENARIO, "-q"],
        "node": [
            sys.executable, "-m", "ums_control.ros.plant_node", "--ros-args",
            "--params-file", params,
        ],
        "builtin": [sys.executable, "-m", "ums_control.cli", "simulate", BUILTIN, "-q",
                    "--duration", "0.1"],
    }  # fmt: skip
    checked = ["cli", "node"]
    if importlib.util.find_spec("rclpy") is not None:  # `run` is a ROS sub-command
        cmds["run"] = [sys.executable, "-m", "ums_control.cli", "run", SCENARIO,
                       "--duration", "1", "--bag", str(tmp_path / "bag")]  # fmt: skip
        checked.append("run")
    procs = {
        name: subprocess.Popen(
            cmd, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        for name, cmd in cmds.items()
    }
    out = {name: p.communicate(timeout=120) for name, p in procs.items()}
    codes = {name: p.returncode for name, p in procs.items()}
    assert codes["builtin"] == 0, out["builtin"][1]  # the builtin engine needs no mujoco
    assert not (tmp_path / "bag").exists()  # run fails before it starts a node
    for name in checked:
        stderr = out[name][1]
        errors = [ln for ln in message_lines(stderr) if "error: " in ln]
        assert codes[name] == 2, (name, codes[name], stderr[-2000:])
        assert "Traceback" not in stderr, stderr
        assert len(errors) == 1, errors
        assert "engine 'mujoco' needs the mujoco package" in errors[0]
        assert errors[0].endswith(INSTALL_HINT), errors[0]


# --------------------------------------------------------------------------- ROS


@needs_mujoco
@pytest.mark.ros
@pytest.mark.skipif(importlib.util.find_spec("rclpy") is None, reason="rclpy not installed")
def test_lockstep_ros_run_on_mujoco_equals_offline_and_tracks(tmp_path: Path) -> None:
    """``ums-control run fjm_pbsmo_pbhsmc_mujoco --mode lockstep`` through the node
    processes: the bag equals the offline MuJoCo run bit for bit, and its link tracking
    error after 1.5 s equals the builtin plant's to 1e-6.

    3 s of simulated time: the equality needs no more, and the tracking check compares
    with the builtin plant over the same window (RMS 0.093 rad here; the 5 s window of
    the paper's metrics would need a 6 s run, twice the node time)."""
    from ums_control.bag.signals import signals_from_bag
    from ums_control.system.launcher import run_system

    bag = tmp_path / "mujoco"
    duration = 3.0
    res = run_system(
        SCENARIO,
        mode="lockstep",
        duration=duration,
        disturbance="nominal",
        bag=bag,
        progress=False,
        keep_logs=True,
        work_parent=tmp_path,
    )
    assert res.exit_code == 0, res.message
    assert "plant engine mujoco" in (res.log_dir / "plant.log").read_text()
    run = signals_from_bag(bag)
    off = simulate(load_scenario(SCENARIO).scenario, duration=duration, disturbance="nominal")
    for k, v in off.signals.items():
        np.testing.assert_array_equal(run.signals[k], v, err_msg=k)
    ours = simulate(load_scenario(BUILTIN).scenario, duration=duration, disturbance="nominal")

    def late_and_early_e3(sig: dict[str, np.ndarray]) -> tuple[float, float]:
        e3 = sig["q_l"] - sig["q_l_ref"]
        late = sig["t"] >= 1.5 - 1e-9
        return float(np.sqrt(np.mean(e3[late] ** 2))), float(np.max(np.abs(e3[sig["t"] < 0.5])))

    e3, early = late_and_early_e3(run.signals)
    e3_builtin, _ = late_and_early_e3(ours.signals)
    assert e3 < 0.25 * early  # it tracks: a quarter of the initial error at most
    assert e3 == pytest.approx(e3_builtin, rel=1e-6)


@needs_mujoco
@pytest.mark.ros
@pytest.mark.skipif(importlib.util.find_spec("rclpy") is None, reason="rclpy not installed")
def test_realtime_ros_run_on_mujoco_publishes_every_sample(tmp_path: Path) -> None:
    from ums_control.bag import read_parameters, topic_counts
    from ums_control.system.launcher import run_system

    bag = tmp_path / "rt"
    res = run_system(
        SCENARIO, mode="realtime", duration=2.0, bag=bag, progress=False, work_parent=tmp_path
    )
    assert res.exit_code == 0, res.message
    counts = topic_counts(bag)
    assert counts["/joint_states"] == counts["/joint_states/ground_truth"] == 2001
    assert counts["/effort_controller/commands"] > 1000
    plant = read_parameters(bag)["plant"]
    assert plant["engine"] == "mujoco" and plant["mode"] == "realtime"  # named in the bag
