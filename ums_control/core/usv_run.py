"""The offline vessel closed loop (docs/design.md §3) with full-state feedback.

At sample k the controller computes (τu, τr) from the state s_k and the path (the
paper's, or a commanded one followed by :class:`~.usv_path.PathFollower`); the plant
advances by classical RK4 over [t_k, t_{k+1}] with the wrench held.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from .disturbances import make_disturbance
from .run_helpers import _columns, _initial, _meta, _progress
from .scenario import RunSettings, USVScenario
from .sim_result import USV_STATE_NAMES, Signal, SimResult, _json_default
from .steppers import USVPlant
from .usv import LinePath, USVControllerGains, usv_control
from .usv_ilos import EXTENSION_LABEL as ILOS_LABEL
from .usv_ilos import ILOSLine
from .usv_path import PathCommand, PathFollower


def run_usv(
    scenario: USVScenario,
    run: RunSettings,
    *,
    controller: USVControllerGains | None = None,
    seeds: Sequence[int] | None = None,
    batch: int | None = None,
    disturbance_sequence: npt.ArrayLike | None = None,
    record: Sequence[str] | None = None,
    progress: bool = False,
    commands: Sequence[PathCommand] = (),
) -> SimResult:
    """The USV closed loop of docs/design.md §3 with full-state feedback (see :func:`simulate`).

    With ``reference_source`` ``path`` the controller is a
    :class:`~.usv_path.PathFollower` receiving ``commands``, exactly as the controller node
    does (docs/design.md §1.4); ``x_d``, ``y_d`` are then its desired point.
    """
    p = scenario.params
    ctl_g = controller or scenario.controller
    path: LinePath = scenario.path
    follower = _path_follower(scenario, run.dt, commands, batch)
    guidance = scenario.path_reference.guidance
    ilos = None if follower is not None or guidance is None else ILOSLine(path, guidance)
    desired: list[tuple[float, float]] = []
    seed_arg: int | Sequence[int] = run.seed if seeds is None else list(seeds)
    dist = make_disturbance(
        run.disturbance,
        3,
        system="USV",
        scale=run.disturbance_scale,
        seed=seed_arg,
        sequence=disturbance_sequence,
    )
    dt, n = run.dt, run.steps
    plant = USVPlant(p, dist, _initial(scenario.initial_state, batch), dt)
    names = list(record) if record is not None else None
    rec: dict[str, list[Any]] = {k: [] for k in ("s", "tau", "S", "ze", "z", "d")}
    bar = _progress(n + 1, progress, scenario.name)
    for k in range(n + 1):
        t = k * dt
        s = plant.state
        if ilos is not None:  # extension (not in the paper): docs/design.md §2.1
            out = ilos.control(s, t, ctl_g, p)  # type: ignore[arg-type]
        elif follower is None:
            out = usv_control(s, t, ctl_g, p, path)  # type: ignore[arg-type]
        else:
            out = follower.control(tuple(float(v) for v in s), t, ctl_g, p)  # type: ignore[arg-type]
            if follower.refusals:
                raise ValueError(follower.refusals[0])
            desired.append(follower.desired)
        rec["s"].append(s)
        rec["tau"].append((out.tau_u, out.tau_r))
        rec["S"].append((out.S1, out.S2))
        rec["ze"].append(out.ze)
        rec["z"].append(out.z)
        rec["d"].append(dist.value(t, k))
        if bar is not None and k % 1000 == 0:
            bar.update(min(1000, n + 1 - bar.n))
        if k == n:
            break
        plant.advance(out.tau_u, out.tau_r, k)
    if bar is not None:
        bar.close()
    t_arr = np.arange(n + 1) * dt
    sig: dict[str, Signal] = {"t": t_arr}
    groups = {
        "s": USV_STATE_NAMES,
        "tau": ("tau_u", "tau_r"),
        "S": ("S1", "S2"),
        "ze": ("z1e", "z2e", "z3e"),
        "z": ("z1", "z2", "z3"),
        "d": ("d_u", "d_v", "d_r"),
    }
    for key, cols in groups.items():
        if names is not None and not any(c in names for c in cols):
            continue
        arr = _columns(rec[key], batch)
        for i, name in enumerate(cols):
            if names is None or name in names:
                sig[name] = arr[:, i]
    if follower is None:
        sig["x_d"] = path.vx * t_arr
        sig["y_d"] = path.vy * t_arr
    else:
        sig["x_d"] = np.array([d[0] for d in desired])
        sig["y_d"] = np.array([d[1] for d in desired])
    meta = _meta(scenario, run, seeds)
    meta["controller"] = dataclasses.asdict(ctl_g) if batch is None else ctl_g
    meta["psi_d"] = path.psi_d
    if guidance is not None:
        meta["extension"] = ILOS_LABEL
        meta["guidance"] = dataclasses.asdict(guidance)
    return SimResult("usv", sig, json.loads(json.dumps(meta, default=_json_default)))


def _path_follower(
    scenario: USVScenario, dt: float, commands: Sequence[PathCommand], batch: int | None
) -> PathFollower | None:
    """The path follower of a run with ``commands`` queued; None for ``paper``."""
    if not scenario.path_reference.commanded:
        if commands:
            raise ValueError(
                "a path for the vessel, but reference_source is 'paper' "
                "(set controller.reference_source: path, docs/design.md §1.4)"
            )
        return None
    if batch is not None:
        raise ValueError("a commanded path runs one vessel at a time (no batches)")
    follower = PathFollower(scenario.path_reference, dt)
    for c in commands:
        follower.schedule(c)
    return follower
