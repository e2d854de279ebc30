"""Perturbations of a batch (extension, not in the paper: ums_control.core.perturbation).

Off, a batch is what it was bit for bit; a delay of d samples is the hand-built delayed
loop; noise is reproducible per seed and independent of the batch and the block size; a
push jumps the unactuated velocity by its size at its sample.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ums_control.config import load_scenario
from ums_control.core import perturbation as pt
from ums_control.core.fjm import rhs as fjm_rhs
from ums_control.core.integral import FJMController
from ums_control.core.integrators import rk4_stacked
from ums_control.core.montecarlo import RunSpec, run_batch
from ums_control.core.observers import observer_step
from ums_control.core.perturbation import Perturbation

T = 0.5
FILES = ("fjm_pbsmo_pbhsmc", "usv_pbhsmc", "twomass_pbsmo_pbhsmc")
NOISE = {
    "fjm_pbsmo_pbhsmc": (1e-3, 1e-3),
    "usv_pbhsmc": (0.05, 0.05, 0.01, 0.02, 0.02, 0.005),
    "twomass_pbsmo_pbhsmc": (1e-3, 1e-3),
}


def _run(name: str, specs: list[RunSpec], duration: float = T, **kw):
    sf = load_scenario(name)
    kw.setdefault("compiled", False) if "usv" in name else None
    return run_batch(sf.scenario, specs, duration=duration, record=True, **kw)


def _same(a, b) -> None:
    for k in a.metrics:
        np.testing.assert_array_equal(a.metrics[k], b.metrics[k], err_msg=k)
    for ra, rb in zip(a.runs, b.runs):
        for k in ra.signals:
            np.testing.assert_array_equal(ra[k], rb[k], err_msg=k)


@pytest.mark.parametrize("name", FILES)
def test_a_perturbation_that_perturbs_nothing_changes_nothing(name: str) -> None:
    off = _run(name, [RunSpec(seed=3), RunSpec(seed=4)])
    zero = _run(name, [RunSpec(seed=3, perturbation=Perturbation())] * 1 + [RunSpec(seed=4)])
    _same(off, zero)


@pytest.mark.parametrize("name", FILES)
def test_noise_is_per_seed_and_independent_of_the_batch(name: str) -> None:
    pert = Perturbation(measurement_noise=NOISE[name], effort_noise=(0.5,))
    a = RunSpec(seed=7, perturbation=pert)
    alone = _run(name, [a])
    other = Perturbation(measurement_noise=NOISE[name][:1], delay=3, push_time=0.2, push=0.1)
    mixed = _run(name, [RunSpec(seed=8, perturbation=other), a, RunSpec(seed=9)])
    other_alone = _run(name, [RunSpec(seed=8, perturbation=other)])
    for k in alone.metrics:
        np.testing.assert_array_equal(alone.metrics[k], mixed.metrics[k][1:2], err_msg=k)
        np.testing.assert_array_equal(other_alone.metrics[k], mixed.metrics[k][:1], err_msg=k)
    again = _run(name, [a])
    _same(alone, again)
    plain = _run(name, [RunSpec(seed=7)])
    reseeded = _run(name, [dataclasses.replace(a, seed=70)])
    only_y = _run(name, [RunSpec(seed=7, perturbation=Perturbation(NOISE[name]))])
    only_u = _run(name, [RunSpec(seed=7, perturbation=Perturbation(effort_noise=(0.5,)))])
    key = next(iter(alone.metrics))
    for acted in (alone, only_y, only_u):  # each noise acts
        assert acted.metrics[key][0] != plain.metrics[key][0]
    assert alone.metrics[key][0] != reseeded.metrics[key][0]  # and is the seed's


def test_noise_does_not_depend_on_the_block_size(monkeypatch: pytest.MonkeyPatch) -> None:
    spec = RunSpec(seed=5, perturbation=Perturbation(measurement_noise=(1e-3, 1e-3)))
    ref = _run("fjm_pbsmo_pbhsmc", [spec])
    monkeypatch.setattr(pt, "NOISE_BLOCK", 7)
    _same(ref, _run("fjm_pbsmo_pbhsmc", [spec]))


def test_noise_rows_are_the_seeds_normal_stream_times_sigma() -> None:
    noise = pt._Noise([(0.5, 2.0), (), (3.0,)], [11, 12, 13], pt.MEASUREMENT_STREAM)
    rows = np.array([noise.row(k) for k in range(1200)])  # (k, channel, run)
    want = np.random.default_rng((11, pt.MEASUREMENT_STREAM)).standard_normal((1200, 2))
    np.testing.assert_allclose(rows[:, :, 0], want * (0.5, 2.0), rtol=0, atol=0)
    assert not rows[:, :, 1].any()
    want3 = np.random.default_rng((13, pt.MEASUREMENT_STREAM)).standard_normal((1200, 1))
    np.testing.assert_array_equal(rows[:, 0, 2], want3[:, 0] * 3.0)
    assert not rows[:, 1, 2].any()


def _delayed_fjm_loop(d: int, duration: float) -> np.ndarray:
    """The FJM loop of montecarlo._run_fjm written out, the plant driven by u_{k-d}."""
    sf = load_scenario("fjm_pbsmo_pbhsmc")
    scn = sf.scenario
    p, dt = scn.params, scn.run.dt
    n = int(round(duration / dt))
    ctl = FJMController(scn.controller, p, dt, 1)
    x = np.array([[float(v)] for v in scn.initial_state])
    xh = tuple(np.array([float(v)]) for v in scn.initial_estimate)
    sent: list = []
    q_l = [x[2].copy()]
    for k in range(n):
        t = k * dt
        out = ctl.control(xh, t)
        sent.append(out.u)
        u_p = sent[k - d] if k >= d else np.zeros(1)
        xh = observer_step(xh, x[0], x[2], out.u, t, dt, scn.observer, p)

        def f(_t: float, s: np.ndarray, u_p: np.ndarray = u_p) -> np.ndarray:
            return np.array(fjm_rhs(s[0], s[1], s[2], s[3], u_p, 0.0, 0.0, p))

        x = rk4_stacked(f, t, x, dt)
        q_l.append(x[2].copy())
    return np.array(q_l)[:, 0]


@pytest.mark.parametrize("d", [0, 1, 17])
def test_a_delay_of_d_samples_is_the_hand_built_delayed_loop(d: int) -> None:
    out = _run(
        "fjm_pbsmo_pbhsmc", [RunSpec(perturbation=Perturbation(delay=d))], disturbance="none"
    )
    np.testing.assert_array_equal(out.runs[0]["q_l"], _delayed_fjm_loop(d, T))


@pytest.mark.parametrize(("name", "coord"), [("fjm_pbsmo_pbhsmc", "dq_l"), ("usv_pbhsmc", "sway")])
def test_a_push_jumps_the_unactuated_velocity_at_its_sample(name: str, coord: str) -> None:
    k_p = 200
    pushed = RunSpec(seed=1, perturbation=Perturbation(push_time=k_p * 1e-3, push=0.3))
    a, b = _run(name, [RunSpec(seed=1), pushed]).runs
    np.testing.assert_array_equal(a[coord][:k_p], b[coord][:k_p])
    assert b[coord][k_p] - a[coord][k_p] == pytest.approx(0.3, abs=1e-12)
    other = [s for s in a.signals if s not in (coord, "t")][0]
    assert a[other][k_p] == b[other][k_p]  # only the velocity jumps


def test_compiled_vessel_batch_refuses_a_perturbation() -> None:
    sf = load_scenario("usv_pbhsmc")
    spec = RunSpec(perturbation=Perturbation(delay=1))
    with pytest.raises(ValueError, match="numpy loop"):
        run_batch(sf.scenario, [spec], duration=0.01, compiled=True)


@pytest.mark.parametrize(
    "kw",
    [{"delay": -1}, {"delay": 1.5}, {"measurement_noise": (-1.0,)}, {"effort_noise": (np.nan,)}],
)
def test_bad_perturbations_are_refused(kw) -> None:
    with pytest.raises(ValueError, match="perturbation"):
        Perturbation(**kw)
