"""A system of the paper's class (Eq. 1) given by Python code: :func:`class1_plugin`.

For a plant that needs code (tables, lookups): an installed package registers, under
the entry-point group ``ums_control.systems``, the :class:`SystemDescription` that
:func:`class1_plugin` returns; a parameter file then names it (``model: NAME``) and
gives what a ``model: class1`` file gives but the ``system.*`` block (the code gives
the constants, their nominal values, f1, g, f2 and the references:
:class:`~ums_control.core.class1_code.Class1Code`). Everything else is ``model:
class1``'s: the same laws, loop, nodes, topics, metrics, batches and gain check
(``docs/systems.md`` "Systems that need code").
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from ..core.scenario import RunSettings
from .base import ConfigError, SystemDescription
from .class1 import CLASS1, check_commanded_reference, class1_scenario, plant_true_values

__all__ = ["SYSTEM_KEYS", "class1_plugin"]

SYSTEM_KEYS = (
    "system.name", "system.constants", "system.values", "system.f1", "system.g",
    "system.f2", "system.x3d", "system.x1d", "system.state_units", "system.effort_unit",
)  # fmt: skip
"""The parameter rows of ``model: class1`` a plug-in's file does not have (its code does)."""


def class1_plugin(
    name: str,
    *,
    constants: Sequence[str],
    values: Sequence[float],
    f1: Callable[..., Any],
    g: Callable[..., Any],
    f2: Callable[..., Any],
    x3d: Callable[..., Any],
    x1d: Callable[..., Any],
    jacobian: Callable[..., Any] | None = None,
    reference_period: float | None = None,
    title: str = "",
    state_units: Sequence[str] = ("", "", "", ""),
    effort_unit: str = "",
) -> SystemDescription:
    """The description of a class-(1) system whose f1, g, f2 and references are code.

    Parameters
    ----------
    name : str
        The ``model`` name (the entry point's name) and the label in reports.
    constants, values
        Names of the constants, in the order the callables take them, and their
        nominal values (the observer's and controller's model; the file's
        ``plant.true_values`` are the true plant's).
    f1, g, f2 : callable
        ``(x1, x2, x3, x4, *constants)`` → the terms of Eq. 1, on floats or numpy
        arrays of shape (B,) (use numpy functions: a batch passes arrays).
    x3d, x1d : callable
        ``(t, *constants)`` → (reference, its first, its second time derivative) [state
        units, per s, per s²]: x4d = ẋ3d, ẋ4d = ẍ3d, x2d = ẋ1d, ẋ2d = ẍ1d of Eq. 1.
    jacobian : callable, optional
        ``(x1, x2, x3, x4, *constants)`` → (∂f1/∂x1 … ∂f1/∂x4, ∂f2/∂x1 … ∂f2/∂x4) for
        ``check-gains`` and ``tune``; default central differences
        (:data:`~ums_control.core.class1_code.JACOBIAN_STEP`).
    reference_period : float, optional
        Period [s] of the reference, which the gain check samples; default: the run.
    title, state_units, effort_unit
        Human name (default ``name``), units of x1 … x4 and of u (figures, reports).

    Raises
    ------
    ConfigError
        A description that cannot run (one line naming the plug-in and the key).
    """
    from ..core.class1_base import Class1Error
    from ..core.class1_code import Class1Code

    units = tuple(state_units)
    try:
        if len(units) != 4:
            raise Class1Error("state_units", f"needs 4 units, got {len(units)}")
        model = Class1Code(
            name=name,
            constants=tuple(constants),
            values=tuple(values),
            f1=f1,
            g=g,
            f2=f2,
            x3d=x3d,
            x1d=x1d,
            jacobian_fn=jacobian,
            reference_period=reference_period,
            state_units=(units[0], units[1], units[2], units[3]),
            effort_unit=effort_unit,
        )
    except Class1Error as exc:
        raise ConfigError(f"class-(1) plug-in {name!r}: {exc}") from None

    def build(
        sections: Mapping[str, Mapping[str, Any]], run: RunSettings, scenario: str, source: str
    ) -> tuple[Any, list[str]]:
        return _build_scenario(model, sections, run, scenario, source)

    return dataclasses.replace(
        CLASS1,
        name=name,
        title=title or name,
        param_omit=SYSTEM_KEYS,
        build_scenario=build,
        leaderboard=(),  # CLASS1's rows are its expression files, not this plug-in's
    )


def _build_scenario(
    model: Any,
    sections: Mapping[str, Mapping[str, Any]],
    run: RunSettings,
    name: str,
    source: str,
) -> tuple[Any, list[str]]:
    """Class1Scenario of the plug-in's model and a file's plant, observer and controller.

    Raises
    ------
    ConfigError
        ``plant.true_values`` of another length than the constants, a reference that is
        not finite or g = 0 along it, a bad disturbance expression: one line.
    """
    from ..core.class1_base import Class1Error

    n = len(model.constants)
    names = f" ({', '.join(model.constants)})"
    true_values = plant_true_values(sections["plant"], model.values, n, run, source, names)
    check_commanded_reference(sections["controller"], model, source)
    try:
        model.check_reference(run.duration, run.dt)
    except Class1Error as exc:
        raise ConfigError(f"{source}: plug-in {model.name!r}: {exc}") from None
    return class1_scenario(model, true_values, sections, run, name, source, model.name), []
