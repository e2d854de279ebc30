"""Tuning targets and scores: what ``ums-control tune`` measures a candidate's runs against.

* the targets (:class:`FJMTargets` — the FJM's, and a class-(1) file's own
  ``system.targets``; :class:`USVTargets`);
* the score (:func:`fjm_ratios`, :func:`usv_ratios`, :func:`worst_case`): the worst case
  over the conditions of the largest *target ratio* — e.g. max(t_s/1.5 s, OS/0.5 %,
  peak|u|/25 N·m) for the FJM. Every target is met iff the score is ≤ 1; below 1 it is
  the margin left on the constraint that binds in the worst condition;
* the chattering preference (:func:`chatter_penalty`).

The search space and conditions are :mod:`ums_control.core.tuning`'s, the checks before a
candidate is simulated :mod:`ums_control.core.tuning_checks`'.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from .metrics import SETTLING_BAND
from .streaming import link_extremes

Array = npt.NDArray[np.float64]

DIVERGED = 1e6
"""Target ratio of a run whose metrics are not finite (and the most any ratio counts)."""

FJM_TARGET_NAMES: tuple[str, ...] = ("settling", "overshoot", "peak_effort")
"""The target ratios of the FJM (:func:`fjm_ratios`)."""
USV_TARGET_NAMES: tuple[str, ...] = ("position", "tau_u", "tau_r")
"""The target ratios of the USV (:func:`usv_ratios`)."""


CHATTER_RATE = 40.0
"""Soft bound on the FJM's torque chattering, TV(u) over t ≥ 5 s per second [N·m/s]
(the paper's tanh PBHSMC: 1052 N·m over 25 s)."""


@dataclass(frozen=True)
class FJMTargets:
    """Targets in every condition: settling (2 % band) [s], overshoot [%], peak |u| [N·m].

    The FJM's (the defaults), and those a class-(1) file states in ``system.targets``
    (docs/design.md §9 "Tuning targets"; peak |u| and the TV rate in its effort unit).
    ``effort_tv_rate`` [effort unit/s] is not a target but the rate above which
    :func:`chatter_penalty` adds its preference.
    """

    settling: float = 1.5
    overshoot: float = 0.5
    peak_effort: float = 25.0
    effort_tv_rate: float = CHATTER_RATE
    band: float = 0.0
    """Settling band half-width [x3 unit] a class-(1) file states (``settling_band``); 0:
    2 % of max|x3d| (or of |x3(0)| for a regulation), the FJM's rule."""


@dataclass(frozen=True)
class USVTargets:
    """USV targets: final position error [m], peak |τu| [N], peak |τr| [N·m], ρ rate [Hz]."""

    position: float = 0.1
    tau_u: float = 1000.0
    tau_r: float = 500.0
    odometry_rate: float = 50.0
    horizon_margin: float = 2.0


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


CHATTER_WEIGHT = 0.1
"""Score added per CHATTER_RATE of chattering above it (a preference, not a target)."""


def chatter_penalty(
    metrics: Mapping[str, Array], duration: float, limit: float = CHATTER_RATE
) -> float:
    """CHATTER_WEIGHT·max(0, rate/limit − 1) for the worst run's TV rate (FJM: ``limit`` =
    CHATTER_RATE; a class-(1) file: its ``system.targets.effort_tv_rate``).

    High observer gains make the estimate, and through f(x̂) the torque, chatter; among
    candidates that meet the targets this prefers the smoother one.
    """
    tv = np.asarray(metrics["effort_tv_ss"], dtype=float)
    rate = float(np.max(np.where(np.isfinite(tv), tv, np.inf))) / max(duration - 5.0, 1e-9)
    if not math.isfinite(rate):
        return DIVERGED
    return CHATTER_WEIGHT * max(0.0, rate / limit - 1.0)


def worst_case(ratios: Mapping[str, Array]) -> tuple[float, str, int]:
    """(score, binding target, run index): the largest ratio over every target and run."""
    best = (-math.inf, "", -1)
    for name, r in ratios.items():
        i = int(np.argmax(r))
        if float(r[i]) > best[0]:
            best = (float(r[i]), name, i)
    return best
