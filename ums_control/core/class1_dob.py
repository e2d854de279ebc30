"""The disturbance observer and its compensation for any system of class (1): an extension.

Extension (not in the paper; docs/design.md §9.2, the FJM's §1.6 made generic). With
``observer.disturbance_gain`` ℓ = (ℓ1, ℓ2) ≠ 0 the class-(1) observer of
:mod:`~ums_control.core.class1_laws` carries the lumped disturbances d̂1, d̂2 of Eq. 1 (the
accelerations the nominal model misses: the file's d1, d2 and the model error
f_true − f_nominal, (g_true − g)·u, along the motion), Han's extended-state form:

- x̂̇2 = (Eq. 22's right-hand side) + d̂1, x̂̇4 = (Eq. 22's right-hand side) + d̂2;
- d̂̇1 = ℓ1·x̃1, d̂̇2 = ℓ2·x̃3 (:func:`class1_dob_observer_step`, explicit Euler with x̂).

With ``controller.disturbance_compensation`` the law (:class:`Class1DobController`) takes
f̂1 + d̂1 and f̂2 + d̂2 for f̂1, f̂2 in the equivalent control (Eq. 43 / Eq. 35), and the
reference follows docs/design.md §9's rule with the estimate, f2(x1d, x3d) + d̂2 = ẍ3d
(:class:`Class1DobFeedforward`): x1d = h(x3d, a), a = ẍ3d − d̂2, h the solution SymPy
gives of f2(h, q0) = a; x2d = ∂h/∂q0·ẋ3d + ∂h/∂a·(x⃛3d − ρ2) with ρ2 the low-passed rate of
d̂2 (``controller.disturbance_rate_filter``, as the FJM's ρ); ẋ2d the total derivative with
d̂̈2 taken as 0, as the FJM's §1.6 (:func:`_shifted_candidates`). For Eq. 48 this is §1.6's
x1d − d̂_l/K, x2d − ρ_l/K and §1.1's ẋ2d exactly.

Unlike the FJM's observer, which sends torques (J·d̂1, I·d̂2), a class-(1) observer has no
inertias: it passes d̂1, d̂2 themselves [state unit/s²] (the ``effort`` of
``joint_states/estimate`` on the nodes), and the offline run passes the same numbers, so a
lock-step run equals the offline run bit for bit.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np
import sympy

from ._ops import Real
from .class1 import Class1Model
from .class1_base import Class1Error, Class1Reference
from .class1_compile import _solve_x1d
from .class1_laws import Class1System, class1_control, class1_observer_rhs
from .controllers import FJMControllerGains, FJMControlOutput
from .disturbance_observer import check_compensation, extended_euler_step
from .expressions import (
    STATE_NAMES,
    TIME_NAME,
    ExpressionError,
    derivative,
    parse_expression,
    symbol,
)
from .observers import Estimate, ObserverGains
from .references import Derivatives
from .scalar_expressions import compile_bindable

__all__ = [
    "DOB_NEEDS_SOLVED_X1D",
    "Class1DobController",
    "Class1DobFeedforward",
    "class1_dob_observer_step",
    "dob_controller",
    "eso_stability",
]

DOB_NEEDS_SOLVED_X1D = (
    "disturbance_compensation (extension, not in the paper) moves x1d by solving "
    "f2(x1d, x3d) + d2_hat = x3d'' (docs/design.md §9.2); this system gives x1d as a "
    "function of t (or is a plug-in), which d2_hat cannot move: set it to false"
)
"""The one line refusing compensation where x1d is given, not solved."""


def class1_dob_observer_step(
    xh: Estimate,
    dh: tuple[Real, Real],
    y1: Real,
    y3: Real,
    u: Real,
    t: float,
    dt: float,
    gains: ObserverGains,
    model: Class1System,
) -> tuple[Estimate, tuple[Real, Real]]:
    """One explicit-Euler step of the extended class-(1) observer (module doc).

    Parameters
    ----------
    xh : tuple of 4
        x̂_k.
    dh : tuple of 2
        (d̂1, d̂2)_k [state unit/s²].
    y1, y3 : float or ndarray
        Measured x1, x3 (Eq. 3).
    u : float or ndarray
        Effort applied over the sample.
    t, dt : float
        Sample time and step [s].
    gains : ObserverGains
        With ``disturbance_gain`` ℓ [1/s³].
    model : Class1System
        The nominal model.

    Returns
    -------
    tuple
        (x̂_{k+1}, (d̂1, d̂2)_{k+1}).
    """
    f = class1_observer_rhs(xh, y1, y3, u, t, gains, model)
    return extended_euler_step(f, xh, dh, y1, y3, dt, gains)


@lru_cache(maxsize=64)
def _x3d_derivatives(constants: tuple[str, ...], x3d_text: str) -> Any:
    """x3d(t) and its first four derivatives, compiled once per (constants, x3d)."""
    t = symbol(TIME_NAME)
    x3 = parse_expression("x3d", x3d_text, (TIME_NAME,), constants)
    exprs = [x3] + [derivative(x3, t, i) for i in range(1, 5)]
    cs = [symbol(n) for n in constants]
    return compile_bindable(
        "x3d derivatives", [t, *cs], [sympy.sympify(e) for e in exprs], len(cs)
    )


@lru_cache(maxsize=64)
def _shifted_candidates(constants: tuple[str, ...], f2_text: str) -> tuple[Any, ...]:
    """Every solution h(q0, a) of f2(h, q0) = a, with x1d = h, x2d = h_q0·q1 + h_a·b and
    ẋ2d = h_q0q0·q1² + 2·h_q0a·q1·b + h_q0·q2 + h_aa·b² + h_a·q4 (the total derivatives
    along q̇0 = q1, q̇1 = q2, ȧ = b, ḃ = q4: d̂̈2 = 0), compiled as
    ``fn(q0, q1, q2, a, b, q4) -> (x1d, x2d, ẋ2d)``. Unlike a substitution of q2 − d̂2 for
    q2 in the commanded feed-forward, ẋ2d keeps the true ẍ3d where the chain rule puts it."""
    xs = [symbol(n) for n in STATE_NAMES]
    f2 = parse_expression("f2", f2_text, STATE_NAMES, constants)
    q0, q1, q2, a, b, q4 = (sympy.Dummy(n, real=True) for n in ("q0", "q1", "q2", "a", "b", "q4"))
    cs = [symbol(n) for n in constants]
    out = []
    for h in _solve_x1d(f2, xs, q0, a):
        h0, ha = sympy.diff(h, q0), sympy.diff(h, a)
        x2d = h0 * q1 + ha * b
        x2d_dot = (
            sympy.diff(h0, q0) * q1**2
            + 2 * sympy.diff(h0, a) * q1 * b
            + h0 * q2
            + sympy.diff(ha, a) * b**2
            + ha * q4
        )
        try:
            fn = compile_bindable(
                "disturbance feed-forward", [q0, q1, q2, a, b, q4, *cs], [h, x2d, x2d_dot], len(cs)
            )
        except ExpressionError:
            continue  # one of several solutions, undefined: the others remain
        out.append(fn)
    if not out:
        raise Class1Error("x1d", "f2(x1, x3d) = a gives an undefined x1d for every solution")
    return tuple(out)


class Class1DobFeedforward:
    """Desired states from x3d's derivatives and the estimate d̂2 (module doc).

    Parameters
    ----------
    model : Class1Model
        The nominal model; its x1d must be solved from f2.

    Raises
    ------
    Class1Error
        ``x1d`` given by the file, or a plug-in's model (:data:`DOB_NEEDS_SOLVED_X1D`).
    """

    def __init__(self, model: Any) -> None:
        if not isinstance(model, Class1Model) or model.x1d_source != "solved":
            raise Class1Error("controller.disturbance_compensation", DOB_NEEDS_SOLVED_X1D)
        ex = model.expressions
        self._functions = [
            fn.bind(model.values) for fn in _shifted_candidates(model.constants, ex.f2)
        ]
        self._paper = _x3d_derivatives(model.constants, ex.x3d).bind(model.values)
        self._branch: int | None = None

    def paper(self, t: float) -> Derivatives:
        """x3d of the file's ``system.x3d`` and its four derivatives at ``t`` [s]."""
        q = self._paper(t)
        return (q[0], q[1], q[2], q[3], q[4])

    def shifted(self, d: Derivatives, d2: Real, rate: Real) -> Class1Reference:
        """x1d, x2d, ẋ2d of f2(x1d, x3d) + ``d2`` = ẍ3d, ``rate`` the rate of d̂2 (module
        doc); ``d2``, ``rate`` floats or arrays of shape (B,) (a batch). The first call
        selects the solution (real, nearest 0: the rule of docs/design.md §9, d̂2 = 0
        there); later calls follow it."""
        q0, q1, q2, q3, q4 = d
        a, b = q2 - d2, q3 - rate
        if self._branch is None:
            self._branch = self._select(float(q0), float(np.ravel(a)[0]))
        x1d, x2d, x2d_dot = self._functions[self._branch](q0, q1, q2, a, b, q4)
        return Class1Reference(x1d, x2d, x2d_dot, q0, q1, q2)

    def _select(self, q0: float, a: float) -> int:
        best, best_key = -1, (math.inf, math.inf)
        for i, fn in enumerate(self._functions):
            with np.errstate(all="ignore"):
                v = complex(fn(q0, 0.0, 0.0, a, 0.0, 0.0)[0])
            key = (abs(v.real), -v.real)
            if math.isfinite(v.real) and v.imag == 0.0 and key < best_key:
                best, best_key = i, key
        if best < 0:
            raise Class1Error("x1d", f"f2(x1, x3d) = a has no real solution x1 at x3d = {q0:g}")
        return best


class Class1DobController:
    """The class-(1) law with the compensation of d̂1, d̂2 and its rate filter's state.

    Parameters
    ----------
    gains : FJMControllerGains
        With ``disturbance_compensation`` (floats, or arrays of shape (B,) for a batch).
    model : Class1Model
        The nominal model (x1d solved from f2).
    dt : float
        Sample period [s] of the rate's difference quotient and filter.
    system : Class1System, optional
        What the laws evaluate f1, g, f2 with (a batch's tabulated model); default ``model``.

    Attributes
    ----------
    z : float
        Always 0 (the integral extension is refused for class (1)).
    d_prev : float, ndarray or None
        d̂2 of the last sample controlled.
    d_rate : float or ndarray
        ρ2, the filtered rate of d̂2 [state unit/s³].
    """

    z: Real = 0.0

    def __init__(
        self, gains: FJMControllerGains, model: Any, dt: float, system: Any = None
    ) -> None:
        self.gains = gains
        self.model = model if system is None else system
        self.dt = dt
        self.feedforward = Class1DobFeedforward(model)
        self.d_prev: Real | None = None
        self.d_rate: Real = 0.0

    def reset(self) -> None:
        """No previous d̂2, ρ2 = 0 (the node re-initialises: activation, a restart, a gap)."""
        self.d_prev = None
        self.d_rate = 0.0

    def _rate(self, d2: Real, h: float) -> Real:
        """ρ2: (d̂2,k − d̂2,k−1)/h over the interval h since the previous sample (= ℓ2·x̃3 of
        sample k − 1 for h = dt) through a first-order low-pass of bandwidth ω_f,
        ρ_k = ρ_{k−1} + min(1, ω_f·h)·(r − ρ_{k−1}); 0 on the first sample and when ω_f = 0
        (the FJM's ρ of docs/design.md §1.6, on d̂2 instead of I·d̂2)."""
        wf = self.gains.disturbance_rate_filter
        if self.d_prev is not None and np.any(np.asarray(wf) > 0.0):
            raw = (d2 - self.d_prev) / h
            a = np.minimum(1.0, np.asarray(wf) * h)
            rate = self.d_rate + a * (raw - self.d_rate)
            self.d_rate = float(rate) if np.ndim(rate) == 0 else np.asarray(rate)
        self.d_prev = d2
        return self.d_rate

    def control(
        self,
        xh: tuple[Real, Real, Real, Real],
        t: Real,
        reference: Derivatives | None = None,
        d_hat: tuple[Real, Real] | None = None,
        interval: float | None = None,
    ) -> FJMControlOutput:
        """u_k from x̂_k, the reference at t_k and ``d_hat`` = (d̂1, d̂2)_k (module doc).

        ``reference``: a commanded x3d's derivatives at ``t``; None: the file's x3d(t).
        ``d_hat`` None (no estimate): the paper's law on the nominal reference.
        ``interval``: the measured time since the previous sample [s] (None: ``dt``).
        """
        ff = self.feedforward
        d = ff.paper(float(t)) if reference is None else reference
        if d_hat is None:
            return class1_control(xh, t, self.gains, self.model, ff.shifted(d, 0.0, 0.0))
        rate = self._rate(d_hat[1], self.dt if interval is None else interval)
        desired = ff.shifted(d, d_hat[1], rate)
        return class1_control(xh, t, self.gains, self.model, desired, d_hat)


def dob_controller(
    observer: ObserverGains,
    controller: FJMControllerGains,
    model: Any,
    dt: float,
    system: Any = None,
) -> Class1DobController | None:
    """The compensating controller of a run (``system`` as :class:`Class1DobController`'s),
    or None when ``disturbance_compensation`` is off (the paper's law runs).

    Raises
    ------
    ValueError
        Compensation without the observer's ℓ > 0, or for a model whose x1d is given
        (one line each).
    """
    if not controller.disturbance_compensation:
        return None
    check_compensation(observer, controller)
    return Class1DobController(controller, model, dt, system)


def eso_stability(gains: ObserverGains, dt: float) -> dict[str, Any]:
    """``check-gains``' check of the extended observer (docs/design.md §1.6, §9.2).

    Each channel's error (x̃1, x̃2, d̃1), with f's Jacobian and the sgn terms neglected, obeys
    s³ + η1 s² + η2 s + ℓ1 (link: η3, η4, ℓ2): Hurwitz iff η1·η2 > ℓ1 (Routh, all > 0); the
    explicit-Euler step at ``dt`` is stable iff the spectral radius of I + dt·A < 1, A the
    companion matrix of that polynomial.

    Returns
    -------
    dict
        ``channels``: per channel ``{"eta": (η_a, η_b), "l": ℓ, "routh_margin": η_a·η_b − ℓ,
        "radius": ρ}``; ``stable``: every channel with ℓ ≠ 0 Hurwitz and ρ < 1.
    """
    eta = [float(v) for v in gains.eta]
    out: list[dict[str, Any]] = []
    stable = True
    for (ea, eb), ell in zip(((eta[0], eta[1]), (eta[2], eta[3])), gains.disturbance_gain):
        lv = float(ell)
        a = np.array([[-ea, 1.0, 0.0], [-eb, 0.0, 1.0], [-lv, 0.0, 0.0]])
        radius = float(np.max(np.abs(np.linalg.eigvals(np.eye(3) + dt * a))))
        margin = ea * eb - lv
        out.append({"eta": (ea, eb), "l": lv, "routh_margin": margin, "radius": radius})
        if lv != 0.0:  # ℓ = 0: the paper's channel, nothing extended
            stable = stable and margin > 0.0 and radius < 1.0 and min(ea, eb) > 0.0
    return {"channels": out, "stable": stable}
