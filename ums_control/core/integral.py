"""The FJM controller with its integrator state: the integral surface, an extension.

Extension (not in the paper; docs/design.md §1.5): with ``integral_gain`` k_i ≠ 0 the
second-layer surface of Eq. 41 becomes s2 = e4 + σ2(e3) + k_i·z, ż = e3, so the controller
keeps a state z [rad·s]. :class:`FJMController` holds it for one closed loop (or a batch: z
of shape (B,)); the offline simulator (:func:`~ums_control.core.fjm_run.run_fjm`), the
studies' batches (:mod:`~ums_control.core.montecarlo`) and the controller node
(through :meth:`~ums_control.core.fjm_loop.FJMLoop.controller`) step this same object,
so a lock-step run still equals the offline one bit for bit. With k_i = 0 it calls
:func:`~ums_control.core.controllers.fjm_control` exactly as before and z stays 0.

Discrete integrator, after the command of sample k (forward Euler):
z_{k+1} = z_k + dt·e3_k, except (anti-windup, conditional integration) at a sample whose
|u_raw| exceeds a set ``effort_limit`` while e3·z > 0 (integrating would grow |z|): then
z_{k+1} = z_k. With ``integral_limit`` > 0, z is then clamped to |k_i·z| ≤ integral_limit.
"""

from __future__ import annotations

import numpy as np

from ._ops import Real
from .controllers import FJMControllerGains, FJMControlOutput, fjm_control
from .fjm import FJMParams, FJMReference

__all__ = ["EXTENSION_LABEL", "FJMController", "integral_step", "refuse_integral"]

EXTENSION_LABEL = "integral surface, extension (not in the paper)"
"""How reports, figures and files name a run with k_i ≠ 0 (issue 24, item 4)."""


def refuse_integral(gains: FJMControllerGains, what: str) -> None:
    """Fail closed where ``what`` (a closed form of the paper's surface) cannot follow z.

    Raises
    ------
    ValueError
        ``gains.integral_gain`` > 0: one line naming ``what`` and what to do.
    """
    if gains.integral:
        raise ValueError(
            f"{what} is derived for the paper's surface; controller.integral_gain > 0 "
            "(integral surface, extension, not in the paper; docs/design.md §1.5) has no "
            "closed form here: set it to 0, or measure the file (ums-control tune FILE "
            "--evaluate, montecarlo, sweep)"
        )
    if gains.disturbance_compensation:
        raise ValueError(
            f"{what} is derived for the paper's law; controller.disturbance_compensation "
            "(disturbance observer, extension, not in the paper; docs/design.md §1.6) has no "
            "closed form here: set it to false, or measure the file (ums-control tune FILE "
            "--evaluate, montecarlo, sweep)"
        )


def integral_step(z: Real, out: FJMControlOutput, gains: FJMControllerGains, dt: float) -> Real:
    """z_{k+1} from z_k and the controller's output at sample k (module docstring).

    Parameters
    ----------
    z : float or ndarray, shape (B,)
        z_k = ∫e3 dt [rad·s].
    out : FJMControlOutput
        Sample k's output (its e3 and u_raw).
    gains : FJMControllerGains
        ``integral_gain``, ``integral_limit``, ``effort_limit`` (floats or arrays (B,)).
    dt : float
        Sample period [s].

    Returns
    -------
    float or ndarray
        z_{k+1}; z_k itself where k_i = 0 (a batch's runs without the extension).
    """
    e3 = out.e[2]
    lim = gains.effort_limit
    k_i = gains.integral_gain
    winding = (np.abs(out.u_raw) > lim) & (lim > 0.0) & (e3 * z > 0.0)
    z_next = np.where(winding | (k_i == 0.0), z, z + dt * e3)
    bound = gains.integral_limit
    if np.any(np.asarray(bound) > 0.0):
        zmax = np.abs(bound) / np.where(k_i == 0.0, 1.0, np.abs(k_i))
        z_next = np.where(bound > 0.0, np.clip(z_next, -zmax, zmax), z_next)
    if isinstance(z, float):
        return float(z_next)
    return np.asarray(z_next, dtype=float)


class FJMController:
    """The FJM control law of Eq. 43 / Eq. 35 with the integrator state z (if on).

    Parameters
    ----------
    gains : FJMControllerGains
        Floats, or arrays of shape (B,) for a batch.
    params : FJMParams
        The controller's (nominal) model.
    dt : float
        Sample period [s] of the integrator.
    batch : int, optional
        B: z is an array of shape (B,).

    Attributes
    ----------
    z : float or ndarray
        ∫e3 dt [rad·s] up to the last sample controlled (0 while the extension is off).
    """

    def __init__(
        self, gains: FJMControllerGains, params: FJMParams, dt: float, batch: int | None = None
    ) -> None:
        self.gains = gains
        self.params = params
        self.dt = dt
        self.batch = batch
        self.z: Real = 0.0
        self.d_prev: Real | None = None
        self.d_rate: Real = 0.0
        self.reset()

    def reset(self) -> None:
        """z = 0 and no previous d̂_l (the node re-initialises: activation, a restart, a
        gap)."""
        self.z = 0.0 if self.batch is None else np.zeros(self.batch)
        self.d_prev = None
        self.d_rate = 0.0

    def _rate(self, d_l: Real, h: float) -> Real:
        """The filtered rate of d̂_l [N·m/s] (docs/design.md §1.6), then d̂_l remembered.

        Its difference quotient r = (d̂_l,k − d̂_l,k−1)/h over the interval h since the
        previous sample (= ℓ2·I·x̃3 of sample k − 1 for h = dt, the observer's own Euler
        step) through a first-order low-pass of bandwidth ω_f = ``disturbance_rate_filter``:
        ρ_k = ρ_{k−1} + min(1, ω_f·h)·(r − ρ_{k−1}); ρ = 0 on the first sample and when
        ω_f = 0 (d̂ then taken as slowly varying).
        """
        wf = self.gains.disturbance_rate_filter
        if self.d_prev is not None and np.any(np.asarray(wf) > 0.0):
            raw = (d_l - self.d_prev) / h
            a = np.minimum(1.0, np.asarray(wf) * h)
            rate = self.d_rate + a * (raw - self.d_rate)
            self.d_rate = float(rate) if np.ndim(rate) == 0 else np.asarray(rate)
        self.d_prev = d_l
        return self.d_rate

    def control(
        self,
        xh: tuple[Real, Real, Real, Real],
        t: Real,
        desired: FJMReference | None = None,
        d_hat: tuple[Real, Real] | None = None,
        interval: float | None = None,
    ) -> FJMControlOutput:
        """u_k from x̂_k at t_k (:func:`fjm_control`), then z_k → z_{k+1}.

        ``desired``: a commanded reference's desired state (None: the paper's).
        ``d_hat``: the extended observer's (d̂_m, d̂_l) [N·m] (extension, docs/design.md
        §1.6; used only with ``disturbance_compensation``).
        ``interval``: t_k − t_{k−1} [s] as measured (a node on a plant we did not write,
        docs/design.md §7.1), the h of the rate of d̂_l and of z's step; None: ``dt``.
        """
        g = self.gains
        h = self.dt if interval is None else interval
        rate: Real = 0.0
        if g.disturbance_compensation and d_hat is not None:
            rate = self._rate(d_hat[1], h)
        if not g.integral:
            return fjm_control(xh, t, g, self.params, desired, d_hat=d_hat, d_hat_rate=rate)
        out = fjm_control(xh, t, g, self.params, desired, self.z, d_hat, rate)
        self.z = integral_step(self.z, out, g, h)
        return out
