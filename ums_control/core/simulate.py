"""Offline closed-loop simulation, exactly the discrete-time scheme of docs/design.md §3.

At sample k (t_k = k·dt):

1. the plant's measurement y_k of x_k is taken;
2. the controller computes u_k from the estimate x̂_k and the reference at t_k;
3. the observer advances by explicit Euler, x̂_{k+1} = x̂_k + dt·F(x̂_k, y_k, u_k, t_k);
4. the plant advances by classical RK4 over [t_k, t_{k+1}] with u_k held.

Samples k = 0..N are recorded (N = T/dt), so every signal has N + 1 rows. The same
plant and observer classes run inside the ROS nodes, which is why a lock-step ROS
run equals the offline run.

A *batch* runs B closed loops at once: every component is an array of shape (B,)
and every recorded signal has shape (N + 1, B). Batch over seeds (disturbance) or
over gain sets (stacked dataclasses).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
import numpy.typing as npt

from ._ops import Real
from .commanded import Command, CommandedReference, fjm_desired
from .controllers import FJMControllerGains
from .disturbances import Disturbance, NominalFJM, make_disturbance
from .fjm import FJMParams
from .integral import EXTENSION_LABEL as INTEGRAL_LABEL
from .integral import FJMController
from .integrators import State, rk4_step
from .joint_loop import JointObserver
from .observers import Estimate, ObserverGains, observer_step
from .plants import FJMPlant as FJMPlant  # re-exported: core.simulate.FJMPlant
from .scenario import FJMScenario, RunSettings, Scenario, USVScenario
from .usv import LinePath, USVControllerGains, USVParams, usv_control
from .usv_ilos import EXTENSION_LABEL as ILOS_LABEL
from .usv_ilos import ILOSLine
from .usv_path import PathCommand, PathFollower

if TYPE_CHECKING:
    from .class1_sim import Class1Scenario
from .usv import rhs as usv_rhs

FJM_STATE_NAMES = ("q_m", "dq_m", "q_l", "dq_l")
FJM_ESTIMATE_NAMES = tuple(f"{n}_hat" for n in FJM_STATE_NAMES)
FJM_REFERENCE_NAMES = tuple(f"{n}_ref" for n in FJM_STATE_NAMES)
USV_STATE_NAMES = ("x", "y", "psi", "surge", "sway", "yaw_rate")

T = TypeVar("T")
Signal = npt.NDArray[Any]
"""A recorded signal: shape (N+1,) or (N+1, B)."""


def make_fjm_plant(
    engine: str,
    params: FJMParams,
    disturbance: Disturbance,
    x0: Sequence[Real],
    dt: float,
) -> FJMPlant:
    """The FJM plant of ``engine``: ``builtin`` (:class:`FJMPlant`) or ``mujoco``.

    ``mujoco`` builds a :class:`~ums_control.core.mujoco_fjm.MuJoCoFJMPlant` (single
    runs only; imports ``mujoco`` now).

    Raises
    ------
    ValueError
        Unknown engine; ``mujoco`` with a batch (array) initial state; the MuJoCo
        plant's own errors (:class:`~ums_control.core.mujoco_fjm.MuJoCoUnavailableError`
        when ``mujoco`` is not installed).
    """
    if engine == "builtin":
        return FJMPlant(params, disturbance, x0, dt)
    if engine == "mujoco":
        if not all(isinstance(v, float) for v in x0):
            raise ValueError(
                "plant engine 'mujoco' runs single closed loops only; batched runs "
                "(Monte Carlo, tuning, gain batches) need engine 'builtin'"
            )
        from .mujoco_fjm import MuJoCoFJMPlant

        return MuJoCoFJMPlant(params, disturbance, [float(v) for v in x0], dt)
    raise ValueError(f"unknown plant engine {engine!r}; expected 'builtin' or 'mujoco'")


class USVPlant:
    """USV simulator state: RK4 of Eq. 50 with zero-order-hold (τu, τr)."""

    def __init__(
        self, params: USVParams, disturbance: Disturbance, s0: Sequence[Real], dt: float
    ) -> None:
        self.params = params
        self.disturbance = disturbance
        self.state: State = tuple(s0)
        self.dt = dt

    def advance(self, tau_u: Real, tau_r: Real, k: int) -> None:
        """Advance from t_k to t_{k+1} holding the wrench."""
        p = self.params
        dist = self.disturbance

        def f(t: float, s: State) -> State:
            return usv_rhs(s, tau_u, tau_r, dist.value(t, k), p)  # type: ignore[arg-type]

        self.state = rk4_step(f, k * self.dt, self.state, self.dt)


class FJMObserver:
    """Observer state x̂ advanced by explicit Euler (docs/design.md §3, step 3)."""

    def __init__(
        self, gains: ObserverGains, params: FJMParams, xh0: Sequence[Real], dt: float
    ) -> None:
        self.gains = gains
        self.params = params
        self.estimate: Estimate = (xh0[0], xh0[1], xh0[2], xh0[3])
        self.dt = dt

    def advance(self, y1: Real, y3: Real, u: Real, t: float) -> None:
        """x̂_{k+1} = x̂_k + dt·F(x̂_k, y_k, u_k, t_k)."""
        self.estimate = observer_step(
            self.estimate, y1, y3, u, t, self.dt, self.gains, self.params
        )

    def advance_interval(self, y1: Real, y3: Real, u: Real, t: float, interval: float) -> int:
        """x̂(t) → x̂(t + Δ) over an interval of any length Δ (docs/design.md §7.1).

        A plant we did not write samples at its own, varying intervals: the estimate
        advances by n = ceil(Δ/dt − 1e-9) explicit-Euler substeps of h = Δ/n (so no
        substep is longer than ``dt``), holding the measurement y and the effort u of
        the interval; substep i is evaluated at t + i·h. For Δ = dt this is one step
        of :meth:`advance`.

        Parameters
        ----------
        y1, y3 : float
            Measurement at the start of the interval [rad].
        u : float
            Effort applied over the interval [N·m].
        t : float
            Start of the interval [s].
        interval : float
            Δ > 0 [s].

        Returns
        -------
        int
            The number of substeps n.
        """
        n = max(1, math.ceil(interval / self.dt - 1e-9))
        h = interval / n
        xh = self.estimate
        for i in range(n):
            xh = observer_step(xh, y1, y3, u, t + i * h, h, self.gains, self.params)
        self.estimate = xh
        return n


@dataclass
class SimResult:
    """Time series of one run (or a batch) with self-describing names.

    Attributes
    ----------
    model : {"fjm", "usv"}
    signals : dict of str to ndarray
        ``t`` has shape (N+1,); every other signal (N+1,) or (N+1, B).
    meta : dict
        Scenario name, dt, duration, disturbance, seed(s), gains, scheme.
    """

    model: str
    signals: dict[str, Signal]
    meta: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> Signal:
        return self.signals[name]

    def save_npz(self, path: str | Path) -> None:
        """Write every signal and a JSON ``meta`` entry to an .npz file."""
        meta = json.dumps({"model": self.model, **self.meta}, default=_json_default)
        arrays: dict[str, Any] = {"meta": np.array(meta), **self.signals}
        np.savez_compressed(Path(path), **arrays)

    @classmethod
    def load_npz(cls, path: str | Path) -> SimResult:
        """Read a file written by :meth:`save_npz`."""
        with np.load(Path(path), allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            signals = {k: np.asarray(data[k]) for k in data.files if k != "meta"}
        return cls(model=str(meta.pop("model")), signals=signals, meta=meta)

    def select(self, index: int) -> SimResult:
        """Run ``index`` of a batch as a single-run result."""
        sig = {k: (v[:, index] if v.ndim == 2 else v) for k, v in self.signals.items()}
        meta = dict(self.meta)
        if isinstance(meta.get("seed"), list):
            meta["seed"] = meta["seed"][index]
        return SimResult(self.model, sig, meta)


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if dataclasses.is_dataclass(o) and not isinstance(o, type):
        return dataclasses.asdict(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def stack_dataclasses(items: Sequence[T]) -> T:
    """Stack equal-typed frozen dataclasses into one whose numeric fields are arrays.

    Numeric fields become arrays of shape (B,); tuples of numbers become tuples of
    arrays; strings must agree across the batch.

    Raises
    ------
    ValueError
        When a non-numeric field differs between items.
    """
    first = items[0]
    values: dict[str, Any] = {}
    for f in dataclasses.fields(first):  # type: ignore[arg-type]
        vals = [getattr(it, f.name) for it in items]
        v0 = vals[0]
        if isinstance(v0, bool) or isinstance(v0, str):
            if any(v != v0 for v in vals):
                raise ValueError(f"field {f.name!r} must be equal across a batch")
            values[f.name] = v0
        elif isinstance(v0, (int, float, np.ndarray)):
            values[f.name] = np.asarray(vals, dtype=float)
        elif isinstance(v0, tuple):
            values[f.name] = tuple(np.asarray(col, dtype=float) for col in zip(*vals))
        else:
            if any(v != v0 for v in vals):
                raise ValueError(f"field {f.name!r} must be equal across a batch")
            values[f.name] = v0
    return dataclasses.replace(first, **values)  # type: ignore[type-var]


def _progress(total: int, enabled: bool, desc: str) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="sample", unit_scale=True, leave=False)


def _run_settings(
    base: RunSettings,
    duration: float | None,
    dt: float | None,
    disturbance: str | None,
    disturbance_scale: float | None,
    seed: int | None,
) -> RunSettings:
    return dataclasses.replace(
        base,
        duration=base.duration if duration is None else float(duration),
        dt=base.dt if dt is None else float(dt),
        disturbance=base.disturbance if disturbance is None else disturbance,
        disturbance_scale=(
            base.disturbance_scale if disturbance_scale is None else float(disturbance_scale)
        ),
        seed=base.seed if seed is None else int(seed),
    )


def _initial(values: Sequence[float], batch: int | None) -> list[Real]:
    if batch is None:
        return [float(v) for v in values]
    return [np.full(batch, float(v)) for v in values]


def _columns(rows: list[Any], batch: int | None) -> Signal:
    """Rows of component tuples -> array (N+1, ncols) or (N+1, ncols, B)."""
    if batch is None:
        return np.asarray(rows, dtype=float)
    return np.asarray([[np.broadcast_to(c, (batch,)) for c in row] for row in rows], dtype=float)


def _series(rows: list[Any], batch: int | None) -> Signal:
    """Rows of scalars -> array (N+1,) or (N+1, B)."""
    if batch is None:
        return np.asarray(rows, dtype=float)
    return np.asarray([np.broadcast_to(v, (batch,)) for v in rows], dtype=float)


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
    zs: list[Real] | None = [] if ctl_g.integral else None  # extension only: z_int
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
        if cref is None:
            out = ctl.control(xh, t)
        else:
            d = cref.at(t, float(np.ravel(xh[2])[0]))
            if cref.refusals:
                raise ValueError(cref.refusals[0])
            out = ctl.control(xh, t, fjm_desired(d, p, ctl_g.reference))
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
    if zs is not None:  # the paper's runs keep their signals and meta as before
        sig["z_int"] = _series(zs, batch)
        meta["extension"] = INTEGRAL_LABEL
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


def _meta(
    scenario: Scenario | Class1Scenario, run: RunSettings, seeds: Sequence[int] | None
) -> dict[str, Any]:
    return {
        "scenario": scenario.name,
        "dt": run.dt,
        "duration": run.duration,
        "disturbance": run.disturbance,
        "disturbance_scale": run.disturbance_scale,
        "seed": run.seed if seeds is None else [int(s) for s in seeds],
        "scheme": "docs/design.md §3: controller on x̂_k, Euler observer, RK4 plant, ZOH",
    }


CLASS1_OFFLINE_ONLY = (
    "this system runs in `ums-control simulate` only: its description does not run in "
    "batches and studies (runs_in_studies; docs/systems.md)"
)
"""The one line every part that does not run a class-(1) system yet answers."""

NOT_ON_NODES = "does not run on the ROS nodes (docs/systems.md)"
"""What the nodes and ``ums-control run`` answer a system whose description has
``runs_on_nodes`` False (a plug-in's, say)."""


def _simulate_class1(scenario: Class1Scenario, run: RunSettings) -> SimResult:
    """A class-(1) run as a :class:`SimResult` (signals: ``CLASS1_SIGNALS``)."""
    from .class1_sim import class1_labels, run_class1

    sig: dict[str, Signal] = dict(run_class1(scenario, run))
    meta = _meta(scenario, run, None)
    meta.update(class1_labels(scenario))
    meta["observer"] = dataclasses.asdict(scenario.observer)
    meta["controller"] = dataclasses.asdict(scenario.controller)
    return SimResult(scenario.system, sig, json.loads(json.dumps(meta, default=_json_default)))


def simulate(
    scenario: Scenario | Class1Scenario,
    *,
    duration: float | None = None,
    dt: float | None = None,
    disturbance: str | None = None,
    disturbance_scale: float | None = None,
    seed: int | None = None,
    disturbance_sequence: npt.ArrayLike | None = None,
    commands: Sequence[Command | PathCommand] = (),
    progress: bool = False,
) -> SimResult:
    """One closed-loop run of ``scenario`` (docs/design.md §3).

    Keyword arguments override the scenario's run settings; ``commands`` are the
    trajectories or setpoints a commanded reference receives (FJM), or the paths the
    vessel's controller receives (USV; docs/design.md §1.4). Returns signals of shape (N+1,).
    """
    run = _run_settings(scenario.run, duration, dt, disturbance, disturbance_scale, seed)
    if not isinstance(scenario, (FJMScenario, USVScenario)) and commands:
        raise ValueError(
            "commanded references (--reference) are for the FJM and the vessel; a class-(1) "
            "file follows its system.x3d (docs/design.md §1.4)"
        )
    if not isinstance(scenario, (FJMScenario, USVScenario)):  # class (1): SymPy, loaded lazily
        return _simulate_class1(scenario, run)
    if isinstance(scenario, FJMScenario):
        return run_fjm(
            scenario,
            run,
            disturbance_sequence=disturbance_sequence,
            commands=commands,  # type: ignore[arg-type]
            progress=progress,
        )
    return run_usv(
        scenario,
        run,
        disturbance_sequence=disturbance_sequence,
        progress=progress,
        commands=commands,  # type: ignore[arg-type]
    )


def _class1_batch(
    scenario: Class1Scenario,
    run: RunSettings,
    seeds: list[int],
    controllers: Sequence[Any] | None,
    observers: Sequence[ObserverGains] | None,
) -> SimResult:
    """:func:`simulate_batch` of a class-(1) scenario (:mod:`.class1_batch`)."""
    from .class1_batch import class1_batch

    _, sig = class1_batch(
        scenario,
        run,
        scenario.true_values,
        stack_dataclasses(list(observers)) if observers else scenario.observer,
        stack_dataclasses(list(controllers)) if controllers else scenario.controller,
        seeds=seeds,
        scale=run.disturbance_scale,
        record=True,
    )
    meta = _meta(scenario, run, seeds)
    meta["system"] = scenario.model.name
    return SimResult(
        scenario.system, dict(sig), json.loads(json.dumps(meta, default=_json_default))
    )


def simulate_batch(
    scenario: Scenario | Class1Scenario,
    *,
    seeds: Sequence[int] | None = None,
    controllers: Sequence[FJMControllerGains] | Sequence[USVControllerGains] | None = None,
    observers: Sequence[ObserverGains] | None = None,
    duration: float | None = None,
    dt: float | None = None,
    disturbance: str | None = None,
    disturbance_scale: float | None = None,
    record: Sequence[str] | None = None,
    progress: bool = False,
) -> SimResult:
    """B closed loops at once, vectorised over the batch (docs/design.md §3).

    Give ``seeds`` (one run per seed of the ``uniform`` disturbance), and/or
    ``controllers`` / ``observers`` (one gain set per run); all given sequences must
    have the same length B. Signals have shape (N+1, B); run i equals
    ``simulate`` of the same settings (tested).
    """
    sizes = {len(s) for s in (seeds, controllers, observers) if s is not None}
    if len(sizes) != 1:
        raise ValueError("give seeds, controllers or observers, all of one length B >= 1")
    b = sizes.pop()
    if b < 1:
        raise ValueError("a batch needs at least one run")
    run = _run_settings(scenario.run, duration, dt, disturbance, disturbance_scale, None)
    seed_list = list(seeds) if seeds is not None else [run.seed] * b
    if not isinstance(scenario, (FJMScenario, USVScenario)):  # class (1): SymPy, lazily
        return _class1_batch(scenario, run, seed_list, controllers, observers)
    if isinstance(scenario, FJMScenario):
        ctl = stack_dataclasses(list(controllers)) if controllers else None
        obs = stack_dataclasses(list(observers)) if observers else None
        return run_fjm(
            scenario,
            run,
            observer=obs,
            controller=ctl,  # type: ignore[arg-type]
            seeds=seed_list,
            batch=b,
            progress=progress,
        )
    uctl = stack_dataclasses(list(controllers)) if controllers else None
    return run_usv(
        scenario,
        run,
        controller=uctl,  # type: ignore[arg-type]
        seeds=seed_list,
        batch=b,
        record=record,
        progress=progress,
    )


def map_runs(fn: Callable[[SimResult], T], result: SimResult) -> list[T]:
    """Apply ``fn`` to each run of a batch result."""
    first = next((v for k, v in result.signals.items() if k != "t" and v.ndim == 2), None)
    if first is None:
        return [fn(result)]
    return [fn(result.select(i)) for i in range(first.shape[1])]


def run_observer(
    y1: npt.ArrayLike,
    y3: npt.ArrayLike,
    u: npt.ArrayLike,
    dt: float,
    gains: ObserverGains,
    params: FJMParams,
    initial_estimate: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
) -> Signal:
    """Re-run an observer open loop on recorded measurements and efforts.

    The same :class:`FJMObserver` the observer node and the offline simulator step,
    with t_k = k·dt, so a bag's own observer reproduces its recorded estimates
    bit for bit.

    Parameters
    ----------
    y1, y3 : array_like, shape (N+1,)
        Measured motor and link angles y_k [rad].
    u : array_like, shape (N+1,)
        Effort u_k applied over [t_k, t_{k+1}) [N·m] (the last one is unused).
    dt : float
        Sample period [s].
    gains, params, initial_estimate
        Observer to run.

    Returns
    -------
    ndarray, shape (N+1, 4)
        x̂_k for every sample, with x̂_0 = ``initial_estimate`` and
        x̂_{k+1} = x̂_k + dt·F(x̂_k, y_k, u_k, t_k) (docs/design.md §3, step 3).
    """
    ya = np.asarray(y1, dtype=float)
    yb = np.asarray(y3, dtype=float)
    ua = np.asarray(u, dtype=float)
    n = ya.shape[0]
    if not (ya.shape == yb.shape == ua.shape == (n,)):
        raise ValueError("y1, y3 and u must all have shape (N+1,)")
    obs = FJMObserver(gains, params, [float(v) for v in initial_estimate], dt)
    return step_observer(obs, ya.tolist(), yb.tolist(), ua.tolist(), dt)


def step_observer(
    obs: JointObserver, y1: Sequence[float], y3: Sequence[float], u: Sequence[float], dt: float
) -> Signal:
    """x̂_k of any observer (:class:`~ums_control.core.joint_loop.JointObserver`, e.g. the
    one a scenario's loop builds) stepped open loop on y_k, u_k at t_k = k·dt.

    Returns
    -------
    ndarray, shape (N+1, 4)
        Row k is x̂_k; the observer starts from its own estimate.
    """
    n = len(y1)
    out = np.empty((n, 4))
    for k in range(n):
        out[k] = obs.estimate
        if k + 1 < n:
            obs.advance(y1[k], y3[k], u[k], k * dt)
    return out
