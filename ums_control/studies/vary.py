"""``--vary KEY=SPEC``: which parameter a study varies, over what, validated like a file.

KEY names a node's parameter of the scenario schema (:data:`ums_control.params.SCHEMA`):

* ``plant.K``, ``plant.m``, ``plant.m11`` … — the *plant's* model parameter only; the
  observer and the controller keep the nominal model: a model error. For a class-(1)
  file, ``plant.NAME`` names one of its ``system.constants`` (``plant.k=±50%``): the
  true plant's value (``plant.true_values``), the observer and the controller keeping
  ``system.values`` (:attr:`~ums_control.systems.base.SystemDescription.plant_constants`);
* ``observer.K``, ``controller.m`` … — the model that node uses (the other way round);
* ``observer.mu[1]``, ``controller.k1``, ``controller.c[0]``, ``controller.phi`` … — gains
  (one element of a list by index);
* ``disturbance.scale`` (= ``plant.disturbance_scale``) — multiplies every channel.

SPEC forms:

* ``±20%`` (or ``+-20%``): nominal × [0.8, 1.2];
* ``uniform(1.6,2.4)`` or ``1.6:2.4``: the interval; ``1.6:2.4:5`` also gives a grid 5 points;
* ``[0.5,1,2]``: these values;
* ``3.0``: this value for every run.

Every value a study can draw (an interval's ends, each listed value) is checked with
the schema's own validation (:func:`ums_control.config.validate_section`), so
``plant.K=±120%`` fails before anything runs, naming the key.

Designs (:func:`design`): Monte Carlo draws each key independently and uniformly (a list:
uniformly among its values) from ``numpy.random.default_rng(seed)``; a sweep is a
``grid`` (Cartesian product of each key's levels), ``random`` (as Monte Carlo) or
``lhs`` (Latin hypercube, :class:`scipy.stats.qmc.LatinHypercube`).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ..config import ConfigError, ScenarioFile, validate_section
from ..core.montecarlo import RunSpec
from ..params import specs_for
from ..systems import system_for

DESIGNS: tuple[str, ...] = ("grid", "random", "lhs")

NOT_PER_RUN = frozenset(
    {
        "model",
        "rate",
        "mode",
        "duration",
        "disturbance",
        "seed",
        "initial_state",
        "initial_estimate",
        "command_timeout",
        "watchdog_timeout",
        "path_velocity",
        # the vessel's path and its ILOS guidance: scenario-wide, not per run
        "path_speed",
        "path_acceptance_radius",
        "ilos_lookahead",
        "ilos_kappa",
        "ilos_bandwidth",
    }
)
"""Schema keys that are not per-run parameters of a batch (structure, time base, I/O)."""

PLANT_CONSTANT_LISTS = frozenset({"true_values", "values"})
"""Schema lists of a system's constants: drawn by the constant's name instead."""

_GAIN_FIELDS = {"lambda": "lam"}
_OBSERVER_FIELDS = {"eta", "mu", "w_bar", "gamma", "r_amplitude"}
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_KEY = re.compile(
    r"^(plant|observer|controller|disturbance)\.([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$"
)


@dataclass(frozen=True)
class Variation:
    """One varied parameter.

    Attributes
    ----------
    key : str
        As given, e.g. ``plant.K`` or ``controller.c[0]``.
    section : {"plant", "observer", "controller"}
    name : str
        Schema name (``disturbance.scale`` is ``plant.disturbance_scale``).
    index : int or None
        Element of a list parameter.
    nominal : float
        The scenario's value.
    low, high : float
        Interval (for a list: its smallest and largest value).
    levels : tuple of float or None
        Explicit values (a list, a single value, or the grid of ``a:b:n``).
    discrete : bool
        Draw among ``levels`` (a list or a single value) instead of in [low, high].
    spec : str
        The SPEC text.
    """

    key: str
    section: str
    name: str
    index: int | None
    nominal: float
    low: float
    high: float
    levels: tuple[float, ...] | None
    discrete: bool
    spec: str

    def grid(self, points: int) -> tuple[float, ...]:
        """Levels of a grid design: the explicit ones, else ``points`` spaced evenly."""
        if self.levels is not None:
            return self.levels
        return tuple(float(v) for v in np.linspace(self.low, self.high, points))

    def scale(self, u: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Map unit samples u ∈ [0, 1) to values (uniform in [low, high], or a level)."""
        if self.discrete and self.levels is not None:
            lv = np.asarray(self.levels, dtype=float)
            idx = np.minimum((u * len(lv)).astype(int), len(lv) - 1)
            out: npt.NDArray[np.float64] = lv[idx]
            return out
        return self.low + u * (self.high - self.low)


def _spec_values(
    text: str, nominal: float, where: str
) -> tuple[float, float, tuple[float, ...] | None, bool]:
    s = text.strip().replace(" ", "")
    m = re.fullmatch(rf"(?:±|\+-|\+/-)({_NUMBER})%", s)
    if m:
        frac = float(m.group(1)) / 100.0
        a, b = nominal * (1.0 - frac), nominal * (1.0 + frac)
        return min(a, b), max(a, b), None, False
    m = re.fullmatch(rf"uniform\(({_NUMBER}),({_NUMBER})\)", s)
    if m:
        a, b = float(m.group(1)), float(m.group(2))
        if not a <= b:
            raise ConfigError(f"{where}: uniform(a,b) needs a <= b")
        return a, b, None, False
    m = re.fullmatch(rf"({_NUMBER}):({_NUMBER})(?::(\d+))?", s)
    if m:
        a, b = float(m.group(1)), float(m.group(2))
        if not a <= b:
            raise ConfigError(f"{where}: a:b needs a <= b")
        levels = None
        if m.group(3) is not None:
            n = int(m.group(3))
            if n < 1:
                raise ConfigError(f"{where}: a:b:n needs n >= 1")
            levels = tuple(float(v) for v in np.linspace(a, b, n))
        return a, b, levels, False
    m = re.fullmatch(rf"\[({_NUMBER}(?:,{_NUMBER})*)\]", s)
    if m:
        vals = tuple(float(v) for v in m.group(1).split(","))
        return min(vals), max(vals), vals, True
    if re.fullmatch(_NUMBER, s):
        v = float(s)
        return v, v, (v,), True
    raise ConfigError(
        f"{where}: cannot read {text!r} (expected ±P%, uniform(a,b), a:b, a:b:n, [v1,v2,...] "
        "or a number)"
    )


def _nominal(sf: ScenarioFile, section: str, name: str, index: int | None, where: str) -> float:
    value = sf.sections[section][name]
    if isinstance(value, list):
        if index is None:
            raise ConfigError(
                f"{where}: {section}.{name} is a list of {len(value)}: name one element, "
                f"e.g. {section}.{name}[0]"
            )
        if not 0 <= index < len(value):
            raise ConfigError(f"{where}: index {index} out of range (0..{len(value) - 1})")
        return float(value[index])
    if index is not None:
        raise ConfigError(f"{where}: {section}.{name} is not a list")
    return float(value)


def _check(
    sf: ScenarioFile, section: str, name: str, index: int | None, v: float, where: str
) -> None:
    """Validate ``v`` as the file loader would (type, sign, bounds)."""
    current = sf.sections[section][name]
    value: Any = v
    if isinstance(current, list) and index is not None:
        value = [float(x) for x in current]
        value[index] = v
    try:
        validate_section(sf.model, section, {name: value}, source=where)
    except ConfigError as exc:
        raise ConfigError(str(exc)) from None
    if not math.isfinite(v):
        raise ConfigError(f"{where}: must be finite")


def parse_variation(sf: ScenarioFile, text: str) -> Variation:
    """Parse and validate one ``KEY=SPEC`` against the scenario ``sf``.

    Raises
    ------
    ConfigError
        Unknown or non-numeric key, a node the model lacks, a value the schema refuses.
    """
    where = f"--vary {text}"
    if "=" not in text:
        raise ConfigError(f"{where}: expected KEY=SPEC, e.g. plant.K=±20%")
    key, spec = (part.strip() for part in text.split("=", 1))
    m = _KEY.match(key)
    if m is None:
        raise ConfigError(
            f"{where}: {key!r} is not SECTION.NAME (plant.K, observer.mu[1], controller.k1, "
            "disturbance.scale)"
        )
    section, name, idx = m.group(1), m.group(2), m.group(3)
    index = int(idx) if idx is not None else None
    if section == "disturbance":
        if name != "scale":
            raise ConfigError(f"{where}: the disturbance has only 'scale'")
        section, name = "plant", "disturbance_scale"
    if section not in sf.sections:
        raise ConfigError(f"{where}: model {sf.model!r} has no {section} node")
    specs = specs_for(sf.model, section)
    constants = plant_constants(sf)
    if name in constants and index is None:
        return _constant_variation(sf, key, section, name, spec, constants, specs, where)
    if name not in specs:
        hint = f" (the plant's constants: {', '.join(constants)})" if constants else ""
        raise ConfigError(
            f"{where}: {section}.{name}: unknown parameter for model {sf.model!r}{hint}"
        )
    listed = bool(constants) and name in PLANT_CONSTANT_LISTS
    if listed or name in NOT_PER_RUN or specs[name].kind not in ("float", "float_array"):
        hint = f"; vary a constant by name, e.g. plant.{next(iter(constants))}" if listed else ""
        raise ConfigError(f"{where}: {section}.{name} is not a per-run number of a study{hint}")
    nominal = _nominal(sf, section, name, index, where)
    low, high, levels, discrete = _spec_values(spec, nominal, where)
    for v in {low, high, *(levels or ())}:
        _check(sf, section, name, index, v, where)
    return Variation(key, section, name, index, nominal, low, high, levels, discrete, spec)


def plant_constants(sf: ScenarioFile) -> Mapping[str, float]:
    """The true plant's constants ``--vary plant.NAME`` may draw (none for the FJM, USV)."""
    get = system_for(sf.model).plant_constants
    return {} if get is None else get(sf.scenario)


def _constant_variation(
    sf: ScenarioFile,
    key: str,
    section: str,
    name: str,
    spec: str,
    constants: Mapping[str, float],
    specs: Mapping[str, Any],
    where: str,
) -> Variation:
    """A variation of one of the true plant's constants (module doc)."""
    if name in specs:
        raise ConfigError(
            f"{where}: {name!r} is both a constant of the system and a parameter of the "
            f"{section} node: rename the constant"
        )
    if section != "plant":
        raise ConfigError(
            f"{where}: {name} is a constant of the system: vary the true plant's, "
            f"plant.{name} (the observer and the controller keep system.values)"
        )
    nominal = float(constants[name])
    low, high, levels, discrete = _spec_values(spec, nominal, where)
    for v in {low, high, *(levels or ())}:
        if not math.isfinite(v):
            raise ConfigError(f"{where}: must be finite")
    return Variation(key, section, name, None, nominal, low, high, levels, discrete, spec)


def parse_variations(sf: ScenarioFile, texts: Sequence[str]) -> list[Variation]:
    """Parse every ``--vary``; a key may appear once."""
    out = [parse_variation(sf, t) for t in texts]
    seen: set[tuple[str, str, int | None]] = set()
    for v in out:
        ident = (v.section, v.name, v.index)
        if ident in seen:
            raise ConfigError(f"--vary {v.key}: given twice")
        seen.add(ident)
    return out


# --------------------------------------------------------------------------- designs


def design(
    variations: Sequence[Variation], kind: str, *, n: int = 0, points: int = 5, seed: int = 0
) -> npt.NDArray[np.float64]:
    """The design matrix, shape (points, len(variations)): one row of values per point.

    Parameters
    ----------
    kind : {"grid", "random", "lhs"}
        ``grid``: Cartesian product of each key's :meth:`Variation.grid` (``points`` per
        key when the SPEC gives none; ``n`` ignored); ``random``: ``n`` independent
        uniform draws; ``lhs``: a Latin hypercube of ``n`` points.
    seed : int
        Seed of ``numpy.random.default_rng`` (random) or of the Latin hypercube.
    """
    k = len(variations)
    if kind == "grid":
        if k == 0:
            return np.zeros((1, 0))
        axes = [v.grid(points) for v in variations]
        return np.array(list(itertools.product(*axes)), dtype=float)
    if n < 1:
        raise ValueError(f"a {kind} design needs at least one point")
    if kind == "random":
        u = np.random.default_rng(seed).random((n, k))
    elif kind == "lhs":
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=max(k, 1), seed=np.random.default_rng(seed)).random(n)[:, :k]
    else:
        raise ValueError(f"unknown design {kind!r}; expected one of {', '.join(DESIGNS)}")
    if k == 0:
        return np.zeros((n, 0))
    return np.stack([v.scale(u[:, j]) for j, v in enumerate(variations)], axis=1)


# --------------------------------------------------------------------------- runs


def _replace_value(obj: Any, field: str, index: int | None, value: float) -> Any:
    current = getattr(obj, field)
    if index is None:
        return dataclasses.replace(obj, **{field: float(value)})
    vals = list(current)
    vals[index] = float(value)
    return dataclasses.replace(obj, **{field: tuple(vals)})


def run_spec(
    sf: ScenarioFile, variations: Sequence[Variation], values: Sequence[float], seed: int
) -> RunSpec:
    """The :class:`RunSpec` of one run: the scenario with ``values`` of ``variations``."""
    scn: Any = sf.scenario
    params = getattr(scn, "params", None)  # a class-(1) scenario has its constants instead
    nodes: dict[str, Any] = {
        "plant": params,
        "observer_model": params,
        "controller_model": params,
        "observer": getattr(scn, "observer", None),
        "controller": scn.controller,
    }
    scale: float | None = None
    model_fields = {f.name for f in dataclasses.fields(params)} if params is not None else set()
    constants = dict(plant_constants(sf))
    drawn = False
    for var, value in zip(variations, values):
        if var.name == "disturbance_scale":
            scale = float(value)
        elif var.section == "plant" and var.index is None and var.name in constants:
            constants[var.name] = float(value)
            drawn = True
        elif var.name in model_fields:
            slot = {"plant": "plant", "observer": "observer_model"}.get(
                var.section, "controller_model"
            )
            nodes[slot] = _replace_value(nodes[slot], var.name, None, value)
        elif var.section == "observer" and var.name in _OBSERVER_FIELDS:
            nodes["observer"] = _replace_value(nodes["observer"], var.name, var.index, value)
        elif var.section == "controller":
            fname = _GAIN_FIELDS.get(var.name, var.name)
            nodes["controller"] = _replace_value(nodes["controller"], fname, var.index, value)
        else:  # parse_variation admits nothing else
            raise ConfigError(f"--vary {var.key}: not a parameter a run can take")
    if drawn:
        nodes["plant"] = tuple(constants.values())
    same = {k: v for k, v in nodes.items() if v is not None}
    return RunSpec(seed=int(seed), disturbance_scale=scale, **same)


def values_of(variations: Sequence[Variation], row: Sequence[float]) -> Mapping[str, float]:
    """{key: value} of a design row."""
    return {v.key: float(x) for v, x in zip(variations, row)}
