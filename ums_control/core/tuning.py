"""Robust gain tuning: search space, conditions, design.md §5 constraints, worst-case objective.

The numerics of ``ums-control tune`` (the CMA-ES loop and its tasks live in
:mod:`ums_control.studies.tune`):

* a :class:`GainSpace` of controller and observer gains searched in log coordinates
  between bounds (each gain rounded to 4 significant digits before it is evaluated, so a
  gain set written to a parameter file reproduces the evaluated one exactly);
* the :class:`Condition` s every candidate is evaluated on at once — FJM
  (:func:`fjm_conditions`): no disturbance, the nominal disturbance, and the *plant's*
  K, m, J at ×0.8 and ×1.2 while observer and controller keep the nominal model; USV
  (:func:`usv_conditions`): the uniform disturbance over seeds;
* constraints checked before a candidate is simulated (:func:`fjm_constraints`,
  :func:`usv_constraints`, from :mod:`ums_control.core.gain_analysis`): FJM — the linearised
  sliding dynamics stable with decay rate ≥ 0.2 1/s (a > b is its Routh condition), the
  discrete boundary layer monotone (ρ = α(k1 + k2)·dt/φ < 1) and the observer SPR
  (Lemma 3); USV — ρ < 1 for both surfaces at the odometry rate (50 Hz) and the
  singular horizon z1 = β/α at least twice as far as the reference goes; on request
  (``tune --prune-first-command``), for both, the first command within the effort targets
  (:func:`first_fjm_command`, :func:`first_usv_wrench`: it is the same in every
  condition, so a candidate whose first command exceeds a peak target cannot meet it;
  off by default, because the worst-ratio objective may prefer a candidate that misses
  the effort target by less than another misses the rest). A candidate that fails them is
  not simulated; its score is :data:`PRUNED` plus its violation, so the
  search still moves towards the admissible region;
* the score (:func:`fjm_ratios`, :func:`usv_ratios`, :func:`worst_case`): the worst case
  over the conditions of the largest *target ratio* — e.g. max(t_s/1.5 s, OS/0.5 %,
  peak|u|/25 N·m) for the FJM. Every target is met iff the score is ≤ 1; below 1 it is
  the margin left on the constraint that binds in the worst condition.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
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
from .metrics import SETTLING_BAND
from .montecarlo import RunSpec
from .observers import ObserverGains
from .scenario import FJMScenario, Scenario, USVScenario
from .streaming import link_extremes
from .usv import USVControllerGains, usv_control

Array = npt.NDArray[np.float64]

PRUNED = 1e12
"""Score of a candidate the docs/design.md §5 constraints reject, before its violation is added
(above any simulated score, even of a diverged run, so CMA-ES leaves that region)."""

DIVERGED = 1e6
"""Target ratio of a run whose metrics are not finite (and the most any ratio counts)."""

HARD_MISSED = 1e9
"""Score of a simulated candidate that misses a hard target (``tune --hard``), before its
worst hard ratio is added: above any score that meets them, below :data:`PRUNED`."""

FJM_TARGET_NAMES: tuple[str, ...] = ("settling", "overshoot", "peak_effort")
"""The target ratios of the FJM (:func:`fjm_ratios`)."""
USV_TARGET_NAMES: tuple[str, ...] = ("position", "tau_u", "tau_r")
"""The target ratios of the USV (:func:`usv_ratios`)."""

DIGITS = 4
"""Significant digits of an evaluated (and written) gain."""


@dataclass(frozen=True)
class FJMTargets:
    """FJM targets in every condition: settling (2 % band) [s], overshoot [%], peak |u| [N·m]."""

    settling: float = 1.5
    overshoot: float = 0.5
    peak_effort: float = 25.0


@dataclass(frozen=True)
class USVTargets:
    """USV targets: final position error [m], peak |τu| [N], peak |τr| [N·m], ρ rate [Hz]."""

    position: float = 0.1
    tau_u: float = 1000.0
    tau_r: float = 500.0
    odometry_rate: float = 50.0
    horizon_margin: float = 2.0


@dataclass(frozen=True)
class Condition:
    """One condition a candidate must meet its targets in.

    Attributes
    ----------
    name : str
    disturbance : {"none", "nominal", "uniform"}
    plant : tuple of (str, float)
        Plant parameters scaled by a factor (a model error; observer and controller keep
        the nominal model).
    seeds : tuple of int
        Disturbance seeds (one run each).
    """

    name: str
    disturbance: str
    plant: tuple[tuple[str, float], ...] = ()
    seeds: tuple[int, ...] = (0,)


def fjm_conditions(error: float = 0.2) -> tuple[Condition, ...]:
    """No disturbance, nominal disturbance, plant K, m, J at ×(1 ∓ error)."""
    out = [Condition("no disturbance", "none"), Condition("nominal disturbance", "nominal")]
    for name in ("K", "m", "J"):
        for f in (1.0 - error, 1.0 + error):
            out.append(Condition(f"plant {name} x{f:g}", "none", ((name, f),)))
    return tuple(out)


def usv_conditions(seeds: Sequence[int] = range(100)) -> tuple[Condition, ...]:
    """The uniform disturbance over ``seeds`` (one condition, one run per seed)."""
    s = tuple(int(x) for x in seeds)
    return (Condition(f"uniform disturbance, seeds {s[0]}-{s[-1]}", "uniform", (), s),)


def condition_runs(scenario: Scenario, cond: Condition, **gains: Any) -> list[RunSpec]:
    """The runs of ``cond`` for one candidate (``controller=``, ``observer=``)."""
    plant = condition_params(scenario.params, cond)
    return [RunSpec(seed=s, plant=plant if cond.plant else None, **gains) for s in cond.seeds]


def condition_params(params: Any, cond: Condition) -> Any:
    """The plant parameters of ``cond``: ``params`` with its scaled fields scaled."""
    return dataclasses.replace(params, **{k: getattr(params, k) * f for k, f in cond.plant})


# --------------------------------------------------------------------------- space


@dataclass(frozen=True)
class Gain:
    """One searched gain: ``node`` field (element ``index``) between ``low`` and ``high``."""

    node: str
    field: str
    index: int | None
    low: float
    high: float

    @property
    def key(self) -> str:
        """Its --vary style name, e.g. ``controller.lambda[0]``."""
        name = "lambda" if self.field == "lam" else self.field
        return f"{self.node}.{name}" + ("" if self.index is None else f"[{self.index}]")


def _g(node: str, spec: str, low: float, high: float) -> Gain:
    field, _, idx = spec.partition("[")
    return Gain(node, field, int(idx.rstrip("]")) if idx else None, low, high)


FJM_SPACE: tuple[Gain, ...] = (
    _g("controller", "c[0]", 0.1, 50.0),
    _g("controller", "c[1]", 0.1, 50.0),
    _g("controller", "lam[0]", 0.01, 10.0),
    _g("controller", "lam[1]", 0.01, 10.0),
    _g("controller", "alpha", 0.1, 20.0),
    _g("controller", "beta", 0.1, 20.0),
    _g("controller", "k1", 0.01, 100.0),
    _g("controller", "phi", 0.01, 2.0),
    _g("observer", "eta[0]", 0.05, 500.0),
    _g("observer", "eta[1]", 0.05, 5000.0),
    _g("observer", "eta[2]", 0.05, 500.0),
    _g("observer", "eta[3]", 0.05, 5000.0),
    _g("observer", "mu[0]", 0.01, 100.0),
    _g("observer", "mu[1]", 0.01, 1000.0),
    _g("observer", "mu[2]", 0.01, 100.0),
    _g("observer", "mu[3]", 0.01, 1000.0),
    _g("observer", "w_bar[0]", 0.05, 20.0),
    _g("observer", "w_bar[1]", 0.05, 20.0),
)
"""FJM search space: PBHSMC c, λ, α, β, k1, φ (k2 kept: only k1 + k2 enters Eq. 43) and
PBSMO η, μ, w̄ (γ kept: only w̄ + γ enters Eqs. 23-24)."""

USV_SPACE: tuple[Gain, ...] = (
    _g("controller", "c[0]", 0.01, 1000.0),
    _g("controller", "c[1]", 0.01, 1000.0),
    _g("controller", "c[2]", 0.01, 1000.0),
    _g("controller", "lam[0]", 0.01, 20.0),
    _g("controller", "lam[1]", 0.01, 20.0),
    _g("controller", "lam[2]", 0.01, 20.0),
    _g("controller", "alpha", 1e-5, 1.0),
    _g("controller", "beta", 0.1, 1000.0),
    _g("controller", "k1", 1e-4, 10.0),
    _g("controller", "k2", 0.01, 50.0),
    _g("controller", "k3", 1e-4, 10.0),
    _g("controller", "k4", 0.01, 50.0),
    _g("controller", "phi", 0.01, 2.0),
)
"""USV search space: every gain of Eqs. 54-61 and φ."""


def round_gain(v: float, digits: int = DIGITS) -> float:
    """``v`` to ``digits`` significant digits (what a parameter file holds)."""
    return float(f"{v:.{digits}g}")


def _set(obj: Any, gain: Gain, value: float) -> Any:
    if gain.index is None:
        return dataclasses.replace(obj, **{gain.field: value})
    vals = list(getattr(obj, gain.field))
    vals[gain.index] = value
    return dataclasses.replace(obj, **{gain.field: tuple(vals)})


def _get(obj: Any, gain: Gain) -> float:
    v = getattr(obj, gain.field)
    return float(v if gain.index is None else v[gain.index])


def _start_sign(scenario: Scenario, gain: Gain) -> float:
    """−1 where the scenario's own value of ``gain`` is negative, else +1.

    The search runs over the magnitude (log coordinates, bounds on |value|) and keeps the
    start point's sign: a class-(1) system whose coupling κ = ∂f2/∂x1 is negative needs
    β < 0 (docs/design.md §9, the ball and beam), every other gain is positive.
    """
    node: Any = scenario.controller if gain.node == "controller" else scenario.observer  # type: ignore[union-attr]
    return -1.0 if _get(node, gain) < 0.0 else 1.0


def decode(
    scenario: Scenario, space: Sequence[Gain], x: npt.ArrayLike
) -> tuple[Any, ObserverGains | None]:
    """(controller, observer) gains of the log-coordinate vector ``x`` (rounded), each with
    the sign of the scenario's own value (:func:`_start_sign`)."""
    xs = np.asarray(x, dtype=float)
    ctl: Any = scenario.controller
    obs = getattr(scenario, "observer", None)  # the USV has none
    for g, xi in zip(space, xs):
        v = round_gain(math.exp(min(max(float(xi), math.log(g.low)), math.log(g.high))))
        v *= _start_sign(scenario, g)
        if g.node == "controller":
            ctl = _set(ctl, g, v)
        else:
            obs = _set(obs, g, v)
    return ctl, obs


def encode(scenario: Scenario, space: Sequence[Gain]) -> Array:
    """The scenario's gains as a log-coordinate vector of their magnitudes (clipped to the
    bounds; :func:`decode` gives the signs back)."""
    out = []
    for g in space:
        node: Any = scenario.controller if g.node == "controller" else scenario.observer  # type: ignore[union-attr]
        out.append(math.log(min(max(abs(_get(node, g)), g.low), g.high)))
    return np.asarray(out)


def bounds(space: Sequence[Gain]) -> tuple[list[float], list[float]]:
    """Lower and upper bounds in log coordinates."""
    return [math.log(g.low) for g in space], [math.log(g.high) for g in space]


def gains_dict(space: Sequence[Gain], ctl: Any, obs: Any) -> dict[str, float]:
    """{key: value} of the searched gains."""
    return {g.key: _get(ctl if g.node == "controller" else obs, g) for g in space}


# --------------------------------------------------------------------------- constraints


def fjm_constraints(
    scenario: FJMScenario,
    ctl: FJMControllerGains,
    obs: ObserverGains,
    targets: FJMTargets = FJMTargets(),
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
        ctl, obs, float(scenario.run.dt), sd, u0, targets, first_command, effort_unit="N m"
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
    targets: USVTargets = USVTargets(),
    first_command: bool = False,
) -> dict[str, Any]:
    """ρ < 1 at the odometry rate for S1 and S2; β/α ≥ margin × the reference's reach;
    with ``first_command``, the first wrench within the peak targets. Returns what
    :func:`fjm_constraints` does, with the vessel's numbers."""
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


# --------------------------------------------------------------------------- scores


def _ratio(v: Any, limit: float) -> Array:
    a = np.asarray(v, dtype=float)
    out: Array = np.where(np.isfinite(a), np.minimum(a / limit, DIVERGED), DIVERGED)
    return out


@functools.lru_cache(maxsize=16)
def _band(duration: float, dt: float) -> float:
    return SETTLING_BAND * link_extremes(int(round(duration / dt)), dt)[2]


def fjm_ratios(
    metrics: Mapping[str, Array],
    duration: float,
    dt: float,
    targets: FJMTargets = FJMTargets(),
    band: float | None = None,
) -> dict[str, Array]:
    """Target ratios per run: settling, overshoot, peak |u| (≤ 1: met).

    A run that does not settle counts T·max(1, max|e3|/band)/t_target (band = 2 % of
    max|x3d|, as the settling time's; the e3 part only grades unsettled runs among
    themselves). ``band`` [rad] defaults to the FJM reference's; a class-(1) file gives
    its own (:func:`ums_control.core.class1_tuning.class1_band`).
    """
    if band is None:
        band = _band(float(duration), float(dt))
    ts = np.asarray(metrics["settling_time"], dtype=float)
    e3 = np.asarray(metrics["e3_max"], dtype=float)
    grade = duration * np.maximum(1.0, np.where(np.isfinite(e3), e3 / band, DIVERGED))
    ts_eff = np.where(np.isfinite(ts), ts, grade)
    return {
        "settling": np.minimum(ts_eff / targets.settling, DIVERGED),
        "overshoot": _ratio(metrics["overshoot_pct"], targets.overshoot),
        "peak_effort": _ratio(metrics["peak_effort"], targets.peak_effort),
    }


def usv_ratios(
    metrics: Mapping[str, Array], targets: USVTargets = USVTargets()
) -> dict[str, Array]:
    """Target ratios per run: final position error, peak |τu|, peak |τr| (≤ 1: met)."""
    return {
        "position": _ratio(metrics["position_error_final"], targets.position),
        "tau_u": _ratio(metrics["peak_tau_u"], targets.tau_u),
        "tau_r": _ratio(metrics["peak_tau_r"], targets.tau_r),
    }


CHATTER_RATE = 40.0
"""Soft bound on the FJM's torque chattering, TV(u) over t ≥ 5 s per second [N·m/s]
(the paper's tanh PBHSMC: 1052 N·m over 25 s)."""

CHATTER_WEIGHT = 0.1
"""Score added per CHATTER_RATE of chattering above it (a preference, not a target)."""


def chatter_penalty(metrics: Mapping[str, Array], duration: float) -> float:
    """CHATTER_WEIGHT·max(0, rate/CHATTER_RATE − 1) for the worst run's TV rate (FJM).

    High observer gains make the estimate, and through f(x̂) the torque, chatter; among
    candidates that meet the targets this prefers the smoother one.
    """
    tv = np.asarray(metrics["effort_tv_ss"], dtype=float)
    rate = float(np.max(np.where(np.isfinite(tv), tv, np.inf))) / max(duration - 5.0, 1e-9)
    if not math.isfinite(rate):
        return DIVERGED
    return CHATTER_WEIGHT * max(0.0, rate / CHATTER_RATE - 1.0)


def worst_case(ratios: Mapping[str, Array]) -> tuple[float, str, int]:
    """(score, binding target, run index): the largest ratio over every target and run."""
    best = (-math.inf, "", -1)
    for name, r in ratios.items():
        i = int(np.argmax(r))
        if float(r[i]) > best[0]:
            best = (float(r[i]), name, i)
    return best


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
