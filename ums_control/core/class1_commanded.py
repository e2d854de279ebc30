"""A commanded reference for a system of class (1): x1d from the commanded x3d (issue 26).

A class-(1) file's reference is ``system.x3d`` in t (``reference_source: paper``). With
``trajectory`` or ``setpoint`` the unactuated coordinate's reference comes from the
:class:`~ums_control.core.commanded.CommandedReference` the FJM uses (a C⁴ trajectory, or
the setpoint prefilter), which gives x3d and its four derivatives (q0 … q4) at each sample.
The desired states follow from them by docs/design.md §9's rule, applied to the commanded
x3d instead of the expression in t (docs/design.md §1.4):

* x4d = q1, ẋ4d = q2;
* x1d = h(q0, q2), the solution of f2(x1d, x3d) = ẍ3d that SymPy gives (the one the paper
  source uses; among several, the one nearest 0 at the first sample, then followed);
* x2d = ẋ1d = ∂h/∂q0·q1 + ∂h/∂q2·q3 and ẋ2d = ẍ1d, the total derivatives along
  q̇i = q(i+1) (so ẍ1d needs q4 = x3d''''), symbolically.

For Eq. 48 this is the FJM's flat-output feed-forward, x1d = x3d + (I·ẍ3d + m g L·sin x3d)/K
(:func:`~ums_control.core.commanded.fjm_desired`). A file that gives ``system.x1d`` (an
expression in t, e.g. the ball and beam, whose f2 depends on x2) and a plug-in (its x1d is a
function of t) have no rule relating x1d to a commanded x3d: a commanded source is refused
for them in one line (:data:`COMMANDED_NEEDS_SOLVED_X1D`), as is the integral extension.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import Any

import numpy as np
import sympy

from .class1 import Class1Model
from .class1_base import Class1Error, Class1Reference
from .class1_compile import _solve_x1d
from .commanded import (
    Command,
    CommandedPeaks,
    CommandedReference,
    ReferenceSettings,
    peaks_of,
    sample_commanded,
)
from .expressions import STATE_NAMES, ExpressionError, derivative, parse_expression, symbol
from .references import Derivatives
from .scalar_expressions import compile_bindable

__all__ = [
    "COMMANDED_NEEDS_SOLVED_X1D",
    "Class1Feedforward",
    "class1_commanded_peaks",
    "class1_commanded_reference",
]

COMMANDED_NEEDS_SOLVED_X1D = (
    "a commanded reference (trajectory, setpoint) needs x1d solved from f2 "
    "(docs/design.md §9); this system gives x1d as a function of t, which says nothing "
    "about a commanded x3d: use reference_source 'paper' (docs/design.md §1.4)"
)
"""The one line refusing ``trajectory``/``setpoint`` where x1d is given, not solved."""


class Class1Feedforward:
    """Desired states (x1d … ẋ4d) of a class-(1) model from a commanded x3d (module doc).

    Parameters
    ----------
    model : Class1Model
        The nominal model; its x1d must be solved from f2 (``x1d_source == "solved"``).

    Raises
    ------
    Class1Error
        ``x1d`` given by the file, or a plug-in's model (:data:`COMMANDED_NEEDS_SOLVED_X1D`),
        or no candidate x1d that can be evaluated.
    """

    def __init__(self, model: Any) -> None:
        if not isinstance(model, Class1Model) or model.x1d_source != "solved":
            raise Class1Error("x1d", COMMANDED_NEEDS_SOLVED_X1D)
        self.model = model
        self._functions = _candidates(model)
        self._branch: int | None = None

    def __call__(self, d: Derivatives) -> Class1Reference:
        """The desired states for x3d and its derivatives ``d`` = (q0, …, q4) at one sample.

        The first call selects the branch of x1d (real, nearest 0); later calls follow it.
        """
        q0, q1, q2, q3, q4 = (float(v) for v in d)
        if self._branch is None:
            self._branch = self._select(q0, q1, q2, q3, q4)
        x1d, x2d, x2d_dot = self._functions[self._branch](q0, q1, q2, q3, q4)
        return Class1Reference(x1d, x2d, x2d_dot, q0, q1, q2)

    def reset(self) -> None:
        """Select the branch of x1d again at the next call (a new run)."""
        self._branch = None

    def _select(self, *q: float) -> int:
        best, best_key = -1, (math.inf, math.inf)
        for i, fn in enumerate(self._functions):
            with np.errstate(all="ignore"):
                v = complex(fn(*q)[0])
            key = (abs(v.real), -v.real)
            if math.isfinite(v.real) and v.imag == 0.0 and key < best_key:
                best, best_key = i, key
        if best < 0:
            raise Class1Error(
                "x1d", f"f2(x1, x3d) = ẍ3d has no real solution x1 at x3d = {q[0]:g}"
            )
        return best


def _candidates(model: Class1Model) -> list[Any]:
    """Every solution x1d = h(q0, q2) of f2(x1d, q0) = q2 with x2d, ẋ2d as total
    derivatives, compiled as ``fn(q0, …, q4) -> (x1d, x2d, ẋ2d)`` at the nominal constants."""
    return [fn.bind(model.values) for fn in _compiled(model.constants, model.expressions.f2)]


@lru_cache(maxsize=64)
def _compiled(constants: tuple[str, ...], f2_text: str) -> tuple[Any, ...]:
    """The SymPy work of :func:`_candidates`, once per (constants, f2): about 0.5 s, which a
    node whose parameters change (a new loop, new values) must not pay again."""
    xs = [symbol(n) for n in STATE_NAMES]
    f2 = parse_expression("f2", f2_text, STATE_NAMES, constants)
    t = sympy.Dummy("t", real=True)
    q = sympy.Function("q", real=True)(t)
    qs = [sympy.Dummy(f"q{i}", real=True) for i in range(5)]
    cs = [symbol(n) for n in constants]
    back = {sympy.Derivative(q, (t, i)): qs[i] for i in range(4, 0, -1)}
    out = []
    for x1 in _solve_x1d(f2, xs, q, sympy.Derivative(q, (t, 2))):
        path = (x1, derivative(x1, t), derivative(x1, t, 2))
        exprs = [sympy.sympify(e).xreplace({**back, q: qs[0]}) for e in path]
        try:
            fn = compile_bindable("commanded reference", [*qs, *cs], exprs, len(cs))
        except ExpressionError:
            continue  # one of several solutions, undefined: the others remain
        out.append(fn)
    if not out:
        raise Class1Error(
            "x1d", "f2(x1, x3d) = ẍ3d gives an undefined x1d (a division by zero, log(0) …)"
        )
    return tuple(out)


def class1_commanded_reference(
    settings: ReferenceSettings, dt: float, commands: Sequence[Command]
) -> CommandedReference | None:
    """The commanded reference of a class-(1) run with ``commands`` queued; None for
    ``paper`` (as the FJM's run).

    Raises
    ------
    ValueError
        ``commands`` with the paper's reference.
    """
    if not settings.commanded:
        if commands:
            raise ValueError(
                "commands for the reference, but reference_source is 'paper' "
                "(set controller.reference_source, docs/design.md §1.4)"
            )
        return None
    cref = CommandedReference(settings, dt)
    for c in commands:
        cref.schedule(c)
    return cref


def class1_commanded_peaks(
    model: Any,
    settings: ReferenceSettings,
    commands: Sequence[Command],
    position: float,
    duration: float,
    dt: float,
) -> CommandedPeaks:
    """:func:`~ums_control.core.commanded.commanded_peaks` of a class-(1) model
    (``check-gains --reference``): u_ff = (ẋ2d − f1(xd))/g(xd) at the nominal constants,
    the effort with which the nominal model follows the reference exactly (Eq. 1, no
    disturbance), held at ``position`` from t = 0.

    Raises
    ------
    ValueError
        A command the reference refuses, a model whose x1d is given (one line), or a
        feed-forward not finite.
    """
    ff = Class1Feedforward(model)
    d = sample_commanded(settings, commands, position, duration, dt)
    r = np.empty((len(d), 6))
    for k, (q0, q1, q2, q3, q4) in enumerate(d.tolist()):
        r[k] = tuple(ff((q0, q1, q2, q3, q4)))
    with np.errstate(all="ignore"):
        f1, g, _ = model.drift(r[:, 0], r[:, 1], r[:, 3], r[:, 4])
        u = np.abs((r[:, 2] - np.asarray(f1, dtype=float)) / np.asarray(g, dtype=float))
    return peaks_of(np.broadcast_to(u, (len(d),)), d, dt)
