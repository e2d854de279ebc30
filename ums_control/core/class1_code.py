"""A plant of the paper's class (Eq. 1) given by Python code (a plug-in, design: issue 27).

:class:`Class1Code` is what :class:`~ums_control.core.class1.Class1Model` is for
expressions, for numpy callables: f1, g, f2 of Eq. 1 and the references, so the same
laws (:mod:`ums_control.core.class1_laws`), the same loop
(:class:`~ums_control.core.class1_sim.Class1Loop`), the batches and the gain check run
it unchanged. No SymPy: what the expression model derives symbolically the plug-in
gives as code (docs/systems.md "Systems that need code"):

* ``f1, g, f2(x1, x2, x3, x4, *constants)``: floats or arrays of shape (B,) in, the
  same out (numpy functions only, no ``math``: a batch calls them on arrays);
* ``x3d(t, *constants) -> (x3d, ẋ3d, ẍ3d)`` and ``x1d(t, *constants) -> (x1d, ẋ1d,
  ẍ1d)``: the references and their first two time derivatives (Eq. 1's x4d = ẋ3d,
  ẋ4d = ẍ3d, x2d = ẋ1d, ẋ2d = ẍ1d). x1d is required: nothing solves f2 for it;
* optionally ``jacobian(x1, x2, x3, x4, *constants) -> (∂f1/∂x1 … ∂f1/∂x4,
  ∂f2/∂x1 … ∂f2/∂x4)`` for the gain check; without it, central differences
  (:data:`JACOBIAN_STEP`), which only ``check-gains`` and ``tune`` use, never a run;
* optionally ``reference_period`` [s] (the gain check samples one period), else None.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from ._ops import Real
from .class1_base import (
    Class1Error,
    Class1Reference,
    _check_values,
    check_reference_samples,
    on_states,
    shaped,
)
from .expressions import check_constant_names

__all__ = ["JACOBIAN_STEP", "Class1Code"]

JACOBIAN_STEP = 1e-6
"""Relative step h of the central differences (∂f/∂xi ≈ (f(xi + h') − f(xi − h'))/2h',
h' = h·max(1, |xi|)) when a plug-in gives no Jacobian (error O(h'²) on smooth f)."""

StateFunction = Callable[..., Any]
"""``fn(x1, x2, x3, x4, *constants)``: one term of Eq. 1."""
TimeFunction = Callable[..., Any]
"""``fn(t, *constants) -> (value, first derivative, second derivative)``."""


@dataclass(frozen=True)
class Class1Code:
    """A system of class (1) from numpy callables, with its nominal constants.

    Attributes
    ----------
    name : str
        Label in reports and figures.
    constants : tuple of str
        Names of the constants, in the order the callables take them.
    values : tuple of float
        Their nominal values (the observer's and controller's model).
    f1, g, f2 : callable
        ``(x1, x2, x3, x4, *values)`` → the drift of the actuated coordinate, the input
        gain (g ≠ 0, Assumption 1) and the drift of the unactuated one (Eq. 1).
    x3d, x1d : callable
        ``(t, *values)`` → (reference, its first and second time derivatives).
    jacobian : callable or None
        ``(x1, x2, x3, x4, *values)`` → 8 partial derivatives of f1 then f2; None:
        central differences.
    reference_period : float or None
        Period [s] of the reference (the gain check samples one), None: not periodic.
    state_units : tuple of 4 str
    effort_unit : str

    Raises
    ------
    Class1Error
        Values that do not match the constants, a callable that is not callable, or
        that does not take its arguments (the key named).
    """

    name: str
    constants: tuple[str, ...]
    values: tuple[float, ...]
    f1: StateFunction
    g: StateFunction
    f2: StateFunction
    x3d: TimeFunction
    x1d: TimeFunction
    jacobian_fn: StateFunction | None = None
    reference_period: float | None = None
    state_units: tuple[str, str, str, str] = ("", "", "", "")
    effort_unit: str = ""

    def __post_init__(self) -> None:
        names = check_constant_names(tuple(self.constants))
        object.__setattr__(self, "constants", names)
        object.__setattr__(self, "values", _check_values(names, self.values))
        if len(self.state_units) != 4:
            raise Class1Error("state_units", f"needs 4 units, got {len(self.state_units)}")
        object.__setattr__(self, "state_units", tuple(self.state_units))
        for key in ("f1", "g", "f2", "x3d", "x1d"):
            if not callable(getattr(self, key)):
                raise Class1Error(
                    key, f"must be a callable, got {type(getattr(self, key)).__name__}"
                )
        if self.jacobian_fn is not None and not callable(self.jacobian_fn):
            raise Class1Error("jacobian", "must be a callable or None")
        p = self.reference_period
        if p is not None and not (math.isfinite(p) and p > 0.0):
            raise Class1Error("reference_period", f"must be a positive period [s], got {p!r}")
        try:  # each callable once, at t = 0 and x = 0: a wrong signature fails here
            self.drift(0.0, 0.0, 0.0, 0.0)
            self.reference(0.0)
        except Class1Error:
            raise
        except Exception as exc:  # a plug-in's failure: one line naming it
            raise Class1Error(self.name, f"{type(exc).__name__}: {exc}") from None

    @property
    def x1d_source(self) -> Literal["given", "solved"]:
        """Always ``given`` (the plug-in's x1d)."""
        return "given"

    def with_values(self, values: Sequence[float]) -> Class1Code:
        """The same system with other constants (the true plant; a run-time change)."""
        return dataclasses.replace(self, values=tuple(values))

    def drift(self, x1: Real, x2: Real, x3: Real, x4: Real) -> tuple[Real, Real, Real]:
        """(f1(x), g(x), f2(x)) of Eq. 1 at the nominal constants (floats or (B,) arrays)."""
        v = self.values
        return self.f1(x1, x2, x3, x4, *v), self.g(x1, x2, x3, x4, *v), self.f2(x1, x2, x3, x4, *v)

    def batch_drift(self, values: Sequence[Any]) -> Callable[..., tuple[Any, Any, Any]]:
        """``fn(x1, x2, x3, x4) -> (f1, g, f2)`` at constants ``values`` (floats, or
        arrays of shape (B,) drawn per run)."""
        v = tuple(values)
        f1, g, f2 = self.f1, self.g, self.f2

        def fn(x1: Any, x2: Any, x3: Any, x4: Any) -> tuple[Any, Any, Any]:
            return f1(x1, x2, x3, x4, *v), g(x1, x2, x3, x4, *v), f2(x1, x2, x3, x4, *v)

        return fn

    def g_on(self, x: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """g(x) on states ``x`` of shape (..., 4)."""
        return on_states(self.drift, x)[1]

    def reference(self, t: Real) -> Class1Reference:
        """The desired states at time ``t`` [s] (float, or an array of times)."""
        v = self.values
        x1d, x2d, x2d_dot = self.x1d(t, *v)
        x3d, x4d, x4d_dot = self.x3d(t, *v)
        return Class1Reference(*shaped([x1d, x2d, x2d_dot, x3d, x4d, x4d_dot], t))

    def jacobian(self, t: Real) -> tuple[tuple[Real, ...], tuple[Real, ...]]:
        """(∂f1/∂x1 … ∂f1/∂x4), (∂f2/∂x1 … ∂f2/∂x4) along the reference at ``t`` [s]:
        the plug-in's, or central differences (:data:`JACOBIAN_STEP`)."""
        r = self.reference(t)
        x = [r.x1d, r.x2d, r.x3d, r.x4d]
        v = self.values
        j: Sequence[Any]
        if self.jacobian_fn is not None:
            j = self.jacobian_fn(*x, *v)
        else:
            j = [[], []]
            for i in range(4):
                xi = np.asarray(x[i], dtype=float)
                h = JACOBIAN_STEP * np.maximum(1.0, np.abs(xi))
                up = [xi + h if k == i else x[k] for k in range(4)]
                dn = [xi - h if k == i else x[k] for k in range(4)]
                for n, f in enumerate((self.f1, self.f2)):
                    j[n].append((np.asarray(f(*up, *v)) - np.asarray(f(*dn, *v))) / (2.0 * h))
            j = [*j[0], *j[1]]
        j = shaped(j, t) if isinstance(t, np.ndarray) else [float(e) for e in j]
        return tuple(j[:4]), tuple(j[4:])

    def linearisation(self, t: Real) -> tuple[Real, Real]:
        """(κ, w) = (∂f2/∂x1, −∂f2/∂x3) along the reference at ``t`` [s]
        (:meth:`Class1Model.linearisation <ums_control.core.class1.Class1Model.linearisation>`)."""
        _, d2 = self.jacobian(t)
        return d2[0], -d2[2]

    def check_reference(self, duration: float, dt: float) -> None:
        """Refuse a reference that is not finite, or g = 0, on t = k·dt in [0, T]
        (as :meth:`ums_control.core.class1.Class1Model.check_reference`).

        Raises
        ------
        Class1Error
            The first sample where it fails, with its time.
        """
        check_reference_samples(self.reference, self.g_on, duration, dt, "is not finite")
