"""An observer re-run open loop on recorded measurements and efforts (docs/design.md §3).

:func:`run_observer` steps a fresh :class:`~.steppers.FJMObserver`; :func:`step_observer`
steps any :class:`~ums_control.core.joint_loop.JointObserver` (a class-(1) file's too).
A bag's own observer reproduces its recorded estimates bit for bit.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from .fjm import FJMParams
from .joint_loop import JointObserver
from .observers import ObserverGains
from .sim_result import Signal
from .steppers import FJMObserver


def run_observer(
    y1: npt.ArrayLike,
    y3: npt.ArrayLike,
    u: npt.ArrayLike,
    dt: float,
    gains: ObserverGains,
    params: FJMParams,
    initial_estimate: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
) -> Signal:
    """Re-run an observer open loop on recorded measurements and efforts.

    The same :class:`FJMObserver` the observer node and the offline simulator step,
    with t_k = k·dt, so a bag's own observer reproduces its recorded estimates
    bit for bit.

    Parameters
    ----------
    y1, y3 : array_like, shape (N+1,)
        Measured motor and link angles y_k [rad].
    u : array_like, shape (N+1,)
        Effort u_k applied over [t_k, t_{k+1}) [N·m] (the last one is unused).
    dt : float
        Sample period [s].
    gains, params, initial_estimate
        Observer to run.

    Returns
    -------
    ndarray, shape (N+1, 4)
        x̂_k for every sample, with x̂_0 = ``initial_estimate`` and
        x̂_{k+1} = x̂_k + dt·F(x̂_k, y_k, u_k, t_k) (docs/design.md §3, step 3).
    """
    ya = np.asarray(y1, dtype=float)
    yb = np.asarray(y3, dtype=float)
    ua = np.asarray(u, dtype=float)
    n = ya.shape[0]
    if not (ya.shape == yb.shape == ua.shape == (n,)):
        raise ValueError("y1, y3 and u must all have shape (N+1,)")
    obs = FJMObserver(gains, params, [float(v) for v in initial_estimate], dt)
    return step_observer(obs, ya.tolist(), yb.tolist(), ua.tolist(), dt)


def step_observer(
    obs: JointObserver, y1: Sequence[float], y3: Sequence[float], u: Sequence[float], dt: float
) -> Signal:
    """x̂_k of any observer (:class:`~ums_control.core.joint_loop.JointObserver`, e.g. the
    one a scenario's loop builds) stepped open loop on y_k, u_k at t_k = k·dt.

    Returns
    -------
    ndarray, shape (N+1, 4)
        Row k is x̂_k; the observer starts from its own estimate.
    """
    n = len(y1)
    out = np.empty((n, 4))
    for k in range(n):
        out[k] = obs.estimate
        if k + 1 < n:
            obs.advance(y1[k], y3[k], u[k], k * dt)
    return out
