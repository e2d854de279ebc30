"""The commanded reference (issue 26, docs/design.md §1.4): what the controller follows when
``reference_source`` is ``setpoint`` or ``trajectory``, offline and on the nodes alike."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ums_control.config import ConfigError, build_scenario, load_scenario
from ums_control.core.commanded import (
    CommandedReference,
    ReferenceSettings,
    SetpointCommand,
    TrajectoryCommand,
    fjm_desired,
)
from ums_control.core.fjm import FJMParams, link_reference, reference
from ums_control.core.reference_model import SetpointReference
from ums_control.core.simulate import simulate
from ums_control.core.trajectory import TrajectoryPoint

DT = 1e-3


def test_desired_state_of_the_sinusoid_is_the_papers_bit_for_bit() -> None:
    """fjm_desired on the sinusoid's derivatives is core.fjm.reference (both kinds)."""
    p = FJMParams()
    t = np.linspace(0.0, 20.0, 2001)
    for kind in ("feedforward", "naive"):
        got = fjm_desired(link_reference(t), p, kind)
        want = reference(t, p, kind)  # type: ignore[arg-type]
        for a, b in zip(got, want, strict=True):
            np.testing.assert_array_equal(a, b)


def test_setpoints_step_the_prefilter_as_setpoint_reference_does() -> None:
    """At every sample the commanded setpoint equals SetpointReference.build's state."""
    s = ReferenceSettings("setpoint", bandwidth=3.0, max_velocity=0.5)
    cref = CommandedReference(s, DT)
    cref.schedule(SetpointCommand(0.0, 0.3))
    cref.schedule(SetpointCommand(2.5, -0.2))
    built = SetpointReference.build(s.model(DT), 0.1, [(0.0, 0.3), (2.5, -0.2)], 5.0)
    got = np.array([cref.at(k * DT, 0.1) for k in range(5001)])
    np.testing.assert_array_equal(got, built.states)
    assert np.max(np.abs(got[:, 1])) <= 0.5  # the velocity limit holds


def test_trajectory_holds_then_replaces_at_the_stamped_sample() -> None:
    """Before the first trajectory the first x̂3 is held; one stamped 0.5 s changes the
    reference from the sample at 0.5 s on, not before; after its end the last point holds."""
    cref = CommandedReference(ReferenceSettings("trajectory"), DT)
    cref.schedule(TrajectoryCommand(0.5, (TrajectoryPoint(1.0, 0.3),)))
    x = [cref.at(k * DT, 0.05 if k == 0 else 9.0)[0] for k in range(2001)]
    assert x[:501] == [0.05] * 501
    assert x[501] != 0.05
    assert len(set(x[1500:])) == 1 and x[-1] == pytest.approx(0.3, abs=1e-12)


def test_a_late_command_counts_from_the_sample_it_is_applied_at() -> None:
    """A trajectory naming a time already passed starts at the next sample (no jump)."""
    cref = CommandedReference(ReferenceSettings("trajectory"), DT)
    for k in range(11):
        cref.at(k * DT, 0.0)
    cref.schedule(TrajectoryCommand(0.002, (TrajectoryPoint(1.0, 0.3),)))
    first = cref.at(11 * DT, 0.0)
    assert first[0] == 0.0  # started at t = 11 ms from the held 0
    assert cref.trajectory is not None and cref.trajectory.end_time == pytest.approx(1.011)


def test_a_trajectory_beyond_the_velocity_limit_is_refused_and_the_current_one_kept() -> None:
    cref = CommandedReference(ReferenceSettings("trajectory", max_velocity=0.2), DT)
    cref.schedule(TrajectoryCommand(0.0, (TrajectoryPoint(1.0, 0.3),)))  # peak ~0.74 rad/s
    cref.schedule(TrajectoryCommand(0.1, (TrajectoryPoint(3.0, 0.3),)))  # peak ~0.25 rad/s
    cref.schedule(TrajectoryCommand(0.2, (TrajectoryPoint(5.0, 0.3),)))  # peak ~0.15 rad/s
    xs = [cref.at(k * DT, 0.0)[0] for k in range(6001)]
    assert len(cref.refusals) == 2
    assert "reference_max_velocity" in cref.refusals[0]
    assert xs[199] == 0.0 and xs[201] > 0.0 and xs[-1] == pytest.approx(0.3, abs=1e-12)


def _scenario(**kw: object):  # type: ignore[no-untyped-def]
    sf = load_scenario("fjm_pbsmo_pbhsmc")
    return dataclasses.replace(sf.scenario, reference=ReferenceSettings(**kw))  # type: ignore[arg-type]


def test_closed_loop_follows_a_setpoint_step_within_the_effort_limit() -> None:
    """Setpoints 0.3 then -0.2 rad through the prefilter (ω = 3 rad/s, v_max = 0.5 rad/s):
    |e3| small once the observer has converged, |u| below the feed-forward's need + 1 N·m."""
    scn = _scenario(source="setpoint", bandwidth=3.0, max_velocity=0.5)
    r = simulate(
        scn, duration=12.0, commands=[SetpointCommand(0.0, 0.3), SetpointCommand(6.0, -0.2)]
    )
    t, e3 = r["t"], r["q_l"] - r["q_l_ref"]
    assert np.max(np.abs(e3[t >= 1.0])) < 1e-3
    assert abs(r["q_l"][5999] - 0.3) < 0.006 and abs(r["q_l"][-1] + 0.2) < 0.004  # 2 %
    assert np.max(np.abs(r["u"])) < 7.0  # mgL·sin(0.3) = 5.8 N·m holds the link
    assert np.max(np.abs(r["dq_l_ref"])) <= 0.5


def test_paper_source_refuses_commands_and_a_given_x1d_refuses_a_commanded_source() -> None:
    """(class-(1) files with x1d solved take a commanded source: test_class1_commanded.py)"""
    scn = _scenario(source="paper")
    with pytest.raises(ValueError, match="reference_source is 'paper'"):
        simulate(scn, duration=0.01, commands=[SetpointCommand(0.0, 0.3)])
    sf = load_scenario("ballbeam_pbsmo_pbhsmc")
    raw = dict(sf.raw)
    ctl = dict(raw["/**/controller"]["ros__parameters"])
    ctl["reference_source"] = "trajectory"
    raw["/**/controller"] = {"ros__parameters": ctl}
    with pytest.raises(ConfigError, match=r"controller.reference_source: 'trajectory'.*paper"):
        build_scenario(raw, "ballbeam_pbsmo_pbhsmc.yaml")
