"""Expressions compiled for a batch: the constant factors computed once, not every step.

:func:`~ums_control.core.expressions.compile_functions` evaluates an expression as SymPy
prints it: ``(K/J)*(x3 - x1)`` becomes ``-_a7*_c0*_c1``, three operations on arrays of
shape (B,) where the FJM's hand-written ``kj*(x3 - x1)`` has one, because K/J is
multiplied into the state term at every evaluation. In a batch the constants do not
change during the run, so :func:`compile_hoisted` lifts every subexpression that depends
on the constants only (a product's constant factors, a sum's constant terms, a
function of constants) out of the expression: it is computed once per batch
(:meth:`HoistedFunction.bind`: floats, or arrays of shape (B,) for constants drawn per
run), and the per-step function takes the state and these coefficients. Its cost per
step is then that of the hand-written FJM (``ums-control benchmark``:
:mod:`ums_control.bench.class1`).

The numbers are those of the same expression, with the constant factors grouped first:
(K·(1/J))·x instead of (K·x)·(1/J), a difference of the last bit of a product, so a
batch equals single runs to rounding (≤ 1e-12 over a run, tested), not bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import sympy

from .expressions import NumericFunction

__all__ = ["HoistedFunction", "compile_hoisted"]


class HoistedFunction:
    """Expressions split into constant coefficients and a per-step function (module doc).

    Use :meth:`bind` with the constants' values, then call the bound function with the
    varying arguments.
    """

    def __init__(self, coefficients: Callable[..., Sequence[Any]], step: Callable[..., Any]):
        self._coefficients = coefficients
        self._step = step

    def bind(self, values: Sequence[Any]) -> NumericFunction:
        """The per-step function at ``values`` (floats, or arrays of shape (B,)).

        Returns ``fn(*varying) -> list`` of the expressions.
        """
        coefs = tuple(self._coefficients(*values)) if values else ()
        step = self._step

        def fn(*varying: Any) -> Sequence[Any]:
            return step(*varying, *coefs)  # type: ignore[no-any-return]

        return fn


def _hoist(exprs: Sequence[Any], varying: set[Any]) -> tuple[list[Any], dict[Any, Any]]:
    """Each expression with its constant-only subexpressions replaced by symbols."""
    coefs: dict[Any, Any] = {}

    def constant(e: Any) -> Any:
        if e.is_Number:
            return e
        if e not in coefs:
            coefs[e] = sympy.Symbol(f"_p{len(coefs)}", real=True)
        return coefs[e]

    def visit(e: Any) -> Any:
        if not (e.free_symbols & varying):
            return constant(e)
        if e.is_Mul or e.is_Add:
            const = [a for a in e.args if not (a.free_symbols & varying)]
            rest = [visit(a) for a in e.args if a.free_symbols & varying]
            if const:
                rest.insert(0, constant(e.func(*const)))
            return e.func(*rest, evaluate=False)
        if not e.args:
            return e
        return e.func(*[visit(a) for a in e.args], evaluate=False)

    return [visit(sympy.sympify(e)) for e in exprs], coefs


def compile_hoisted(
    varying: Sequence[sympy.Symbol], constants: Sequence[sympy.Symbol], exprs: Sequence[Any]
) -> HoistedFunction:
    """Compile ``exprs`` over ``varying`` (the state, t) and ``constants`` for a batch.

    Parameters
    ----------
    varying : sequence of sympy.Symbol
        Arguments that change every step (x1 … x4, or t).
    constants : sequence of sympy.Symbol
        Arguments fixed for a batch (the system's constants).
    exprs : sequence of sympy.Expr
        Expressions over both (already checked by ``compile_functions``).

    Returns
    -------
    HoistedFunction
    """
    body, coefs = _hoist(exprs, set(varying))
    symbols = list(coefs.values())

    def cse(e: Any) -> Any:
        return sympy.cse(e, symbols=sympy.numbered_symbols("_c"))

    step = sympy.lambdify([*varying, *symbols], body, modules="numpy", cse=cse)
    values = [sympy.Float(sympy.N(e, 17), 17) if e.is_number else e for e in coefs]
    coefficients = sympy.lambdify(list(constants), values, modules="numpy")
    return HoistedFunction(coefficients, step)
