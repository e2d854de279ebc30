"""``JointLoop.retune_*`` (what the plant and observer nodes do on a parameter change):
a running plant or observer of the FJM's or a class-(1) loop steps on with the new
scenario's model and gains, exactly as one built from that scenario; a loop refuses
another system's stepper."""

from __future__ import annotations

import dataclasses

import pytest

from ums_control.config import load_scenario
from ums_control.core.class1_sim import Class1Loop
from ums_control.core.fjm_loop import FJMLoop


def _loops():
    fjm = load_scenario("fjm_pbsmo_pbhsmc").scenario
    fjm2 = dataclasses.replace(
        fjm,
        params=dataclasses.replace(fjm.params, K=12.0),
        observer=dataclasses.replace(fjm.observer, eta=(1.0, 0.5, 0.8, 0.9)),
    )
    c1 = load_scenario("fjm_class1").scenario
    values = list(c1.true_values)
    values[3] = 12.0  # K
    c12 = dataclasses.replace(
        c1,
        true_values=tuple(values),
        model=c1.model.with_values(values),
        observer=dataclasses.replace(c1.observer, eta=(1.0, 0.5, 0.8, 0.9)),
    )
    return [(FJMLoop(fjm), FJMLoop(fjm2)), (Class1Loop(c1), Class1Loop(c12))]


@pytest.mark.parametrize("index", [0, 1], ids=["fjm", "class1"])
def test_a_retuned_plant_and_observer_step_as_fresh_ones(index: int) -> None:
    old, new = _loops()[index]
    dist = old.disturbance()
    plant, obs = old.plant(dist, 1e-3), old.observer(1e-3)
    for k in range(50):  # run a little on the old scenario
        obs.advance(plant.state[0], plant.state[2], 1.0, k * 1e-3)
        plant.advance(1.0, k)
    fresh_plant, fresh_obs = new.plant(dist, 1e-3), new.observer(1e-3)
    fresh_plant.state, fresh_obs.estimate = plant.state, obs.estimate
    new.retune_plant(plant)
    new.retune_observer(obs)
    before = plant.state
    for k in range(50, 60):
        for p, o in ((plant, obs), (fresh_plant, fresh_obs)):
            o.advance(p.state[0], p.state[2], 1.0, k * 1e-3)
            p.advance(1.0, k)
        assert plant.state == fresh_plant.state and obs.estimate == fresh_obs.estimate
    # and the change mattered: the old scenario steps elsewhere
    stale_plant = old.plant(dist, 1e-3)
    stale_plant.state = before
    for k in range(50, 60):
        stale_plant.advance(1.0, k)
    assert stale_plant.state != plant.state
    assert obs.gains == new.scenario.observer != old.scenario.observer


def test_a_loop_refuses_another_systems_stepper() -> None:
    (fjm, _), (c1, _) = _loops()
    with pytest.raises(AssertionError, match="is not a"):
        fjm.retune_plant(c1.plant(c1.disturbance(), 1e-3))
    with pytest.raises(AssertionError, match="is not a"):
        c1.retune_observer(fjm.observer(1e-3))
