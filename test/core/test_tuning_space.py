"""The tuner's search coordinates (core/tuning.py): log of each gain's magnitude, the sign
of the file's own value kept, so a class-(1) file that needs β < 0 is searched with β < 0."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ums_control.config import load_scenario
from ums_control.core import tuning as tn


@pytest.mark.parametrize("name", ["ballbeam_pbsmo_pbhsmc", "tora_pbsmo_pbhsmc"])
def test_decode_of_encode_gives_the_files_gains_back(name: str) -> None:
    scn = load_scenario(name).scenario
    ctl, obs = tn.decode(scn, tn.FJM_SPACE, tn.encode(scn, tn.FJM_SPACE))
    for g in tn.FJM_SPACE:
        node = scn.controller if g.node == "controller" else scn.observer
        want = tn._get(node, g)
        if g.low <= abs(want) <= g.high:
            assert tn._get(ctl if g.node == "controller" else obs, g) == tn.round_gain(want)


def test_a_negative_beta_stays_negative_across_the_space() -> None:
    scn = load_scenario("ballbeam_pbsmo_pbhsmc").scenario
    assert scn.controller.beta < 0.0  # the ball and beam's coupling is negative
    i = [g.key for g in tn.FJM_SPACE].index("controller.beta")
    lo, hi = tn.bounds(tn.FJM_SPACE)
    for xi in np.linspace(lo[i], hi[i], 7):
        x = tn.encode(scn, tn.FJM_SPACE)
        x[i] = xi
        ctl, _ = tn.decode(scn, tn.FJM_SPACE, x)
        assert ctl.beta < 0.0 and abs(ctl.beta) == tn.round_gain(float(np.exp(xi)))
    # a positive start stays positive
    pos = dataclasses.replace(scn, controller=dataclasses.replace(scn.controller, beta=2.0))
    assert tn.decode(pos, tn.FJM_SPACE, tn.encode(pos, tn.FJM_SPACE))[0].beta == 2.0
