"""Offline: a scenario's observer and controller on a plant sampled at irregular intervals.

What a wall-clock robot does to the nodes (docs/robots.md, "Stamps from any clock"), without
ROS: the plant (Eq. 48 with its own m, K: ``--scale``) is integrated by RK4 (steps ≤ 0.5 ms)
between sample times t_j; at t_j the observer advances over Δ_j = t_j − t_{j−1} exactly as
the observer node does (``advance_interval``: n = ceil(Δ/dt) substeps with the effort of
the interval and the measurement interpolated linearly from y_{j−1} to y_j; ``--hold``:
y_{j−1} held, as before 2026-12-24), the controller computes u_j from x̂_j at t_j, and the
plant holds u_j over [t_j, t_{j+1}] (a command that reaches the robot before its next tick,
as ``test/support/foreign_plant.py`` applies it). The controller is called as the controller
node calls it, with the measured interval (``--fixed-dt``: the scenario's dt in the rate of
d̂_l and the integral whatever the interval, as before 2026-12-24).

Intervals: ``--intervals FILE`` takes the sample times from a robot's record (column 0 of
the CSV that ``foreign_plant.py --log`` writes); otherwise they are drawn (seeded): dt with
probability 1 − ``--late``, else uniform in [dt, ``--worst``]. Prints settling (2 % band of
max|x3d|), overshoot and peak |u| (docs/design.md §4) and the targets of issue 24.
``--lag N``: each command reaches the robot N ticks late (the effort the observer is given is
the one applied, as the robot's effort field reports it).

Usage (from the repo root):
``PYTHONPATH=$PWD .venv/bin/python docs/notes/irregular_intervals.py config/fjm_robust.yaml
--scale m=0.8 --scale K=1.2 --late 0.2 --worst 0.008``
"""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np

from ums_control.config import load_scenario
from ums_control.core.fjm_loop import FJMLoop
from ums_control.core.metrics import SETTLING_BAND, settling_time

MAX_STEP = 0.0005  # [s], as foreign_plant.py


def rhs(x: np.ndarray, u: float, p: dict[str, float]) -> np.ndarray:
    """Eq. 48 (no disturbance: the foreign plant has none)."""
    q1, w1, q2, w2 = x
    acc_m = (p["K"] * (q2 - q1) - p["B_m"] * w1 + u) / p["J"]
    acc_l = (p["K"] * (q1 - q2) - p["m"] * p["g"] * p["L"] * math.sin(q2)) / p["I"]
    return np.array([w1, acc_m, w2, acc_l])


def integrate(x: np.ndarray, u: float, span: float, p: dict[str, float]) -> np.ndarray:
    n = max(1, math.ceil(span / MAX_STEP))
    h = span / n
    for _ in range(n):
        k1 = rhs(x, u, p)
        k2 = rhs(x + 0.5 * h * k1, u, p)
        k3 = rhs(x + 0.5 * h * k2, u, p)
        k4 = rhs(x + h * k3, u, p)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def sample_times(args: argparse.Namespace, dt: float) -> np.ndarray:
    if args.intervals:
        t = np.loadtxt(args.intervals, delimiter=",", usecols=0)
        return t[t <= args.duration]
    rng = np.random.default_rng(args.seed)
    n = int(args.duration / dt) + 1
    late = rng.random(n) < args.late
    d = np.where(late, rng.uniform(dt, max(dt, args.worst), n), dt)
    t = np.concatenate([[0.0], np.cumsum(d)])
    return t[t <= args.duration]


def run(args: argparse.Namespace) -> dict[str, float | None]:
    scn = load_scenario(args.scenario).scenario
    p = {f.name: float(getattr(scn.params, f.name)) for f in dataclasses.fields(scn.params)}
    for item in args.scale:
        name, _, factor = item.partition("=")
        p[name] *= float(factor)
    dt = scn.run.dt
    loop = FJMLoop(scn)
    obs, ctl = loop.observer(dt), loop.controller(dt)
    ts = sample_times(args, dt)
    x = np.zeros(4)
    y_prev, u_prev, peak = (0.0, 0.0), 0.0, 0.0
    sent: list[float] = []  # the commands computed so far (--lag: the robot applies an older)
    q_l = np.empty(len(ts))
    for j, t in enumerate(ts):
        if j:
            span = float(t - ts[j - 1])
            x = integrate(x, u_prev, span, p)
            y_end = None if args.hold else (float(x[0]), float(x[2]))
            obs.advance_interval(y_prev[0], y_prev[1], u_prev, float(ts[j - 1]), span, y_end)
        interval = None if (j == 0 or args.fixed_dt) else float(t - ts[j - 1])
        out = ctl.control(obs.estimate, float(t), None, obs.disturbance_torques(), interval)
        sent.append(float(out.u))
        u_prev = sent[len(sent) - 1 - args.lag] if len(sent) > args.lag else u_prev
        peak = max(peak, abs(sent[-1]))
        y_prev = (float(x[0]), float(x[2]))
        q_l[j] = x[2]
    x3d = 0.5 * np.sin(ts) + np.sin(0.5 * ts)
    amp = float(np.max(np.abs(x3d)))
    over = max(0.0, q_l.max() - x3d.max(), x3d.min() - q_l.min())
    d = np.diff(ts)
    return {
        "rate_hz": len(ts) / ts[-1],
        "max_interval_ms": 1e3 * float(d.max()),
        "settling_s": settling_time(ts, q_l - x3d, SETTLING_BAND * amp),
        "overshoot_pct": 100.0 * over / amp,
        "peak_u": peak,
        "e3_rms": float(np.sqrt(np.mean((q_l - x3d) ** 2))),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--scale", action="append", default=[], metavar="NAME=FACTOR")
    ap.add_argument("--duration", type=float, default=12.0)
    ap.add_argument("--intervals", help="a robot record (CSV, t in column 0)")
    ap.add_argument("--late", type=float, default=0.0, help="fraction of late intervals")
    ap.add_argument("--worst", type=float, default=0.008, help="longest late interval [s]")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--fixed-dt", action="store_true", help="the controller ignores intervals")
    ap.add_argument("--hold", action="store_true", help="the observer holds y_{j-1} over Δ")
    ap.add_argument("--lag", type=int, default=0, help="commands reach the robot N ticks late")
    r = run(ap.parse_args())
    s = r["settling_s"]
    met = s is not None and s <= 1.5 and r["overshoot_pct"] <= 0.5 and r["peak_u"] <= 25.0
    print(
        f"{r['rate_hz']:.0f} Hz, longest interval {r['max_interval_ms']:.3g} ms: settling "
        f"{'not settled' if s is None else f'{s:.3f} s'}, overshoot {r['overshoot_pct']:.3g} %, "
        f"peak |u| {r['peak_u']:.4g} N m, e3 RMS {r['e3_rms']:.3g} rad; targets met: {met}"
    )


if __name__ == "__main__":
    main()
