"""Batches of class-(1) closed loops (``model: class1`` in studies): B runs at once.

:func:`class1_batch` is the kernel :func:`ums_control.core.montecarlo.run_batch` and
:func:`ums_control.core.simulate.simulate_batch` run for a
:class:`~ums_control.core.class1_sim.Class1Scenario`: the scheme of docs/design.md §3
with the laws of :mod:`ums_control.core.class1_laws`, as
:func:`~ums_control.core.class1_sim.simulate_class1`, on components of shape (B,):

* the expressions are evaluated on numpy arrays over the runs: the model's compiled
  f1, g, f2 (:func:`~ums_control.core.expressions.compile_functions`, one lambdified
  call with shared subexpressions per evaluation) take the state as arrays and the
  constants as floats or, for the true plant drawn per run (``--vary plant.k=±50%``),
  as arrays of shape (B,);
* the reference depends on t only (and the nominal constants), so it is evaluated once
  per sample before the run, with the same scalar calls a single run makes (its values
  are the recorded ``x3d`` bit for bit); the metric stream takes its extremes from it;
* the plant state is one (4, B) array stepped by
  :func:`~ums_control.core.integrators.rk4_stacked` (the operations of
  ``integrators.rk4_step``, elementwise).

A run's numbers do not depend on which other runs share its batch, and run j equals
``simulate`` of the same values (``test/core/test_class1_batch.py``: bit for bit where
the expressions give numpy the same operations as :mod:`math`; measured on the FJM
file, ≤ 1e-12).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ._ops import Real
from .class1_base import Class1Reference
from .class1_dob import class1_dob_observer_step, dob_controller
from .class1_laws import class1_control, class1_observer_step
from .class1_sim import CLASS1_SIGNALS, Class1Description, Class1Disturbance, Class1Scenario
from .controllers import FJMControllerGains
from .disturbances import Disturbance, NoDisturbance, PerRunScale, UniformHeld
from .integrators import rk4_stacked
from .observers import ObserverGains
from .perturbation import BatchPerturbation
from .scenario import RunSettings
from .streaming import FJMMetricStream

__all__ = ["class1_batch"]

Array = npt.NDArray[np.float64]

UNIFORM_BLOCK = 512
"""Samples drawn at a time per seed (as :data:`ums_control.core.montecarlo.UNIFORM_BLOCK`)."""


class _BatchModel:
    """A class-(1) model's drift at constants that may differ per run.

    ``values`` holds one entry per constant: a float (shared by every run) or an array
    of shape (B,); the constant factors of f1, g, f2 are computed once here.
    """

    def __init__(self, model: Class1Description, values: Sequence[Any]) -> None:
        self._fn = model.batch_drift(values)

    def drift(self, x1: Real, x2: Real, x3: Real, x4: Real) -> tuple[Real, Real, Real]:
        a, b, c = self._fn(x1, x2, x3, x4)
        return a, b, c


class _Tabulated:
    """The nominal model with its reference evaluated once per sample (module doc)."""

    def __init__(self, model: Class1Description, steps: int, dt: float) -> None:
        self.model = model
        self.dt = dt
        self._drift = _BatchModel(model, model.values).drift
        # the same scalar calls class1_control makes at t_k = k·dt in a single run
        self.rows = [model.reference(k * dt) for k in range(steps + 1)]
        self._index = {k * dt: k for k in range(steps + 1)}

    def drift(self, x1: Real, x2: Real, x3: Real, x4: Real) -> tuple[Real, Real, Real]:
        return self._drift(x1, x2, x3, x4)

    def reference(self, t: Real) -> Class1Reference:
        k = self._index.get(t) if type(t) is float else None
        return self.rows[k] if k is not None else self.model.reference(t)

    def x3d_extremes(self) -> tuple[float, float, float]:
        """(max x3d, min x3d, max|x3d|) over the samples."""
        x3 = [float(r.x3d) for r in self.rows]
        return max(x3), min(x3), max(abs(v) for v in x3)


class _BatchDisturbance:
    """(d1, d2) of the file at true constants that may differ per run, times ``scale``."""

    channels = 2

    def __init__(self, scn: Class1Scenario, values: Sequence[Any], scale: Any) -> None:
        base = Class1Disturbance(scn.d1, scn.d2, scn.plant_model)
        self._fn = base.function
        self._values = tuple(values)
        self._per_run = any(isinstance(v, np.ndarray) for v in self._values)
        self.scale = scale

    def value(self, t: float, k: int) -> tuple[Real, ...]:
        # shared constants: the float call of a single run; per-run ones: numpy
        a, b = self._fn(np.float64(t) if self._per_run else t, *self._values)
        return (self.scale * a, self.scale * b)


def _disturbance(
    scn: Class1Scenario, run: RunSettings, values: Sequence[Any], seeds: list[int], scale: Any
) -> Disturbance:
    per_run = isinstance(scale, np.ndarray)
    s = 1.0 if per_run else float(scale)
    dist: Disturbance
    if run.disturbance == "nominal":
        dist = _BatchDisturbance(scn, values, s)
    elif run.disturbance == "none":
        dist = NoDisturbance(2)
    elif run.disturbance == "uniform":
        dist = UniformHeld(2, seeds, s, block=UNIFORM_BLOCK)
    else:
        raise ValueError(f"disturbance {run.disturbance!r}: not available for a class-(1) batch")
    return PerRunScale(dist, scale) if per_run else dist


def class1_batch(
    scn: Class1Scenario,
    run: RunSettings,
    true_values: Sequence[Any],
    observer: ObserverGains,
    controller: FJMControllerGains,
    *,
    seeds: Sequence[int],
    scale: Any = 1.0,
    record: bool = False,
    perturbation: BatchPerturbation | None = None,
) -> tuple[dict[str, Array], dict[str, Array]]:
    """B closed loops of ``scn`` at once (module doc); B = ``len(seeds)``.

    Parameters
    ----------
    scn : Class1Scenario
        Nominal model (the observer's and controller's), initial conditions.
    run : RunSettings
        dt, T and the disturbance kind (``none``; ``nominal``: d1, d2 at each run's true
        constants; ``uniform``: each run's seed).
    true_values : sequence
        The true plant's constants, one entry per ``system.constants``: a float (every
        run) or an array of shape (B,) (drawn per run).
    observer, controller : ObserverGains, FJMControllerGains
        Gains; numeric fields may be arrays of shape (B,) (``stack_dataclasses``).
    seeds : sequence of int
        Seeds of the ``uniform`` disturbance, one per run.
    scale : float or ndarray of shape (B,)
        Multiplies both disturbance channels.
    record : bool
        Also return the time series.
    perturbation : BatchPerturbation or None
        Noise, effort delay, a push on x4 (extension, not in the paper:
        :mod:`ums_control.core.perturbation`).

    Returns
    -------
    metrics : dict of str to ndarray of shape (B,)
        :data:`~ums_control.core.streaming.FJM_STREAM_KEYS` (docs/design.md §4 with
        e3 = x3 − x3d; settling band 2 % of |x3(0)| when x3d ≡ 0).
    signals : dict of str to ndarray
        With ``record``: :data:`CLASS1_SIGNALS`, ``t`` of shape (N+1,), the others
        (N+1, B); else empty.
    """
    b, dt, n = len(seeds), run.dt, run.steps
    dist = _disturbance(scn, run, true_values, [int(s) for s in seeds], scale)
    value = dist.value
    model = _Tabulated(scn.model, n, dt)
    plant = _BatchModel(scn.model, true_values)
    band = scn.targets.band if scn.targets.band > 0.0 else None  # system.targets.settling_band
    stream = FJMMetricStream(
        n, dt, b, controller.phi, x3d_extremes=model.x3d_extremes(), band=band
    )
    x = np.array([np.full(b, float(v)) for v in scn.initial_state])
    xh: tuple[Any, ...] = tuple(np.full(b, float(v)) for v in scn.initial_estimate)
    rows: list[tuple[Array, tuple[Any, ...], Any]] = []
    u: Any = 0.0
    u_p: Any = 0.0  # what drives the plant (u, or delayed and noisy: ``perturbation``)
    k = 0
    # the disturbance observer and its compensation (extension, docs/design.md §9.2)
    dob = dob_controller(observer, controller, scn.model, dt, model)
    dh: tuple[Any, Any] = (np.zeros(b), np.zeros(b))

    def f(t: float, s: Array) -> Array:
        d1, d2 = value(t, k)
        a, g, c = plant.drift(s[0], s[1], s[2], s[3])
        x2_dot, x4_dot = a + g * u_p + d1, c + d2
        if type(x2_dot) is np.ndarray and type(x4_dot) is np.ndarray:
            return np.array((s[1], x2_dot, s[3], x4_dot))
        out = np.empty_like(s)  # a term that depends on no state: a float, broadcast
        out[0], out[1], out[2], out[3] = s[1], x2_dot, s[3], x4_dot
        return out

    for k in range(n + 1):
        t = k * dt
        if dob is not None:
            out = dob.control(xh, t, None, dh)
        else:
            out = class1_control(xh, t, controller, model)
        stream.update(k, x, xh, out.u, out.S, float(out.ref[2]))
        if record:
            rows.append((x, xh, out))
        if k == n:
            break
        u = u_p = out.u
        y1, y3 = x[0], x[2]
        if perturbation is not None:  # extension (not in the paper)
            (y1, y3), (u_p,) = perturbation.measure(k, (y1, y3)), perturbation.effort(k, (u,))
        if observer.disturbance:
            xh, dh = class1_dob_observer_step(xh, dh, y1, y3, u, t, dt, observer, model)
        else:
            xh = class1_observer_step(xh, y1, y3, u, t, dt, observer, model)
        x = rk4_stacked(f, t, x, dt)
        x = x if perturbation is None else perturbation.push(k + 1, x)
    return stream.result(), (_columns(rows, run.dt, b) if record else {})


def _column(values: Any, batch: int) -> Array:
    return np.broadcast_to(np.asarray(values, dtype=float), (batch,))


def _columns(
    rows: list[tuple[Array, tuple[Any, ...], Any]], dt: float, b: int
) -> dict[str, Array]:
    cols: dict[str, Array] = {"t": np.arange(len(rows), dtype=float) * dt}
    for i in range(4):
        cols[CLASS1_SIGNALS[1 + i]] = np.array([r[0][i] for r in rows])
        cols[CLASS1_SIGNALS[5 + i]] = np.array([_column(r[1][i], b) for r in rows])
    cols["u"] = np.array([_column(r[2].u, b) for r in rows])
    cols["S"] = np.array([_column(r[2].S, b) for r in rows])
    cols["x1d"] = np.array([_column(r[2].ref[0], b) for r in rows])
    cols["x3d"] = np.array([_column(r[2].ref[2], b) for r in rows])
    return cols
