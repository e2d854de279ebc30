"""Signals of a recorded run: a bag written by the ums_control nodes → :class:`SimResult`.

:func:`signals_from_bag` gives a bag the very signal names of the offline simulator
(:mod:`ums_control.core.simulate`), so every report, metric and figure reads a ROS
run and an offline run alike. No rclpy: bags are read with rosbags (:mod:`.reader`)
and messages decoded by :mod:`ums_control.interface`, as the nodes decoded them.

Alignment: every sample is put at its sample index k = stamp / dt
(:func:`ums_control.interface.index_from_ns`), from the message's own stamp
(``header.stamp``; ``t`` of ``controller/status``) or, for the stamp-less FJM
effort commands, from their bag log time (the recorder logs a command at the
``t`` of the status row published with it, see :mod:`ums_control.ros.recorder_node`). A
repeated sample (the plant's start-up re-send) keeps its first message. The run
has n = min over the required topics of (last index + 1) samples; a sample
missing inside that range is NaN and counted in ``meta["missing"]``.

Integrity: the bag is verified once (:func:`ums_control.bag.reader.check_bag`: every MCAP
CRC, the message counts of ``metadata.yaml``, summary and message indexes, then what
was read against them), so a damaged bag raises :class:`BagSignalsError` rather than
giving other numbers. A bag that checks out but holds less than its run loads with
``meta["incomplete"]``, one phrase per reason: salvaged by ``recover_mcap``,
samples missing inside the range, fewer samples than the recorder's
``samples_expected``. Reports and ``reobserve`` carry and print these reasons.

FJM signals: ``t``; ``q_m, dq_m, q_l, dq_l`` (``joint_states/ground_truth``);
``*_hat`` (``joint_states/estimate``); ``u`` (``effort_controller/commands``);
``u_raw, S, s1, s2`` and the reference ``q_m_ref .. dq_l_ref`` (x1d..x4d of
``controller/status``); ``d_m, d_l`` re-evaluated from the recorded disturbance
settings (as the plant evaluates them). USV: ``t, x, y, psi`` (unwrapped),
``surge, sway, yaw_rate`` (``odom``); ``tau_u, tau_r`` (``cmd_wrench``); ``S1, S2,
z1e, z2e, z3e, z1, z2, z3`` (status); ``x_d, y_d``; ``d_u, d_v, d_r``.

``meta`` is built from the parameters embedded in the bag exactly as the offline
simulator builds it (scenario, dt, duration, disturbance, scale, seed, scheme,
observer and controller gains — ``phi`` included —, ``psi_d`` for the USV), plus
``source``, ``bag``, ``mode``, ``samples``, ``missing``, ``crcs`` (the CRCs
verified), ``incomplete`` and the recorder's ``run`` info. A lock-step bag therefore
gives the same signals and metrics as the offline run of its scenario, bit for bit
(``test/bag/test_bag_roundtrip.py``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import struct
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from .. import interface as itf
from ..config import ConfigError, ScenarioFile, build_scenario
from ..core.scenario import USVScenario
from ..core.sim_result import (
    FJM_ESTIMATE_NAMES,
    FJM_REFERENCE_NAMES,
    FJM_STATE_NAMES,
    USV_STATE_NAMES,
    SimResult,
    _json_default,
)
from ..systems import system_for
from .errors import BagError
from .reader import BagCheck, check_bag, read_messages, read_parameters

__all__ = [
    "BagSignalsError",
    "Measurements",
    "bag_scenario",
    "measurements_from_bag",
    "resolve_topics",
    "signals_from_bag",
]

SCHEME = "docs/design.md §3: controller on x̂_k, Euler observer, RK4 plant, ZOH"


class BagSignalsError(ValueError):
    """A bag cannot be turned into signals (one line naming the bag and the reason)."""


# --------------------------------------------------------------------------- fast CDR

# The nodes' messages are decoded with a small CDR (XCDR1) reader into light objects
# with the message's field names (the interface decoders are duck-typed). Any message
# it does not understand (bad encapsulation, out-of-bounds lengths, a string without
# its NUL) is decoded by rosbags instead; the bytes themselves are CRC-checked by
# reader.check_bag before. Measured on this 2-core machine under load (30 000-sample
# FJM bag of test_bad_bags.write_fjm_bag, min of 3): ~25 us per message, 0.7-1.6x
# rosbags' deserializer, and signals_from_bag 8.2 s against 8.7 s with rosbags alone;
# an earlier "ten times faster" did not reproduce.


class _Obj:
    __slots__ = ("__dict__",)

    def __init__(self, **kw: Any) -> None:
        self.__dict__.update(kw)


class _Cdr:
    __slots__ = ("buf", "pos", "e")

    def __init__(self, buf: bytes) -> None:
        if len(buf) < 4 or buf[0] != 0 or buf[1] not in (0, 1):
            raise ValueError("unsupported CDR encapsulation")
        self.buf = buf
        self.pos = 4
        self.e = "<" if buf[1] else ">"

    def _align(self, n: int) -> None:
        r = (self.pos - 4) % n
        if r:
            self.pos += n - r

    def u32(self) -> int:
        self._align(4)
        (v,) = struct.unpack_from(self.e + "I", self.buf, self.pos)
        self.pos += 4
        return int(v)

    def i32(self) -> int:
        self._align(4)
        (v,) = struct.unpack_from(self.e + "i", self.buf, self.pos)
        self.pos += 4
        return int(v)

    def string(self) -> str:
        n = self.u32()
        raw = self.buf[self.pos : self.pos + n]
        if len(raw) != n:
            raise ValueError("truncated string")
        if n and raw[-1] != 0:
            raise ValueError("string without its NUL terminator")
        self.pos += n
        return raw[:-1].decode() if n else ""

    def f64s(self, n: int) -> tuple[float, ...]:
        if n == 0:
            return ()
        self._align(8)
        out = struct.unpack_from(f"{self.e}{n}d", self.buf, self.pos)
        self.pos += 8 * n
        return out

    def f64_seq(self) -> tuple[float, ...]:
        return self.f64s(self.u32())

    def header(self) -> _Obj:
        sec = self.i32()
        nsec = self.u32()
        return _Obj(stamp=_Obj(sec=sec, nanosec=nsec), frame_id=self.string())


def _v3(c: _Cdr) -> _Obj:
    x, y, z = c.f64s(3)
    return _Obj(x=x, y=y, z=z)


def _fast_joint_state(buf: bytes) -> Any:
    c = _Cdr(buf)
    header = c.header()
    names = [c.string() for _ in range(c.u32())]
    return _Obj(
        header=header, name=names, position=c.f64_seq(), velocity=c.f64_seq(), effort=c.f64_seq()
    )


def _fast_multi_array(buf: bytes) -> Any:
    c = _Cdr(buf)
    dims = []
    for _ in range(c.u32()):
        label = c.string()
        size = c.u32()
        stride = c.u32()
        dims.append(_Obj(label=label, size=size, stride=stride))
    offset = c.u32()
    return _Obj(layout=_Obj(dim=dims, data_offset=offset), data=c.f64_seq())


def _fast_odometry(buf: bytes) -> Any:
    c = _Cdr(buf)
    header = c.header()
    child = c.string()
    px, py, pz, qx, qy, qz, qw = c.f64s(7)
    c.f64s(36)
    lin = _v3(c)
    ang = _v3(c)
    pose = _Obj(position=_Obj(x=px, y=py, z=pz), orientation=_Obj(x=qx, y=qy, z=qz, w=qw))
    return _Obj(
        header=header,
        child_frame_id=child,
        pose=_Obj(pose=pose),
        twist=_Obj(twist=_Obj(linear=lin, angular=ang)),
    )


def _fast_wrench(buf: bytes) -> Any:
    c = _Cdr(buf)
    header = c.header()
    force = _v3(c)
    torque = _v3(c)
    return _Obj(header=header, wrench=_Obj(force=force, torque=torque))


_FAST = {
    itf.MSG_JOINT_STATE: _fast_joint_state,
    itf.MSG_FLOAT64_MULTI_ARRAY: _fast_multi_array,
    itf.MSG_ODOMETRY: _fast_odometry,
    itf.MSG_WRENCH_STAMPED: _fast_wrench,
}


def _decode(m: Any, bag: Path) -> Any:
    """A bag message as an object with the message's fields (fast path, else rosbags)."""
    fast = _FAST.get(m.msgtype)
    if fast is not None:
        try:
            return fast(m.rawdata)
        except (ValueError, struct.error, UnicodeDecodeError):
            pass
    try:
        return m.decode()
    except BagError as exc:
        raise BagSignalsError(f"{bag}: {exc}") from None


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

    The bag's own reasons (:attr:`~ums_control.bag.reader.BagCheck.incomplete`), samples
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


def signals_from_bag(path: str | Path) -> SimResult:
    """A bag recorded by the ums_control nodes as a :class:`SimResult` (module docstring).

    Parameters
    ----------
    path : str or Path
        The bag directory (or its ``.mcap`` file).

    Raises
    ------
    BagSignalsError (a ValueError)
        No embedded parameters, required topics empty, stamps off the sample grid,
        corrupt data (one line naming the bag).
    """
    ctx = _context(path)
    try:
        return _fjm(ctx) if system_for(ctx.sf.model).has_observer else _usv(ctx)
    except BagError as exc:  # corrupt data met while reading: one line, a ValueError
        raise BagSignalsError(str(exc)) from None


def _joint_names(ctx: _Context) -> tuple[str, str]:
    """The joints the run's plant published (the loop's: ``motor, link`` for the FJM)."""
    make_loop = system_for(ctx.sf.model).joint_loop
    return itf.JOINT_NAMES if make_loop is None else make_loop(ctx.sf.scenario).joint_names


def _fjm(ctx: _Context) -> SimResult:
    """A run on ``joint_states`` (the FJM, a class-(1) file: its ``signal_names``)."""
    T = ctx.topics
    names = _joint_names(ctx)
    need = (itf.TOPIC_GROUND_TRUTH, itf.TOPIC_ESTIMATE, itf.TOPIC_STATUS)
    _require(ctx, need)
    fields = itf.FJM_STATUS_FIELDS
    gt, est, st, cmd = _Series(4), _Series(4), _Series(len(fields)), _Series(1)
    by_topic = {T[r]: r for r in (*need, itf.TOPIC_EFFORT_COMMANDS) if r in T}
    dt, dt_ns, bag = ctx.dt, ctx.dt_ns, ctx.bag
    for m in read_messages(bag, list(by_topic), checked=ctx.check):
        rel = by_topic[m.topic]
        try:
            msg = _decode(m, bag)
            if rel == itf.TOPIC_GROUND_TRUTH:
                s = itf.decode_ground_truth(msg, names)
                gt.put(_index(s.stamp_ns, dt_ns, rel, bag), s.state)
            elif rel == itf.TOPIC_ESTIMATE:
                s = itf.decode_estimate(msg, names)
                est.put(_index(s.stamp_ns, dt_ns, rel, bag), s.state)
            elif rel == itf.TOPIC_STATUS:
                row = itf.decode_status(msg, fields)
                st.put(int(round(row["t"] / dt)), tuple(row[f] for f in fields))
            else:
                u = itf.decode_effort_command(msg)
                cmd.put(m.timestamp_ns // dt_ns, (u,))
        except itf.MessageRejected as exc:
            raise BagSignalsError(
                f"{bag}: {m.topic} at {m.timestamp_ns} ns: {exc.reason}"
            ) from None
    n = min(gt.end, est.end, st.end)
    if n < 1:
        raise BagSignalsError(f"{bag}: no complete sample recorded")
    x, miss_gt = gt.array(n)
    xh, miss_est = est.array(n)
    status, miss_st = st.array(n)
    u_cmd, miss_cmd = cmd.array(n)
    col = {f: status[:, i] for i, f in enumerate(fields)}
    u_arr = u_cmd[:, 0].copy()
    from_status = np.isnan(u_arr) & ~np.isnan(col["u"])
    u_arr[from_status] = col["u"][from_status]
    both = ~np.isnan(u_cmd[:, 0]) & ~np.isnan(col["u"])
    mismatch = int(np.count_nonzero(u_cmd[both, 0] != col["u"][both]))
    sig: dict[str, Any] = {"t": np.arange(n) * dt}
    for i, name in enumerate(FJM_STATE_NAMES):
        sig[name] = x[:, i]
    for i, name in enumerate(FJM_ESTIMATE_NAMES):
        sig[name] = xh[:, i]
    for name, f in zip(FJM_REFERENCE_NAMES, ("x1d", "x2d", "x3d", "x4d")):
        sig[name] = col[f]
    sig["u"] = u_arr
    sig["u_raw"] = col["u_raw"]
    for name in ("S", "s1", "s2"):
        sig[name] = col[name]
    sig.update(_disturbances(ctx, n, ("d_m", "d_l")))
    missing = {
        itf.TOPIC_GROUND_TRUTH: miss_gt,
        itf.TOPIC_ESTIMATE: miss_est,
        itf.TOPIC_STATUS: miss_st,
        itf.TOPIC_EFFORT_COMMANDS: miss_cmd,
    }
    meta = _meta(ctx, n, missing)
    meta["u_from_status"] = int(np.count_nonzero(from_status))
    meta["command_status_mismatch"] = mismatch
    meta["duplicates"] = {
        k: v.duplicates
        for k, v in (
            (itf.TOPIC_GROUND_TRUTH, gt),
            (itf.TOPIC_ESTIMATE, est),
            (itf.TOPIC_STATUS, st),
        )
        if v.duplicates
    }
    rename = system_for(ctx.sf.model).signal_names
    sig = {rename.get(k, k): v for k, v in sig.items()}
    return SimResult(ctx.sf.model, sig, meta)


def _usv(ctx: _Context) -> SimResult:
    T = ctx.topics
    need = (itf.TOPIC_ODOM, itf.TOPIC_CMD_WRENCH, itf.TOPIC_STATUS)
    _require(ctx, need)
    fields = itf.USV_STATUS_FIELDS
    od, wr, st = _Series(6), _Series(2), _Series(len(fields))
    by_topic = {T[r]: r for r in need}
    dt, dt_ns, bag = ctx.dt, ctx.dt_ns, ctx.bag
    for m in read_messages(bag, list(by_topic), checked=ctx.check):
        rel = by_topic[m.topic]
        try:
            msg = _decode(m, bag)
            if rel == itf.TOPIC_ODOM:
                s = itf.decode_odometry(msg)
                od.put(_index(s.stamp_ns, dt_ns, rel, bag), s.state)
            elif rel == itf.TOPIC_CMD_WRENCH:
                w = itf.decode_wrench(msg)
                wr.put(_index(w.stamp_ns, dt_ns, rel, bag), (w.tau_u, w.tau_r))
            else:
                row = itf.decode_status(msg, fields)
                st.put(int(round(row["t"] / dt)), tuple(row[f] for f in fields))
        except itf.MessageRejected as exc:
            raise BagSignalsError(
                f"{bag}: {m.topic} at {m.timestamp_ns} ns: {exc.reason}"
            ) from None
    n = min(od.end, wr.end, st.end)
    if n < 1:
        raise BagSignalsError(f"{bag}: no complete sample recorded")
    s_arr, miss_od = od.array(n)
    tau, miss_wr = wr.array(n)
    status, miss_st = st.array(n)
    # odom carries the heading modulo 2π: unwrap it as the controller does
    psi = s_arr[:, 2].copy()
    prev: float | None = None
    for k in range(n):
        if math.isnan(psi[k]):
            continue
        psi[k] = itf.unwrap_angle(float(psi[k]), prev)
        prev = float(psi[k])
    s_arr[:, 2] = psi
    t = np.arange(n) * dt
    sig: dict[str, Any] = {"t": t}
    for i, name in enumerate(USV_STATE_NAMES):
        sig[name] = s_arr[:, i]
    sig["tau_u"], sig["tau_r"] = tau[:, 0], tau[:, 1]
    col = {f: status[:, i] for i, f in enumerate(fields)}
    for name in ("S1", "S2", "z1e", "z2e", "z3e", "z1", "z2", "z3"):
        sig[name] = col[name]
    scn = ctx.sf.scenario
    assert isinstance(scn, USVScenario)
    sig["x_d"] = scn.path.vx * t
    sig["y_d"] = scn.path.vy * t
    sig.update(_disturbances(ctx, n, ("d_u", "d_v", "d_r")))
    missing = {itf.TOPIC_ODOM: miss_od, itf.TOPIC_CMD_WRENCH: miss_wr, itf.TOPIC_STATUS: miss_st}
    meta = _meta(ctx, n, missing)
    meta["duplicates"] = {
        k: v.duplicates
        for k, v in ((itf.TOPIC_ODOM, od), (itf.TOPIC_CMD_WRENCH, wr), (itf.TOPIC_STATUS, st))
        if v.duplicates
    }
    return SimResult("usv", sig, meta)


# --------------------------------------------------------------------------- reobserve


@dataclass
class Measurements:
    """What an FJM observer saw in a bag, per sample k = 0..n-1.

    Attributes
    ----------
    t : ndarray
        t_k [s].
    y1, y3 : ndarray
        Measured q_m, q_l (``joint_states`` position).
    u : ndarray
        Effort u_k applied over [t_k, t_{k+1}): the effort field of sample k+1
        (which carries u_k), else the command of sample k; NaN when neither.
    estimate : ndarray or None, shape (n, 4)
        The recorded x̂_k (``joint_states/estimate``).
    truth : ndarray or None, shape (n, 4)
        The simulated x_k (``joint_states/ground_truth``), when recorded.
    scenario : ScenarioFile
        The scenario the bag was recorded with.
    incomplete : list of str
        Why the bag's run is incomplete, one phrase each (as ``meta["incomplete"]``
        of :func:`signals_from_bag`); empty for a complete run.
    """

    t: npt.NDArray[np.float64]
    y1: npt.NDArray[np.float64]
    y3: npt.NDArray[np.float64]
    u: npt.NDArray[np.float64]
    estimate: npt.NDArray[np.float64] | None
    truth: npt.NDArray[np.float64] | None
    scenario: ScenarioFile
    incomplete: list[str] = dataclasses.field(default_factory=list)


def measurements_from_bag(path: str | Path) -> Measurements:
    """The measurements, efforts, estimates and ground truth of an FJM bag.

    Raises
    ------
    BagSignalsError
        Not an FJM bag, or no ``joint_states``.
    """
    ctx = _context(path)
    if not system_for(ctx.sf.model).has_observer:
        raise BagSignalsError(
            f"{ctx.bag}: reobserve needs a bag of a system with an observer "
            f"(this one is {ctx.sf.model.upper()}, which has none)"
        )
    _require(ctx, (itf.TOPIC_JOINT_STATES,))
    T = ctx.topics
    rels = (
        itf.TOPIC_JOINT_STATES,
        itf.TOPIC_ESTIMATE,
        itf.TOPIC_GROUND_TRUTH,
        itf.TOPIC_EFFORT_COMMANDS,
    )
    by_topic = {T[r]: r for r in rels if r in T and ctx.counts.get(T[r])}
    meas, est, gt, cmd = _Series(3), _Series(4), _Series(4), _Series(1)
    dt_ns, bag = ctx.dt_ns, ctx.bag
    names = _joint_names(ctx)
    try:
        messages = list(read_messages(bag, list(by_topic), checked=ctx.check))
    except BagError as exc:
        raise BagSignalsError(str(exc)) from None
    for m in messages:
        rel = by_topic[m.topic]
        try:
            msg = _decode(m, bag)
            if rel == itf.TOPIC_JOINT_STATES:
                ym = itf.decode_measurement(msg, names)
                u_prev = math.nan if ym.effort is None else ym.effort
                meas.put(_index(ym.stamp_ns, dt_ns, rel, bag), (ym.y1, ym.y3, u_prev))
            elif rel == itf.TOPIC_ESTIMATE:
                s = itf.decode_estimate(msg, names)
                est.put(_index(s.stamp_ns, dt_ns, rel, bag), s.state)
            elif rel == itf.TOPIC_GROUND_TRUTH:
                s = itf.decode_ground_truth(msg, names)
                gt.put(_index(s.stamp_ns, dt_ns, rel, bag), s.state)
            else:
                cmd.put(m.timestamp_ns // dt_ns, (itf.decode_effort_command(msg),))
        except itf.MessageRejected as exc:
            raise BagSignalsError(
                f"{bag}: {m.topic} at {m.timestamp_ns} ns: {exc.reason}"
            ) from None
    n = meas.end
    y, miss_y = meas.array(n)
    u = np.full(n, np.nan)
    u[:-1] = y[1:, 2]  # the effort field of sample k+1 is u_k
    c, _ = cmd.array(n)
    fill = np.isnan(u)
    u[fill] = c[fill, 0]
    estimate, miss_est = est.array(n) if est.rows else (None, 0)
    truth, miss_gt = gt.array(n) if gt.rows else (None, 0)
    missing = {
        itf.TOPIC_JOINT_STATES: miss_y,
        itf.TOPIC_ESTIMATE: miss_est,
        itf.TOPIC_GROUND_TRUTH: miss_gt,
    }
    return Measurements(
        t=np.arange(n, dtype=np.float64) * ctx.dt,
        y1=y[:, 0],
        y3=y[:, 1],
        u=u,
        estimate=estimate,
        truth=truth,
        scenario=ctx.sf,
        incomplete=_incomplete(ctx, n, missing),
    )
