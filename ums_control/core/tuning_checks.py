"""Checks of a candidate before it is simulated (docs/design.md §5); lower bounds on its effort.

:func:`fjm_constraints`, :func:`usv_constraints` (from :mod:`ums_control.core.gain_analysis`):
FJM — the linearised sliding dynamics stable with decay rate ≥ 0.2 1/s (a > b is its Routh
condition), the discrete boundary layer monotone (ρ = α(k1 + k2)·dt/φ < 1) and the observer
SPR (Lemma 3); USV — ρ < 1 for both surfaces at the odometry rate (50 Hz) and the singular
horizon z1 = β/α at least twice as far as the reference goes; on request (``tune
--prune-first-command``), for both, the first command within the effort targets
(:func:`first_fjm_command`, :func:`first_usv_wrench`). :func:`feedforward_peak`: the torque
the FJM's reference itself demands.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from .controllers import FJMControllerGains, fjm_control
from .fjm import FJMParams, f1, reference
from .gain_analysis import (
    SLOW_DECAY_RATE,
    boundary_layer,
    sliding_dynamics,
    spr_analysis,
    usv_boundary_layer,
)
from .observers import ObserverGains
from .scenario import FJMScenario, USVScenario
from .tuning_targets import FJMTargets, USVTargets
from .usv import USVControllerGains, usv_control

Array = npt.NDArray[np.float64]


def fjm_constraints(
    scenario: FJMScenario,
    ctl: FJMControllerGains,
    obs: ObserverGains,
    targets: FJMTargets | None = None,
    first_command: bool = False,
) -> dict[str, Any]:
    """docs/design.md §5 checks of a candidate: SPR, sliding dynamics, boundary layer, and, with
    ``first_command``, its first command within the peak target (module doc).

    Returns ``passed``, ``violation`` (0 iff passed; the sum of the relative amounts by
    which each check fails), ``failed`` (the names of the checks that fail) and the
    checked numbers.
    """
    sd = sliding_dynamics(dataclasses.replace(scenario, controller=ctl), samples=401)
    u0 = first_fjm_command(scenario, ctl)
    return candidate_checks(
        ctl,
        obs,
        float(scenario.run.dt),
        sd,
        u0,
        targets or FJMTargets(),
        first_command,
        effort_unit="N m",
    )


def candidate_checks(
    ctl: FJMControllerGains,
    obs: ObserverGains,
    dt: float,
    sliding: Mapping[str, Any],
    first_u: float,
    targets: FJMTargets,
    first_command: bool,
    effort_unit: str = "",
) -> dict[str, Any]:
    """The checks of :func:`fjm_constraints` given a candidate's sliding dynamics
    (``slowest_decay_rate``, ``a``, ``b``) and its first command [``effort_unit``]: the same
    for the FJM and for a system of class (1) (:mod:`~ums_control.core.class1_tuning`)."""
    bl = boundary_layer(ctl, dt)
    spr = spr_analysis(obs, dt=dt)
    mu = [float(v) for v in obs.mu]
    v_spr = sum(max(0.0, -m) / mu[i] for i, m in zip((1, 3), spr["margins"]))
    v_bl = max(0.0, bl["ratio"] - 1.0 + 1e-9)
    decay = float(sliding["slowest_decay_rate"])
    v_sd = max(0.0, SLOW_DECAY_RATE - decay) / SLOW_DECAY_RATE
    u0 = float(first_u)
    v_u0 = max(0.0, abs(u0) - targets.peak_effort) / targets.peak_effort if first_command else 0.0
    violation = v_spr + v_bl + v_sd + v_u0
    unit = f" {effort_unit}" if effort_unit else ""
    failed = [
        name
        for name, v in (
            ("observer SPR (Lemma 3)", v_spr),
            ("boundary layer rho < 1", v_bl),
            (f"sliding dynamics decay >= {SLOW_DECAY_RATE:g} 1/s", v_sd),
            (f"first command <= {targets.peak_effort:g}{unit}", v_u0),
        )
        if v > 0.0
    ]
    return {
        "passed": violation == 0.0,
        "violation": violation,
        "failed": failed,
        "first_command": u0,
        "spr_margins": [float(m) for m in spr["margins"]],
        "boundary_ratio": float(bl["ratio"]),
        "slowest_decay_rate": decay,
        "a": float(sliding["a"]),
        "b": float(sliding["b"]),
    }


def usv_constraints(
    scenario: USVScenario,
    ctl: USVControllerGains,
    targets: USVTargets | None = None,
    first_command: bool = False,
) -> dict[str, Any]:
    """ρ < 1 at the odometry rate for S1 and S2; β/α ≥ margin × the reference's reach;
    with ``first_command``, the first wrench within the peak targets. Returns what
    :func:`fjm_constraints` does, with the vessel's numbers."""
    targets = targets or USVTargets()
    bl = usv_boundary_layer(ctl, 1.0 / targets.odometry_rate)
    r1, r2 = bl["ratios"]["S1"], bl["ratios"]["S2"]
    z1_reach = abs(scenario.initial_state[0]) + float(
        scenario.path.z_reference(scenario.run.duration)[0]
    )
    horizon = float(ctl.beta) / float(ctl.alpha)
    need = targets.horizon_margin * z1_reach
    v_layer = max(0.0, r1 - 1.0 + 1e-9) + max(0.0, r2 - 1.0 + 1e-9)
    v_horizon = max(0.0, need - horizon) / need
    violation = v_layer + v_horizon
    tau_u0, tau_r0 = first_usv_wrench(scenario, ctl)
    v_wrench = 0.0
    if first_command:
        v_wrench += max(0.0, abs(tau_u0) - targets.tau_u) / targets.tau_u
        v_wrench += max(0.0, abs(tau_r0) - targets.tau_r) / targets.tau_r
    violation += v_wrench
    failed = [
        name
        for name, v in (
            (f"boundary layers rho < 1 at {targets.odometry_rate:g} Hz", v_layer),
            ("singular horizon beta/alpha", v_horizon),
            ("first wrench within the peak targets", v_wrench),
        )
        if v > 0.0
    ]
    return {
        "passed": violation == 0.0,
        "violation": violation,
        "failed": failed,
        "first_wrench": [tau_u0, tau_r0],
        "boundary_ratios_at_odometry_rate": [r1, r2],
        "singular_z1": horizon,
        "required_singular_z1": need,
    }


def first_fjm_command(scenario: FJMScenario, ctl: FJMControllerGains) -> float:
    """u_0 [N·m]: Eq. 43 at t = 0 on the initial estimate (the same in every condition).

    The controller sees only x̂(0) and the reference at t = 0, neither of which a plant
    condition changes, so |u_0| is a lower bound on the peak |u| of every run of the
    candidate: a candidate with |u_0| above the target cannot meet it anywhere. (For
    fjm_tuned as of 2026-12-16, u_0 = J·(2.837·c1λ1 + (β/α)·c2λ2 + k1 + k2) = 168 N·m, its
    peak: with x̂(0) = 0, e2(0) = −x2d(0) = −2.837 rad/s and e4(0) = −1 rad/s.)
    """
    x1, x2, x3, x4 = (float(v) for v in scenario.initial_estimate)
    return float(fjm_control((x1, x2, x3, x4), 0.0, ctl, scenario.params).u)


def first_usv_wrench(scenario: USVScenario, ctl: USVControllerGains) -> tuple[float, float]:
    """(τu(0) [N], τr(0) [N·m]): Eqs. 55-61 at t = 0 on the initial state.

    The initial state is the same for every seed (the disturbance acts from t = 0 on), so
    these bound the peaks of every run from below.
    """
    s0 = tuple(float(v) for v in scenario.initial_state)
    out = usv_control(s0, 0.0, ctl, scenario.params, scenario.path)  # type: ignore[arg-type]
    return float(out.tau_u), float(out.tau_r)


def feedforward_peak(scenario: FJMScenario, duration: float) -> float:
    """max |u_ff| over [0, duration], u_ff = (ẋ2d − f1(x1d, x2d, x3d))/g [N·m].

    The torque the reference itself demands (docs/design.md §1.1): a lower bound, up to the
    tracking error, on the peak torque of any controller that tracks it (17.27 N·m over
    30 s, under the 25 N·m target).
    """
    t = np.arange(int(round(duration / scenario.run.dt)) + 1) * scenario.run.dt
    u_ff = feedforward_torque(t, scenario.params, scenario.controller.reference)
    return float(np.max(np.abs(u_ff)))


def feedforward_torque(t: npt.ArrayLike, params: FJMParams, kind: Any = "feedforward") -> Array:
    """u_ff(t) = (ẋ2d − f1(x1d, x2d, x3d))/g [N·m]: the torque that makes the reference an
    exact solution of Eq. 48 on a plant with ``params`` (docs/design.md §1.1)."""
    r = reference(np.asarray(t, dtype=float), params, kind)
    u_ff = (
        np.asarray(r.x2d_dot) - np.asarray(f1(r.x1d, r.x2d, r.x3d, params))
    ) / params.input_gain
    return np.asarray(u_ff, dtype=float)
