"""The vessel's closed loop (Eqs. 50, 51, 54-61) has a curve of equilibria, not one.

docs/studies.md ("What binds for the vessel") derives it: with z1e = 0, u = ż1d, v = r = 0,
S1 = S2 = 0, every (z2e, z3e) with α·σ1(z2e) + β·σ2(z3e) = 0 is an equilibrium of the
z-coordinates (ż2 = v − z1·r = 0, ż3 = r = 0, and Ṡ1 = (β − α·z1)·ṙ = 0 gives ṙ = 0). The
world's cross-track error L = z1·sin z3e + z2·cos z3e then grows at u·sin z3e while the
controller sees nothing to correct. These tests show both on the shipped gains, without
disturbance: two starts end at different points of that curve, and the vessel drifts.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ums_control.config import load_scenario
from ums_control.core.potentials import sigma
from ums_control.core.scenario import USVScenario
from ums_control.core.simulate import simulate

T = 60.0
STEADY = (40.0, 60.0)


def _lateral(r) -> np.ndarray:
    """Signed distance from the line y = x [m] (the world's cross-track error)."""
    return (r["y"] - r["x"]) / math.sqrt(2.0)


def _at(r, t: float) -> int:
    return int(round(t / float(r["t"][1] - r["t"][0])))


@pytest.fixture(scope="module")
def tuned() -> USVScenario:
    sc = load_scenario("usv_tuned").scenario
    assert isinstance(sc, USVScenario)
    return sc


def _run(sc: USVScenario, y0: float):
    start = (sc.initial_state[0], y0, *sc.initial_state[2:])
    return simulate(dataclasses.replace(sc, initial_state=start), duration=T, disturbance="none")


def test_two_starts_settle_on_different_points_of_the_equilibrium_curve(
    tuned: USVScenario,
) -> None:
    g = tuned.controller
    ends = []
    for y0 in (0.0, 1.0):
        r = _run(tuned, y0)
        i, j = _at(r, STEADY[0]), _at(r, STEADY[1])
        # at rest in the z-coordinates: no yaw rate, no sway, on both surfaces
        for name in ("yaw_rate", "sway", "S1", "S2", "z1e"):
            assert np.max(np.abs(r[name][i : j + 1])) < 2e-3, (y0, name)
        z2e, z3e = float(r["z2e"][j]), float(r["z3e"][j])
        cross_track_term = g.alpha * sigma(z2e, g.c[0], g.lam[0], g.sigma)
        heading_term = g.beta * sigma(z3e, g.c[1], g.lam[1], g.sigma)
        # the two terms of S1 cancel (residuals 1e-10 and 1.5e-13 measured, terms 0.034 and 0.70)
        assert abs(cross_track_term + heading_term) < 1e-6 * abs(cross_track_term), y0
        assert abs(z3e) > 1e-4  # a heading error the controller does not correct
        ends.append((z2e, z3e))
        # ... so the vessel drifts off the line at u·sin z3e
        lat = _lateral(r)
        drift = (lat[j] - lat[i]) / (STEADY[1] - STEADY[0])
        assert drift == pytest.approx(math.sqrt(2.0) * math.sin(z3e), rel=0.05, abs=2e-4)
    (a2, a3), (b2, b3) = ends
    assert abs(a2 - b2) > 0.05 and abs(a3 - b3) > 1e-4  # two different equilibria


def test_the_papers_gains_leave_the_cross_track_offset_uncorrected() -> None:
    paper = load_scenario("usv_pbhsmc").scenario
    assert isinstance(paper, USVScenario)
    r = _run(paper, 0.0)
    i, j = _at(r, STEADY[0]), _at(r, STEADY[1])
    # alpha/beta = 1.1e-5: the heading is held, z2e stays where the first turn left it
    assert np.max(np.abs(r["z3e"][i : j + 1])) < 1e-4
    assert abs(float(r["z2e"][j])) > 0.1
    assert np.ptp(r["z2e"][i : j + 1]) < 1e-3 and np.ptp(_lateral(r)[i : j + 1]) < 1e-2
