"""The least peak torque *any* input needs to meet the FJM targets on a known plant.

A bound on every controller, not a controller: for one plant (its true parameters and
disturbance known in advance) :func:`least_peak_input` searches the torque signal u(t),
held over intervals of ``hold`` seconds, of least peak |u| that brings the link from
rest (x(0) = 0, while the reference starts at 1 rad/s) into the settling band and keeps
it there:

* |x3(t_k) − x3d(t_k)| ≤ band for every sample t_k in [settle, horizon] (band = 2 % of
  max|x3d| over the 30 s run, as the settling time of docs/design.md §4 and the tuner use), and
* min x3d − 0.005·max|x3d| ≤ x3(t_k) ≤ max x3d + 0.005·max|x3d| for every sample
  (overshoot ≤ 0.5 %, docs/design.md §4).

If that least peak is below the torque target on a condition, physics does not forbid
the targets there: a signal exists that meets them, and what a controller misses is its
own. (The reverse does not hold: a controller must meet them on every condition with
one law, without knowing which plant it drives.)

Method: sequential linear programming. The link angle is linearised in the held inputs
by finite differences (one batch of the package's own :class:`~ums_control.core.plants.FJMPlant`,
one column per input), the linear programme "least z with |u_i| ≤ z and the band and
overshoot rows held to a margin" (rows every ``check_every`` samples) is solved by HiGHS
(``scipy.optimize.linprog``; scipy comes with the ``studies`` extra) inside a trust
region, and a step is kept only when the merit peak + 10⁴·excess of the simulated
signal improves. The horizon grows in stages of 3 s, each started from the input of
the one before (from rest, the feed-forward torque alone loses the link within
seconds, too far for the linearisation). The answer is a local optimum: an *upper*
bound on the least peak, and the input that attains it, checked at every sample of the
plant simulation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from .disturbances import Disturbance
from .fjm import FJMParams, link_reference
from .metrics import SETTLING_BAND, settling_time
from .plants import FJMPlant
from .streaming import link_extremes
from .tuning_checks import feedforward_torque
from .tuning_targets import FJMTargets

Array = npt.NDArray[np.float64]

MERIT_WEIGHT = 1e4
"""Weight of the constraint excess [rad] against the peak [N·m] in the merit."""


@dataclass(frozen=True)
class TrackingTargets:
    """What the input must achieve (docs/design.md §4 definitions; the defaults are the tuner's
    :class:`~ums_control.core.tuning_targets.FJMTargets`).

    Attributes
    ----------
    settle : float
        The link is in the band from this time on [s].
    overshoot_pct : float
        Overshoot bound [% of max|x3d|].
    band_fraction : float
        Band half-width as a fraction of max|x3d|.
    reference_duration : float
        The run over which max x3d, min x3d and max|x3d| are taken [s].
    """

    settle: float = FJMTargets.settling
    overshoot_pct: float = FJMTargets.overshoot
    band_fraction: float = SETTLING_BAND
    reference_duration: float = 30.0


@dataclass(frozen=True)
class LeastPeakInput:
    """The result of :func:`least_peak_input`.

    Attributes
    ----------
    peak : float
        max |u| of the input [N·m].
    inputs : ndarray, shape (n,)
        The torque held over each interval [N·m].
    hold : float
        Interval length [s].
    horizon : float
        End of the checked run [s].
    excess : float
        Largest constraint excess over every sample of the run [rad]: max of
        |e3| − band on [settle, horizon] and of the overshoot bounds' excess;
        ≤ 0 means the targets are met on the horizon.
    band : float
        Band half-width [rad].
    settling_time : float
        First sample time after the last one outside the band [s].
    overshoot_pct : float
        Overshoot over the horizon [%] (docs/design.md §4, extremes of the 30 s reference).
    iterations : int
        Linear programmes solved.
    """

    peak: float
    inputs: Array = field(repr=False)
    hold: float
    horizon: float
    excess: float
    band: float
    settling_time: float
    overshoot_pct: float
    iterations: int

    @property
    def meets_targets(self) -> bool:
        """Band and overshoot hold at every sample of the horizon."""
        return self.excess <= 0.0


def link_angles(
    params: FJMParams,
    disturbance: Disturbance,
    inputs: npt.ArrayLike,
    hold_steps: int,
    steps: int,
    dt: float,
) -> Array:
    """x3(t_k), k = 0..steps, from rest, for a batch of held input signals [rad].

    Parameters
    ----------
    params : FJMParams
        The plant's (true) parameters.
    disturbance : Disturbance
        Torques (d_m, d_l), evaluated inside the integrator.
    inputs : array_like, shape (batch, n)
        Torque held over samples [i·hold_steps, (i + 1)·hold_steps) [N·m].
    hold_steps, steps : int
        Samples per input and samples of the run.
    dt : float
        Sample period [s].

    Returns
    -------
    ndarray, shape (batch, steps + 1)
    """
    u = np.atleast_2d(np.asarray(inputs, dtype=float))
    zero = np.zeros(u.shape[0])
    plant = FJMPlant(params, disturbance, (zero, zero, zero, zero), dt)
    out = np.empty((u.shape[0], steps + 1))
    out[:, 0] = 0.0
    last = u.shape[1] - 1
    for k in range(steps):
        plant.advance(u[:, min(k // hold_steps, last)], k)
        out[:, k + 1] = plant.state[2]
    return out


def _excess(
    x3: Array, ref: Array, after: npt.NDArray[np.bool_], band: float, hi: float, lo: float
) -> float:
    worst = max(float(np.max(x3 - hi)), float(np.max(lo - x3)))
    if after.any():
        worst = max(worst, float(np.max(np.abs(x3[after] - ref[after]) - band)))
    return worst


def least_peak_input(
    params: FJMParams,
    disturbance: Disturbance,
    *,
    dt: float = 1e-3,
    horizon: float = 4.0 * math.pi,
    hold: float = 0.05,
    targets: TrackingTargets = TrackingTargets(),
    check_every: int = 10,
    margin: float = 2e-4,
    max_iterations: int = 40,
    stage: float = 3.0,
) -> LeastPeakInput:
    """Search the held torque signal of least peak that meets ``targets`` (module doc).

    Parameters
    ----------
    params : FJMParams
        The plant's true parameters (the feed-forward start uses them too).
    disturbance : Disturbance
        Known in advance, as to an open-loop input.
    dt : float
        Plant sample period [s].
    horizon : float
        End of the run [s]; the default 4π s is one period of x3d (docs/design.md §1.1).
    hold : float
        Interval over which each input value is held [s] (a multiple of ``dt``).
    targets : TrackingTargets
    check_every : int
        The programme's band and overshoot rows every this many samples.
    margin : float
        The rows hold the band and bounds tightened by this much [rad], so that the
        samples between rows hold them too.
    max_iterations : int
        Linear programmes at most, per stage.
    stage : float
        The horizon grows by this much per stage [s]; each stage starts from the input
        of the one before.

    Returns
    -------
    LeastPeakInput

    Raises
    ------
    ValueError
        ``hold`` not a positive multiple of ``dt``, or ``horizon`` not after ``settle``.
    """
    from scipy.optimize import linprog

    hold_steps = int(round(hold / dt))
    if hold_steps < 1 or not math.isclose(hold_steps * dt, hold, rel_tol=1e-9):
        raise ValueError(f"hold {hold:g} s is not a positive multiple of dt = {dt:g} s")
    if not horizon > targets.settle:
        raise ValueError(f"horizon {horizon:g} s must be after settle = {targets.settle:g} s")
    stage_steps = max(int(round(stage / dt)), int(round(targets.settle / dt)) + hold_steps)
    steps = int(round(horizon / dt))
    n = -(-steps // hold_steps)
    hi_ref, lo_ref, amp = link_extremes(int(round(targets.reference_duration / dt)), dt)
    band = targets.band_fraction * amp
    hi = hi_ref + targets.overshoot_pct / 100.0 * amp
    lo = lo_ref - targets.overshoot_pct / 100.0 * amp
    t = np.arange(steps + 1) * dt
    ref = np.asarray(link_reference(t)[0], dtype=float)
    after = t >= targets.settle - 0.5 * dt

    # start: the torque that tracks the reference exactly on this plant (docs/design.md §1.1)
    u = feedforward_torque(t[::hold_steps][:n], params).reshape(n)

    iterations = 0
    x3 = ref
    excess = math.inf
    # Stages of growing horizon: from rest, the feed-forward alone loses the link within
    # seconds (measured: 15-44 rad off by 4π s on five of the eight conditions), too far
    # for the linearisation; each stage starts from the last one's input, in band.
    ends = [min(steps, s) for s in range(stage_steps, steps + stage_steps, stage_steps)]
    for end in sorted(set(ends)):
        m_inputs = -(-end // hold_steps)
        u_stage, x3, excess, used = _sequential_lp(
            linprog,
            lambda batch, end=end: link_angles(params, disturbance, batch, hold_steps, end, dt),
            u[:m_inputs],
            ref[: end + 1],
            after[: end + 1],
            band,
            (lo, hi),
            check_every,
            margin,
            max_iterations,
        )
        u[:m_inputs] = u_stage
        iterations += used

    # design.md §4's settling time, without its T − 5 s margin (the horizon is one period, 4π s);
    # inf where the link is outside the band at the horizon.
    settled = settling_time(np.asarray(t, dtype=np.float64), x3 - ref, band, margin=0.0)
    settling = math.inf if settled is None else float(settled)
    overshoot = 100.0 * max(0.0, float(x3.max()) - hi_ref, lo_ref - float(x3.min())) / amp
    return LeastPeakInput(
        peak=float(np.max(np.abs(u))),
        inputs=u,
        hold=hold,
        horizon=steps * dt,
        excess=excess,
        band=band,
        settling_time=settling,
        overshoot_pct=overshoot,
        iterations=iterations,
    )


def _sequential_lp(
    linprog: Any,
    simulate: Any,
    u: Array,
    ref: Array,
    after: npt.NDArray[np.bool_],
    band: float,
    bounds: tuple[float, float],
    check_every: int,
    margin: float,
    max_iterations: int,
) -> tuple[Array, Array, float, int]:
    """Trust-region sequential LP of one stage: (input, x3, excess, programmes solved)."""
    lo, hi = bounds
    n = u.size
    rows = np.arange(0, ref.size, check_every)
    band_rows = rows[after[rows]]
    x3 = simulate(u[None, :])[0]
    excess = _excess(x3, ref, after, band, hi, lo)
    trust, eps = 5.0, 1e-3
    iterations = 0
    while iterations < max_iterations and trust >= 1e-3:
        iterations += 1
        jac = (simulate(u[None, :] + eps * np.eye(n)) - x3).T / eps  # (samples, n)
        blocks_a, blocks_b = [], []
        for idx, upper, lower in (
            (band_rows, ref[band_rows] + band - margin, ref[band_rows] - band + margin),
            (rows, np.full(rows.size, hi - margin), np.full(rows.size, lo + margin)),
        ):
            jr = jac[idx]
            ones = np.ones((idx.size, 1))
            blocks_a += [np.hstack([jr, 0 * ones, -ones]), np.hstack([-jr, 0 * ones, -ones])]
            blocks_b += [upper - x3[idx], x3[idx] - lower]
        eye = np.eye(n)
        col = np.ones((n, 1))
        blocks_a += [np.hstack([eye, -col, 0 * col]), np.hstack([-eye, -col, 0 * col])]
        blocks_b += [-u, u]
        cost = np.zeros(n + 2)
        cost[n], cost[n + 1] = 1.0, MERIT_WEIGHT  # peak z, slack s of the rows
        res = linprog(
            cost,
            A_ub=np.vstack(blocks_a),
            b_ub=np.concatenate(blocks_b),
            bounds=[(-trust, trust)] * n + [(0.0, None), (0.0, None)],
            method="highs",
        )
        accepted = False
        if res.status == 0 and res.x is not None:
            trial = u + res.x[:n]
            x3_trial = simulate(trial[None, :])[0]
            excess_trial = _excess(x3_trial, ref, after, band, hi, lo)
            merit = float(np.max(np.abs(u))) + MERIT_WEIGHT * max(excess, 0.0)
            merit_trial = float(np.max(np.abs(trial))) + MERIT_WEIGHT * max(excess_trial, 0.0)
            if merit_trial < merit - 1e-9:
                u, x3, excess = trial, x3_trial, excess_trial
                accepted = True
        trust = min(trust * 1.5, 20.0) if accepted else trust * 0.4
    return u, x3, excess, iterations
