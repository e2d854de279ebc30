"""Builders of the core dataclasses from validated parameter sections (one per concept).

Shared by the systems' scenario builders and by the nodes' run-time ``param set``
checks: a section is the dict :func:`ums_control.config.validate_section` returns.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, Literal

from ..core.commanded import ReferenceSettings
from ..core.controllers import FJMControllerGains
from ..core.fjm import FJMParams
from ..core.observers import ObserverGains
from ..core.usv import USVControllerGains, USVParams
from .base import ConfigError

__all__ = [
    "SPR_POINTER",
    "class1_controller_gains",
    "fjm_controller_gains",
    "fjm_params",
    "reference_settings",
    "observer_gains",
    "spr_warnings",
    "usv_controller_gains",
    "usv_params",
]


def fjm_params(v: Mapping[str, Any]) -> FJMParams:
    """FJMParams from a validated section (Table 1's names)."""
    return FJMParams(**{f.name: float(v[f.name]) for f in dataclasses.fields(FJMParams)})


def usv_params(v: Mapping[str, Any]) -> USVParams:
    """USVParams from a validated section (Sec. 5.2's names)."""
    return USVParams(**{f.name: float(v[f.name]) for f in dataclasses.fields(USVParams)})


def observer_gains(v: Mapping[str, Any]) -> ObserverGains:
    """ObserverGains from a validated observer section."""
    return ObserverGains(
        kind=v["type"],
        eta=tuple(v["eta"]),
        mu=tuple(v["mu"]),
        w_bar=tuple(v["w_bar"]),
        gamma=tuple(v["gamma"]),
        r_amplitude=tuple(v["r_amplitude"]),
        disturbance_gain=tuple(v.get("disturbance_gain", (0.0, 0.0))),
    )


def fjm_controller_gains(v: Mapping[str, Any], where: str = "controller") -> FJMControllerGains:
    """FJMControllerGains from a validated controller section."""
    return FJMControllerGains(
        kind=v["type"],
        sigma=v["sigma"],
        c=tuple(v["c"]),
        lam=tuple(v["lambda"]),
        alpha=v["alpha"],
        beta=v["beta"],
        k1=v["k1"],
        k2=v["k2"],
        phi=v["phi"],
        effort_limit=v["effort_limit"],
        reference=v["reference"],
        integral_gain=v.get("integral_gain", 0.0),
        integral_limit=v.get("integral_limit", 0.0),
        disturbance_compensation=bool(v.get("disturbance_compensation", False)),
        disturbance_rate_filter=v.get("disturbance_rate_filter", 30.0),
    )


INTEGRAL_FJM_ONLY = (
    "integral_gain > 0: the integral surface (extension, not in the paper) runs on the FJM "
    "only, not on a class-(1) file yet (docs/design.md §1.5); set it to 0"
)
"""What a class-(1) file with the integral extension on is answered (fail closed)."""


def class1_controller_gains(v: Mapping[str, Any], where: str = "controller") -> FJMControllerGains:
    """:func:`fjm_controller_gains` of a class-(1) file: the integral extension refused.

    Raises
    ------
    ConfigError
        ``integral_gain`` > 0 (class-(1) laws do not carry its state z).
    """
    gains = fjm_controller_gains(v, where)
    if gains.integral:
        raise ConfigError(f"{where}.{INTEGRAL_FJM_ONLY}")
    return gains


def reference_settings(v: Mapping[str, Any]) -> ReferenceSettings:
    """ReferenceSettings from a validated FJM controller section (docs/design.md §1.4)."""
    sources: dict[str, Literal["paper", "setpoint", "trajectory"]] = {
        "paper": "paper",
        "setpoint": "setpoint",
        "trajectory": "trajectory",
    }
    return ReferenceSettings(
        source=sources[str(v["reference_source"])],
        bandwidth=float(v["reference_bandwidth"]),
        max_velocity=float(v["reference_max_velocity"]),
        max_acceleration=float(v["reference_max_acceleration"]),
    )


def usv_controller_gains(v: Mapping[str, Any], where: str = "controller") -> USVControllerGains:
    """USVControllerGains from a validated controller section."""
    if v["type"] != "pbhsmc":
        raise ConfigError(f"{where}.type: the USV has only the 'pbhsmc' controller")
    lim = v["effort_limit"]
    return USVControllerGains(
        sigma=v["sigma"],
        c=tuple(v["c"]),
        lam=tuple(v["lambda"]),
        alpha=v["alpha"],
        beta=v["beta"],
        k1=v["k1"],
        k2=v["k2"],
        k3=v["k3"],
        k4=v["k4"],
        phi=v["phi"],
        effort_limit=(lim[0], lim[1]),
    )


SPR_POINTER = "docs/reproduction.md, deviation 6; an SPR set: config/fjm_pbsmo_pbhsmc_spr.yaml"
"""Where a user reads why the paper's own observer gains violate Lemma 3, and what else to use."""


def spr_warnings(g: ObserverGains) -> list[str]:
    """Lemma 3: H(s) is SPR iff 0 < μ2 < μ1 η1 and 0 < μ4 < μ3 η3 (a warning, not an error).

    Returns
    -------
    list of str
        One line naming every violated condition and :data:`SPR_POINTER`; empty when
        both hold.
    """
    m1, m2, m3, m4 = (float(x) for x in g.mu)
    e1, _, e3, _ = (float(x) for x in g.eta)
    broken = []
    if not m2 < m1 * e1:
        broken.append(f"mu2 = {m2:g} >= mu1*eta1 = {m1 * e1:.4g}")
    if not m4 < m3 * e3:
        broken.append(f"mu4 = {m4:g} >= mu3*eta3 = {m3 * e3:.4g}")
    if not broken:
        return []
    return [f"observer gains violate Lemma 3 (SPR): {', '.join(broken)} ({SPR_POINTER})"]
