"""Classical fixed-step RK4 over tuples of components (SPEC §3, step 4)."""

from __future__ import annotations

from collections.abc import Callable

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
    """
    h2 = 0.5 * dt
    k1 = rhs(t, x)
    k2 = rhs(t + h2, tuple(xi + h2 * ki for xi, ki in zip(x, k1)))
    k3 = rhs(t + h2, tuple(xi + h2 * ki for xi, ki in zip(x, k2)))
    k4 = rhs(t + dt, tuple(xi + dt * ki for xi, ki in zip(x, k3)))
    h6 = dt / 6.0
    return tuple(
        xi + h6 * (a + 2.0 * b + 2.0 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4)
    )
