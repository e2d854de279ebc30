"""The parameter table and its look-ups (docs/design.md §6, docs/parameters.md).

:data:`SCHEMA` is every parameter of ums_control, one :class:`~.spec.ParamSpec` row
each: the scenario rows (:mod:`.scenario_rows`) and the nodes' own rows
(:mod:`.node_rows`). A name may have several rows, for different models or nodes
(``initial_state`` of the FJM and of the USV; the loop nodes' and the recorder's
``qos_depth``); for one model and node it has at most one.
"""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Iterable

from ..systems import registered, system_for
from .node_rows import NODE_ROWS
from .scenario_rows import SCENARIO_ROWS
from .spec import ParamSpec

__all__ = [
    "SCHEMA",
    "did_you_mean",
    "missing_message",
    "model_spec",
    "node_specs",
    "recorder_specs",
    "required_names",
    "specs_for",
]

SCHEMA: tuple[ParamSpec, ...] = (*SCENARIO_ROWS, *NODE_ROWS)
"""Every parameter: the scenario rows, then the nodes' own."""


def _applies(spec: ParamSpec, tag: str, omit: set[str]) -> bool:
    return spec.name not in omit and (not spec.models or tag in spec.models)


def specs_for(model: str, section: str) -> dict[str, ParamSpec]:
    """The scenario rows a node of ``section`` declares for ``model`` (common ones included).

    A row applies when the system's ``param_tag`` is in its ``models`` and its name is
    not in the system's ``param_omit``; ``section`` ``common`` gives the ``/**`` rows.

    Raises
    ------
    ConfigError
        ``model`` is not a registered system.
    """
    system = system_for(model)
    tag, omit = system.param_tag, set(system.param_omit)
    out: dict[str, ParamSpec] = {}
    for s in SCENARIO_ROWS:
        if _applies(s, tag, omit) and ("common" in s.nodes or section in s.nodes):
            out[s.name] = s
    if "model" in out:
        out["model"] = model_spec()
    return out


def node_specs(model: str, node: str) -> dict[str, ParamSpec]:
    """The node-only rows (not in a scenario) node ``node`` declares for ``model``.

    Raises
    ------
    ConfigError
        ``model`` is not a registered system.
    """
    system = system_for(model)
    tag, omit = system.param_tag, set(system.param_omit)
    return {s.name: s for s in NODE_ROWS if _applies(s, tag, omit) and s.declared_by(node)}


def recorder_specs() -> dict[str, ParamSpec]:
    """The recorder's rows (it records any model: none of them depends on it)."""
    return {s.name: s for s in NODE_ROWS if s.declared_by("recorder")}


def model_spec() -> ParamSpec:
    """The common ``model`` row, its choices the registered systems (plug-ins included)."""
    spec = next(s for s in SCENARIO_ROWS if s.name == "model")
    names = registered()
    return spec if spec.choices == names else dataclasses.replace(spec, choices=names)


def did_you_mean(name: str, known: Iterable[str]) -> str:
    """`` (did you mean k1?)`` for the known name closest to ``name``; "" if none is close."""
    close = difflib.get_close_matches(name, sorted(known), n=1, cutoff=0.6)
    if not close and len(name) > 1:  # k_1 -> k1, Eta -> eta
        squeezed = {k.replace("_", "").lower(): k for k in known}
        hit = squeezed.get(name.replace("_", "").lower())
        close = [hit] if hit else []
    return f" (did you mean {close[0]}?)" if close else ""


def required_names(model: str, section: str) -> list[str]:
    """Parameters a node of ``section`` must be given (:attr:`ParamSpec.required`)."""
    return [name for name, spec in specs_for(model, section).items() if spec.required]


def missing_message(model: str, section: str, given: Iterable[str], where: str) -> str | None:
    """One line naming the required parameters of ``section`` not in ``given`` (None: none)."""
    have = set(given)
    missing = [k for k in required_names(model, section) if k not in have]
    if not missing:
        return None
    what = ", ".join(missing)
    return (
        f"{where}: missing required parameter{'s' if len(missing) > 1 else ''} {what} "
        f"(a {section} runs only on gains the file gives: docs/parameters.md)"
    )
