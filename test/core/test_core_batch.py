"""A batch of closed loops equals the loop of single runs (simulate_batch vs simulate).

Also the seeded, sample-held uniform disturbance: block draws give the same stream as
one draw per sample from a fresh generator, and different seeds give different runs.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ums_control.core.controllers import FJMControllerGains
from ums_control.core.disturbances import UniformHeld, make_disturbance
from ums_control.core.observers import ObserverGains
from ums_control.core.scenario import FJMScenario, RunSettings, USVScenario
from ums_control.core.sim_result import map_runs, stack_dataclasses
from ums_control.core.simulate import simulate, simulate_batch
from ums_control.core.usv import USVControllerGains
from ums_control.systems import system_for

T = 2.0
T_SHORT = 1.0  # the variants
TOL = 1e-12


def _assert_batch_equals_singles(batch, singles) -> None:
    b = len(singles)
    np.testing.assert_array_equal(batch["t"], singles[0]["t"])
    for name, arr in batch.signals.items():
        if name in ("t", "x_d", "y_d"):
            np.testing.assert_array_equal(arr, singles[0][name])
            continue
        assert arr.shape == (singles[0]["t"].size, b), name
        for i, s in enumerate(singles):
            assert set(s.signals) == set(batch.signals)
            diff = float(np.abs(arr[:, i] - s[name]).max())
            bound = TOL * max(1.0, float(np.abs(s[name]).max()))
            assert diff <= bound, f"signal {name!r}, run {i}: batch - single = {diff:.3g}"


FJM_GAINS = [
    FJMControllerGains(),
    FJMControllerGains(k1=3.0, c=(2.0, 6.0)),
    FJMControllerGains(k1=0.5, c=(6.0, 3.0), lam=(0.3, 0.2), phi=0.2),
]


@pytest.mark.parametrize("sigma", ["tanh", "saturation"])
def test_fjm_batch_over_controller_gains(sigma: str) -> None:
    gains = [dataclasses.replace(g, sigma=sigma) for g in FJM_GAINS]
    scn = FJMScenario(
        initial_state=(0.1, 0.0, -0.05, 0.0),
        run=RunSettings(duration=T if sigma == "tanh" else T_SHORT, disturbance="nominal"),
    )
    batch = simulate_batch(scn, controllers=gains)
    singles = [simulate(dataclasses.replace(scn, controller=g)) for g in gains]
    _assert_batch_equals_singles(batch, singles)
    # the runs differ (the batch really carries three gain sets)
    u = batch["u"]
    assert np.abs(u[:, 0] - u[:, 1]).max() > 1e-3 and np.abs(u[:, 1] - u[:, 2]).max() > 1e-3


def test_fjm_batch_over_observer_gains_hsmc() -> None:
    obs = [
        ObserverGains(kind="smo"),
        ObserverGains(kind="smo", eta=(2.0, 1.0, 2.0, 1.0)),
        ObserverGains(kind="smo", mu=(0.5, 0.1, 0.5, 0.1)),
    ]
    scn = FJMScenario(
        controller=FJMControllerGains(kind="hsmc", sigma="linear"),
        initial_estimate=(0.05, 0.1, -0.05, 0.0),
        run=RunSettings(duration=T_SHORT),
    )
    batch = simulate_batch(scn, observers=obs)
    singles = [simulate(dataclasses.replace(scn, observer=o)) for o in obs]
    _assert_batch_equals_singles(batch, singles)


def test_fjm_effort_limit_single_run() -> None:
    """Single run: |u| ≤ limit, u_raw unclamped, and the limit binds in this run."""
    scn = FJMScenario(
        initial_state=(0.5, -0.3, 0.25, 0.2),
        controller=FJMControllerGains(effort_limit=5.0),
        run=RunSettings(duration=0.5),
    )
    r = simulate(scn)
    assert np.abs(r["u"]).max() <= 5.0
    assert np.abs(r["u_raw"]).max() > 5.0
    np.testing.assert_array_equal(r["u"], np.clip(r["u_raw"], -5.0, 5.0))


@pytest.mark.parametrize("limits", [(3.0, 5.0), (0.0, 5.0), (5.0, 0.0)], ids=str)
def test_fjm_batch_with_effort_limits(limits: tuple[float, float]) -> None:
    """A batch whose runs have different effort limits (0 = no clamp) equals the singles."""
    gains = [FJMControllerGains(effort_limit=lim) for lim in limits]
    scn = FJMScenario(initial_state=(0.5, -0.3, 0.25, 0.2), run=RunSettings(duration=0.5))
    batch = simulate_batch(scn, controllers=gains)
    singles = [simulate(dataclasses.replace(scn, controller=g)) for g in gains]
    _assert_batch_equals_singles(batch, singles)


def test_usv_batch_with_effort_limits() -> None:
    gains = [
        USVControllerGains(effort_limit=(0.0, 0.0)),
        USVControllerGains(effort_limit=(500.0, 50.0)),
        USVControllerGains(effort_limit=(0.0, 100.0)),
    ]
    scn = USVScenario(run=RunSettings(duration=0.5, disturbance="none"))
    batch = simulate_batch(scn, controllers=gains)
    singles = [simulate(dataclasses.replace(scn, controller=g)) for g in gains]
    _assert_batch_equals_singles(batch, singles)
    assert np.abs(singles[1]["tau_u"]).max() <= 500.0
    assert np.abs(singles[0]["tau_u"]).max() > 500.0


USV_SEEDS = [3, 11, 2024]


@pytest.mark.parametrize("sigma", ["tanh", "saturation"])
def test_usv_batch_over_seeds(sigma: str) -> None:
    scn = USVScenario(
        controller=USVControllerGains(sigma=sigma),  # type: ignore[arg-type]
        run=RunSettings(duration=T if sigma == "tanh" else T_SHORT, disturbance="uniform"),
    )
    batch = simulate_batch(scn, seeds=USV_SEEDS)
    singles = [simulate(scn, seed=s) for s in USV_SEEDS]
    _assert_batch_equals_singles(batch, singles)
    assert batch.meta["seed"] == USV_SEEDS
    # each seed's disturbance is its own; and so is the response
    d = batch["d_u"]
    for i in range(3):
        for j in range(i + 1, 3):
            assert np.abs(d[:, i] - d[:, j]).max() > 0.1
            assert np.abs(batch["y"][:, i] - batch["y"][:, j]).max() > 0.0
    # disturbance values are in [−1, 1] and held per sample (one value per row)
    assert np.all(np.abs(d) <= 1.0)
    for i, s in enumerate(USV_SEEDS):
        ref = UniformHeld(3, s)
        for k in (0, 1, 999, batch["t"].size - 1):
            np.testing.assert_array_equal(
                [batch["d_u"][k, i], batch["d_v"][k, i], batch["d_r"][k, i]], ref.sample(k)
            )


def test_usv_batch_over_controller_gains() -> None:
    gains = [
        USVControllerGains(),
        USVControllerGains(k2=50.0, k4=80.0),
        USVControllerGains(c=(1.5, 1.0, 10.0)),
    ]
    scn = USVScenario(run=RunSettings(duration=T_SHORT, disturbance="uniform", seed=5))
    batch = simulate_batch(scn, controllers=gains, seeds=[5, 5, 5])
    singles = [simulate(dataclasses.replace(scn, controller=g)) for g in gains]
    _assert_batch_equals_singles(batch, singles)


def test_select_and_map_runs() -> None:
    scn = USVScenario(run=RunSettings(duration=0.5, disturbance="uniform"))
    batch = simulate_batch(scn, seeds=USV_SEEDS)
    for i, s in enumerate(USV_SEEDS):
        sel = batch.select(i)
        assert sel.meta["seed"] == s
        np.testing.assert_array_equal(sel["x"], batch["x"][:, i])
    finals = map_runs(lambda r: float(r["y"][-1]), batch)
    assert finals == [float(v) for v in batch["y"][-1]]


def test_batch_argument_errors() -> None:
    scn = FJMScenario(run=RunSettings(duration=0.01))
    with pytest.raises(ValueError):
        simulate_batch(scn)
    with pytest.raises(ValueError):
        simulate_batch(scn, seeds=[1, 2], controllers=FJM_GAINS)
    with pytest.raises(ValueError):
        simulate_batch(scn, seeds=[])


def test_stack_dataclasses() -> None:
    st = stack_dataclasses(FJM_GAINS)
    np.testing.assert_array_equal(st.k1, [1.15, 3.0, 0.5])
    np.testing.assert_array_equal(st.c[0], [4.5, 2.0, 6.0])
    assert st.kind == "pbhsmc"
    with pytest.raises(ValueError):
        stack_dataclasses([FJMControllerGains(kind="hsmc"), FJMControllerGains()])


# --------------------------------------------------------------------- UniformHeld


@pytest.mark.parametrize("block", [1, 7, 4096])
@pytest.mark.parametrize("channels", [2, 3])
def test_uniform_block_draws_equal_per_sample_draws(block: int, channels: int) -> None:
    seed, n = 42, 4500
    u = UniformHeld(channels, seed, block=block)
    rng = np.random.default_rng(seed)
    for k in range(n):
        want = rng.uniform(-1.0, 1.0, size=channels)
        np.testing.assert_array_equal(u.sample(k), want)
        if k % 1000 == 0:
            assert u.value(k * 1e-3, k) == tuple(float(v) for v in want)


def test_uniform_held_over_the_sample_and_rewinds() -> None:
    u = UniformHeld(3, 7, block=16)
    a = u.value(0.0, 5)
    assert u.value(0.0049, 5) == a  # t is ignored: held over the sample
    later = u.value(0.0, 100)
    assert u.value(0.0, 5) == a  # going back re-creates the stream
    assert u.value(0.0, 100) == later
    assert a != u.value(0.0, 6)


def test_uniform_scale_and_range() -> None:
    u1 = UniformHeld(3, 9)
    u3 = UniformHeld(3, 9, scale=0.25)
    vals = np.array([u1.sample(k) for k in range(5000)])
    assert np.all(vals >= -1.0) and np.all(vals <= 1.0)
    assert vals.min() < -0.99 and vals.max() > 0.99
    assert abs(vals.mean()) < 0.03
    for k in range(0, 5000, 97):
        np.testing.assert_array_equal(u3.sample(k), 0.25 * u1.sample(k))


def test_uniform_batch_of_seeds_equals_single_generators() -> None:
    seeds = [0, 1, 2, 3]
    batch = UniformHeld(3, seeds, block=50)
    singles = [UniformHeld(3, s, block=333) for s in seeds]
    for k in (0, 1, 49, 50, 51, 500, 1234):
        rows = batch.sample(k)
        assert rows.shape == (4, 3)
        for i, s in enumerate(singles):
            np.testing.assert_array_equal(rows[i], s.sample(k))
        vals = batch.value(0.0, k)
        assert len(vals) == 3 and vals[0].shape == (4,)
    # different seeds give different streams
    a = np.array([batch.sample(k) for k in range(200)])
    for i in range(4):
        for j in range(i + 1, 4):
            assert np.abs(a[:, i] - a[:, j]).max() > 0.5


def test_make_disturbance_errors() -> None:
    with pytest.raises(ValueError):
        system_for("usv").make_disturbance("nominal")
    with pytest.raises(ValueError):
        system_for("fjm").make_disturbance("replay")
    with pytest.raises(ValueError):
        make_disturbance("gale", 2)
    assert isinstance(system_for("usv").make_disturbance("uniform", seed=[1, 2]), UniformHeld)


def test_replay_of_recorded_uniform_disturbance_reproduces_the_run() -> None:
    """Replaying the recorded d_u, d_v, d_r (held per sample) gives the same run."""
    scn = USVScenario(run=RunSettings(duration=T_SHORT, disturbance="uniform", seed=11))
    rec = simulate(scn)
    seq = np.stack([rec["d_u"], rec["d_v"], rec["d_r"]], axis=1)
    rep = simulate(scn, disturbance="replay", disturbance_sequence=seq)
    for name in ("x", "y", "psi", "surge", "sway", "yaw_rate", "tau_u", "tau_r"):
        np.testing.assert_array_equal(rep[name], rec[name])


def test_run_observer_on_recorded_data_reproduces_the_closed_loop_estimates() -> None:
    """Offline re-observation (reobserve) steps the same observer as the closed loop."""
    from ums_control.config import load_scenario
    from ums_control.core.observer_replay import run_observer

    sf = load_scenario("fjm_pbsmo_pbhsmc")
    r = simulate(sf.scenario, duration=1.0)
    est = run_observer(
        r["q_m"], r["q_l"], r["u"], r.meta["dt"], sf.scenario.observer, sf.scenario.params
    )
    expected = np.stack([r["q_m_hat"], r["dq_m_hat"], r["q_l_hat"], r["dq_l_hat"]], axis=1)
    np.testing.assert_array_equal(est, expected)
