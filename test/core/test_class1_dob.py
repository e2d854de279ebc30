"""The disturbance observer and its compensation on a class-(1) file (extension, not in the
paper; docs/design.md §9.2).

* ``fjm_class1.yaml`` with the observer and controller of ``fjm_robust.yaml`` reproduces the
  FJM's own extension (``model: fjm``, ``core/disturbance_observer.py``, written by hand for
  Eq. 48) to 1e-9 in every state and 1e-8 N·m in u over 5 s: an independent check of the
  generic observer, the law and the feed-forward solved by SymPy (measured: 3e-15 rad in
  x3, 1.4e-13 in x1d, 1.1e-10 N·m in u over 10 s);
* a constant d2 the file's model misses is rejected: the steady error → ~0 with the
  compensation, and not without it (same observer);
* a batch (studies) equals ``simulate`` bit for bit;
* what cannot run it refuses it in one line.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml

from ums_control.config import ConfigError, load_scenario
from ums_control.core.class1_batch import class1_batch
from ums_control.core.class1_sim import Class1Observer
from ums_control.core.simulate import simulate

REPO = Path(__file__).resolve().parents[2]
ROBUST = load_scenario(REPO / "config" / "fjm_robust.yaml").scenario
CLASS1 = load_scenario(REPO / "config" / "fjm_class1.yaml").scenario
C1_ROBUST = dataclasses.replace(CLASS1, observer=ROBUST.observer, controller=ROBUST.controller)
"""``fjm_class1`` with ``fjm_robust``'s observer (ℓ = 50³) and compensating controller."""


def test_the_class1_extension_reproduces_the_fjms() -> None:
    """Eq. 48 as expressions against the FJM's hand-written extension, nominal disturbance,
    5 s (the clamp acts for the first 52 samples, then d̂ and the moved x1d matter)."""
    a = simulate(ROBUST, duration=5.0, disturbance="nominal").signals
    b = simulate(C1_ROBUST, duration=5.0, disturbance="nominal").signals
    for fjm_name, c1_name in (("q_m", "x1"), ("dq_m", "x2"), ("q_l", "x3"), ("dq_l", "x4")):
        np.testing.assert_allclose(b[c1_name], a[fjm_name], rtol=0, atol=1e-9, err_msg=c1_name)
    np.testing.assert_allclose(b["x1d"], a["q_m_ref"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(b["u"], a["u"], rtol=0, atol=1e-8)
    # the estimates: a class-(1) observer passes d̂1, d̂2, the FJM's J·d̂1, I·d̂2
    p = ROBUST.params
    np.testing.assert_allclose(b["d1_hat"], a["d_m_hat"] / p.J, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b["d2_hat"], a["d_l_hat"] / p.I, rtol=0, atol=1e-9)
    assert np.abs(b["d2_hat"]).max() > 0.05  # the nominal disturbance is seen


def test_with_a_commanded_setpoint_too() -> None:
    """``reference_source: setpoint`` (docs/design.md §1.4): the commanded x3d's derivatives
    feed the same shifted feed-forward (measured: 5.7e-11 N·m in u over 5 s)."""
    from ums_control.core.commanded import ReferenceSettings, SetpointCommand

    ref = ReferenceSettings(
        source="setpoint", bandwidth=5.0, max_velocity=2.0, max_acceleration=10.0
    )
    cmds = [SetpointCommand(0.5, 0.8)]
    a = simulate(dataclasses.replace(ROBUST, reference=ref), duration=3.0, commands=cmds).signals
    b = simulate(
        dataclasses.replace(C1_ROBUST, reference=ref), duration=3.0, commands=cmds
    ).signals
    np.testing.assert_allclose(b["x3"], a["q_l"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(b["x1d"], a["q_m_ref"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(b["u"], a["u"], rtol=0, atol=1e-8)
    assert abs(b["x3d"][-1] - 0.8) < 0.05  # the setpoint was followed


def test_off_by_default_the_file_runs_as_before() -> None:
    """No key: no estimate, the paper's signals and meta (fjm_class1 ≡ FJM is tested in
    test/cli/test_systems_class1.py)."""
    assert (
        Class1Observer(CLASS1.observer, CLASS1.model, [0.0] * 4, 1e-3).disturbance_torques()
        is None
    )
    res = simulate(CLASS1, duration=0.05)
    assert "d2_hat" not in res.signals and "extension" not in res.meta


D2 = 0.5
"""A constant d2 [rad/s²] the model misses (the file's own d2 is a sine)."""


def _steady_error(compensate: bool) -> tuple[float, float]:
    """(RMS, max |e3|) over [6 s, 8 s] with d2 = D2 constant and no d1."""
    ctl = dataclasses.replace(C1_ROBUST.controller, disturbance_compensation=compensate)
    scn = dataclasses.replace(C1_ROBUST, controller=ctl, d1="0", d2=str(D2))
    s = simulate(scn, duration=8.0, disturbance="nominal").signals
    e3 = (s["x3"] - s["x3d"])[s["t"] >= 6.0]
    return float(np.sqrt(np.mean(e3**2))), float(np.abs(e3).max())


def test_a_constant_mismatched_d2_is_rejected() -> None:
    """The steady error → ~0 with the compensation and ≠ 0 without (the same extended
    observer; measured RMS 4.7e-5 against 0.033 rad)."""
    on_rms, on_max = _steady_error(True)
    off_rms, off_max = _steady_error(False)
    assert off_rms > 3e-3
    assert on_rms < 1e-2 * off_rms and on_max < 5e-4


def test_a_batch_equals_simulate_bit_for_bit() -> None:
    """class1_batch (tune --evaluate, montecarlo, sweep) with two true stiffnesses runs the
    very loop of simulate, run by run."""
    run = dataclasses.replace(C1_ROBUST.run, duration=0.6, disturbance="nominal")
    tv = list(C1_ROBUST.true_values)
    tv[3] = np.array([10.0, 8.0])
    _, sig = class1_batch(
        C1_ROBUST, run, tv, C1_ROBUST.observer, C1_ROBUST.controller, seeds=[0, 1], record=True
    )
    for j, k in enumerate((10.0, 8.0)):
        values = tuple(k if i == 3 else v for i, v in enumerate(C1_ROBUST.true_values))
        one = simulate(
            dataclasses.replace(C1_ROBUST, true_values=values), duration=0.6, disturbance="nominal"
        ).signals
        for name in ("x1", "x3", "x2_hat", "u", "x1d"):
            np.testing.assert_array_equal(sig[name][:, j], one[name], err_msg=f"{name}, K={k}")


def test_an_interval_steps_the_estimates_too() -> None:
    """advance_interval of dt is one advance; 2.5 dt three substeps that move d̂ as well."""
    a = Class1Observer(C1_ROBUST.observer, CLASS1.model, [0.0] * 4, 1e-3)
    b = Class1Observer(C1_ROBUST.observer, CLASS1.model, [0.0] * 4, 1e-3)
    a.advance(0.01, -0.02, 1.0, 0.0)
    assert b.advance_interval(0.01, -0.02, 1.0, 0.0, 1e-3) == 1
    assert (a.estimate, a.disturbance) == (b.estimate, b.disturbance)
    assert b.advance_interval(0.01, -0.02, 1.0, 1e-3, 2.5e-3) == 3
    assert b.disturbance != a.disturbance and all(v != 0.0 for v in b.disturbance)


def _variant(tmp: Path, name: str, **sections: dict[str, object]) -> Path:
    raw = yaml.safe_load((REPO / "config" / f"{name}.yaml").read_text(encoding="utf-8"))
    for sec, keys in sections.items():
        raw[f"/**/{sec}"]["ros__parameters"].update(keys)
    path = tmp / f"{name}_variant.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return path


def test_a_given_x1d_refuses_the_compensation_in_one_line(tmp_path: Path) -> None:
    """The ball and beam gives x1d in t (its f2 depends on x2): d̂2 cannot move it."""
    path = _variant(
        tmp_path,
        "ballbeam_pbsmo_pbhsmc",
        observer={"disturbance_gain": [1000.0, 1000.0]},
        controller={"disturbance_compensation": True},
    )
    with pytest.raises(ConfigError) as exc:
        load_scenario(path)
    msg = str(exc.value)
    assert "\n" not in msg and "controller.disturbance_compensation" in msg
    assert "x1d" in msg and "§9.2" in msg
    # the observer alone estimates for any file
    ok = _variant(tmp_path, "ballbeam_pbsmo_pbhsmc", observer={"disturbance_gain": [1.0, 1.0]})
    assert load_scenario(ok).scenario.observer.disturbance


@pytest.mark.parametrize(
    ("section", "key", "value", "words"),
    [
        ("observer", "disturbance_gain", [1.0], "expected 2 values"),
        ("observer", "disturbance_gain", [-1.0, 1.0], "disturbance_gain"),
        ("controller", "disturbance_rate_filter", -1.0, "disturbance_rate_filter"),
        ("controller", "disturbance_compensation", "yes", "disturbance_compensation"),
        ("controller", "disturbance_gain", [1.0, 1.0], "unknown parameter"),
    ],
)
def test_bad_keys_are_refused_in_one_line(
    tmp_path: Path, section: str, key: str, value: object, words: str
) -> None:
    path = _variant(tmp_path, "fjm_class1", **{section: {key: value}})
    with pytest.raises(ConfigError) as exc:
        load_scenario(path)
    msg = str(exc.value)
    assert "\n" not in msg and key in msg and words in msg, msg


def test_compensation_without_the_observer_is_refused() -> None:
    """Nothing to compensate with: one line, before the first sample."""
    obs = dataclasses.replace(C1_ROBUST.observer, disturbance_gain=(0.0, 0.0))
    with pytest.raises(ValueError, match="disturbance_gain > 0"):
        simulate(dataclasses.replace(C1_ROBUST, observer=obs), duration=0.01)


def test_twomass_robust_meets_the_acc_targets_at_the_benchmarks_springs() -> None:
    """config/twomass_robust.yaml (issue 24 item 6): after the unit impulse on mass 2,
    |x3| ≤ 0.1 m from ≤ 15 s on with |u| ≤ 1 N at k = 0.5, 1, 1.25, 2 — the batch's streamed
    settling time in the file's ``settling_band`` (measured 4.706–4.844 s), checked against
    the recorded x3 itself."""
    scn = load_scenario(REPO / "config" / "twomass_robust.yaml").scenario
    assert scn.targets.band == 0.1 and scn.targets.settling == 15.0
    ks = np.array([0.5, 1.0, 1.25, 2.0])
    run = dataclasses.replace(scn.run, duration=30.0, disturbance="none")
    m, sig = class1_batch(
        scn, run, [ks, 1.0, 1.0], scn.observer, scn.controller, seeds=[0, 1, 2, 3], record=True
    )
    assert np.all(m["settling_time"] <= 15.0), m["settling_time"]
    assert np.all(m["peak_effort"] <= 1.0)
    late = sig["t"] >= 15.0
    assert np.abs(sig["x3"][late]).max() <= 0.1
    outside = np.abs(sig["x3"]) > 0.1  # the streamed time is the last exit from the band
    last = np.array([np.nonzero(outside[:, j])[0][-1] + 1 for j in range(4)]) * run.dt
    np.testing.assert_allclose(m["settling_time"], last, rtol=0, atol=1e-12)


def test_check_gains_checks_the_extended_observer(tmp_path: Path) -> None:
    """check-gains on a compensating file adds the ESO's Routh and Euler checks to its
    verdict: twomass_robust passes (η1·η2 = 243000 > ℓ = 27000); ℓ above η1·η2 fails."""
    from ums_control.core.gain_analysis import check_gains

    ok = check_gains(load_scenario(REPO / "config" / "twomass_robust.yaml").scenario)
    assert ok["ok"] and ok["disturbance_observer"]["stable"]
    assert ok["disturbance_observer"]["channels"][1]["routh_margin"] == pytest.approx(216000.0)
    text = (REPO / "config" / "twomass_robust.yaml").read_text(encoding="utf-8")
    line = "    disturbance_gain: [27000.0, 27000.0]"
    assert line in text  # (a text edit: YAML dumping would unquote the effort unit "N")
    bad = tmp_path / "eso_too_fast.yaml"
    bad.write_text(
        text.replace(line, "    disturbance_gain: [27000.0, 300000.0]"), encoding="utf-8"
    )
    report = check_gains(load_scenario(bad).scenario)
    assert not report["disturbance_observer"]["stable"] and not report["ok"]
    assert report["sliding_dynamics"]["stable"]  # only the observer fails
    # (s + 2500)³ is Hurwitz, but its Euler step at dt = 1 ms is not (1 − 2.5 = −1.5)
    w = 2500.0
    fast = text.replace(line, f"    disturbance_gain: [27000.0, {w**3:.1f}]").replace(
        "    eta: [90.0, 2700.0, 90.0, 2700.0]",
        f"    eta: [90.0, 2700.0, {3 * w:.1f}, {3 * w * w:.1f}]",
    )
    assert fast.count(f"{w**3:.1f}") == 1 and fast.count(f"{3 * w:.1f}") == 1
    bad.write_text(fast, encoding="utf-8")
    report = check_gains(load_scenario(bad).scenario)
    ch = report["disturbance_observer"]["channels"][1]
    assert ch["routh_margin"] > 0.0 and ch["radius"] == pytest.approx(1.5, rel=1e-4)
    assert not report["ok"]
    off = check_gains(load_scenario(REPO / "config" / "twomass_pbsmo_pbhsmc.yaml").scenario)
    assert "disturbance_observer" not in off  # the paper's files: the report as before
