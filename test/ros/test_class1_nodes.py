"""``model: class1`` through the plant, observer and controller processes (design: issue 27).

* ``ums-control run`` of a class-(1) file in lock-step records a bag whose samples equal
  ``simulate`` of the same file BIT FOR BIT (x, x̂, u, S, x1d, x3d), as the FJM's do
  (``test_ros_nodes.py::test_lockstep_processes_equal_offline``), on a file whose joints
  are renamed, whose true plant differs from the nominal model and with the file's
  disturbance expressions d1, d2: a node that ran the FJM's laws, ignored a value of the
  file or the joint names fails;
* a short real-time run closes the loop: every sample recorded, everything finite, and the
  link's tracking error over its second half within 7x of the offline run's (measured
  1.1x to 3.8x; a loop that does not track: 11x to 15x).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import yaml
from _repo import REPO

from ums_control.bag import read_messages, topic_counts
from ums_control.config import load_scenario
from ums_control.core.simulate import simulate

pytestmark = [
    pytest.mark.ros,
    pytest.mark.skipif(importlib.util.find_spec("rclpy") is None, reason="rclpy not installed"),
]

FILE = REPO / "config" / "fjm_class1.yaml"


ROBUST_KEYS = ("eta", "mu", "r_amplitude", "disturbance_gain"), (
    "sigma", "c", "alpha", "beta", "k1", "k2", "phi", "effort_limit",
    "disturbance_compensation", "disturbance_rate_filter",
)  # fmt: skip
"""The observer and controller keys ``fjm_robust.yaml`` sets (the disturbance observer and
its compensation, extension, docs/design.md §9.2)."""


def cartpole_file(tmp: Path, robust: bool = False) -> Path:
    """``fjm_class1.yaml`` with joints ``cart, pole``, a stiffer true spring (K = 11, the
    model keeps 10) and the file's nominal disturbance; ``robust``: with the observer and
    controller keys of ``fjm_robust.yaml`` (the extension on)."""
    raw = yaml.safe_load(FILE.read_text(encoding="utf-8"))
    plant = raw["/**/plant"]["ros__parameters"]
    plant["joint_names"] = ["cart", "pole"]
    plant["true_values"] = [1.0, 2.0, 2.0, 11.0, 0.5, 0.5, 9.81]
    plant["disturbance"] = "nominal"
    if robust:
        src = yaml.safe_load((REPO / "config" / "fjm_robust.yaml").read_text(encoding="utf-8"))
        for section, keys in zip(("observer", "controller"), ROBUST_KEYS):
            dst = raw[f"/**/{section}"]["ros__parameters"]
            dst.update({k: src[f"/**/{section}"]["ros__parameters"][k] for k in keys})
    path = tmp / f"cartpole_class1{'_robust' if robust else ''}.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("robust", "fuse"),
    [(False, False), (True, False), (True, True)],
    ids=["paper", "disturbance_observer", "disturbance_observer_fused"],
)
def test_lockstep_class1_run_equals_offline_bit_for_bit(
    tmp_path: Path, robust: bool, fuse: bool
) -> None:
    """``disturbance_observer``: (d̂1, d̂2) travel in the estimate's effort to the
    controller node, whose compensating law keeps d̂2's rate (extension, docs/design.md
    §9.2); a node that dropped them: u differs from sample 52 on (the clamp's end).
    ``fused``: observer and controller in one process (``run --fuse``), the estimate
    handed over by a call."""
    from ums_control.bag.signals import signals_from_bag
    from ums_control.system.launcher import run_system

    path = cartpole_file(tmp_path, robust)
    bag = tmp_path / "class1"
    res = run_system(
        str(path),
        mode="lockstep",
        duration=2.0,
        bag=bag,
        progress=False,
        work_parent=tmp_path,
        fuse=fuse,
    )
    assert res.exit_code == 0, res.message
    run = signals_from_bag(bag)
    off = simulate(load_scenario(path).scenario, duration=2.0)
    assert run.model == off.model == "class1"
    assert len(off.signals["t"]) == 2001
    extension = {"d1_hat", "d2_hat"} if robust else set()
    assert set(off.signals) - set(run.signals) == extension  # offline-only records
    for k, v in off.signals.items():
        if k not in extension:
            np.testing.assert_array_equal(run.signals[k], v, err_msg=k)
    assert not run.meta["incomplete"]
    # the file's labels travel with the bag (reports and figures use them)
    assert run.meta["system"] == "fjm" and run.meta["effort_unit"] == "N m"
    assert run.meta["state_units"] == ["rad", "rad/s", "rad", "rad/s"]
    # the plant published the file's joints; a class-(1) plant draws no markers
    msg = next(iter(read_messages(bag, ["/joint_states"]))).decode()
    assert list(msg.name) == ["cart", "pole"]
    assert "/visualization/markers" not in topic_counts(bag)


RT_DURATION = 4.0
"""Length [s] of the real-time run."""
RT_WINDOW = 2.0
"""Start [s] of the window whose link tracking error is compared with the offline run's."""
RT_FACTOR = 7.0
"""Largest ratio of the real-time run's e3 RMS over [RT_WINDOW, RT_DURATION] to the
offline run's, about the geometric middle of what a tracking loop and a broken one give.
Measured in real time on the shared 2 cores at a load of 8 to 11: 1.06x, 1.09x, 1.8x,
3.3x (161 command timeouts: the plant applied zero effort) and 3.8x; offline with the
effort held for m samples, as a plant receiving every m-th command: 1.33x (m = 30),
1.59x (m = 50). A loop that does not track gives 11x to 15x: the effort's sign flipped
14x, zero effort 14x, the feed-forward f̂1 − ẋ2d + (β/α)(f̂2 − ẋ4d) dropped 14x, half
the effort 15x."""
OFFLINE_TRACKING = 0.1
"""Largest e3 RMS of the offline run over the window, relative to the RMS of x3d there
(0.070: 0.0736 rad of 1.044 rad); a law that does not track (flipped, no feed-forward)
gives about 1. This anchors the bound above, which a wrong law shared by the offline run
and the nodes would otherwise move with it."""


def _window_rms(signals: dict[str, np.ndarray], model: object) -> tuple[float, float]:
    """RMS [rad] of e3 = x3 − x3d and of x3d over t ≥ :data:`RT_WINDOW` (x3d: the file's)."""
    t = np.asarray(signals["t"], dtype=float)
    sel = t >= RT_WINDOW - 1e-9
    x3d = np.asarray(model.reference(t[sel]).x3d, dtype=float)  # type: ignore[attr-defined]
    e3 = np.asarray(signals["x3"], dtype=float)[sel] - x3d
    return float(np.sqrt(np.mean(e3**2))), float(np.sqrt(np.mean(x3d**2)))


@pytest.mark.realtime  # wall-clock paced: run alone (setup.cfg)
def test_realtime_class1_run_closes_the_loop(tmp_path: Path) -> None:
    """Every sample recorded, every state and command finite, and the link tracks x3d:
    e3 RMS over [2, 4] s within :data:`RT_FACTOR` of the offline run of the same file,
    which itself tracks (:data:`OFFLINE_TRACKING`).

    Not bit for bit: the plant holds the latest command, which on a loaded machine is
    several samples old (measured at load 10 on 2 cores: 131 Hz of 1000 Hz achieved).
    """
    from ums_control.bag.signals import signals_from_bag
    from ums_control.system.launcher import run_system

    bag = tmp_path / "rt"
    res = run_system(
        str(FILE),
        mode="realtime",
        duration=RT_DURATION,
        bag=bag,
        progress=False,
        work_parent=tmp_path,
    )
    assert res.exit_code == 0, res.message
    n = int(round(RT_DURATION * 1000)) + 1
    counts = topic_counts(bag)
    assert counts["/joint_states"] == counts["/joint_states/ground_truth"] == n
    run = signals_from_bag(bag)
    scn = load_scenario(FILE).scenario
    off = simulate(scn, duration=RT_DURATION)
    assert len(run["t"]) == len(off["t"]) == n
    for key in ("x1", "x2", "x3", "x4"):
        assert np.all(np.isfinite(run[key])), key
    efforts = [
        v for m in read_messages(bag, ["/effort_controller/commands"]) for v in m.decode().data
    ]
    assert efforts and np.all(np.isfinite(efforts))
    (rt, _), (ref, size) = _window_rms(run.signals, scn.model), _window_rms(off.signals, scn.model)
    report = f"e3 RMS [{RT_WINDOW:g}, {RT_DURATION:g}] s: {rt:.4g} rad, offline {ref:.4g} rad"
    print(f"{report} ({rt / ref:.2f}x), x3d RMS {size:.4g} rad; {res.timing}")
    assert ref <= OFFLINE_TRACKING * size, f"the offline run does not track: {report}"
    assert rt <= RT_FACTOR * ref, report
