"""Expressions bound to their constants (``core/scalar_expressions.py``) give the numbers
of the plain compiled expressions bit for bit: on floats (the constant-only common
subexpressions computed once), on arrays, and where :mod:`math` raises (numpy's
``nan``/``inf`` instead, as before)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ums_control.core.expressions import STATE_NAMES, compile_functions, parse_expression, symbol
from ums_control.core.scalar_expressions import compile_bindable

NAMES = ("K", "J", "I", "m", "g", "L", "B_m")
VALUES = (10.0, 0.5, 2.0, 2.0, 9.81, 1.0, 0.5)
TEXTS = [
    "(K/J)*(x3 - x1) - (B_m/J)*x2",
    "(K/I)*(x1 - x3) - (m*g*L/I)*sin(x3)",
    "1/J",
    "exp(-K*x1**2)/(1 + J*x2**2) + sqrt(K)*tanh(x3/J) - atan2(x4, K)",
    "max(K*x1, J) - abs(x2 - K) + sign(x3)*K**2 + 2.5 + cos(m*g/L)*x4/(I + sqrt(m*g))",
]


def _both(texts: list[str]):
    exprs = [parse_expression(f"f{i}", s, STATE_NAMES, NAMES) for i, s in enumerate(texts)]
    args = [*(symbol(n) for n in STATE_NAMES), *(symbol(n) for n in NAMES)]
    return compile_functions("f", args, exprs), compile_bindable("f", args, exprs, len(NAMES))


def _bits(values) -> list[int]:
    return [int(np.float64(v).view(np.int64)) for v in values]


def test_bound_functions_equal_the_plain_ones_bit_for_bit_on_floats() -> None:
    plain, bindable = _both(TEXTS)
    bound = bindable.bind(VALUES)
    rng = np.random.default_rng(3)
    for x in rng.uniform(-3.0, 3.0, size=(500, 4)):
        xs = [float(v) for v in x]
        want = plain(*xs, *VALUES)
        got = bound(*xs)
        assert all(type(v) is float for v in got)
        assert _bits(got) == _bits(want), xs


def test_bound_functions_equal_the_plain_ones_on_arrays() -> None:
    plain, bindable = _both(TEXTS)
    x = np.random.default_rng(4).uniform(-3.0, 3.0, size=(4, 64))
    for got, want in zip(bindable.bind(VALUES)(*x), plain(*x, *VALUES)):
        np.testing.assert_array_equal(np.broadcast_to(got, (64,)), np.broadcast_to(want, (64,)))


@pytest.mark.parametrize(
    ("text", "values", "want"),
    [
        ("log(x1 - K)", VALUES, math.nan),  # math raises in the varying part
        ("x2/(x1 - x1 + J - 0.5)", VALUES, math.inf),  # a division by zero
        # math raises on a common subexpression of the constants (computed at bind time)
        ("sqrt(K - 20)*x1 + sqrt(K - 20)*x2", VALUES, math.nan),
    ],
)
def test_where_math_raises_the_bound_function_answers_as_numpy(
    text: str, values: tuple[float, ...], want: float
) -> None:
    plain, bindable = _both([text])
    got = bindable.bind(values)(1.0, 2.0, 0.0, 0.0)[0]
    ref = plain(1.0, 2.0, 0.0, 0.0, *values)[0]
    assert _bits([got]) == _bits([ref])
    assert (math.isnan(got) and math.isnan(want)) or got == want
