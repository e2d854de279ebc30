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

Integrity: the bag is verified once (:func:`ums_control.bag.check.check_bag`: every MCAP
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

import math
from pathlib import Path
from typing import Any

import numpy as np

from .. import interface as itf
from ..core.scenario import USVScenario
from ..core.sim_result import (
    FJM_ESTIMATE_NAMES,
    FJM_REFERENCE_NAMES,
    FJM_STATE_NAMES,
    USV_STATE_NAMES,
    SimResult,
)
from ..systems import system_for
from .cdr import _decode
from .context import (
    _Context,
    _context,
    _disturbances,
    _index,
    _joint_names,
    _meta,
    _require,
    _Series,
)
from .errors import BagError, BagSignalsError
from .reader import read_messages

__all__ = ["signals_from_bag"]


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
