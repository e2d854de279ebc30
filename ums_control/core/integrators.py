"""Classical fixed-step RK4 over tuples of components (docs/design.md §3, step 4).

States of 4 (FJM) and 6 (USV) components take unrolled code paths, twice as fast
as the generic one on Python floats and bit-identical to it (same operations in the
same order).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ._ops import Real

State = tuple[Real, ...]
RHS = Callable[[float, State], State]


def rk4_step(rhs: RHS, t: float, x: State, dt: float) -> State:
    """Advance ``x`` from ``t`` to ``t + dt`` with classical Runge-Kutta 4.

    Parameters
    ----------
    rhs : callable ``rhs(t, x) -> ẋ``
        Input held constant over the step by the caller (zero-order hold).
    t : float
        Start time [s].
    x : tuple of float or ndarray
        State components.
    dt : float
        Step [s].

    Returns
    -------
    tuple
        x + dt/6·(k1 + 2(k2 + k3) + k4).
    """
    if len(x) == 4:
        return _rk4_4(rhs, t, x, dt)
    if len(x) == 6:
        return _rk4_6(rhs, t, x, dt)
    h2 = 0.5 * dt
    k1 = rhs(t, x)
    k2 = rhs(t + h2, tuple([xi + h2 * ki for xi, ki in zip(x, k1)]))
    k3 = rhs(t + h2, tuple([xi + h2 * ki for xi, ki in zip(x, k2)]))
    k4 = rhs(t + dt, tuple([xi + dt * ki for xi, ki in zip(x, k3)]))
    h6 = dt / 6.0
    return tuple([xi + h6 * (a + 2.0 * (b + c) + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4)])


def _rk4_4(rhs: RHS, t: float, x: State, dt: float) -> State:
    h2 = 0.5 * dt
    x0, x1, x2, x3 = x
    a0, a1, a2, a3 = rhs(t, x)
    b0, b1, b2, b3 = rhs(t + h2, (x0 + h2 * a0, x1 + h2 * a1, x2 + h2 * a2, x3 + h2 * a3))
    c0, c1, c2, c3 = rhs(t + h2, (x0 + h2 * b0, x1 + h2 * b1, x2 + h2 * b2, x3 + h2 * b3))
    d0, d1, d2, d3 = rhs(t + dt, (x0 + dt * c0, x1 + dt * c1, x2 + dt * c2, x3 + dt * c3))
    h6 = dt / 6.0
    return (
        x0 + h6 * (a0 + 2.0 * (b0 + c0) + d0),
        x1 + h6 * (a1 + 2.0 * (b1 + c1) + d1),
        x2 + h6 * (a2 + 2.0 * (b2 + c2) + d2),
        x3 + h6 * (a3 + 2.0 * (b3 + c3) + d3),
    )


def _rk4_6(rhs: RHS, t: float, x: State, dt: float) -> State:
    h2 = 0.5 * dt
    x0, x1, x2, x3, x4, x5 = x
    a0, a1, a2, a3, a4, a5 = rhs(t, x)
    b0, b1, b2, b3, b4, b5 = rhs(
        t + h2,
        (x0 + h2 * a0, x1 + h2 * a1, x2 + h2 * a2, x3 + h2 * a3, x4 + h2 * a4, x5 + h2 * a5),
    )
    c0, c1, c2, c3, c4, c5 = rhs(
        t + h2,
        (x0 + h2 * b0, x1 + h2 * b1, x2 + h2 * b2, x3 + h2 * b3, x4 + h2 * b4, x5 + h2 * b5),
    )
    d0, d1, d2, d3, d4, d5 = rhs(
        t + dt,
        (x0 + dt * c0, x1 + dt * c1, x2 + dt * c2, x3 + dt * c3, x4 + dt * c4, x5 + dt * c5),
    )
    h6 = dt / 6.0
    return (
        x0 + h6 * (a0 + 2.0 * (b0 + c0) + d0),
        x1 + h6 * (a1 + 2.0 * (b1 + c1) + d1),
        x2 + h6 * (a2 + 2.0 * (b2 + c2) + d2),
        x3 + h6 * (a3 + 2.0 * (b3 + c3) + d3),
        x4 + h6 * (a4 + 2.0 * (b4 + c4) + d4),
        x5 + h6 * (a5 + 2.0 * (b5 + c5) + d5),
    )


def rk4_stacked(f: Callable[[float, Any], Any], t: float, x: Any, dt: float) -> Any:
    """Classical RK4 on a stacked state of shape (n, B): elementwise as :func:`rk4_step`.

    The batch kernels' step (:mod:`ums_control.core.montecarlo`,
    :mod:`ums_control.core.class1_batch`): a stage costs a few numpy calls instead of one
    per component, with the same operations per element.
    """
    h2 = 0.5 * dt
    k1 = f(t, x)
    k2 = f(t + h2, x + h2 * k1)
    k3 = f(t + h2, x + h2 * k2)
    k4 = f(t + dt, x + dt * k3)
    return x + (dt / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
