"""A bag opened for signal extraction: its scenario, topics, sample grid and ``meta``.

:func:`bag_scenario` rebuilds the scenario a bag was recorded with from its embedded
parameters, :func:`resolve_topics` finds the system's topics in the bag, and
:func:`_context` verifies the bag once (:func:`ums_control.bag.check.check_bag`) and
gathers what :mod:`.signals` and :mod:`.measurements` need: the sample period,
:class:`_Series` (values per sample index k = stamp / dt, first message wins), the
``incomplete`` reasons and the ``meta`` of a run, built as the offline simulator builds it.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .. import interface as itf
from ..config import ConfigError, ScenarioFile, build_scenario
from ..core.scenario import USVScenario
from ..core.sim_result import _json_default
from ..systems import system_for
from .check import BagCheck, check_bag
from .errors import BagError, BagSignalsError
from .reader import read_parameters

__all__ = ["bag_scenario", "resolve_topics"]

SCHEME = "docs/design.md §3: controller on x̂_k, Euler observer, RK4 plant, ZOH"


def _bag_dir(path: str | Path) -> Path:
    p = Path(path)
    return p.parent if p.is_file() and p.suffix == ".mcap" else p


def bag_scenario(path: str | Path, params: Mapping[str, Any] | None = None) -> ScenarioFile:
    """The scenario a bag was recorded with, rebuilt from its embedded parameters.

    Raises
    ------
    BagSignalsError
        No parameters, or parameters that do not validate.
    """
    bag = _bag_dir(path)
    if params is None:
        try:
            params = read_parameters(bag)
        except BagError as exc:
            raise BagSignalsError(str(exc)) from None
    model = params.get("model")
    try:
        sections = system_for(model).node_roles
    except ConfigError:
        msg = f"{bag}: embedded parameters have no valid model ({model!r})"
        raise BagSignalsError(msg) from None
    name = str(params.get("scenario") or model)
    raw: dict[str, Any] = {"/**": {"ros__parameters": {"model": model}}}
    for s in sections:
        sec = params.get(s)
        if not isinstance(sec, Mapping):
            raise BagSignalsError(f"{bag}: embedded parameters lack the {s!r} section")
        raw[s] = {"ros__parameters": dict(sec)}
    try:
        return build_scenario(
            raw, f"{bag} (embedded parameters)", Path(f"{name}.yaml"), complete=False
        )
    except ConfigError as exc:
        raise BagSignalsError(str(exc)) from None


def resolve_topics(
    bag: Path, model: str, namespace: str | None, available: Iterable[str]
) -> dict[str, str]:
    """Relative topic name → name in the bag (by the recorded namespace, else by suffix)."""
    names = set(available)
    ns = (namespace or "/").rstrip("/")
    out: dict[str, str] = {}
    for rel in system_for(model).topics:
        if rel.startswith("/"):
            if rel in names:
                out[rel] = rel
            continue
        cand = f"{ns}/{rel}"
        if cand in names:
            out[rel] = cand
            continue
        hits = sorted(n for n in names if n == f"/{rel}" or n.endswith(f"/{rel}"))
        if len(hits) == 1:
            out[rel] = hits[0]
        elif len(hits) > 1:
            raise BagSignalsError(
                f"{bag}: several topics end with {rel!r} ({', '.join(hits)}): "
                "record one system per bag"
            )
    return out


class _Series:
    """Values per sample index (first message per index wins)."""

    def __init__(self, width: int) -> None:
        self.width = width
        self.rows: dict[int, tuple[float, ...]] = {}
        self.duplicates = 0

    def put(self, k: int, values: tuple[float, ...]) -> None:
        if k in self.rows:
            self.duplicates += 1
            return
        self.rows[k] = values

    @property
    def end(self) -> int:
        """Last index + 1 (0 when empty)."""
        return max(self.rows) + 1 if self.rows else 0

    def array(self, n: int) -> tuple[npt.NDArray[np.float64], int]:
        out = np.full((n, self.width), np.nan)
        missing = 0
        rows = self.rows
        for k in range(n):
            row = rows.get(k)
            if row is None:
                missing += 1
            else:
                out[k] = row
        return out, missing


def _rejected(bag: Path, m: Any, exc: itf.MessageRejected) -> BagSignalsError:
    return BagSignalsError(f"{bag}: {m.topic} at {m.timestamp_ns} ns: {exc.reason}")


def _index(stamp_ns: int, dt_ns: int, what: str, bag: Path) -> int:
    try:
        return itf.index_from_ns(stamp_ns, dt_ns)
    except itf.MessageRejected as exc:
        raise BagSignalsError(f"{bag}: {what}: {exc.reason}") from None


def _json_meta(meta: Mapping[str, Any]) -> dict[str, Any]:
    def default(o: Any) -> Any:
        try:
            return _json_default(o)
        except TypeError:
            return str(o)

    return json.loads(json.dumps(dict(meta), default=default))  # type: ignore[no-any-return]


@dataclass
class _Context:
    bag: Path
    params: dict[str, Any]
    sf: ScenarioFile
    dt: float
    dt_ns: int
    topics: dict[str, str]
    counts: dict[str, int]
    check: BagCheck


def _context(path: str | Path) -> _Context:
    bag = _bag_dir(path)
    try:
        check = check_bag(bag)  # CRCs and counts verified once; read_messages reuses it
        params = check.parameters()
    except BagError as exc:
        raise BagSignalsError(str(exc)) from None
    sf = bag_scenario(bag, params)
    rate = float(sf.sections["plant"]["rate"])
    run = params.get("run") if isinstance(params.get("run"), Mapping) else {}
    ns = str(run.get("namespace", "/")) if isinstance(run, Mapping) else "/"
    counts = check.counts
    topics = resolve_topics(bag, sf.model, ns, counts)
    return _Context(
        bag, params, sf, sf.scenario.run.dt, itf.period_ns(rate), topics, counts, check
    )


def _incomplete(ctx: _Context, n: int, missing: Mapping[str, int]) -> list[str]:
    """Why a bag's run is incomplete, one phrase each (empty: complete).

    The bag's own reasons (:attr:`~ums_control.bag.check.BagCheck.incomplete`), samples
    missing inside the recorded range, and fewer samples than the run planned
    (``samples_expected`` of the recorder's run info, when recorded).
    """
    out = list(ctx.check.incomplete)
    for topic, k in missing.items():
        if k:
            out.append(f"{k} of {n} samples missing on {topic}")
    run = ctx.params.get("run")
    expected = run.get("samples_expected") if isinstance(run, Mapping) else None
    if type(expected) is int and n < expected:
        out.append(
            f"{n} of {expected} planned samples recorded (the run ends at "
            f"t = {(n - 1) * ctx.dt:.6g} s)"
        )
    return out


def _require(ctx: _Context, rels: Iterable[str]) -> None:
    missing = [r for r in rels if r not in ctx.topics or not ctx.counts.get(ctx.topics[r])]
    if missing:
        raise BagSignalsError(
            f"{ctx.bag}: a {ctx.sf.model.upper()} run needs messages on {', '.join(missing)}"
        )


def _meta(ctx: _Context, n: int, missing: Mapping[str, int]) -> dict[str, Any]:
    scn = ctx.sf.scenario
    run = scn.run
    meta: dict[str, Any] = {
        "scenario": scn.name,
        "dt": run.dt,
        "duration": run.duration,
        "disturbance": run.disturbance,
        "disturbance_scale": run.disturbance_scale,
        "seed": run.seed,
        "scheme": SCHEME,
    }
    system = system_for(ctx.sf.model)
    if system.run_labels is not None:
        meta.update(system.run_labels(scn))
    if system.has_observer:
        meta["observer"] = dataclasses.asdict(scn.observer)  # type: ignore[union-attr]
        meta["controller"] = dataclasses.asdict(scn.controller)
    else:
        assert isinstance(scn, USVScenario)
        meta["controller"] = dataclasses.asdict(scn.controller)
        meta["psi_d"] = scn.path.psi_d
    rinfo = ctx.params.get("run")
    meta.update(
        {
            "source": "bag",
            "bag": str(ctx.bag),
            "mode": str(ctx.sf.sections["plant"]["mode"]),
            "samples": n,
            "recorded_duration": (n - 1) * run.dt if n else 0.0,
            "missing": {k: int(v) for k, v in missing.items() if v},
            "run": rinfo if isinstance(rinfo, Mapping) else {},
            "crcs": list(ctx.check.crcs),
            "incomplete": _incomplete(ctx, n, missing),
        }
    )
    return _json_meta(meta)


def _disturbances(ctx: _Context, n: int, names: tuple[str, ...]) -> dict[str, Any]:
    run = ctx.sf.scenario.run
    if run.disturbance == "replay":
        return {}
    system = system_for(ctx.sf.model)
    if system.joint_loop is not None:  # as the plant node builds it
        dist = system.joint_loop(ctx.sf.scenario).disturbance()
    else:
        dist = system.make_disturbance(run.disturbance, scale=run.disturbance_scale, seed=run.seed)
    dt = run.dt
    rows = [tuple(float(v) for v in dist.value(k * dt, k)) for k in range(n)]
    arr = np.asarray(rows, dtype=float).reshape(n, len(names))
    return {name: arr[:, i] for i, name in enumerate(names)}


def _joint_names(ctx: _Context) -> tuple[str, str]:
    """The joints the run's plant published (the loop's: ``motor, link`` for the FJM)."""
    make_loop = system_for(ctx.sf.model).joint_loop
    return itf.JOINT_NAMES if make_loop is None else make_loop(ctx.sf.scenario).joint_names
