"""What every class-(1) description shares (Eq. 1; design: issue 27).

Both :class:`~ums_control.core.class1.Class1Model` (expressions) and
:class:`~ums_control.core.class1_code.Class1Code` (Python functions) raise
:class:`Class1Error`, give their reference as a :class:`Class1Reference`, their drift as
a :data:`DriftFunction`, and run the same start-up check on the reference
(:func:`check_reference_samples`); :func:`shaped` and :func:`on_states` put values on the
shape of the times or states asked for.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from ._ops import Real

__all__ = [
    "Class1Error",
    "Class1Reference",
    "DriftFunction",
    "check_reference_samples",
    "on_states",
    "shaped",
]


DriftFunction = Callable[[Real, Real, Real, Real], Sequence[Real]]
"""``drift(x1, x2, x3, x4) -> (f1, g, f2)`` of Eq. 1 (floats or arrays of shape (B,))."""


class Class1Error(ValueError):
    """A class-(1) description that cannot run: one line, ``<key>: <reason>``."""

    def __init__(self, key: str, reason: str) -> None:
        self.key = key
        self.reason = reason
        super().__init__(f"{key}: {reason}")


class Class1Reference(NamedTuple):
    """Desired states at one time (the FJM's :class:`~ums_control.core.fjm.FJMReference`).

    ``x1d, x2d, x2d_dot`` of the actuated coordinate, ``x3d, x4d, x4d_dot`` of the
    unactuated one, in the file's state units.
    """

    x1d: Real
    x2d: Real
    x2d_dot: Real
    x3d: Real
    x4d: Real
    x4d_dot: Real


def _check_values(names: tuple[str, ...], values: Sequence[float]) -> tuple[float, ...]:
    vals = tuple(values)
    if len(vals) != len(names):
        raise Class1Error("values", f"{len(vals)} values for {len(names)} constants")
    out = []
    for name, v in zip(names, vals):
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise Class1Error("values", f"{name} = {v!r} is not a number") from None
        if isinstance(v, bool) or not math.isfinite(f):
            raise Class1Error("values", f"{name} = {v!r} is not a finite number")
        out.append(f)
    return tuple(out)


def shaped(values: Sequence[Any], t: Real) -> list[Any]:
    """``values`` with the shape of ``t`` when ``t`` is an array of times (a constant one
    too, broadcast), else as they are."""
    if isinstance(t, np.ndarray):
        return [np.broadcast_to(np.asarray(v, dtype=float), t.shape) for v in values]
    return list(values)


def on_states(drift: DriftFunction, x: npt.ArrayLike) -> list[npt.NDArray[np.float64]]:
    """[f1, g, f2] of ``drift`` on states ``x`` of shape (..., 4), each of shape (...)."""
    xa = np.asarray(x, dtype=float)
    if xa.shape[-1:] != (4,):
        raise ValueError(f"states must have shape (..., 4), got {xa.shape}")
    out = drift(xa[..., 0], xa[..., 1], xa[..., 2], xa[..., 3])
    return [np.broadcast_to(np.asarray(v, dtype=float), xa.shape[:-1]) for v in out]


def check_reference_samples(
    reference: Callable[[Real], Class1Reference],
    g: Callable[[npt.ArrayLike], npt.NDArray[np.float64]],
    duration: float,
    dt: float,
    not_finite: str,
) -> None:
    """The start-up check of a class-(1) description (``check_reference``).

    Parameters
    ----------
    reference : callable
        ``reference(t)`` on an array of times [s].
    g : callable
        g(x) on states of shape (..., 4).
    duration, dt : float
        T [s] and the sample period [s]: the samples t = k·dt in [0, T].
    not_finite : str
        How the message says a reference state is not finite (``leaves its domain``).

    Raises
    ------
    Class1Error
        At the first sample where a reference state is not finite (x3d, x4d, ẋ4d
        first: x1d is solved from them), or where g along the reference is zero, not
        finite, or has changed sign.
    """
    n = int(round(duration / dt))
    t = np.arange(n + 1) * dt
    with np.errstate(all="ignore"):
        ref = list(reference(t))
        for i in (3, 4, 5, 0, 1, 2):
            bad = ~np.isfinite(ref[i])
            if bad.any():
                k = int(np.argmax(bad))
                raise Class1Error(Class1Reference._fields[i], f"{not_finite} at t = {t[k]:.6g} s")
        gv = g(np.stack([ref[0], ref[1], ref[3], ref[4]], axis=-1))
    bad = ~np.isfinite(gv) | (gv == 0.0)
    bad[1:] |= np.sign(gv[1:]) != np.sign(gv[:-1])
    if bad.any():
        k = int(np.argmax(bad))
        raise Class1Error("g", f"is zero or undefined along the reference at t = {t[k]:.6g} s")
