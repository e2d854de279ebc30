"""The SymPy work on a class-(1) description, once per set of expressions (issue 27).

:func:`_compile` parses f1, g, f2, x3d (and x1d, or solves it from f2 with
:func:`_solve_x1d`), derives the reference and the Jacobian and lambdifies them, cached
by the expressions' text; :func:`_select_branch` picks the reference whose x1d(0) is real
and nearest 0 (:mod:`ums_control.core.class1`'s module doc).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Literal

import numpy as np
import sympy

from .batch_expressions import HoistedFunction, compile_hoisted
from .class1_base import Class1Error
from .expressions import (
    STATE_NAMES,
    TIME_NAME,
    ExpressionError,
    NumericFunction,
    compile_functions,
    derivative,
    parse_expression,
    symbol,
)
from .scalar_expressions import BindableFunction, compile_bindable

X1D_NEAREST_ZERO_TOL = 1e-9
"""Largest imaginary part [state unit] of a SymPy solution still taken as real at t = 0."""


@dataclass(frozen=True)
class _Compiled:
    """What the SymPy work gives for one set of expressions (cached by their text)."""

    f: tuple[Any, Any, Any]
    drift: BindableFunction
    drift_batch: HoistedFunction
    """f1, g, f2 for a batch: constant factors computed once (:mod:`.batch_expressions`)."""
    jacobian: NumericFunction
    x1d_source: Literal["given", "solved"]
    references: tuple[tuple[Any, ...], ...]
    """Candidate references, each (x1d, x2d, x2d_dot, x3d, x4d, x4d_dot) in SymPy."""
    reference_functions: tuple[BindableFunction, ...]


@lru_cache(maxsize=64)
def _compile(
    constants: tuple[str, ...], f1: str, g: str, f2: str, x3d: str, x1d: str
) -> _Compiled:
    """Parse, derive and lambdify once per set of expressions (values stay arguments)."""
    xs = [symbol(n) for n in STATE_NAMES]
    t = symbol(TIME_NAME)
    cs = [symbol(n) for n in constants]
    fe = (
        parse_expression("f1", f1, STATE_NAMES, constants),
        parse_expression("g", g, STATE_NAMES, constants),
        parse_expression("f2", f2, STATE_NAMES, constants),
    )
    x3 = parse_expression("x3d", x3d, (TIME_NAME,), constants)
    x4, x4_dot = derivative(x3, t), derivative(x3, t, 2)
    if x1d:
        x1s = [parse_expression("x1d", x1d, (TIME_NAME,), constants)]
        source: Literal["given", "solved"] = "given"
    else:
        x1s = _solve_x1d(fe[2], xs, x3, x4_dot)
        source = "solved"
    refs = []
    functions = []
    for x1 in x1s:
        ref = (x1, derivative(x1, t), derivative(x1, t, 2), x3, x4, x4_dot)
        try:
            functions.append(compile_bindable("reference", [t, *cs], list(ref), len(cs)))
        except ExpressionError as exc:
            if source == "given":
                raise Class1Error("x1d", f"{exc.reason}: {exc.text}") from None
            continue  # one of several solutions, undefined: the others remain
        refs.append(ref)
    if not refs:
        raise Class1Error(
            "x1d", "f2(x1, x3d) = ẍ3d gives an undefined x1d (a division by zero, log(0) …)"
        )
    jac = [derivative(f, x) for f in (fe[0], fe[2]) for x in xs]
    return _Compiled(
        f=fe,
        drift=compile_bindable("f1, g, f2", [*xs, *cs], list(fe), len(cs)),
        drift_batch=compile_hoisted(xs, cs, list(fe)),
        jacobian=compile_functions("jacobian of f1, f2", [*xs, *cs], jac),
        x1d_source=source,
        references=tuple(refs),
        reference_functions=tuple(functions),
    )


def _solve_x1d(f2: Any, xs: Sequence[Any], x3d: Any, x3d_ddot: Any) -> list[Any]:
    """Every SymPy solution x1 of f2(x1, x3d) = ẍ3d, as expressions in t (module doc)."""
    used = [n for n, x in zip(STATE_NAMES, xs) if f2.has(x)]
    moving = [n for n in ("x2", "x4") if n in used]
    if moving:
        raise Class1Error(
            "x1d",
            f"f2 depends on {' and '.join(moving)}, so x1d cannot be solved from it: "
            "give system.x1d",
        )
    if "x1" not in used:
        raise Class1Error("x1d", "f2 does not depend on x1, so x1d cannot be solved from it")
    x3_, acc = sympy.Dummy("x3", real=True), sympy.Dummy("a", real=True)
    eq = f2.xreplace({xs[2]: x3_}) - acc
    try:
        found = sympy.solve(eq, xs[0], dict=False)
    except Exception:  # noqa: BLE001 - any SymPy failure means: no closed form
        found = []
    sols = [s for s in found if not s.has(sympy.I)]
    if not sols:
        raise Class1Error(
            "x1d", "SymPy cannot solve f2(x1, x3d) = ẍ3d for x1 in closed form: give system.x1d"
        )
    return [s.xreplace({x3_: x3d, acc: x3d_ddot}) for s in sols]


def _select_branch(c: _Compiled, values: tuple[float, ...]) -> int:
    """Index of the reference whose x1d(0) is real and nearest 0 (module doc).

    Of two solutions equally near 0 (±√·) the positive one is kept, whatever order
    SymPy returns them in.
    """
    if len(c.references) == 1:
        return 0
    best, best_key = -1, (math.inf, math.inf)
    for i, fn in enumerate(c.reference_functions):
        try:
            with np.errstate(all="ignore"):
                v = complex(fn(0.0, *values)[0])
        except (ValueError, TypeError, ZeroDivisionError, OverflowError):
            continue
        key = (abs(v.real), -v.real)
        if math.isfinite(v.real) and abs(v.imag) <= X1D_NEAREST_ZERO_TOL and key < best_key:
            best, best_key = i, key
    if best < 0:
        raise Class1Error("x1d", "f2(x1, x3d(0)) = ẍ3d(0) has no real solution x1 at t = 0")
    return best
