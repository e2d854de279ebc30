"""Robust gain tuning: the search space and the conditions.

The numerics of ``ums-control tune`` (the CMA-ES loop and its tasks live in
:mod:`ums_control.studies.tune`):

* a :class:`GainSpace` of controller and observer gains searched in log coordinates
  between bounds (each gain rounded to 4 significant digits before it is evaluated, so a
  gain set written to a parameter file reproduces the evaluated one exactly);
* the :class:`Condition` s every candidate is evaluated on at once — FJM
  (:func:`fjm_conditions`): no disturbance, the nominal disturbance, and the *plant's*
  K, m, J at ×0.8 and ×1.2 while observer and controller keep the nominal model; USV
  (:func:`usv_conditions`): the uniform disturbance over seeds;
* constraints checked before a candidate is simulated (:mod:`ums_control.core.tuning_checks`;
  the first command, on request, is the same in every condition, so a candidate whose first
  command exceeds a peak target cannot meet it; off by default, because the worst-ratio
  objective may prefer a candidate that misses the effort target by less than another
  misses the rest). A candidate that fails them is not simulated; its score is
  :data:`PRUNED` plus its violation, so the search still moves towards the admissible
  region;
* the targets and the score (:mod:`ums_control.core.tuning_targets`): the worst case over
  the conditions of the largest *target ratio*; ≤ 1 meets every target.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from .montecarlo import RunSpec
from .observers import ObserverGains
from .scenario import Scenario

Array = npt.NDArray[np.float64]

PRUNED = 1e12
"""Score of a candidate the docs/design.md §5 constraints reject, before its violation is added
(above any simulated score, even of a diverged run, so CMA-ES leaves that region)."""

HARD_MISSED = 1e9
"""Score of a simulated candidate that misses a hard target (``tune --hard``), before its
worst hard ratio is added: above any score that meets them, below :data:`PRUNED`."""

DIGITS = 4
"""Significant digits of an evaluated (and written) gain."""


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
