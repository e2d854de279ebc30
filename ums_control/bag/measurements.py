"""What an FJM observer saw in a bag: :func:`measurements_from_bag` for ``reobserve``.

The measured joint positions, the efforts applied over each sample period, the recorded
estimates and ground truth, aligned on the sample grid as :mod:`.signals` aligns them
(:mod:`.context`), for :mod:`ums_control.analysis.reobserve` to run another observer on.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from .. import interface as itf
from ..config import ScenarioFile
from ..systems import system_for
from .cdr import _decode
from .context import _context, _incomplete, _index, _joint_names, _require, _Series
from .errors import BagError, BagSignalsError
from .reader import read_messages

__all__ = ["Measurements", "measurements_from_bag"]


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
