"""Elementwise operations fast on Python floats and correct on numpy arrays.

Every kernel of the core is written once over *components* (floats for a single
run, arrays of shape ``(B,)`` for a batch of runs). numpy ufuncs cost ~1 µs on a
Python float; these helpers dispatch to :mod:`math` for floats so a single
closed-loop sample stays in the tens of microseconds.
"""

from __future__ import annotations

import math
from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt

Real: TypeAlias = "float | npt.NDArray[Any]"
"""A scalar (single run) or an array of shape ``(B,)`` (a batch of runs)."""


def sin(a: Real) -> Real:
    """Elementwise sine."""
    return math.sin(a) if type(a) is float else np.sin(a)


def cos(a: Real) -> Real:
    """Elementwise cosine."""
    return math.cos(a) if type(a) is float else np.cos(a)


def tanh(a: Real) -> Real:
    """Elementwise hyperbolic tangent."""
    return math.tanh(a) if type(a) is float else np.tanh(a)


def sgn(a: Real) -> Real:
    """Sign function with sgn(0) = 0 (docs/design.md notation)."""
    if type(a) is float:
        return (a > 0.0) - (a < 0.0) + 0.0
    return np.sign(a)


def sat(a: Real) -> Real:
    """Unit saturation sat(z) = clip(z, -1, 1)."""
    if type(a) is float:
        return 1.0 if a > 1.0 else (-1.0 if a < -1.0 else a)
    # minimum(maximum(.)) is np.clip's result bit for bit (NaN passes through), at
    # about half of np.clip's per-call cost on a batch.
    return np.minimum(np.maximum(a, -1.0), 1.0)


def clip(a: Real, low: Real, high: Real) -> Real:
    """Elementwise clip of ``a`` to ``[low, high]``."""
    if type(a) is float and type(low) is float and type(high) is float:
        return high if a > high else (low if a < low else a)
    return np.minimum(np.maximum(a, low), high)


def where(cond: Any, a: Real, b: Real) -> Real:
    """Elementwise select: ``a`` where ``cond`` else ``b``."""
    if isinstance(cond, (bool, np.bool_)):
        return a if cond else b
    return np.where(cond, a, b)
