"""The offline FJM closed loop (docs/design.md §3), single or batched.

At sample k the plant's measurement y_k of x_k is taken, the controller computes u_k
from the estimate x̂_k and the reference at t_k, the observer advances by explicit Euler
and the plant by classical RK4 over [t_k, t_{k+1}] with u_k held.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ._ops import Real
from .commanded import Command, CommandedReference, fjm_desired
from .controllers import FJMControllerGains
from .disturbance_observer import DISTURBANCE_LABEL, check_compensation
from .disturbances import NominalFJM, make_disturbance
from .integral import EXTENSION_LABEL as INTEGRAL_LABEL
from .integral import FJMController
from .integrators import State
from .observers import Estimate, ObserverGains
from .run_helpers import _columns, _initial, _meta, _progress, _series
from .scenario import FJMScenario, RunSettings
from .sim_result import (
    FJM_ESTIMATE_NAMES,
    FJM_REFERENCE_NAMES,
    FJM_STATE_NAMES,
    Signal,
    SimResult,
    _json_default,
)
from .steppers import FJMObserver, make_fjm_plant


def run_fjm(
    scenario: FJMScenario,
    run: RunSettings,
    *,
    observer: ObserverGains | None = None,
    controller: FJMControllerGains | None = None,
    seeds: Sequence[int] | None = None,
    batch: int | None = None,
    disturbance_sequence: npt.ArrayLike | None = None,
    commands: Sequence[Command] = (),
    progress: bool = False,
) -> SimResult:
    """The FJM closed loop of docs/design.md §3 (single or batched; see :func:`simulate`).

    With a commanded reference (``scenario.reference.source`` not ``paper``), the controller
    follows a :class:`~ums_control.core.commanded.CommandedReference` holding x̂3(0) and
    receiving ``commands``, exactly as the controller node does.

    Raises
    ------
    ValueError
        ``commands`` with the paper's reference, or a command the reference refuses.
    """
    p = scenario.params
    obs_g = observer or scenario.observer
    ctl_g = controller or scenario.controller
    seed_arg: int | Sequence[int] = run.seed if seeds is None else list(seeds)
    dist = make_disturbance(
        run.disturbance,
        2,
        nominal=NominalFJM,
        system="FJM",
        scale=run.disturbance_scale,
        seed=seed_arg,
        sequence=disturbance_sequence,
    )
    dt, n = run.dt, run.steps
    plant = make_fjm_plant(scenario.engine, p, dist, _initial(scenario.initial_state, batch), dt)
    obs = FJMObserver(obs_g, p, _initial(scenario.initial_estimate, batch), dt)
    cref = _commanded(scenario, dt, commands)
    ctl = FJMController(ctl_g, p, dt, batch)
    check_compensation(obs_g, ctl_g)
    zs: list[Real] | None = [] if ctl_g.integral else None  # extension only: z_int
    dhs: list[tuple[Real, Real]] | None = [] if obs_g.disturbance else None  # extension only
    rows: list[tuple[State, Estimate, Any, tuple[Real, ...]]] = []
    append = rows.append
    value = dist.value
    bar = _progress(n + 1, progress, scenario.name)
    for k in range(n + 1):
        t = k * dt
        x = plant.state
        xh = obs.estimate
        if zs is not None:
            zs.append(ctl.z)
        dh = obs.disturbance_torques()
        if dhs is not None:
            dhs.append(dh)  # type: ignore[arg-type]
        if cref is None:
            out = ctl.control(xh, t, d_hat=dh)
        else:
            d = cref.at(t, float(np.ravel(xh[2])[0]))
            if cref.refusals:
                raise ValueError(cref.refusals[0])
            out = ctl.control(xh, t, fjm_desired(d, p, ctl_g.reference), dh)
        append((x, xh, out, value(t, k)))
        if bar is not None and k % 1000 == 0:
            bar.update(min(1000, n + 1 - bar.n))
        if k == n:
            break
        obs.advance(x[0], x[2], out.u, t)  # y_k = (x1, x3), FJMPlant.measure()
        plant.advance(out.u, k)
    if bar is not None:
        bar.close()
    xs, xhs, outs, ds = zip(*rows)
    sig: dict[str, Signal] = {"t": np.arange(n + 1) * dt}
    groups = {
        FJM_STATE_NAMES: xs,
        FJM_ESTIMATE_NAMES: xhs,
        FJM_REFERENCE_NAMES: [o.ref for o in outs],
        ("d_m", "d_l"): ds,
    }
    for cols, data in groups.items():
        arr = _columns(list(data), batch)
        for i, name in enumerate(cols):
            sig[name] = arr[:, i]
    for key in ("u", "u_raw", "S", "s1", "s2"):
        sig[key] = _series([getattr(o, key) for o in outs], batch)
    meta = _meta(scenario, run, seeds)
    labels = []
    if zs is not None:  # the paper's runs keep their signals and meta as before
        sig["z_int"] = _series(zs, batch)
        labels.append(INTEGRAL_LABEL)
    if dhs is not None:  # the extended observer's (d̂_m, d̂_l) [N·m], docs/design.md §1.6
        arr = _columns(list(dhs), batch)
        sig["d_m_hat"], sig["d_l_hat"] = arr[:, 0], arr[:, 1]
        labels.append(DISTURBANCE_LABEL)
    if labels:
        meta["extension"] = "; ".join(labels)
    meta["engine"] = scenario.engine
    if cref is not None:  # the paper's runs keep their meta as before
        meta["reference_source"] = scenario.reference.source
    meta["observer"] = dataclasses.asdict(obs_g) if batch is None else obs_g
    meta["controller"] = dataclasses.asdict(ctl_g) if batch is None else ctl_g
    return SimResult("fjm", sig, json.loads(json.dumps(meta, default=_json_default)))


def _commanded(
    scenario: FJMScenario, dt: float, commands: Sequence[Command]
) -> CommandedReference | None:
    """The commanded reference of a run with ``commands`` queued; None for ``paper``."""
    if not scenario.reference.commanded:
        if commands:
            raise ValueError(
                "commands for the reference, but reference_source is 'paper' "
                "(set controller.reference_source, docs/design.md §1.4)"
            )
        return None
    cref = CommandedReference(scenario.reference, dt)
    for c in commands:
        cref.schedule(c)
    return cref
