"""Expressions compiled for a single run: the constants bound once, the same numbers.

:func:`~ums_control.core.expressions.compile_functions` takes the system's constants as
arguments at every call: ``drift(x1, x2, x3, x4, L, I, m, K, B_m, J, g)`` passes eleven
floats where the hand-written FJM passes four, and recomputes the common
subexpressions that depend on the constants only (``_c0 = 1/J``) at every call. In a
single run the constants do not change, so :func:`compile_bindable` splits SymPy's
common subexpressions (the same ``cse`` as ``compile_functions``) into those over the
constants only and the rest; :meth:`BindableFunction.bind` computes the former once
and gives a function of the varying arguments whose code is the rest, with the
constants and those subexpressions as its globals. Every operation is the one
``compile_functions`` performs, in the same order, on the same floats: the numbers are
equal bit for bit (``test/core/test_scalar_expressions.py``); only the work per call
is smaller (``ums-control benchmark``: :mod:`ums_control.bench.class1`).

Arrays (a batch) and the cases where :mod:`math` raises (a domain error, a division by
zero: numpy's ``nan``/``inf`` instead) go through the full ``compile_functions`` call,
as before.
"""

from __future__ import annotations

import types
from collections.abc import Callable, Sequence
from typing import Any

import sympy

from .expressions import (
    NumericFunction,
    checked_expressions,
    common,
    compile_functions,
    real_in_python,
)

__all__ = ["BindableFunction", "compile_bindable"]

_MATH_ERRORS = (ValueError, ZeroDivisionError, OverflowError, TypeError)
"""What :mod:`math` raises where numpy gives ``nan``/``inf`` (TypeError: an array)."""


class BindableFunction:
    """A :data:`~ums_control.core.expressions.NumericFunction` whose trailing arguments
    (the constants) can be bound once (module doc).

    Calling it is calling the ``compile_functions`` result; :meth:`bind` gives the
    function of the leading (varying) arguments.
    """

    def __init__(
        self,
        call: NumericFunction,
        step: Callable[..., Any] | None,
        coefficients: Callable[..., Sequence[Any]] | None,
        names: tuple[str, ...],
    ) -> None:
        self._call = call
        self._step = step
        self._coefficients = coefficients
        self._names = names

    def __call__(self, *values: Any) -> Sequence[Any]:
        """The expressions at ``values`` (all arguments), floats or arrays."""
        return self._call(*values)

    def _scalar(self, values: tuple[Any, ...]) -> Callable[..., Sequence[Any]] | None:
        """The per-call code at ``values`` on floats, or None (math raises on them)."""
        step, coefficients = self._step, self._coefficients
        if step is None or coefficients is None:
            return None
        try:
            coefs = tuple(coefficients(*values))
        except _MATH_ERRORS:
            return None
        namespace = dict(step.__globals__)
        namespace.update(zip(self._names, (*values, *coefs)))
        return types.FunctionType(step.__code__, namespace, step.__name__)

    def bind(self, values: Sequence[Any]) -> NumericFunction:
        """``fn(*varying) -> list``: this function with its trailing arguments ``values``.

        Equal bit for bit to ``self(*varying, *values)`` on floats and on arrays.
        """
        vals = tuple(values)
        call = self._call
        scalar = self._scalar(vals)
        if scalar is None:

            def full(*varying: Any) -> Sequence[Any]:
                return call(*varying, *vals)

            return full

        def fn(*varying: Any) -> Sequence[Any]:
            first = type(varying[0])
            if first is float or first is int:
                try:
                    return scalar(*varying)
                except _MATH_ERRORS:
                    pass
            return call(*varying, *vals)

        return fn


def compile_bindable(
    key: str, args: Sequence[sympy.Symbol], exprs: Sequence[sympy.Expr], constants: int
) -> BindableFunction:
    """:func:`~ums_control.core.expressions.compile_functions` whose last ``constants``
    arguments :meth:`BindableFunction.bind` can fix (module doc).

    Parameters
    ----------
    key : str
        What is compiled, for messages.
    args : sequence of sympy.Symbol
        The positional arguments: the varying ones first, then ``constants`` constants.
    exprs : sequence of sympy.Expr
    constants : int
        How many trailing arguments are constants.

    Raises
    ------
    ExpressionError
        As ``compile_functions``.
    """
    call = compile_functions(key, args, exprs)
    safe, renamed = checked_expressions(key, args, exprs)
    if not real_in_python(renamed):
        return BindableFunction(call, None, None, ())
    n = len(safe) - constants
    varying, fixed = safe[:n], safe[n:]
    reps, reduced = common(renamed)
    known = set(fixed)
    hoisted, rest = [], []
    for sym, expr in reps:
        if expr.free_symbols <= known:
            hoisted.append((sym, expr))
            known.add(sym)
        else:
            rest.append((sym, expr))

    def split(part: list[Any]) -> Callable[[Any], Any]:
        return lambda e: (part, e)

    step = sympy.lambdify(varying, reduced, modules="math", cse=split(rest))
    coefficients = sympy.lambdify(
        fixed, [s for s, _ in hoisted], modules="math", cse=split(hoisted)
    )
    names = tuple(str(s) for s in fixed) + tuple(str(s) for s, _ in hoisted)
    return BindableFunction(call, step, coefficients, names)
