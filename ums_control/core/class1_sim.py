"""The closed loop of docs/design.md §3 for a system of class (1): plant, disturbance, one run.

:class:`Class1Plant` integrates Eq. 1 by classical RK4 with the effort held over the
sample, at the plant's true constants; :class:`Class1Disturbance` gives the
accelerations d1(t) (matched) and d2(t) (unmatched) from expressions;
:func:`simulate_class1` runs the scheme of docs/design.md §3 with the laws of
:mod:`ums_control.core.class1_laws`. :class:`Class1Scenario` is a run of
``model: class1`` and :func:`run_class1` its offline run, which
:func:`ums_control.core.simulate.simulate` calls.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from ._ops import Real
from .class1 import Class1Model
from .class1_code import Class1Code
from .class1_dob import Class1DobController, class1_dob_observer_step, dob_controller
from .class1_laws import Class1System, class1_control, class1_observer_step
from .commanded import Command, CommandedReference, ReferenceSettings
from .controllers import FJMControllerGains, FJMControlOutput
from .disturbances import Disturbance, NoDisturbance, UniformHeld
from .expressions import TIME_NAME, NumericFunction, parse_expression, symbol
from .integrators import State, rk4_step
from .joint_loop import JointController, JointObserver, JointPlant, retune
from .observers import Estimate, ObserverGains
from .references import Derivatives
from .scalar_expressions import compile_bindable
from .scenario import RunSettings
from .steppers import interval_substeps
from .tuning_targets import FJMTargets

__all__ = [
    "CLASS1_SIGNALS",
    "Class1Description",
    "Class1Disturbance",
    "Class1Loop",
    "Class1Observer",
    "Class1Plant",
    "Class1Scenario",
    "class1_disturbance",
    "class1_labels",
    "run_class1",
    "simulate_class1",
]

CLASS1_SIGNALS = (
    "t",
    "x1",
    "x2",
    "x3",
    "x4",
    "x1_hat",
    "x2_hat",
    "x3_hat",
    "x4_hat",
    "u",
    "S",
    "x1d",
    "x3d",
)
"""The signals of a class-(1) run (the names of its ``.npz``, design: issue 27)."""

Class1Description = Class1Model | Class1Code
"""A model of Eq. 1: from a file's expressions, or from a plug-in's code."""


class Class1Disturbance:
    """Disturbance accelerations (d1, d2) of Eq. 1 from expressions in t and constants.

    Parameters
    ----------
    d1, d2 : str
        Expressions (grammar: :mod:`ums_control.core.expressions`), in ``t`` [s] and
        the constants, evaluated with the plant's true values.
    model : Class1Model or Class1Code
        The true plant (its constants and values).
    scale : float
        Multiplies both channels.
    """

    channels = 2

    def __init__(self, d1: str, d2: str, model: Class1Description, scale: float = 1.0) -> None:
        names = model.constants
        exprs = [parse_expression(k, s, (TIME_NAME,), names) for k, s in (("d1", d1), ("d2", d2))]
        compiled = compile_bindable(
            "d1, d2", [symbol(TIME_NAME), *[symbol(n) for n in names]], exprs, len(names)
        )
        self.function: NumericFunction = compiled
        """``fn(t, *constants) -> (d1, d2)`` before ``scale`` (a batch's constants per run)."""
        self._fn = compiled.bind(model.values)
        self.scale = float(scale)

    def value(self, t: float, k: int) -> tuple[Real, ...]:
        """(d1, d2) at time ``t`` [s] (accelerations in the state units per s²)."""
        a, b = self._fn(t)
        return (self.scale * a, self.scale * b)


class Class1Plant:
    """A plant of Eq. 1 advanced by RK4 with zero-order-hold effort (docs/design.md §3, step 4).

    Parameters
    ----------
    model : Class1System
        The true plant (``Class1Model.with_values(true_values)``).
    disturbance : Disturbance
        Accelerations (d1, d2), evaluated inside the integrator.
    x0 : sequence of 4 floats or arrays
    dt : float
        Step [s].
    """

    def __init__(
        self, model: Class1System, disturbance: Disturbance, x0: Sequence[Real], dt: float
    ) -> None:
        self.model = model
        self.disturbance = disturbance
        self.state: State = tuple(x0)
        self.dt = dt

    def measure(self) -> tuple[Real, Real]:
        """y = (x1, x3) (Eq. 3)."""
        return self.state[0], self.state[2]

    def advance(self, u: Real, k: int) -> None:
        """Advance from t_k = k·dt to t_{k+1} holding effort ``u``."""
        drift = self.model.drift
        value = self.disturbance.value

        def f(t: float, x: State) -> State:
            d1, d2 = value(t, k)
            a, g, b = drift(x[0], x[1], x[2], x[3])
            return (x[1], a + g * u + d1, x[3], b + d2)

        self.state = rk4_step(f, k * self.dt, self.state, self.dt)


class Class1Observer:
    """Observer state x̂ of a class-(1) system advanced by explicit Euler (docs/design.md §3).

    The offline run (:func:`simulate_class1`) and the observer node step this object. With
    ``gains.disturbance_gain`` ≠ 0 (extension, not in the paper; docs/design.md §9.2) it
    also advances ``disturbance`` = (d̂1, d̂2) (:mod:`~ums_control.core.class1_dob`).

    Parameters
    ----------
    gains : ObserverGains
    model : Class1System
        The nominal model (``Class1Scenario.model``).
    xh0 : sequence of 4 floats
        x̂(0).
    dt : float
        Step [s].
    """

    def __init__(
        self, gains: ObserverGains, model: Class1System, xh0: Sequence[Real], dt: float
    ) -> None:
        self.gains = gains
        self.model = model
        self.estimate: Estimate = (xh0[0], xh0[1], xh0[2], xh0[3])
        self.disturbance: tuple[Real, Real] = (0.0, 0.0)
        self.dt = dt

    def _step(self, xh: Estimate, y1: Real, y3: Real, u: Real, t: float, h: float) -> Estimate:
        if not self.gains.disturbance:
            return class1_observer_step(xh, y1, y3, u, t, h, self.gains, self.model)
        xh, self.disturbance = class1_dob_observer_step(
            xh, self.disturbance, y1, y3, u, t, h, self.gains, self.model
        )
        return xh

    def advance(self, y1: Real, y3: Real, u: Real, t: float) -> None:
        """x̂_{k+1} = x̂_k + dt·F(x̂_k, y_k, u_k, t_k) (:func:`class1_observer_step`)."""
        self.estimate = self._step(self.estimate, y1, y3, u, t, self.dt)

    def disturbance_torques(self) -> tuple[Real, Real] | None:
        """(d̂1, d̂2) [state unit/s²] (docs/design.md §9.2: accelerations); None when off."""
        return self.disturbance if self.gains.disturbance else None

    def advance_interval(
        self, y1: Real, y3: Real, u: Real, t: float, interval: float, y_end: Any = None
    ) -> int:
        """x̂(t) → x̂(t + Δ) in n = ceil(Δ/dt − 1e-9) equal substeps (docs/design.md §7.1).

        As :meth:`~ums_control.core.steppers.FJMObserver.advance_interval`: substep i at
        t + i·h, h = Δ/n, u held, y held or interpolated linearly to ``y_end``; returns n.
        """
        start = (y1, y3, u, t)
        self.estimate, n = interval_substeps(
            self._step, self.estimate, start, interval, self.dt, y_end
        )
        return n


def simulate_class1(
    model: Class1System,
    plant_model: Class1System,
    observer: ObserverGains,
    controller: FJMControllerGains,
    *,
    duration: float,
    dt: float = 1e-3,
    initial_state: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
    initial_estimate: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
    disturbance: Disturbance | None = None,
    commanded: CommandedReference | None = None,
) -> dict[str, npt.NDArray[Any]]:
    """One closed-loop run of docs/design.md §3 on a system of class (1).

    At sample k: y_k = (x1, x3); u_k from x̂_k and the reference at t_k
    (:func:`~ums_control.core.class1_laws.class1_control`); x̂ advanced by explicit
    Euler with y_k, u_k, t_k; the plant by RK4 over [t_k, t_{k+1}] with u_k held.
    With ``commanded``, the reference at t_k is its x3d (holding x̂3 of the first sample)
    through :class:`~ums_control.core.class1_commanded.Class1Feedforward`, exactly as the
    controller node does (:meth:`Class1Loop.control`).

    Parameters
    ----------
    model : Class1System
        The observer's and controller's model (nominal constants).
    plant_model : Class1System
        The true plant.
    observer, controller : ObserverGains, FJMControllerGains
    duration : float
        T [s]; samples k = 0 … N = round(T/dt) are recorded.
    dt : float
        Sample period [s].
    initial_state, initial_estimate : sequence of 4 floats
        x(0), x̂(0).
    disturbance : Disturbance, optional
        (d1, d2) accelerations; none by default.
    commanded : CommandedReference, optional
        A commanded reference with its commands queued (docs/design.md §1.4); None: the
        model's own x3d(t).

    Returns
    -------
    dict of str to ndarray, shape (N+1,)
        :data:`CLASS1_SIGNALS`.
    """
    n = int(round(duration / dt))
    plant = Class1Plant(
        plant_model, disturbance or NoDisturbance(2), [float(v) for v in initial_state], dt
    )
    obs = Class1Observer(observer, model, [float(v) for v in initial_estimate], dt)
    feedforward = None if commanded is None else _feedforward(model)
    dob = dob_controller(observer, controller, model, dt)  # extension (§9.2), else None
    rows: list[tuple[Any, ...]] = []
    dhs: list[tuple[Real, Real]] = []
    for k in range(n + 1):
        t = k * dt
        x = plant.state
        xh = obs.estimate
        d = None
        if commanded is not None:
            d = commanded.at(t, float(xh[2]))
            if commanded.refusals:
                raise ValueError(commanded.refusals[0])
        if observer.disturbance:
            dhs.append(obs.disturbance)
        if dob is not None:
            out = dob.control(xh, t, d, obs.disturbance_torques())
        elif d is None or feedforward is None:
            out = class1_control(xh, t, controller, model)
        else:
            out = class1_control(xh, t, controller, model, feedforward(d))
        rows.append((t, *x, *xh, out.u, out.S, out.ref[0], out.ref[2]))
        if k == n:
            break
        obs.advance(x[0], x[2], out.u, t)  # y_k = (x1, x3), Class1Plant.measure()
        plant.advance(out.u, k)
    arr = np.asarray(rows, dtype=float)
    out_sig = {name: arr[:, i] for i, name in enumerate(CLASS1_SIGNALS)}
    if observer.disturbance:  # extension only: the paper's runs keep their signals
        dh = np.asarray(dhs, dtype=float).reshape(-1, 2)
        out_sig["d1_hat"], out_sig["d2_hat"] = dh[:, 0], dh[:, 1]
    return out_sig


@dataclass(frozen=True)
class Class1Scenario:
    """A run of a class-(1) system (``model: class1``, design: issue 27).

    Attributes
    ----------
    name : str
    model : Class1Model or Class1Code
        The observer's and controller's model (the file's nominal ``system.values``, or
        a plug-in's code and values).
    true_values : tuple of float
        The true plant's constants (``plant.true_values``).
    d1, d2 : str
        Disturbance accelerations in t and the constants (``disturbance: nominal``).
    observer : ObserverGains
    controller : FJMControllerGains
        The flat keys of docs/design.md §6 (its ``reference`` field is not used: the reference
        is the model's).
    initial_state, initial_estimate : tuple of 4 floats
    run : RunSettings
    joint_names : tuple of 2 str
        Names of the actuated and unactuated joints on ``joint_states``.
    system : str
        The ``model`` name the run belongs to (``class1``, a plug-in's name).
    reference : ReferenceSettings
        ``controller.reference_source`` and the prefilter's settings: ``paper`` follows
        ``system.x3d``; ``trajectory``/``setpoint`` a commanded x3d (docs/design.md §1.4).
    targets : FJMTargets
        What ``ums-control tune`` scores it against (``system.targets``; default the
        FJM's).
    """

    name: str
    model: Class1Description
    true_values: tuple[float, ...]
    d1: str
    d2: str
    observer: ObserverGains
    controller: FJMControllerGains
    initial_state: tuple[float, ...]
    initial_estimate: tuple[float, ...]
    run: RunSettings
    joint_names: tuple[str, ...] = ("actuated", "unactuated")
    system: str = "class1"
    reference: ReferenceSettings = field(default_factory=ReferenceSettings)
    targets: FJMTargets = FJMTargets()

    @property
    def plant_model(self) -> Class1Description:
        """The true plant: the model at :attr:`true_values`."""
        return self.model.with_values(self.true_values)


def class1_disturbance(scenario: Class1Scenario, run: RunSettings) -> Disturbance:
    """The run's disturbance: ``none``, ``nominal`` (d1, d2 at the true values) or ``uniform``.

    Raises
    ------
    ValueError
        ``replay`` (needs a recorded sequence) or an unknown kind.
    """
    kind = run.disturbance
    if kind == "nominal":
        return Class1Disturbance(
            scenario.d1, scenario.d2, scenario.plant_model, run.disturbance_scale
        )
    if kind == "none":
        return NoDisturbance(2)
    if kind == "uniform":
        return UniformHeld(2, run.seed, run.disturbance_scale)
    raise ValueError(f"disturbance {kind!r}: not available for a class-(1) run offline")


def class1_labels(scenario: Class1Scenario) -> dict[str, Any]:
    """The run's labels for reports and figures: ``system`` (the file's ``system.name``),
    ``state_units`` (of x1..x4) and ``effort_unit`` (of u)."""
    m = scenario.model
    return {
        "system": m.name,
        "state_units": list(m.state_units),
        "effort_unit": m.effort_unit,
    }


def run_class1(
    scenario: Class1Scenario, run: RunSettings, commands: Sequence[Command] = ()
) -> dict[str, npt.NDArray[Any]]:
    """One offline run of ``scenario`` with the settings ``run`` (:data:`CLASS1_SIGNALS`);
    ``commands``: what its commanded reference receives (docs/design.md §1.4).

    Raises
    ------
    ValueError
        ``commands`` with the paper's reference, a command the reference refuses, or a
        commanded source for a system whose x1d is given (one line).
    """
    from .class1_commanded import class1_commanded_reference

    return simulate_class1(
        scenario.model,
        scenario.plant_model,
        scenario.observer,
        scenario.controller,
        duration=run.duration,
        dt=run.dt,
        initial_state=scenario.initial_state,
        initial_estimate=scenario.initial_estimate,
        disturbance=class1_disturbance(scenario, run),
        commanded=class1_commanded_reference(scenario.reference, run.dt, commands),
    )


def _feedforward(model: Class1System) -> Any:
    """:class:`~ums_control.core.class1_commanded.Class1Feedforward` of ``model`` (its
    refusal, for a given x1d, is a ValueError of one line)."""
    from .class1_commanded import Class1Feedforward

    return Class1Feedforward(model)


class Class1Loop:
    """A class-(1) scenario's :class:`~ums_control.core.joint_loop.JointLoop`: what its
    nodes run — :class:`Class1Plant`, :class:`Class1Observer` and
    :func:`~ums_control.core.class1_laws.class1_control`, the objects of
    :func:`simulate_class1`."""

    def __init__(self, scenario: Class1Scenario) -> None:
        self.scenario = scenario
        self._feedforward: Any = (
            _feedforward(scenario.model) if scenario.reference.commanded else None
        )

    @property
    def joint_names(self) -> tuple[str, str]:
        """The file's ``joint_names`` (actuated, unactuated)."""
        a, b = self.scenario.joint_names
        return (a, b)

    @property
    def engine(self) -> str:
        """Always ``builtin`` (RK4 of the expressions)."""
        return "builtin"

    def disturbance(self) -> Disturbance:
        """:func:`class1_disturbance` of the scenario's run."""
        return class1_disturbance(self.scenario, self.scenario.run)

    def plant(self, disturbance: Disturbance, dt: float) -> Class1Plant:
        """The true plant (:attr:`Class1Scenario.plant_model`) at x(0)."""
        scn = self.scenario
        return Class1Plant(scn.plant_model, disturbance, [float(v) for v in scn.initial_state], dt)

    def observer(self, dt: float) -> Class1Observer:
        """The observer on the nominal model at x̂(0)."""
        scn = self.scenario
        return Class1Observer(scn.observer, scn.model, list(map(float, scn.initial_estimate)), dt)

    z: Real = 0.0
    """No integrator state: the integral extension is refused at load (docs/design.md §1.5)."""

    def controller(self, dt: float, previous: JointController | None = None) -> Any:
        """Itself (the paper's law keeps no state); with compensation (docs/design.md §9.2)
        a ``Class1DobController``, d̂2 and its rate carried over from ``previous``."""
        scn = self.scenario
        if not scn.controller.disturbance_compensation:
            return self
        # not checked against the observer here: a node's other sections hold defaults
        ctl = Class1DobController(scn.controller, scn.model, dt)
        ctl.d_prev = getattr(previous, "d_prev", None)
        ctl.d_rate = getattr(previous, "d_rate", 0.0)
        return ctl

    def reset(self) -> None:
        """Nothing to forget (the law keeps no state)."""

    def control(
        self,
        xh: tuple[Real, Real, Real, Real],
        t: Real,
        reference: Derivatives | None = None,
        d_hat: tuple[Real, Real] | None = None,
        interval: float | None = None,
    ) -> FJMControlOutput:
        """:func:`class1_control` with the scenario's gains and nominal model.

        ``reference``: x3d and four derivatives of a commanded reference at ``t``
        (:class:`~ums_control.core.commanded.CommandedReference`), turned into the desired
        states by :class:`~ums_control.core.class1_commanded.Class1Feedforward` (as
        :func:`simulate_class1`); None: the model's own x3d(t).
        ``d_hat``, ``interval``: unused (no state; with compensation on, :meth:`controller`
        gives the compensating law instead: extension, docs/design.md §9.2).

        Raises
        ------
        ValueError
            A commanded ``reference`` to a scenario whose ``reference_source`` is ``paper``.
        """
        scn = self.scenario
        if reference is None:
            return class1_control(xh, t, scn.controller, scn.model)
        if self._feedforward is None:
            raise ValueError("a commanded reference, but reference_source is 'paper'")
        return class1_control(xh, t, scn.controller, scn.model, self._feedforward(reference))

    def retune_plant(self, plant: JointPlant) -> None:
        """The true constants (``true_values``) for a running plant."""
        retune(plant, Class1Plant, model=self.scenario.plant_model)

    def retune_observer(self, observer: JointObserver) -> None:
        """New gains and nominal constants for a running observer."""
        retune(observer, Class1Observer, gains=self.scenario.observer, model=self.scenario.model)
