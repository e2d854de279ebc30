"""The compiled vessel step (core/usv_kernel.py, numba) gives the numpy loop's numbers.

``run_batch(..., compiled=True)`` against ``compiled=False`` on the same runs: every
streamed metric and every recorded signal equal bit for bit (``assert_array_equal``,
NaN equal to NaN), over each potential kind, gains and plant parameters that differ per
run (a model error), effort limits that bind, per-run disturbance scales, no
disturbance, and a run that diverges.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ums_control.config import load_scenario
from ums_control.core import usv_kernel
from ums_control.core.montecarlo import RunSpec, run_batch
from ums_control.core.scenario import USVScenario


@pytest.fixture(scope="module")
def usv() -> USVScenario:
    sc = load_scenario("usv_tuned").scenario
    assert isinstance(sc, USVScenario)
    return sc


def _runs(usv: USVScenario, sigma: str) -> list[RunSpec]:
    g = dataclasses.replace(usv.controller, sigma=sigma)
    p = usv.params
    return [
        RunSpec(seed=0, controller=g),
        RunSpec(seed=1, controller=dataclasses.replace(g, k4=0.7 * g.k4, c=(2.0, g.c[1], g.c[2]))),
        # a model error: the plant heavier and draggier than the controller's model
        RunSpec(
            seed=2, controller=g, plant=dataclasses.replace(p, m11=1.2 * p.m11, d22=0.8 * p.d22)
        ),
        # limits that bind from the first sample
        RunSpec(seed=3, controller=dataclasses.replace(g, effort_limit=(300.0, 80.0))),
        RunSpec(seed=4, controller=g, disturbance_scale=2.5),
        # beta/alpha inside the path: 1/(alpha z1 - beta) of Eq. 55 blows up
        RunSpec(seed=5, controller=dataclasses.replace(g, alpha=1.0, beta=3.0)),
    ]


def _both(usv: USVScenario, runs: list[RunSpec], disturbance: str, duration: float):
    with np.errstate(all="ignore"):
        fast = run_batch(
            usv, runs, duration=duration, disturbance=disturbance, record=True, compiled=True
        )
        slow = run_batch(
            usv, runs, duration=duration, disturbance=disturbance, record=True, compiled=False
        )
    return fast, slow


def _assert_equal(fast, slow) -> None:
    assert set(fast.metrics) == set(slow.metrics)
    for key in slow.metrics:
        np.testing.assert_array_equal(fast.metrics[key], slow.metrics[key], err_msg=key)
    for j, (a, b) in enumerate(zip(fast.runs, slow.runs, strict=True)):
        assert set(a.signals) == set(b.signals)
        for name in b.signals:  # states, wrench, surfaces, errors, disturbance, reference
            np.testing.assert_array_equal(a[name], b[name], err_msg=f"run {j}: {name}")


pytestmark = pytest.mark.skipif(not usv_kernel.available(), reason="numba is not installed")


@pytest.mark.parametrize("sigma", ["tanh", "saturation", "linear"])
def test_compiled_step_equals_the_numpy_loop(usv: USVScenario, sigma: str) -> None:
    fast, slow = _both(usv, _runs(usv, sigma), "uniform", 6.0)
    _assert_equal(fast, slow)
    tau_u = slow.runs[3]["tau_u"]
    assert np.max(np.abs(tau_u)) == 300.0  # the limit bound, so the clamp was exercised
    finals = slow.metrics["position_error_final"]
    assert not np.isfinite(finals[5]) or finals[5] > 10.0  # run 5 diverged
    finals = finals[:5]
    assert np.all(np.isfinite(finals)) and len(set(finals.tolist())) == 5  # five different runs


def test_compiled_step_equals_the_numpy_loop_without_disturbance(usv: USVScenario) -> None:
    fast, slow = _both(usv, _runs(usv, "tanh")[:3], "none", 4.0)
    _assert_equal(fast, slow)
    assert np.all(slow.runs[0]["d_v"] == 0.0)


def test_a_study_uses_the_compiled_step_by_default(usv: USVScenario, monkeypatch) -> None:
    calls = []
    real = usv_kernel.USVStepper.step

    def counting(self, *args):
        calls.append(1)
        return real(self, *args)

    monkeypatch.setattr(usv_kernel.USVStepper, "step", counting)
    run_batch(usv, [RunSpec(seed=0)], duration=0.1)
    assert len(calls) == 101


def test_without_numba_the_numpy_loop_runs(usv: USVScenario, monkeypatch) -> None:
    monkeypatch.setattr(usv_kernel, "available", lambda: False)
    with pytest.raises(ValueError, match="compiled=True needs numba"):
        run_batch(usv, [RunSpec(seed=0)], duration=0.1, compiled=True)
    slow = run_batch(usv, [RunSpec(seed=0)], duration=0.1)
    monkeypatch.undo()
    fast = run_batch(usv, [RunSpec(seed=0)], duration=0.1)
    for key in fast.metrics:
        np.testing.assert_array_equal(fast.metrics[key], slow.metrics[key], err_msg=key)


def test_without_a_cache_location_the_step_compiles_per_process(tmp_path) -> None:
    """numba refuses cache=True where it finds no writable cache location (a read-only
    install without a home): the step then compiles without a cache and runs."""
    import subprocess
    import sys

    code = (
        "import numba.core.caching as caching\n"
        "caching.CacheImpl._locator_classes = []  # no location anywhere\n"
        "from ums_control.config import load_scenario\n"
        "from ums_control.core.montecarlo import RunSpec, run_batch\n"
        "sc = load_scenario('usv_pbhsmc').scenario\n"
        "out = run_batch(sc, [RunSpec(seed=0)], duration=0.05, compiled=True)\n"
        "print(out.metrics['peak_tau_u'][0])\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert res.returncode == 0, res.stderr[-2000:]
    assert float(res.stdout.strip().splitlines()[-1]) > 0
