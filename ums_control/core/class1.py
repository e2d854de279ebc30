"""A plant of the paper's class (Eq. 1) given by expressions (design: issue 27).

Eq. 1: ``ẋ1 = x2, ẋ2 = f1(x) + g(x)·u + d1, ẋ3 = x4, ẋ4 = f2(x) + d2``, with x1 the
actuated and x3 the unactuated coordinate. :class:`Class1Model` holds f1, g, f2 and
the reference x3d(t) (optionally x1d(t)) as strings over the state, the time and
named constants (grammar: :mod:`ums_control.core.expressions`), their nominal values,
and the units for figures. It compiles them once and offers

* f1, g, f2 on numpy arrays (:meth:`Class1Model.f1` …) and, for the laws, all three at
  once on components (:attr:`Class1Model.drift`, floats or arrays of shape (B,));
* the reference of every state (:meth:`Class1Model.reference`): x4d = ẋ3d and
  ẋ4d = ẍ3d symbolically; x1d either given, or, when f2 depends on neither x2 nor x4,
  solved by SymPy from f2(x1d, x3d) = ẍ3d with the nominal constants (the flat-output
  feed-forward; for Eq. 48 it is the FJM's x1d = x3d + (I·ẍ3d + m g L sin x3d)/K);
  then x2d = ẋ1d and ẋ2d = ẍ1d symbolically. Where SymPy finds several solutions the
  one nearest 0 at t = 0 is kept (each is one continuous branch);
* the start-up checks (:meth:`Class1Model.check_reference`): the reference stays in
  its domain over [0, T] and g ≠ 0 along it, else the time where it fails;
* the linearisation about the reference used by the gain check (:meth:`jacobian`,
  :meth:`linearisation`: κ = ∂f2/∂x1 and w = −∂f2/∂x3) and the reference's period
  (:attr:`reference_period`) over which it samples them.

The SymPy work is :mod:`.class1_compile`; the error, the reference tuple and the start-up
check shared with :class:`~ums_control.core.class1_code.Class1Code` are :mod:`.class1_base`.

Errors are :class:`~ums_control.core.class1_base.Class1Error` (or the parser's
:class:`~ums_control.core.expressions.ExpressionError`), both ``ValueError``, one line
naming the key.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
import sympy

from ._ops import Real
from .class1_base import (
    Class1Error,
    Class1Reference,
    DriftFunction,
    _check_values,
    check_reference_samples,
    on_states,
    shaped,
)
from .class1_compile import _compile, _Compiled, _select_branch
from .expressions import TIME_NAME, NumericFunction, check_constant_names, symbol

__all__ = ["Class1Expressions", "Class1Model"]


@dataclass(frozen=True)
class Class1Expressions:
    """The expression strings of a class-(1) system (parameter keys ``system.*``).

    Attributes
    ----------
    f1, g, f2 : str
        Drift of the actuated coordinate, input gain (g ≠ 0, Assumption 1) and drift of
        the unactuated coordinate, in ``x1 … x4`` and the constants.
    x3d : str
        Reference of the unactuated coordinate, in ``t`` [s] and the constants.
    x1d : str
        Reference of the actuated coordinate, or ``""``: solved from f2 (module doc).
    """

    f1: str
    g: str
    f2: str
    x3d: str
    x1d: str = ""


@dataclass(frozen=True)
class Class1Model:
    """A system of class (1) from expressions, with its nominal constants.

    Attributes
    ----------
    name : str
        Label in reports and figures.
    constants : tuple of str
        Names the expressions may use.
    values : tuple of float
        Their nominal values (the observer's and controller's model); the plant's
        true values are another model, :meth:`with_values`.
    expressions : Class1Expressions
    state_units : tuple of 4 str
        Units of x1 … x4 for figures (optional).
    effort_unit : str
        Unit of u (optional).

    Raises
    ------
    ExpressionError
        An expression or a constant's name outside the grammar.
    Class1Error
        Values that do not match the constants or are not finite; no x1d given while
        f2 depends on x2 or x4, or is not solvable for x1; no real x1d at t = 0.
    """

    name: str
    constants: tuple[str, ...]
    values: tuple[float, ...]
    expressions: Class1Expressions
    state_units: tuple[str, str, str, str] = ("", "", "", "")
    effort_unit: str = ""

    def __post_init__(self) -> None:
        names = check_constant_names(tuple(self.constants))
        object.__setattr__(self, "constants", names)
        object.__setattr__(self, "values", _check_values(names, self.values))
        ex = self.expressions
        _compile(names, ex.f1, ex.g, ex.f2, ex.x3d, ex.x1d.strip())
        self._branch  # noqa: B018 - selects x1d now, so a bad description fails here

    @classmethod
    def build(
        cls,
        *,
        name: str,
        constants: Sequence[str],
        values: Sequence[float],
        f1: str,
        g: str,
        f2: str,
        x3d: str,
        x1d: str = "",
        state_units: Sequence[str] = ("", "", "", ""),
        effort_unit: str = "",
    ) -> Class1Model:
        """The model of the parameter keys ``system.*`` (flat keyword arguments)."""
        units = tuple(state_units)
        if len(units) != 4:
            raise Class1Error("state_units", f"needs 4 units, got {len(units)}")
        return cls(
            name,
            tuple(constants),
            tuple(values),
            Class1Expressions(f1, g, f2, x3d, x1d),
            (units[0], units[1], units[2], units[3]),
            effort_unit,
        )

    def __getstate__(self) -> dict[str, Any]:
        """The fields only: the compiled functions are rebuilt (from the cache) on load.

        So a model pickles (to a Dask worker, a process pool) as its description.
        """
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def __setstate__(self, state: dict[str, Any]) -> None:
        for name, value in state.items():
            object.__setattr__(self, name, value)
        self.__post_init__()

    def with_values(self, values: Sequence[float]) -> Class1Model:
        """The same system with other constants (the true plant; a run-time change)."""
        return dataclasses.replace(self, values=tuple(values))

    # ------------------------------------------------------------------ internals

    @cached_property
    def _compiled(self) -> _Compiled:
        ex = self.expressions
        return _compile(self.constants, ex.f1, ex.g, ex.f2, ex.x3d, ex.x1d.strip())

    @cached_property
    def _branch(self) -> int:
        return _select_branch(self._compiled, self.values)

    @cached_property
    def _reference(self) -> NumericFunction:
        return self._compiled.reference_functions[self._branch].bind(self.values)

    # ------------------------------------------------------------------ the model

    @property
    def x1d_source(self) -> Literal["given", "solved"]:
        """``given`` (the file's x1d) or ``solved`` (from f2, module doc)."""
        return self._compiled.x1d_source

    @property
    def symbolic(self) -> dict[str, Any]:
        """SymPy expressions: f1, g, f2 and the reference x1d … x4d_dot (in t)."""
        c = self._compiled
        out = dict(zip(("f1", "g", "f2"), c.f))
        out.update(zip(Class1Reference._fields, c.references[self._branch]))
        return out

    @cached_property
    def drift(self) -> DriftFunction:
        """``drift(x1, x2, x3, x4) -> (f1(x), g(x), f2(x))`` of Eq. 1 at the nominal constants.

        Components are floats (a single run) or arrays of shape (B,) (a batch); a term
        that does not depend on the state comes back as a float. The function is bound
        to :attr:`values` once per model (:mod:`ums_control.core.scalar_expressions`:
        the same numbers, less work per call than passing the constants each time).
        """
        return self._compiled.drift.bind(self.values)

    def batch_drift(self, values: Sequence[Any]) -> NumericFunction:
        """``fn(x1, x2, x3, x4) -> (f1, g, f2)`` on arrays of shape (B,) at constants
        ``values`` (floats, or arrays of shape (B,) drawn per run), the constant factors
        computed once here (:mod:`ums_control.core.batch_expressions`)."""
        return self._compiled.drift_batch.bind(values)

    def f1(self, x: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """f1(x) on states ``x`` of shape (..., 4)."""
        return self._on_states(x)[0]

    def g(self, x: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """g(x) on states ``x`` of shape (..., 4)."""
        return self._on_states(x)[1]

    def f2(self, x: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """f2(x) on states ``x`` of shape (..., 4)."""
        return self._on_states(x)[2]

    def _on_states(self, x: npt.ArrayLike) -> list[npt.NDArray[np.float64]]:
        return on_states(self.drift, x)

    def reference(self, t: Real) -> Class1Reference:
        """The desired states at time ``t`` [s] (float, or an array of times).

        For an array of times every state has the shape of ``t`` (a constant one too).
        """
        return Class1Reference(*shaped(self._reference(t), t))

    def jacobian(self, t: Real) -> tuple[tuple[Real, ...], tuple[Real, ...]]:
        """(∂f1/∂x1 … ∂f1/∂x4), (∂f2/∂x1 … ∂f2/∂x4) along the reference at ``t`` [s].

        For an array of times every entry has the shape of ``t`` (a constant one too).
        """
        r = self.reference(t)
        j = shaped(self._compiled.jacobian(r.x1d, r.x2d, r.x3d, r.x4d, *self.values), t)
        return tuple(j[:4]), tuple(j[4:])

    def linearisation(self, t: Real) -> tuple[Real, Real]:
        """(κ, w) = (∂f2/∂x1, −∂f2/∂x3) along the reference at ``t`` [s].

        The sliding dynamics on S = 0 linearised about the reference are
        (s + a)(s² + w) + κ·(β/α)·(s + b) = 0, a = σ1′(0), b = σ2′(0) (design:
        issue 27; the FJM's is κ = K/I, w = K/I + (m g L/I)·cos x3d).
        """
        _, d2 = self.jacobian(t)
        return d2[0], -d2[2]

    @cached_property
    def reference_period(self) -> float | None:
        """The reference's period [s] at the nominal constants, or None.

        SymPy's ``periodicity`` of x3d, and of x1d when the file gives it (a solved x1d
        depends on t only through x3d and ẍ3d), their least common multiple; None when
        a part is not periodic, the periods are incommensurate, or the reference is
        constant. The gain check samples one period (the FJM's 4π).
        """
        t = symbol(TIME_NAME)
        sym = self.symbolic
        parts = [sym["x3d"]] + ([sym["x1d"]] if self.x1d_source == "given" else [])
        periods = []
        try:
            for expr in parts:
                if not expr.has(t):
                    continue
                found = sympy.periodicity(expr, t)
                if found is None:
                    return None
                periods.append(found)
            if not periods:
                return None
            both = periods[0] if len(periods) == 1 else sympy.calculus.util.lcim(periods)
            if both is None:
                return None
            values = {symbol(n): sympy.Float(v) for n, v in zip(self.constants, self.values)}
            out = float(sympy.sympify(both).xreplace(values))
        except (TypeError, ValueError, NotImplementedError):
            return None
        return out if math.isfinite(out) and out > 0.0 else None

    def check_reference(self, duration: float, dt: float) -> None:
        """Refuse a reference that leaves its domain, or g = 0, on t = k·dt in [0, T].

        Parameters
        ----------
        duration : float
            T [s].
        dt : float
            Sample period [s].

        Raises
        ------
        Class1Error
            The first sample where a reference state is not finite (``x1d leaves its
            domain at t = 1.571 s``: asin beyond ±1, a division by zero …), or where g
            along the reference is zero, not finite, or has changed sign.
        """
        check_reference_samples(self.reference, self.g, duration, dt, "leaves its domain")
