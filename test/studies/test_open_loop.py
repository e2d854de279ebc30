"""The least-peak input (core/open_loop.py, ``ums-control torque-bound``).

The bound claims that an input exists which meets the FJM settling and overshoot targets
on a known plant with a given peak torque. The input it returns is checked here by an
integrator that is not ours (scipy's DOP853 on ``core.fjm.dynamics``), and the search is
checked to answer a harder target with more torque.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from _shared import shared_value
from scipy.integrate import solve_ivp

from ums_control.cli.main import main as cli_main
from ums_control.core.disturbances import NoDisturbance
from ums_control.core.fjm import FJMParams, dynamics, link_reference
from ums_control.core.open_loop import TrackingTargets, least_peak_input

HEAVY = dataclasses.replace(FJMParams(), m=2.4)  # m x1.2: the most torque to track


@pytest.fixture(scope="module")
def heavy_bound():  # type: ignore[no-untyped-def]
    return shared_value(  # once per session, not once per xdist worker (36 s)
        "open_loop_heavy_bound",
        lambda: least_peak_input(HEAVY, NoDisturbance(2), horizon=3.0, hold=0.25),
    )


def test_the_input_meets_the_targets_under_the_torque_target(heavy_bound) -> None:  # type: ignore[no-untyped-def]
    r = heavy_bound
    assert r.meets_targets, r
    assert r.settling_time <= 1.5 and r.overshoot_pct <= 0.5, r
    assert r.inputs.shape == (12,) and np.max(np.abs(r.inputs)) == r.peak
    # the torque that tracks the reference exactly from its own start peaks at 20.9 N m
    # over [0, 3] s on this plant; meeting the band from rest cannot cost much less
    assert 15.0 < r.peak < 25.0, r.peak


def test_another_integrator_confirms_the_input(heavy_bound) -> None:  # type: ignore[no-untyped-def]
    r = heavy_bound
    x = np.zeros(4)
    t_all, x3_all = [0.0], [0.0]
    for i, u in enumerate(r.inputs):
        t0, t1 = i * r.hold, min((i + 1) * r.hold, r.horizon)
        ts = np.linspace(t0, t1, int(round((t1 - t0) / 1e-3)) + 1)
        sol = solve_ivp(
            lambda t, y, u=u: dynamics(t, y, u, HEAVY),
            (t0, t1),
            x,
            method="DOP853",
            t_eval=ts,
            rtol=1e-11,
            atol=1e-12,
        )
        x = sol.y[:, -1]
        t_all += list(sol.t[1:])
        x3_all += list(sol.y[2, 1:])
    t = np.asarray(t_all)
    e3 = np.asarray(x3_all) - np.asarray(link_reference(t)[0])
    after = t >= 1.5 - 1e-9
    assert np.max(np.abs(e3[after])) <= r.band, np.max(np.abs(e3[after]))
    assert np.max(np.abs(e3[t < 1.0])) > r.band  # it starts outside: the bound is not trivial


def test_settling_sooner_costs_more_torque(heavy_bound) -> None:  # type: ignore[no-untyped-def]
    sooner = least_peak_input(
        HEAVY, NoDisturbance(2), horizon=3.0, hold=0.25, targets=TrackingTargets(settle=0.75)
    )
    assert sooner.meets_targets and sooner.settling_time <= 0.75, sooner
    # measured: 20.57 against 19.94 N m (hold 0.25 s): settling in half the time is cheap
    assert sooner.peak > heavy_bound.peak + 0.3, (sooner.peak, heavy_bound.peak)


def test_bad_hold_and_horizon_are_refused() -> None:
    with pytest.raises(ValueError, match="multiple of dt"):
        least_peak_input(FJMParams(), NoDisturbance(2), hold=0.0015)
    with pytest.raises(ValueError, match="after settle"):
        least_peak_input(FJMParams(), NoDisturbance(2), horizon=1.0)


def test_the_command_refuses_a_vessel_and_a_bad_horizon(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert cli_main(["torque-bound", "usv_pbhsmc", "--workers", "0", "-q"]) == 2
    assert "torque-bound needs an FJM scenario" in capsys.readouterr().err
    assert cli_main(["torque-bound", "--horizon", "1", "--workers", "0", "-q"]) == 2
    assert "--horizon > 1.5 s" in capsys.readouterr().err


def test_readme_section_replaces_only_its_markers(
    heavy_bound,  # type: ignore[no-untyped-def]
    tmp_path,  # type: ignore[no-untyped-def]
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    from ums_control.studies import torque_bound as tb
    from ums_control.studies.engine import MapResult

    names = ["plant m x1.2", "plant K x0.8"]

    def bounds(scenario, horizon, hold, backend, progress=False):  # type: ignore[no-untyped-def]
        assert (horizon, hold) == (3.0, 0.25)
        return names, MapResult(results=[heavy_bound, None], interrupted=False)

    monkeypatch.setattr(tb, "torque_bounds", bounds)
    doc = tmp_path / "studies.md"
    doc.write_text(f"before\n{tb.BEGIN}\nold table\n{tb.END}\nafter\n", encoding="utf-8")
    args = ["torque-bound", "--horizon", "3", "--hold", "0.25", "--workers", "0", "-q"]
    assert cli_main([*args, "--readme", str(doc)]) == 0
    text = doc.read_text(encoding="utf-8")
    assert text.startswith(f"before\n{tb.BEGIN}\n") and text.endswith(f"{tb.END}\nafter\n")
    assert "old table" not in text
    rows = [line for line in text.splitlines() if line.startswith("| plant")]
    assert rows[0].startswith(f"| plant m x1.2 | {heavy_bound.peak:.2f} | ")
    assert rows[0].endswith("| under |") and rows[1] == "| plant K x0.8 | (not finished) | | | | |"
    assert "--horizon 3 --hold 0.25" in text  # the heading names the command
    assert capsys.readouterr().out.strip() in text  # what it printed is what it wrote
    bare = tmp_path / "bare.md"
    bare.write_text("no markers\n", encoding="utf-8")
    monkeypatch.setattr(tb, "torque_bounds", None)  # refused before anything runs
    assert cli_main([*args, "--readme", str(bare)]) == 2
    assert "markers '<!-- BEGIN torque-bound' ... " in capsys.readouterr().err
    assert bare.read_text(encoding="utf-8") == "no markers\n"
