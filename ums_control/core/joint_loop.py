"""What the joint-state nodes run: a system of class (1) with one actuated joint (Eq. 1).

The plant, observer and controller nodes of the ``joint_states`` topology (the FJM's,
docs/design.md §7) do not know which system they run: they ask the scenario's
:class:`JointLoop` (``SystemDescription.joint_loop``) for the plant stepper, the observer
stepper and the control law, and execute exactly what the offline simulator of that
system executes (the same objects and functions), so a lock-step run equals the
offline run bit for bit. The FJM's loop is :class:`~ums_control.core.fjm_loop.FJMLoop`,
a file-defined system's :class:`~ums_control.core.class1_sim.Class1Loop`.
"""

from __future__ import annotations

from typing import Any, Protocol

from ._ops import Real
from .controllers import FJMControlOutput
from .disturbances import Disturbance
from .integrators import State
from .observers import Estimate, ObserverGains
from .references import Derivatives

__all__ = ["JointController", "JointLoop", "JointObserver", "JointPlant", "retune"]


class JointPlant(Protocol):
    """A plant of Eq. 1 stepped one sample at a time (RK4, zero-order-hold effort)."""

    state: State
    disturbance: Disturbance

    def measure(self) -> tuple[Real, Real]:
        """y = (x1, x3) (Eq. 3)."""
        ...

    def advance(self, u: Real, k: int) -> None:
        """x_k → x_{k+1} holding effort ``u`` over [t_k, t_{k+1}]."""
        ...


class JointObserver(Protocol):
    """An observer state x̂ advanced by explicit Euler (docs/design.md §3, §7.1)."""

    gains: ObserverGains
    estimate: Estimate

    def advance(self, y1: Real, y3: Real, u: Real, t: float) -> None:
        """x̂_{k+1} = x̂_k + dt·F(x̂_k, y_k, u_k, t_k)."""
        ...

    def advance_interval(
        self,
        y1: Real,
        y3: Real,
        u: Real,
        t: float,
        interval: float,
        y_end: tuple[Real, Real] | None = None,
    ) -> int:
        """x̂(t) → x̂(t + Δ) in ceil(Δ/dt) equal substeps, y held or interpolated linearly
        to ``y_end`` (the measurement at t + Δ); returns their number."""
        ...

    def disturbance_torques(self) -> tuple[Real, Real] | None:
        """(d̂_m, d̂_l) [N·m] of the disturbance observer (extension, docs/design.md §1.6;
        a class-(1) observer's d̂1, d̂2 [state unit/s²], §9.2); None when it has none."""
        ...


class JointController(Protocol):
    """The control law of a loop, called once per new sample (it may keep a state).

    Attributes
    ----------
    z : float
        The integral surface's ∫e3 dt [rad·s] (extension, docs/design.md §1.5); 0 when off.
    """

    z: Real

    def control(
        self,
        xh: tuple[Real, Real, Real, Real],
        t: Real,
        reference: Derivatives | None = None,
        d_hat: tuple[Real, Real] | None = None,
        interval: float | None = None,
    ) -> FJMControlOutput:
        """u from the estimate ``xh`` and the reference at ``t`` [s] (Eq. 43 / Eq. 35).

        ``reference``: x3d and its four derivatives of a commanded reference at ``t``
        (docs/design.md §1.4); None: the scenario's own (``reference_source: paper``).
        ``d_hat``: the observer's lumped-disturbance torques (d̂_m, d̂_l) [N·m] when the
        disturbance observer (extension, docs/design.md §1.6) is on (a class-(1) loop's
        d̂1, d̂2, §9.2), else None.
        ``interval``: the measured time since the previous sample [s], the step of a state
        that integrates or differentiates (off the grid, docs/design.md §7.1); None: dt.
        Called once per sample, in order: a state advances with each call.

        Raises
        ------
        ValueError
            A commanded reference given to a system that cannot follow one.
        """
        ...

    def reset(self) -> None:
        """Forget the state (the node re-initialises: activation, a restart, a gap)."""
        ...


class JointLoop(Protocol):
    """One scenario's plant, observer and controller, as the nodes run them.

    Attributes
    ----------
    joint_names : tuple of 2 str
        Names of the actuated and unactuated joints the plant publishes.
    engine : str
        What integrates the plant (``builtin``, ``mujoco``), for the plant's log.
    """

    @property
    def joint_names(self) -> tuple[str, str]: ...

    @property
    def engine(self) -> str: ...

    def disturbance(self) -> Disturbance:
        """The run's disturbance, as the offline simulator builds it.

        Raises
        ------
        ValueError
            A kind this system has not.
        """
        ...

    def plant(self, disturbance: Disturbance, dt: float) -> JointPlant:
        """The true plant at x(0), stepping ``dt`` [s].

        Raises
        ------
        ValueError, FileNotFoundError
            The plant's engine cannot be built.
        """
        ...

    def observer(self, dt: float) -> JointObserver:
        """The observer at x̂(0), stepping ``dt`` [s]."""
        ...

    def controller(self, dt: float, previous: JointController | None = None) -> JointController:
        """The control law stepping ``dt`` [s], with its state (the integral surface's z,
        an extension, docs/design.md §1.5) carried over from ``previous`` (new gains from
        ``ros2 param set``) or zero."""
        ...

    def retune_plant(self, plant: JointPlant) -> None:
        """Give a running plant this scenario's (true) model parameters."""
        ...

    def retune_observer(self, observer: JointObserver) -> None:
        """Give a running observer this scenario's gains and nominal model."""
        ...


def retune(stepper: object, kind: type, **fields: Any) -> None:
    """Set ``fields`` on a running plant or observer (``JointLoop.retune_*``).

    Parameters
    ----------
    stepper : object
        The plant or observer, one the loop built.
    kind : type
        Its class (a loop retunes only its own).
    **fields
        Attribute → new value (the gains, the model's parameters).
    """
    assert isinstance(stepper, kind), f"{type(stepper).__name__} is not a {kind.__name__}"
    for name, value in fields.items():
        setattr(stepper, name, value)
