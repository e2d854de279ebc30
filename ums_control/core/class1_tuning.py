"""Robust gain tuning of a system of class (1): its conditions, constraints and band.

``ums-control tune`` of a ``model: class1`` file searches the FJM's gains
(:data:`~ums_control.core.tuning.FJM_SPACE`: PBHSMC c, λ, α, β, k1, φ and PBSMO η, μ, w̄)
against the FJM's targets (:class:`~ums_control.core.tuning_targets.FJMTargets`: settling in
the 2 % band ≤ 1.5 s, overshoot ≤ 0.5 %, peak |u| ≤ 25 in the file's effort unit), with
what depends on the file computed from it:

* the conditions (:func:`class1_conditions`): no disturbance, the file's disturbance
  (d1, d2 as ``nominal``), and every constant of the *true plant* at ×0.8 and ×1.2
  while observer and controller keep ``system.values`` (the FJM's K, m, J conditions,
  for every constant the file declares);
* the settling band (:func:`class1_band`): 2 % of max|x3d| over the run, or of |x3(0)|
  for a regulation x3d ≡ 0 (docs/design.md §9), as the metrics use it;
* the constraints (:func:`class1_constraints`): the observer SPR (Lemma 3) and the
  discrete boundary layer (docs/design.md §5, unchanged), and the sliding dynamics
  linearised along the reference, (s + a)(s² + w) + κ·(β/α)·(s + b) = 0 with
  κ = ∂f2/∂x1 and w = −∂f2/∂x3 there (docs/design.md §9), their slowest decay rate at
  least :data:`~ums_control.core.gain_sliding.SLOW_DECAY_RATE` over 401 samples of
  [0, T]; with ``first_command`` also |u_0| within the peak target.

Gains are searched in log coordinates of their magnitude, with the sign of the file's own
value (``tuning.decode``): a file whose coupling κ is negative starts from β < 0 (the ball
and beam) and its candidates keep β < 0.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from .class1_laws import class1_control
from .class1_sim import Class1Scenario
from .controllers import FJMControllerGains
from .metrics import SETTLING_BAND
from .montecarlo import RunSpec
from .observers import ObserverGains
from .potentials import sigma_slope
from .tuning import Condition
from .tuning_checks import candidate_checks
from .tuning_targets import FJMTargets

__all__ = [
    "class1_band",
    "class1_conditions",
    "class1_constraints",
    "class1_runs",
    "impulse_regulation",
]

SAMPLES = 401
"""Samples of [0, T] at which the linearised sliding dynamics are checked."""


def class1_conditions(scenario: Class1Scenario, error: float = 0.2) -> tuple[Condition, ...]:
    """No disturbance, the file's disturbance, each true constant at ×(1 ∓ error)."""
    out = [Condition("no disturbance", "none"), Condition("nominal disturbance", "nominal")]
    for name in scenario.model.constants:
        for f in (1.0 - error, 1.0 + error):
            out.append(Condition(f"plant {name} x{f:g}", "none", ((name, f),)))
    return tuple(out)


def class1_runs(scenario: Class1Scenario, cond: Condition, **gains: Any) -> list[RunSpec]:
    """The runs of ``cond`` for one candidate: ``RunSpec.plant`` the scaled true constants."""
    plant: tuple[float, ...] | None = None
    if cond.plant:
        scale = dict(cond.plant)
        plant = tuple(
            v * scale.get(n, 1.0) for n, v in zip(scenario.model.constants, scenario.true_values)
        )
    return [RunSpec(seed=s, plant=plant, **gains) for s in cond.seeds]


@functools.lru_cache(maxsize=16)
def class1_band(scenario: Class1Scenario, duration: float) -> float:
    """The settling band over [0, ``duration``]: the file's ``settling_band`` if set, else
    2 % of max|x3d|, or of |x3(0)| for x3d ≡ 0."""
    if scenario.targets.band > 0.0:
        return float(scenario.targets.band)
    n = int(round(duration / scenario.run.dt))
    t = np.arange(n + 1) * scenario.run.dt
    amp = float(np.max(np.abs(scenario.model.reference(t).x3d)))
    if amp == 0.0:
        amp = abs(float(scenario.initial_state[2]))
    return SETTLING_BAND * amp


def impulse_regulation(scenario: Class1Scenario) -> bool:
    """x3d ≡ 0 from x3(0) = 0 with a ``settling_band`` (an impulse response, the ACC
    benchmark's): its overshoot (relative to |x3(0)|) is undefined and not scored."""
    if scenario.targets.band <= 0.0 or float(scenario.initial_state[2]) != 0.0:
        return False
    t = np.arange(int(round(scenario.run.duration / scenario.run.dt)) + 1) * scenario.run.dt
    return not bool(np.any(scenario.model.reference(t).x3d))


def class1_constraints(
    scenario: Class1Scenario,
    ctl: FJMControllerGains,
    obs: ObserverGains,
    targets: FJMTargets | None = None,
    first_command: bool = False,
) -> dict[str, Any]:
    """The module doc's checks of a candidate; the keys of ``tuning_checks.fjm_constraints``."""
    targets = targets or FJMTargets()
    x1, x2, x3, x4 = (float(v) for v in scenario.initial_estimate)
    u0 = float(class1_control((x1, x2, x3, x4), 0.0, ctl, scenario.model).u)
    sd = sliding_decay(scenario, ctl)
    return candidate_checks(ctl, obs, float(scenario.run.dt), sd, u0, targets, first_command)


def sliding_decay(scenario: Class1Scenario, ctl: FJMControllerGains) -> dict[str, float]:
    """a, b and the slowest decay rate of the sliding dynamics along the reference.

    min over t of −max Re of the roots of (s + a)(s² + w) + κ r (s + b), r = β/α
    (docs/design.md §9), at :data:`SAMPLES` times of [0, T].
    """
    kind = ctl.effective_sigma
    c1, c2 = (float(v) for v in ctl.c)
    l1, l2 = (float(v) for v in ctl.lam)
    a = float(sigma_slope(0.0, c1, l1, kind))
    b = float(sigma_slope(0.0, c2, l2, kind))
    r = float(ctl.beta) / float(ctl.alpha)
    t = np.linspace(0.0, float(scenario.run.duration), SAMPLES)
    kappa, w = (np.asarray(v, dtype=float) for v in scenario.model.linearisation(t))
    decay = np.inf
    for k, ww in zip(kappa.tolist(), w.tolist()):
        # s³ + a s² + (w + κr) s + (a w + κ r b)
        roots = np.roots([1.0, a, ww + k * r, a * ww + k * r * b])
        decay = min(decay, float(-np.max(roots.real)))
    return {"a": a, "b": b, "slowest_decay_rate": decay}
