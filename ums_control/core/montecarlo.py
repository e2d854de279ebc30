"""Batches of closed loops for studies: per-run seeds and parameters, streamed metrics.

:func:`run_batch` runs B closed loops of one scenario at once, the discrete-time
scheme of docs/design.md §3 exactly as :mod:`ums_control.core.simulate` (the same
``fjm_control``, ``observer_step``, ``usv_control`` and plant right-hand sides), with
three differences that make a study cheap and able to ask about model error:

* each run has its own :class:`RunSpec`: disturbance seed and scale, and, per node, the
  parameters that node uses — so the *plant* can draw its K, m, J (or m11 … d33) while
  the observer and the controller keep the nominal model (a model error);
* the docs/design.md §4 metrics are accumulated while the batch runs
  (:mod:`ums_control.core.streaming`); no time series is kept unless ``record=True``;
* a class-(1) scenario (``model: class1``) runs on :mod:`ums_control.core.class1_batch`
  (its expressions on arrays over the runs; ``RunSpec.plant`` its true constants);
* a vessel batch steps on :mod:`ums_control.core.usv_kernel` (the controller and the
  RK4 stages as numba loops, numpy's cos/sin/tanh between them: the numpy loop's
  numbers bit for bit, tested) when numba is importable;
* the plant state is one (n_states, B) array, so an RK4 stage costs a few numpy calls
  instead of one per component (same operations per element, so bit-identical to
  ``simulate_batch``: tested). A sample-held disturbance (uniform, replay, none) is
  evaluated once per sample instead of once per stage (its value does not depend on t
  within the sample).

A run's numbers do not depend on which other runs share its batch (every operation is
elementwise over the batch; tested), which is what lets a study split its runs into
tasks of any size and get bit-identical results on every backend.

The orchestration (tasks on ``dask.distributed``) lives in :mod:`ums_control.studies`;
this module is pure numpy. Recorded runs (``record=True``) are split into single-run
results by :mod:`ums_control.core.batch_records`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from . import usv_kernel
from ._ops import Real
from .batch_records import _fjm_records, _meta, _usv_records
from .disturbance_observer import check_compensation, disturbance_torques, dob_observer_step
from .disturbances import (
    Disturbance,
    NoDisturbance,
    NominalFJM,
    PerRunScale,
    Replay,
    UniformHeld,
    make_disturbance,
)
from .fjm import rhs as fjm_rhs
from .integral import FJMController
from .integrators import rk4_stacked
from .observers import observer_step
from .perturbation import batch_perturbation
from .run_spec import RunSpec
from .scenario import FJMScenario, RunSettings, Scenario, USVScenario
from .sim_result import (
    SimResult,
    stack_dataclasses,
)
from .streaming import FJMMetricStream, USVMetricStream
from .usv import input_accelerations, rhs_accel, usv_control
from .usv_ilos import ILOSLine

if TYPE_CHECKING:
    from .class1_sim import Class1Scenario

__all__ = [
    "UNIFORM_BLOCK",
    "BatchOutcome",
    "BatchTask",
    "RunSpec",  # re-exported from .run_spec: part of run_batch's public API
    "run_batch",
    "run_task",
]

Array = npt.NDArray[np.float64]

UNIFORM_BLOCK = 512
"""Samples drawn at a time per seed (the stream does not depend on it; memory does)."""


@dataclass
class BatchOutcome:
    """Metrics of a batch and, when recorded, its runs' time series.

    Attributes
    ----------
    metrics : dict of str to ndarray of shape (B,)
        :data:`~ums_control.core.streaming.FJM_STREAM_KEYS` or ``USV_STREAM_KEYS``.
    runs : list of SimResult
        One single-run result per run when ``record=True`` (else empty).
    """

    metrics: dict[str, Array]
    runs: list[SimResult] = dataclasses.field(default_factory=list)


def _merge(values: Sequence[Any]) -> Any:
    """One shared value when all runs agree, else the runs stacked along the batch."""
    first = values[0]
    if all(v == first for v in values[1:]):
        return first
    if dataclasses.is_dataclass(first):
        return stack_dataclasses(list(values))
    return np.asarray(values, dtype=float)


def _disturbance(
    kind: str, channels: int, nominal: Any, seeds: list[int], scale: Any, system: str
) -> Disturbance:
    per_run = isinstance(scale, np.ndarray)
    s = 1.0 if per_run else float(scale)
    dist: Disturbance
    if kind == "uniform":
        dist = UniformHeld(channels, seeds, s, block=UNIFORM_BLOCK)
    else:
        dist = make_disturbance(
            kind, channels, nominal=nominal, scale=s, seed=seeds, system=system
        )
    return PerRunScale(dist, scale) if per_run else dist


def _held(dist: Disturbance) -> bool:
    base = dist.base if isinstance(dist, PerRunScale) else dist
    return isinstance(base, (UniformHeld, Replay, NoDisturbance))


_rk4 = rk4_stacked
"""Classical RK4 on a stacked state (n, B): elementwise as ``integrators.rk4_step``."""


def _initial(values: Sequence[float], batch: int) -> Array:
    return np.array([np.full(batch, float(v)) for v in values])


def run_batch(
    scenario: Scenario | Class1Scenario,
    runs: Sequence[RunSpec],
    *,
    duration: float | None = None,
    disturbance: str | None = None,
    record: bool = False,
    compiled: bool | None = None,
) -> BatchOutcome:
    """Run every :class:`RunSpec` of ``runs`` as one batch (docs/design.md §3) and measure it.

    Parameters
    ----------
    scenario : FJMScenario or USVScenario or Class1Scenario
        Nominal parameters, gains, initial conditions, dt (a class-(1) scenario runs on
        :mod:`ums_control.core.class1_batch`).
    runs : sequence of RunSpec
        B >= 1 runs.
    duration : float, optional
        T [s] (default the scenario's).
    disturbance : {"none", "nominal", "uniform"}, optional
        Kind (default the scenario's); each run uses its own seed and scale.
    record : bool
        Also return every run's time series (names as ``simulate``).
    compiled : bool, optional
        A vessel batch with a held disturbance steps on :mod:`usv_kernel` (numba) when
        numba is importable (``None``, the default) or ``True``; ``False`` forces the
        numpy loop. Both give the same numbers bit for bit (tested).

    Returns
    -------
    BatchOutcome
    """
    if not runs:
        raise ValueError("a batch needs at least one run")
    run = dataclasses.replace(
        scenario.run,
        duration=scenario.run.duration if duration is None else float(duration),
        disturbance=scenario.run.disturbance if disturbance is None else disturbance,
    )
    if not isinstance(scenario, (FJMScenario, USVScenario)):  # class (1): SymPy, lazily
        return _run_class1(scenario, run, list(runs), record)
    if isinstance(scenario, FJMScenario):
        return _run_fjm(scenario, run, list(runs), record)
    return _run_usv(scenario, run, list(runs), record, compiled)


def _scale(run: RunSettings, runs: list[RunSpec]) -> Any:
    return _merge(
        [
            run.disturbance_scale if r.disturbance_scale is None else r.disturbance_scale
            for r in runs
        ]
    )


def _run_fjm(
    scn: FJMScenario, run: RunSettings, runs: list[RunSpec], record: bool
) -> BatchOutcome:
    b, dt, n = len(runs), run.dt, run.steps
    p_plant = _merge([r.plant or scn.params for r in runs])
    p_obs = _merge([r.observer_model or scn.params for r in runs])
    p_ctl = _merge([r.controller_model or scn.params for r in runs])
    obs_g = _merge([r.observer or scn.observer for r in runs])
    ctl_g = _merge([r.controller or scn.controller for r in runs])
    seeds = [int(r.seed) for r in runs]
    dist = _disturbance(run.disturbance, 2, NominalFJM, seeds, _scale(run, runs), "FJM")
    value = dist.value
    inv_j, inv_i = 1.0 / p_plant.J, 1.0 / p_plant.I
    pert = batch_perturbation(runs, dt, 1, 3)  # noise, delay, a push on x4 (extension)
    stream = FJMMetricStream(n, dt, b, ctl_g.phi)
    x = _initial(scn.initial_state, b)
    xh: tuple[Any, ...] = tuple(_initial(scn.initial_estimate, b))
    rows: list[tuple[Array, tuple[Any, ...], Any, tuple[Real, ...]]] = []
    u: Any = 0.0
    u_p: Any = 0.0  # what drives the plant: u, or u delayed and noisy (perturbation)
    k = 0

    def f(t: float, s: Array) -> Array:
        d_m, d_l = value(t, k)
        return np.array(fjm_rhs(s[0], s[1], s[2], s[3], u_p, d_m * inv_j, d_l * inv_i, p_plant))

    ctl = FJMController(ctl_g, p_ctl, dt, b)  # z of the integral surface (extension), if on
    check_compensation(obs_g, ctl_g)
    dob = obs_g.disturbance  # the extended observer's d̂ (extension, docs/design.md §1.6)
    dh: tuple[Any, Any] = (0.0, 0.0)
    for k in range(n + 1):
        t = k * dt
        out = ctl.control(xh, t, d_hat=disturbance_torques(dh, p_obs) if dob else None)
        stream.update(k, x, xh, out.u, out.S, float(out.ref[2]))
        if record:
            rows.append((x, xh, out, value(t, k)))
        if k == n:
            break
        u = u_p = out.u
        y1, y3 = x[0], x[2]
        if pert is not None:
            y1, y3 = pert.measure(k, (y1, y3))
            (u_p,) = pert.effort(k, (u,))
        if dob:
            xh, dh = dob_observer_step(xh, dh, y1, y3, u, t, dt, obs_g, p_obs)
        else:
            xh = observer_step(xh, y1, y3, u, t, dt, obs_g, p_obs)
        x = _rk4(f, t, x, dt)
        if pert is not None:
            x = pert.push(k + 1, x)
    result = BatchOutcome(stream.result())
    if record:
        result.runs = _fjm_records(scn, run, runs, rows, b)
    return result


def _run_class1(
    scn: Class1Scenario, run: RunSettings, runs: list[RunSpec], record: bool
) -> BatchOutcome:
    """A class-(1) batch (:func:`ums_control.core.class1_batch.class1_batch`): each run's
    ``plant`` is its true constants (None: ``plant.true_values``)."""
    from .class1_batch import class1_batch

    plant = [tuple(r.plant or scn.true_values) for r in runs]  # type: ignore[arg-type]
    metrics, signals = class1_batch(
        scn,
        run,
        tuple(_merge(list(col)) for col in zip(*plant)),
        _merge([r.observer or scn.observer for r in runs]),
        _merge([r.controller or scn.controller for r in runs]),
        seeds=[int(r.seed) for r in runs],
        scale=_scale(run, runs),
        record=record,
        perturbation=batch_perturbation(runs, run.dt, 1, 3),
    )
    result = BatchOutcome(metrics)
    for j, spec in enumerate(runs if record else ()):
        sig = {k: (v if v.ndim == 1 else v[:, j].copy()) for k, v in signals.items()}
        meta = _meta(
            scn, run, spec, spec.controller or scn.controller, spec.observer or scn.observer
        )
        meta["system"] = scn.model.name
        meta["true_values"] = list(plant[j])
        result.runs.append(SimResult(scn.system, sig, meta))
    return result


def _run_usv(
    scn: USVScenario, run: RunSettings, runs: list[RunSpec], record: bool, compiled: bool | None
) -> BatchOutcome:
    b, dt, n = len(runs), run.dt, run.steps
    p_plant = _merge([r.plant or scn.params for r in runs])
    p_ctl = _merge([r.controller_model or scn.params for r in runs])
    ctl_g = _merge([r.controller or scn.controller for r in runs])
    path = scn.path
    seeds = [int(r.seed) for r in runs]
    dist = _disturbance(run.disturbance, 3, None, seeds, _scale(run, runs), "USV")
    held = _held(dist)
    stream = USVMetricStream(n, dt, b, path.psi_d, (path.vx, path.vy))
    s = _initial(scn.initial_state, b)
    rows: list[tuple[Array, Any, tuple[Real, ...]]] = []
    if compiled and not usv_kernel.available():
        raise ValueError("compiled=True needs numba: pip install 'ums_control[studies]'")
    guidance = scn.path_reference.guidance
    if compiled and guidance is not None:
        raise ValueError("guidance: ilos runs on the numpy loop only (compiled=False)")
    ilos = None if guidance is None else ILOSLine(path, guidance)
    pert = batch_perturbation(runs, dt, 2, 4)  # noise, delay, a push on v (extension)
    if compiled and pert is not None:
        raise ValueError("a perturbed vessel batch runs on the numpy loop only (compiled=False)")
    fast = ilos is None and pert is None
    if held and usv_kernel.available() and compiled is not False and fast:
        _usv_compiled(scn, run, dist, stream, s, p_plant, p_ctl, ctl_g, rows if record else None)
        return _usv_outcome(scn, run, runs, stream, rows, record, b)
    tau_u: Any = 0.0
    tau_r: Any = 0.0
    accel: tuple[Real, Real, Real] = (0.0, 0.0, 0.0)
    heading: tuple[Real, Real] | None = None
    k = 0

    def f(t: float, x: Array) -> Array:
        # The held inputs enter through `accel`, computed once per sample; a
        # disturbance that varies within the sample is evaluated at every stage.
        acc = accel if held else input_accelerations(tau_u, tau_r, dist.value(t, k), p_plant)
        state = (x[0], x[1], x[2], x[3], x[4], x[5])
        return np.array(rhs_accel(state, acc, p_plant, heading if x is s else None))

    for k in range(n + 1):
        t = k * dt
        state = (s[0], s[1], s[2], s[3], s[4], s[5])
        heading = seen = (np.cos(s[2]), np.sin(s[2]))
        if pert is not None:  # the controller sees the noisy state (extension)
            state = pert.measure(k, state)
            seen = (np.cos(state[2]), np.sin(state[2]))
        if ilos is None:
            out = usv_control(state, t, ctl_g, p_ctl, path, heading=seen)
        else:  # extension (not in the paper): docs/design.md §2.1
            out = ilos.control(state, t, ctl_g, p_ctl, heading=seen)
        stream.update(k, s, out.tau_u, out.tau_r, out.ze)
        if record:
            rows.append((s, out, dist.value(t, k)))
        if k == n:
            break
        tau_u, tau_r = out.tau_u, out.tau_r
        if pert is not None:
            tau_u, tau_r = pert.effort(k, (tau_u, tau_r))
        if held:
            accel = input_accelerations(tau_u, tau_r, dist.value(t, k), p_plant)
        s = _rk4(f, t, s, dt)
        if pert is not None:
            s = pert.push(k + 1, s)
    return _usv_outcome(scn, run, runs, stream, rows, record, b)


def _usv_outcome(
    scn: USVScenario,
    run: RunSettings,
    runs: list[RunSpec],
    stream: USVMetricStream,
    rows: list[tuple[Array, Any, tuple[Real, ...]]],
    record: bool,
    b: int,
) -> BatchOutcome:
    result = BatchOutcome(stream.result())
    if record:
        result.runs = _usv_records(scn, run, runs, rows, b)
    return result


def _usv_compiled(
    scn: USVScenario,
    run: RunSettings,
    dist: Disturbance,
    stream: USVMetricStream,
    s: Array,
    p_plant: Any,
    p_ctl: Any,
    ctl_g: Any,
    rows: list[tuple[Array, Any, tuple[Real, ...]]] | None,
) -> None:
    """The loop of :func:`_run_usv` on :class:`usv_kernel.USVStepper` (same numbers).

    A held disturbance only: the compiled stage takes the input accelerations computed
    once a sample.
    """
    b, dt, n = s.shape[1], run.dt, run.steps
    stepper = usv_kernel.USVStepper(p_plant, p_ctl, ctl_g, b, dt)
    path = scn.path
    # (z1d, ż1d, z̈1d, z2d, ż2d, z̈2d, ψ_d) of every sample at once: z_reference is
    # elementwise in t, and k·dt equals arange(n + 1)·dt exactly
    times = np.arange(n + 1) * dt
    refs = np.ascontiguousarray(
        np.array([*np.broadcast_arrays(*path.z_reference(times)), np.full(n + 1, path.psi_d)]).T
    )
    idle = (0.0, 0.0, 0.0)  # the last sample's wrench drives no step
    for k in range(n + 1):
        t = k * dt
        ref = refs[k]
        d = dist.value(t, k) if k < n or rows is not None else idle
        s_next = stepper.step(s, ref, d)
        stream.update(
            k, s, stepper.out[usv_kernel.TAU_U], stepper.out[usv_kernel.TAU_R], stepper.ze
        )
        if rows is not None:
            rows.append((s, stepper.output(s), d))
        s = s_next


# --------------------------------------------------------------------------- tasks


@dataclass(frozen=True)
class BatchTask:
    """A chunk of a study: what one worker runs (picklable, pure data).

    Attributes
    ----------
    index : int
        Position of the chunk in the study (results are put back in this order).
    scenario : Scenario
    runs : tuple of RunSpec
    duration : float or None
    disturbance : str or None
    record : bool
    """

    index: int
    scenario: Scenario | Class1Scenario
    runs: tuple[RunSpec, ...]
    duration: float | None = None
    disturbance: str | None = None
    record: bool = False


def run_task(task: BatchTask) -> tuple[int, BatchOutcome]:
    """Run one :class:`BatchTask` (the function a study maps over its chunks)."""
    with np.errstate(all="ignore"):  # a run that diverges gives NaN/inf metrics, not noise
        out = run_batch(
            task.scenario,
            task.runs,
            duration=task.duration,
            disturbance=task.disturbance,
            record=task.record,
        )
    return task.index, out
