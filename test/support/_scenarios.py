"""Scenario files whose every section differs from the nodes' defaults (equality tests).

The shipped scenarios mostly repeat the schema defaults the nodes fall back on, so a
node that ignored its parameter file would still equal the offline simulator on
them. :func:`write_changed` writes, into a test's temporary directory, a shipped
file with every model parameter, sample rate, initial state, initial estimate,
disturbance setting and observer/controller gain changed (:data:`CHANGES`), node
sections keyed ``/**/<node>`` (docs/design.md §6: they apply in any namespace).
:func:`assert_every_section_changed` proves that each numeric parameter a node
reads (bar the three timeouts) differs from the schema default and from the
shipped file. :func:`tuned` writes a shipped file with some node sections' values changed
(a robot-side tuning of the foreign-plant tests). Nothing new ships.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml
from _repo import REPO

from ums_control.config import NODE_SECTIONS, ScenarioFile, load_scenario
from ums_control.params import specs_for

CONFIG = REPO / "config"

NOT_CHANGED = frozenset(
    {
        "duration",
        "command_timeout",
        "watchdog_timeout",
        "integral_gain",
        "integral_limit",
        "disturbance_gain",
        "disturbance_rate_filter",
    }
)
"""Numeric parameters that may keep their default (run length and timeouts; the keys of the
integral surface and of the disturbance observer, extensions whose defaults are the paper's
laws: these files run the paper's laws, and ``fjm_integral``'s and ``fjm_robust``'s lock-step
tests carry them through the nodes)."""

CHANGES: dict[str, tuple[str, dict[str, dict[str, Any]]]] = {
    # PBSMO + PBHSMC from the SPR variant: still SPR (mu2 < mu1*eta1, mu4 < mu3*eta3),
    # saturation potentials, an effort clamp, the nominal disturbance scaled.
    "fjm_changed": (
        "fjm_pbsmo_pbhsmc_spr",
        {
            "/**": {
                "rate": 500.0,
                "L": 1.2,
                "I": 2.4,
                "m": 1.6,
                "K": 12.5,
                "B_m": 0.45,
                "J": 0.55,
                "g": 9.79,
            },
            "plant": {
                "initial_state": [0.05, -0.1, 0.02, 0.15],
                "disturbance": "nominal",
                "disturbance_scale": 0.6,
                "seed": 3,
            },
            "observer": {
                "eta": [0.6, 0.25, 0.5, 0.7],
                "mu": [0.25, 0.07, 0.15, 0.035],
                "w_bar": [0.35, 0.45],
                "gamma": [0.12, 0.08],
                "r_amplitude": [0.12, 0.04],
                "initial_estimate": [0.02, 0.05, -0.03, 0.1],
            },
            "controller": {
                "sigma": "saturation",
                "c": [4.0, 5.5],
                "lambda": [0.5, 0.2],
                "alpha": 6.5,
                "beta": 4.2,
                "k1": 1.3,
                "k2": 1.2,
                "phi": 0.08,
                "effort_limit": 12.0,
                # the commanded reference's settings (unused by a paper run: declared and
                # carried by every node and bag all the same)
                "reference_bandwidth": 2.5,
                "reference_max_velocity": 4.0,
                "reference_max_acceleration": 30.0,
            },
        },
    ),
    # SMO + HSMC, another rate, the uniform disturbance.
    "fjm_hsmc_changed": (
        "fjm_smo_hsmc",
        {
            "/**": {
                "rate": 800.0,
                "L": 0.9,
                "I": 1.8,
                "m": 2.2,
                "K": 9.0,
                "B_m": 0.55,
                "J": 0.48,
                "g": 9.82,
            },
            "plant": {
                "initial_state": [-0.05, 0.02, -0.02, 0.01],
                "disturbance": "uniform",
                "disturbance_scale": 0.5,
                "seed": 11,
            },
            "observer": {
                "eta": [0.5, 0.2, 0.4, 0.6],
                "mu": [0.22, 0.9, 0.13, 0.3],
                "w_bar": [0.25, 0.55],
                "gamma": [0.09, 0.11],
                "r_amplitude": [0.09, 0.06],
                "initial_estimate": [0.01, 0.02, 0.01, -0.02],
            },
            "controller": {
                "reference": "naive",
                "c": [4.8, 4.6],
                "lambda": [0.45, 0.18],
                "alpha": 7.5,
                "beta": 3.5,
                "k1": 1.0,
                "k2": 0.9,
                "phi": 0.12,
                "effort_limit": 25.0,
                # the commanded reference's settings (unused by a paper run: declared and
                # carried by every node and bag all the same)
                "reference_bandwidth": 2.5,
                "reference_max_velocity": 4.0,
                "reference_max_acceleration": 30.0,
            },
        },
    ),
    "usv_changed": (
        "usv_pbhsmc",
        {
            "/**": {
                "rate": 500.0,
                "m11": 210.0,
                "m22": 240.0,
                "m33": 85.0,
                "d11": 72.0,
                "d22": 95.0,
                "d33": 52.0,
                "path_velocity": [1.1, 0.9],
            },
            "plant": {
                "initial_state": [1.5, 0.3, 0.1, 0.05, -0.02, 0.01],
                "disturbance": "uniform",
                "disturbance_scale": 0.8,
                "seed": 5,
            },
            "controller": {
                "c": [1.1, 1.2, 12.0],
                "lambda": [1.9, 1.1, 1.3],
                "alpha": 0.002,
                "beta": 85.0,
                "k1": 0.002,
                "k2": 95.0,
                "k3": 0.002,
                "k4": 95.0,
                "phi": 0.12,
                "effort_limit": [600.0, 300.0],
                # the commanded path's settings (unused by a paper run: declared and carried
                # by every node and bag all the same)
                "path_speed": 1.3,
                "path_acceptance_radius": 2.5,
                # ILOS guidance's settings (extension; unused with guidance none)
                "ilos_lookahead": 4.0,
                "ilos_kappa": 0.2,
                "ilos_bandwidth": 1.5,
            },
        },
    ),
}


def write_changed(tmp: Path, name: str, plant: Mapping[str, Any] | None = None) -> Path:
    """``tmp/<name>.yaml``: the shipped base of ``name`` with :data:`CHANGES` applied.

    Sections are keyed ``/**`` and ``/**/<node>``; ``plant`` adds run overrides
    (duration, lock-step handshake) to the plant section.
    """
    base, changes = CHANGES[name]
    raw = yaml.safe_load((CONFIG / f"{base}.yaml").read_text(encoding="utf-8"))
    out: dict[str, Any] = {}
    for key, body in raw.items():
        section = "/**" if key == "/**" else str(key).removeprefix("/**/").lstrip("/")
        params = dict(body["ros__parameters"])
        params.update(changes.get(section, {}))
        if section == "plant":
            params.update(plant or {})
        out["/**" if section == "/**" else f"/**/{section}"] = {"ros__parameters": params}
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(out, sort_keys=False), encoding="utf-8")
    return path


def _differs(a: Any, b: Any) -> bool:
    if isinstance(a, list) and isinstance(b, list):
        return len(a) != len(b) or all(x != y for x, y in zip(a, b))
    return bool(a != b)


def assert_every_section_changed(sf: ScenarioFile, name: str) -> None:
    """Every numeric parameter of every node section differs from default and base.

    For arrays every element differs (a node that dropped one element would show).
    """
    base = load_scenario(CONFIG / f"{CHANGES[name][0]}.yaml")
    same = []
    for section in NODE_SECTIONS:
        if section not in sf.sections:
            continue
        for key, spec in specs_for(sf.model, section).items():
            if spec.kind not in ("float", "float_array", "int") or key in NOT_CHANGED:
                continue
            value, shipped = sf.sections[section][key], base.sections[section][key]
            if not (_differs(value, spec.default) and _differs(value, shipped)):
                same.append(f"{section}.{key} = {value!r}")
    assert not same, f"{name}: parameters equal to the default or to the shipped file: {same}"


def tuned(
    tmp: Path, scenario: str, sections: Mapping[str, Mapping[str, Any]], name: str | None = None
) -> Path:
    """The shipped ``scenario`` file with node sections' values changed (robot-side tuning),
    written to ``tmp/<name>.yaml`` (``name`` defaults to ``scenario``).

    ``sections`` maps a node's name (``controller``, ``observer``) to the values to set in
    every section keyed ``<ns>/<node>`` of the file; the other sections stay as shipped.
    """
    doc = yaml.safe_load((CONFIG / f"{scenario}.yaml").read_text())
    for key, section in doc.items():
        values = sections.get(key.rsplit("/", 1)[-1])
        if values:
            section["ros__parameters"].update(values)
    path = tmp / f"{name or scenario}.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path
