"""The documented names of :mod:`ums_control.core.simulate` still import from it.

The README and docs/offline.md import ``simulate`` and ``simulate_batch`` from
``ums_control.core.simulate``, and the changelog keeps ``FJMPlant``, ``make_fjm_plant``
there; the module re-exports them (and ``SimResult``, what both return) from the modules
that now define them, so user code keeps working after the split of issue 27.
"""

from __future__ import annotations

import ums_control.core.simulate as sim
from ums_control.core.plants import FJMPlant
from ums_control.core.sim_result import SimResult
from ums_control.core.steppers import make_fjm_plant


def test_the_documented_names_are_the_defining_modules_objects() -> None:
    assert sim.FJMPlant is FJMPlant
    assert sim.make_fjm_plant is make_fjm_plant
    assert sim.SimResult is SimResult
    assert callable(sim.simulate) and callable(sim.simulate_batch)
