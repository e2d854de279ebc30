"""Expressions of a class-(1) system, parsed safely and compiled to numpy (design: issue 27).

A parameter file describes a plant of the paper's class (Eq. 1) by strings such as
``"k*(x3 - x1)/m1"``. They are untrusted text, so they are never handed to ``eval``
(nor to :func:`sympy.sympify`, which evaluates): :func:`parse_expression` parses them
with Python's :mod:`ast` and accepts only this grammar, node by node:

* numbers (finite int and float literals);
* names: the state ``x1 … x4`` and the time ``t`` where the key allows them, and the
  declared constants;
* ``+ - * / **``, unary minus, parentheses;
* calls of ``sin cos tan asin acos atan atan2 sinh cosh tanh exp log sqrt abs sign min
  max`` (positional arguments only).

Anything else (attributes, subscripts, lambdas, comparisons, strings, keyword
arguments, unknown names or functions) raises :class:`ExpressionError`, one line naming
the key and the offending text; the caller prefixes the file. The accepted tree is
built into a SymPy expression directly (for derivatives and solving), and
:func:`compile_functions` turns SymPy expressions into one numeric function that
returns all of them at once, usable on Python floats (a single run, via :mod:`math`)
and on arrays of shape ``(B,)`` (a batch, via numpy).

Literals become exact rationals (``9.81`` is ``981/100``), so derivatives and the
solution for x1d stay exact until evaluated.
"""

from __future__ import annotations

import ast
import keyword
import math
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import sympy

STATE_NAMES: tuple[str, str, str, str] = ("x1", "x2", "x3", "x4")
TIME_NAME = "t"
FUNCTIONS: Mapping[str, tuple[Any, int]] = {
    # name: (SymPy function, number of arguments; 0 means two or more)
    "sin": (sympy.sin, 1),
    "cos": (sympy.cos, 1),
    "tan": (sympy.tan, 1),
    "asin": (sympy.asin, 1),
    "acos": (sympy.acos, 1),
    "atan": (sympy.atan, 1),
    "atan2": (sympy.atan2, 2),
    "sinh": (sympy.sinh, 1),
    "cosh": (sympy.cosh, 1),
    "tanh": (sympy.tanh, 1),
    "exp": (sympy.exp, 1),
    "log": (sympy.log, 1),
    "sqrt": (sympy.sqrt, 1),
    "abs": (sympy.Abs, 1),
    "sign": (sympy.sign, 1),
    "min": (sympy.Min, 0),
    "max": (sympy.Max, 0),
}
"""The functions an expression may call (design: issue 27)."""

MAX_LENGTH = 2000
"""Longest expression accepted [characters] (bounds parse and SymPy time)."""
_MAX_MAGNITUDE = 1e300
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
_RESERVED = frozenset(
    {*STATE_NAMES, TIME_NAME, *FUNCTIONS, "numpy", "math", "builtins", "nan", "inf"}
)
_BINOPS: Mapping[type[ast.operator], Callable[[Any, Any], Any]] = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}


class ExpressionError(ValueError):
    """An expression (or a constant's name) that the grammar refuses.

    The message is one line, ``<key>: <reason> in '<text>'``; the caller adds the
    file. ``key``, ``text`` and ``reason`` are kept as attributes.
    """

    def __init__(self, key: str, text: str, reason: str) -> None:
        self.key = key
        self.text = text
        self.reason = reason
        shown = " ".join(text.split())
        if len(shown) > 80:
            shown = shown[:77] + "..."
        super().__init__(f"{key}: {reason} in {shown!r}")


def check_constant_names(names: Sequence[str], key: str = "constants") -> tuple[str, ...]:
    """Validate the declared constants' names and return them as a tuple.

    A name is a letter followed by letters, digits and ``_``, not a Python keyword,
    and none of ``x1 … x4``, ``t``, the function names, ``numpy``, ``math``,
    ``builtins``, ``nan``, ``inf``; names are unique.

    Raises
    ------
    ExpressionError
        On the first name that breaks a rule.
    """
    seen: set[str] = set()
    for name in names:
        if not isinstance(name, str) or not _NAME.match(name) or keyword.iskeyword(name):
            raise ExpressionError(key, str(name), "a constant's name must be an identifier")
        if name in _RESERVED:
            raise ExpressionError(key, name, f"{name!r} is reserved and cannot name a constant")
        if name in seen:
            raise ExpressionError(key, name, f"constant {name!r} is declared twice")
        seen.add(name)
    return tuple(names)


def symbol(name: str) -> sympy.Symbol:
    """The SymPy symbol of a state, time or constant name (all real)."""
    return sympy.Symbol(name, real=True)


def parse_expression(
    key: str, text: str, variables: Iterable[str], constants: Iterable[str]
) -> sympy.Expr:
    """Parse ``text`` under the grammar above into a SymPy expression.

    Parameters
    ----------
    key : str
        The parameter's key (``f1``, ``x3d`` …), for messages.
    text : str
        The expression.
    variables : iterable of str
        The state or time names this key may use (``x1 … x4`` for f1, g, f2; ``t`` for
        x3d, x1d, d1, d2).
    constants : iterable of str
        The declared constants (checked with :func:`check_constant_names` by the caller).

    Returns
    -------
    sympy.Expr
        Over :func:`symbol` of the names used.

    Raises
    ------
    ExpressionError
        Empty or too long text, a syntax error, or any node outside the grammar; the
        reason names the node (``attribute access``, ``unknown name 'os'``,
        ``'t' is not allowed in f1`` …).
    """
    if not isinstance(text, str):
        raise ExpressionError(key, str(text), "an expression must be a string")
    if not text.strip():
        raise ExpressionError(key, text, "empty expression")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(key, text, f"expression longer than {MAX_LENGTH} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError) as exc:
        reason = exc.msg if isinstance(exc, SyntaxError) else "cannot be parsed"
        raise ExpressionError(key, text, f"syntax error ({reason})") from None
    builder = _Builder(key, text, frozenset(variables), frozenset(constants))
    try:
        expr = builder.build(tree.body)
    except RecursionError:
        raise ExpressionError(key, text, "expression nested too deeply") from None
    return expr


class _Builder:
    """Walk an :mod:`ast` tree, accepting only the grammar, into SymPy."""

    def __init__(
        self, key: str, text: str, variables: frozenset[str], constants: frozenset[str]
    ) -> None:
        self.key = key
        self.text = text
        self.variables = variables
        self.constants = constants

    def fail(self, reason: str) -> ExpressionError:
        return ExpressionError(self.key, self.text, reason)

    def build(self, node: ast.expr) -> Any:
        if isinstance(node, ast.Constant):
            return self.number(node.value)
        if isinstance(node, ast.Name):
            return self.name(node.id)
        if isinstance(node, ast.BinOp):
            op = _BINOPS.get(type(node.op))
            if op is None:
                raise self.fail(f"operator {_describe(node.op)} is not allowed")
            left, right = self.build(node.left), self.build(node.right)
            if isinstance(node.op, ast.Div) and right == 0:
                raise self.fail("division by zero")
            if isinstance(node.op, ast.Pow):
                self.check_power(left, right)
            return self.finite(op(left, right))
        if isinstance(node, ast.UnaryOp):
            if not isinstance(node.op, ast.USub):
                raise self.fail(f"operator {_describe(node.op)} is not allowed")
            return -self.build(node.operand)
        if isinstance(node, ast.Call):
            return self.call(node)
        raise self.fail(f"{_describe(node)} is not allowed")

    def number(self, value: object) -> Any:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(f"literal {value!r} is not a number")
        if isinstance(value, float) and not math.isfinite(value):
            raise self.fail(f"number {value!r} is not finite")
        if abs(value) > _MAX_MAGNITUDE:
            raise self.fail(f"number {value!r} is too large")
        return sympy.Integer(value) if isinstance(value, int) else sympy.Rational(repr(value))

    def name(self, name: str) -> Any:
        if name in self.constants or name in self.variables:
            return symbol(name)
        if name in STATE_NAMES or name == TIME_NAME:
            raise self.fail(f"{name!r} is not allowed in {self.key}")
        if name in FUNCTIONS:
            raise self.fail(f"function {name!r} used without a call")
        raise self.fail(f"unknown name {name!r}")

    def call(self, node: ast.Call) -> Any:
        if not isinstance(node.func, ast.Name):
            raise self.fail(f"call of {_describe(node.func)} is not allowed")
        fname = node.func.id
        if fname not in FUNCTIONS:
            raise self.fail(f"function {fname!r} is not allowed")
        if node.keywords or any(isinstance(a, ast.Starred) for a in node.args):
            raise self.fail(f"{fname}() takes positional arguments only")
        func, arity = FUNCTIONS[fname]
        n = len(node.args)
        if (arity and n != arity) or (not arity and n < 2):
            want = f"{arity}" if arity else "at least 2"
            raise self.fail(f"{fname}() takes {want} argument(s), got {n}")
        return self.finite(func(*[self.build(a) for a in node.args]))

    def check_power(self, base: Any, exponent: Any) -> None:
        """Refuse constant powers whose value would not fit a float (``9**9**9``)."""
        if getattr(exponent, "is_number", False) and getattr(base, "is_number", False):
            try:
                b, e = complex(base), complex(exponent)
                if b == 0 and e.real < 0:
                    raise self.fail("division by zero")
                value = abs(b) ** e.real if b != 0 else 0.0
            except (OverflowError, TypeError):
                raise self.fail("number too large") from None
            if value > _MAX_MAGNITUDE:
                raise self.fail("number too large")
        elif getattr(exponent, "is_number", False):
            try:
                if abs(complex(exponent)) > 1000:
                    raise self.fail("exponent too large")
            except TypeError:
                raise self.fail("exponent is not a number") from None

    def finite(self, value: Any) -> Any:
        if value.has(sympy.zoo, sympy.oo, -sympy.oo, sympy.nan):
            raise self.fail("the expression is undefined (a division by zero, log(0) …)")
        if value.has(sympy.I) or (value.is_number and value.is_real is False):
            raise self.fail(f"{value} is not a real number")
        return value


def _describe(node: ast.AST) -> str:
    names = {
        ast.Attribute: "attribute access",
        ast.Subscript: "subscript",
        ast.Lambda: "lambda",
        ast.Compare: "comparison",
        ast.BoolOp: "boolean operator",
        ast.IfExp: "conditional expression",
        ast.List: "list",
        ast.Tuple: "tuple",
        ast.Dict: "dict",
        ast.Set: "set",
        ast.ListComp: "comprehension",
        ast.GeneratorExp: "generator",
        ast.DictComp: "comprehension",
        ast.SetComp: "comprehension",
        ast.JoinedStr: "f-string",
        ast.NamedExpr: "assignment",
        ast.Starred: "starred argument",
        ast.Await: "await",
        ast.Yield: "yield",
        ast.YieldFrom: "yield",
        ast.Call: "call",
        ast.FloorDiv: "'//'",
        ast.Mod: "'%'",
        ast.MatMult: "'@'",
        ast.BitAnd: "'&'",
        ast.BitOr: "'|'",
        ast.BitXor: "'^'",
        ast.LShift: "'<<'",
        ast.RShift: "'>>'",
        ast.UAdd: "unary '+'",
        ast.Not: "'not'",
        ast.Invert: "'~'",
    }
    return names.get(type(node), type(node).__name__)


# --------------------------------------------------------------------------- deriving


def derivative(expr: Any, var: sympy.Symbol, order: int = 1) -> Any:
    """d^n expr / d var^n, almost everywhere.

    The impulses that derivatives of ``abs``, ``sign``, ``min`` and ``max`` produce at
    their corners (SymPy's ``DiracDelta``) are dropped: the value between the corners,
    which is what a sampled controller sees.
    """
    out = sympy.diff(expr, var, order)
    return out.replace(lambda e: isinstance(e, sympy.DiracDelta), lambda e: sympy.S.Zero)


# --------------------------------------------------------------------------- compiling

NumericFunction = Callable[..., Sequence[Any]]
"""``fn(*args) -> list`` of the compiled expressions, on floats or arrays."""


def compile_functions(
    key: str, args: Sequence[sympy.Symbol], exprs: Sequence[sympy.Expr]
) -> NumericFunction:
    """One numeric function returning every expression of ``exprs`` at once.

    Two lambdified versions with common subexpressions shared (``cse``): one over
    :mod:`math` for Python floats (a single closed loop: a numpy ufunc costs about
    1 µs on a float, see :mod:`ums_control.core._ops`), one over numpy for arrays of
    shape ``(B,)`` (a batch). The call dispatches on the type of its first argument,
    as :mod:`ums_control.core._ops` does. Where :mod:`math` raises (a domain error,
    a division by zero), the float call is answered by numpy on float64 instead, so a
    single run sees the same ``nan``/``inf`` a batch would.

    A power with an exponent other than an integer or ±1/2 (``x**(1/3)``, ``x**x2``)
    would give a complex number on a negative float in plain Python; where one occurs
    floats are evaluated by numpy too (``nan`` there, as in a batch).

    Parameters
    ----------
    key : str
        What is compiled (``f1, g, f2``, ``reference`` …), for messages.
    args : sequence of sympy.Symbol
        The function's positional arguments, in order.
    exprs : sequence of sympy.Expr
        Expressions over (a subset of) ``args``.

    Returns
    -------
    callable
        ``fn(*values) -> list`` of ``len(exprs)`` floats or arrays (a constant
        expression gives a float even for array arguments; numpy broadcasts it).

    Raises
    ------
    ExpressionError
        An expression that is undefined (``zoo``, ``nan``) or that numpy cannot
        evaluate (an unevaluated derivative).
    """
    safe, renamed = checked_expressions(key, args, exprs)
    vector: Callable[..., Any] = sympy.lambdify(safe, renamed, modules="numpy", cse=common)
    fast: Callable[..., Any] | None = None
    if real_in_python(renamed):
        fast = sympy.lambdify(safe, renamed, modules="math", cse=common)

    def on_float64(values: tuple[Any, ...]) -> list[float]:
        with np.errstate(all="ignore"):
            return [float(v) for v in vector(*map(np.float64, values))]

    def call(*values: Any) -> Sequence[Any]:
        first = type(values[0])
        if first is float or first is int:
            if fast is None:
                return on_float64(values)
            try:
                return fast(*values)  # type: ignore[no-any-return]
            except (ValueError, ZeroDivisionError, OverflowError):
                return on_float64(values)
        return vector(*values)  # type: ignore[no-any-return]

    return call


def checked_expressions(
    key: str, args: Sequence[sympy.Symbol], exprs: Sequence[sympy.Expr]
) -> tuple[list[sympy.Symbol], list[Any]]:
    """``exprs`` over the safe names ``_a0, _a1 …`` of ``args`` (what is lambdified),
    numbers as 17-digit floats; refuses what :func:`compile_functions` refuses."""
    safe = [sympy.Symbol(f"_a{i}", real=True) for i in range(len(args))]
    renamed = []
    for e in exprs:
        e = sympy.sympify(e).xreplace(dict(zip(args, safe)))
        if e.has(sympy.zoo, sympy.oo, -sympy.oo, sympy.nan, sympy.I):
            raise ExpressionError(key, str(e), "the expression is undefined")
        if e.has(sympy.Derivative, sympy.Subs, sympy.DiracDelta, sympy.Integral):
            raise ExpressionError(key, str(e), "the expression cannot be evaluated numerically")
        renamed.append(sympy.Float(sympy.N(e, 17), 17) if e.is_number else e)
    return safe, renamed


def common(exprs: Any) -> Any:
    """SymPy's common subexpressions ``(_c0, …), reduced`` (lambdify's ``cse``)."""
    return sympy.cse(exprs, symbols=sympy.numbered_symbols("_c"))


def real_in_python(exprs: Iterable[Any]) -> bool:
    """True when Python's float arithmetic cannot turn ``exprs`` complex (see above)."""
    for expr in exprs:
        for p in expr.atoms(sympy.Pow):
            if not (p.exp.is_Integer or p.exp in (sympy.S.Half, -sympy.S.Half)):
                return False
    return True
