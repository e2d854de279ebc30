"""A class-(1) plug-in: the two-mass benchmark of ``config/twomass_pbsmo_pbhsmc.yaml`` as code.

The example of docs/systems.md "Systems that need code" and the plug-in the tests
install (``test/support/_plugin.py``). Eq. 1 with x1, x2 = position, velocity of mass 1
[m, m/s] and x3, x4 those of mass 2: f1 = k(x3 − x1)/m1, g = 1/m1, f2 = k(x1 − x3)/m2;
x3d = 0.5 sin(0.5 t) m and the flat-output feed-forward x1d = x3d + m2·ẍ3d/k (what the
expression model solves from f2), with their derivatives written out.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ums_control.systems import class1_plugin

W = 0.5
"""Frequency of the reference [rad/s]."""
A = 0.5
"""Amplitude of the reference [m]."""


def f1(x1: Any, x2: Any, x3: Any, x4: Any, k: Any, m1: Any, m2: Any) -> Any:
    """Spring force on mass 1 over its mass [m/s²]."""
    return k * (x3 - x1) / m1


def g(x1: Any, x2: Any, x3: Any, x4: Any, k: Any, m1: Any, m2: Any) -> Any:
    """Input gain 1/m1 [1/kg]."""
    return 1.0 / m1


def f2(x1: Any, x2: Any, x3: Any, x4: Any, k: Any, m1: Any, m2: Any) -> Any:
    """Spring force on mass 2 over its mass [m/s²]."""
    return k * (x1 - x3) / m2


def x3d(t: Any, k: Any, m1: Any, m2: Any) -> tuple[Any, Any, Any]:
    """Reference of mass 2 and its two time derivatives [m, m/s, m/s²]."""
    s, c = np.sin(W * t), np.cos(W * t)
    return A * s, A * W * c, -A * W * W * s


def x1d(t: Any, k: Any, m1: Any, m2: Any) -> tuple[Any, Any, Any]:
    """x1d = x3d + m2·ẍ3d/k = A(1 − m2 W²/k) sin(W t) and its derivatives [m, m/s, m/s²]."""
    s, c = np.sin(W * t), np.cos(W * t)
    a = A * (1.0 - m2 * W * W / k)
    return a * s, a * W * c, -a * W * W * s


def system() -> Any:
    """The entry point's object: the description of ``model: twomass_code``."""
    return class1_plugin(
        "twomass_code",
        constants=("k", "m1", "m2"),
        values=(1.0, 1.0, 1.0),
        f1=f1,
        g=g,
        f2=f2,
        x3d=x3d,
        x1d=x1d,
        reference_period=2.0 * np.pi / W,
        title="Two masses (code)",
        state_units=("m", "m/s", "m", "m/s"),
        effort_unit="N",
    )
