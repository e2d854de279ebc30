"""The FJM plant stepped one sample at a time: RK4 of Eq. 48, zero-order-hold torque.

:class:`FJMPlant` is the builtin engine of the offline simulator
(:mod:`ums_control.core.simulate`, which re-exports it), of the plant node and the base
of MuJoCo's (:class:`ums_control.core.mujoco_fjm.MuJoCoFJMPlant`).
"""

from __future__ import annotations

from collections.abc import Sequence

from ._ops import Real
from .disturbances import Disturbance
from .fjm import FJMParams
from .fjm import rhs as fjm_rhs
from .integrators import State, rk4_step

__all__ = ["FJMPlant"]


class FJMPlant:
    """FJM simulator state: RK4 of Eq. 48 with zero-order-hold torque (docs/design.md §3).

    Parameters
    ----------
    params : FJMParams
    disturbance : Disturbance
        Torques (d_m, d_l) [N·m], evaluated inside the integrator.
    x0 : sequence of 4 floats or arrays
    dt : float
        Step [s].
    """

    def __init__(
        self, params: FJMParams, disturbance: Disturbance, x0: Sequence[Real], dt: float
    ) -> None:
        self.params = params
        self.disturbance = disturbance
        self.state: State = tuple(x0)
        self.dt = dt

    def measure(self) -> tuple[Real, Real]:
        """y = (x1, x3) = (q_m, q_l) [rad] (Eq. 3)."""
        return self.state[0], self.state[2]

    def advance(self, u: Real, k: int) -> None:
        """Advance from t_k = k·dt to t_{k+1} holding torque ``u`` [N·m]."""
        p = self.params
        value = self.disturbance.value
        inv_j, inv_i = 1.0 / p.J, 1.0 / p.I

        def f(t: float, x: State) -> State:
            d_m, d_l = value(t, k)
            return fjm_rhs(x[0], x[1], x[2], x[3], u, d_m * inv_j, d_l * inv_i, p)

        self.state = rk4_step(f, k * self.dt, self.state, self.dt)
