"""The plant and observer objects a closed loop steps one sample at a time (docs/design.md §3).

:func:`make_fjm_plant` builds the FJM plant of an engine (builtin RK4 or MuJoCo),
:class:`USVPlant` the vessel's RK4 with zero-order hold, :class:`FJMObserver` the
explicit-Euler observer x̂. The offline simulator and the ROS nodes step these very
objects, which is why a lock-step ROS run equals the offline run.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from ._ops import Real
from .disturbance_observer import disturbance_torques, dob_observer_step
from .disturbances import Disturbance
from .fjm import FJMParams
from .integrators import State, rk4_step
from .observers import Estimate, ObserverGains, observer_step
from .plants import FJMPlant
from .usv import USVParams
from .usv import rhs as usv_rhs


def make_fjm_plant(
    engine: str,
    params: FJMParams,
    disturbance: Disturbance,
    x0: Sequence[Real],
    dt: float,
) -> FJMPlant:
    """The FJM plant of ``engine``: ``builtin`` (:class:`FJMPlant`) or ``mujoco``.

    ``mujoco`` builds a :class:`~ums_control.core.mujoco_fjm.MuJoCoFJMPlant` (single
    runs only; imports ``mujoco`` now).

    Raises
    ------
    ValueError
        Unknown engine; ``mujoco`` with a batch (array) initial state; the MuJoCo
        plant's own errors (:class:`~ums_control.core.mujoco_fjm.MuJoCoUnavailableError`
        when ``mujoco`` is not installed).
    """
    if engine == "builtin":
        return FJMPlant(params, disturbance, x0, dt)
    if engine == "mujoco":
        if not all(isinstance(v, float) for v in x0):
            raise ValueError(
                "plant engine 'mujoco' runs single closed loops only; batched runs "
                "(Monte Carlo, tuning, gain batches) need engine 'builtin'"
            )
        from .mujoco_fjm import MuJoCoFJMPlant

        return MuJoCoFJMPlant(params, disturbance, [float(v) for v in x0], dt)
    raise ValueError(f"unknown plant engine {engine!r}; expected 'builtin' or 'mujoco'")


class USVPlant:
    """USV simulator state: RK4 of Eq. 50 with zero-order-hold (τu, τr)."""

    def __init__(
        self, params: USVParams, disturbance: Disturbance, s0: Sequence[Real], dt: float
    ) -> None:
        self.params = params
        self.disturbance = disturbance
        self.state: State = tuple(s0)
        self.dt = dt

    def advance(self, tau_u: Real, tau_r: Real, k: int) -> None:
        """Advance from t_k to t_{k+1} holding the wrench."""
        p = self.params
        dist = self.disturbance

        def f(t: float, s: State) -> State:
            return usv_rhs(s, tau_u, tau_r, dist.value(t, k), p)  # type: ignore[arg-type]

        self.state = rk4_step(f, k * self.dt, self.state, self.dt)


class FJMObserver:
    """Observer state x̂ advanced by explicit Euler (docs/design.md §3, step 3).

    With ``gains.disturbance_gain`` ≠ 0 (extension, not in the paper; docs/design.md §1.6)
    it also advances the lumped-disturbance estimate ``disturbance`` = (d̂1, d̂2) [rad/s²]
    (:func:`~ums_control.core.disturbance_observer.dob_observer_step`); otherwise that stays
    (0, 0) and x̂ advances by :func:`observer_step` exactly as before.
    """

    def __init__(
        self, gains: ObserverGains, params: FJMParams, xh0: Sequence[Real], dt: float
    ) -> None:
        self.gains = gains
        self.params = params
        self.estimate: Estimate = (xh0[0], xh0[1], xh0[2], xh0[3])
        self.disturbance: tuple[Real, Real] = (0.0, 0.0)
        self.dt = dt

    def _step(self, xh: Estimate, y1: Real, y3: Real, u: Real, t: float, h: float) -> Estimate:
        if not self.gains.disturbance:
            return observer_step(xh, y1, y3, u, t, h, self.gains, self.params)
        xh, self.disturbance = dob_observer_step(
            xh, self.disturbance, y1, y3, u, t, h, self.gains, self.params
        )
        return xh

    def disturbance_torques(self) -> tuple[Real, Real] | None:
        """(d̂_m, d̂_l) = (J·d̂1, I·d̂2) [N·m] (docs/design.md §1.6); None when off."""
        if not self.gains.disturbance:
            return None
        return disturbance_torques(self.disturbance, self.params)

    def advance(self, y1: Real, y3: Real, u: Real, t: float) -> None:
        """x̂_{k+1} = x̂_k + dt·F(x̂_k, y_k, u_k, t_k)."""
        self.estimate = self._step(self.estimate, y1, y3, u, t, self.dt)

    def advance_interval(
        self,
        y1: Real,
        y3: Real,
        u: Real,
        t: float,
        interval: float,
        y_end: tuple[Real, Real] | None = None,
    ) -> int:
        """x̂(t) → x̂(t + Δ) over an interval of any length Δ (docs/design.md §7.1).

        A plant we did not write samples at its own, varying intervals: the estimate
        advances by n = ceil(Δ/dt − 1e-9) explicit-Euler substeps of h = Δ/n (so no
        substep is longer than ``dt``) with the effort u of the interval; substep i is
        evaluated at t + i·h with the measurement y (held), or, given ``y_end`` (the
        measurement at t + Δ), with y + (i/n)·(y_end − y), the measurement interpolated
        linearly (first-order hold) as if it had been sampled at each substep. For
        Δ ≤ dt (n = 1) both are one step of :meth:`advance`.

        Parameters
        ----------
        y1, y3 : float
            Measurement at the start of the interval [rad].
        u : float
            Effort applied over the interval [N·m].
        t : float
            Start of the interval [s].
        interval : float
            Δ > 0 [s].
        y_end : tuple of 2, optional
            Measurement (y1, y3) at the end of the interval [rad]; None: y held.

        Returns
        -------
        int
            The number of substeps n.
        """
        self.estimate, n = interval_substeps(
            self._step, self.estimate, (y1, y3, u, t), interval, self.dt, y_end
        )
        return n


StepFn = Callable[[Estimate, Real, Real, Real, float, float], Estimate]
"""An observer's explicit-Euler step ``(x̂, y1, y3, u, t, h) -> x̂'``."""


def interval_substeps(
    step: StepFn,
    xh: Estimate,
    start: tuple[Real, Real, Real, float],
    interval: float,
    dt: float,
    y_end: tuple[Real, Real] | None = None,
) -> tuple[Estimate, int]:
    """x̂ over Δ = ``interval`` in n = ceil(Δ/dt − 1e-9) substeps of ``step`` (docs/design.md
    §7.1; :meth:`FJMObserver.advance_interval`): ``start`` = (y1, y3, u, t) at the start;
    substep i at t + i·h, h = Δ/n, with y held or, given ``y_end``, interpolated linearly
    to it. Returns (x̂ at t + Δ, n)."""
    y1, y3, u, t = start
    n = max(1, math.ceil(interval / dt - 1e-9))
    h = interval / n
    for i in range(n):
        if y_end is None or i == 0:
            xh = step(xh, y1, y3, u, t + i * h, h)
        else:
            a = i / n
            xh = step(xh, y1 + a * (y_end[0] - y1), y3 + a * (y_end[1] - y3), u, t + i * h, h)
    return xh, n
