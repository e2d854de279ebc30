"""Random gain search for the FJM controller over the batch simulator.

:func:`search_fjm_gains` looks for PBHSMC (or HSMC) gains that meet the paper's
Table 2 claim for the proposed scheme — the link settles within 2.5 s (SPEC §4:
|e3| ≤ 2 % of max|x3d| from then on) with no overshoot — without a needlessly
large peak torque.

* Sampling: log-uniform, independently per gain, over :data:`DEFAULT_SPACE`
  (c1, c2, λ1, λ2, α, β, k1, k2; φ and everything else stay the scenario's), from
  ``numpy.random.default_rng(seed)``: the same seed gives the same candidates.
* Pre-checks (SPEC §5, :mod:`ums_control.core.analysis`): a draw is evaluated only
  if its linearised sliding dynamics are stable over the reference and its
  discrete boundary layer is stable (ρ < 2); rejected draws are counted.
* Evaluation: batches of closed loops (``simulate_batch``) without disturbance,
  keeping the scenario's observer (the paper's PBSMO gains); metrics of SPEC §4.
  Two stages: every candidate is screened over ``screen_duration`` (12 s by
  default, which covers both extremes of x3d, at 2.09 s and 10.47 s, so the
  overshoot is seen), then the best ones are confirmed over the full ``duration``.
* Objective (:func:`objective_key`, lexicographic): constraint violation
  v = max(0, t_s − 2.5)/2.5 + max(0, OS − 0.5)/0.5 (t_s = T when not settled; OS in
  %; v = 0 iff the claim is met: "no overshoot" is read as OS < 0.5 %, because a
  link that tracks within the 2 % band still grazes its reference's extreme, and
  most candidates that meet it have OS of a few thousandths of a percent), then
  the peak |u|, then the steady-window TV of u (chattering), then e3 RMS.
  The peak is counted only above a floor: any controller that tracks the reference
  needs its feed-forward torque u_ff = (ẋ2d − f1(x_d))/g, whose maximum over the run
  (:func:`feedforward_peak`, 17.27 N·m for this reference over 30 s) bounds every
  peak from below. Peaks up to ``(1 + PEAK_TOLERANCE)``·max|u_ff| (1 %) are not
  "needlessly large" and tie, so the chattering decides among them; above it the
  smaller peak (to 0.01 N·m) wins.
  The best is the minimum of that key among the candidates confirmed over the full
  duration; if none meets the claim it is the closest.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .analysis import boundary_layer, sliding_dynamics
from .controllers import FJMControllerGains
from .fjm import f1, reference
from .metrics import fjm_metrics
from .scenario import FJMScenario
from .simulate import simulate, simulate_batch

SETTLING_LIMIT = 2.5
"""Table 2's claim for the proposed scheme: settling within 2.5 s."""

OVERSHOOT_LIMIT = 0.5
""""No overshoot", read as overshoot < 0.5 % of max|x3d|."""

PEAK_RESOLUTION = 0.01
"""Peak torques are compared to this resolution [N·m]."""

PEAK_TOLERANCE = 0.01
"""Peaks within this fraction above the feed-forward peak tie (1 %)."""

GAIN_NAMES: tuple[str, ...] = ("c1", "c2", "lambda1", "lambda2", "alpha", "beta", "k1", "k2")

DEFAULT_SPACE: dict[str, tuple[float, float]] = {
    "c1": (0.5, 50.0),
    "c2": (0.5, 50.0),
    "lambda1": (0.05, 5.0),
    "lambda2": (0.05, 5.0),
    "alpha": (0.5, 20.0),
    "beta": (0.1, 20.0),
    "k1": (0.1, 30.0),
    "k2": (0.1, 30.0),
}
"""Log-uniform bounds (low, high) per gain; low == high fixes a gain."""

SUMMARY_KEYS: tuple[str, ...] = (
    "settling_time",
    "overshoot_pct",
    "peak_effort",
    "effort_tv",
    "effort_tv_ss",
    "e3_rms",
    "e3_max",
    "iae",
    "reaching_time",
)


@dataclass(frozen=True)
class SearchResult:
    """Outcome of :func:`search_fjm_gains`.

    Attributes
    ----------
    best : FJMControllerGains
        The best candidate under :func:`objective_key` among the confirmed ones.
    best_index : int
        Its row in ``table``.
    best_metrics : dict
        Its SPEC §4 metrics over ``duration`` without disturbance.
    nominal_metrics : dict
        Its metrics over ``duration`` under the ``nominal`` disturbance.
    meets_claim : bool
        settling ≤ 2.5 s and overshoot < 0.5 % (without disturbance).
    table : tuple of dict
        One row per evaluated candidate: ``index``, ``gains`` (dict), ``precheck``
        (slowest decay rate, boundary-layer ratio), ``screen`` (metrics over
        ``screen_duration``), ``confirm`` (metrics over ``duration`` or None),
        ``violation`` and ``key`` (of the final-stage metrics), ``feasible``.
    seed, n_candidates, duration, screen_duration, batch_size : settings
    n_drawn, n_rejected : int
        Draws made and draws the pre-checks rejected.
    space : dict
        The bounds used.
    elapsed_s : float
        Wall-clock time of the search [s].
    peak_floor : float
        Peaks below it tie [N·m] ((1 + PEAK_TOLERANCE)·max|u_ff| over ``duration``);
        ``key`` = :func:`objective_key` (confirm, duration, peak_floor).
    timings : dict
        Seconds spent in pre-checks, screening, confirmation, nominal run.
    objective : str
        The objective in words.
    """

    best: FJMControllerGains
    best_index: int
    best_metrics: dict[str, Any]
    nominal_metrics: dict[str, Any]
    meets_claim: bool
    table: tuple[dict[str, Any], ...]
    seed: int
    n_candidates: int
    duration: float
    screen_duration: float
    batch_size: int
    n_drawn: int
    n_rejected: int
    space: dict[str, tuple[float, float]]
    elapsed_s: float
    peak_floor: float = 0.0
    timings: dict[str, float] = field(default_factory=dict)
    objective: str = ""


OBJECTIVE_TEXT = (
    f"meet settling_time <= {SETTLING_LIMIT} s and overshoot_pct < {OVERSHOOT_LIMIT} % "
    "(no disturbance); among those minimise peak |u| counted from "
    f"(1 + {PEAK_TOLERANCE:g})*max|u_ff| up (the reference's own feed-forward torque; "
    "to 0.01 N m), then effort_tv_ss, then e3_rms; if none meets it, the smallest "
    "violation max(0, t_s - 2.5)/2.5 + max(0, OS - 0.5)/0.5 (t_s = T if not settled) wins"
)


def _f(v: Any) -> float | None:
    """A metric as a JSON-ready float (None for NaN/inf/None)."""
    if v is None:
        return None
    x = float(v)
    return x if math.isfinite(x) else None


def violation(metrics: Mapping[str, Any], duration: float) -> float:
    """Constraint violation of the claim (0 iff met); inf for a diverged run."""
    ts = metrics.get("settling_time")
    os_ = metrics.get("overshoot_pct")
    peak = metrics.get("peak_effort")
    if os_ is None or peak is None or not math.isfinite(float(os_)):
        return math.inf
    if not math.isfinite(float(peak)):
        return math.inf
    t_s = float(duration) if ts is None or not math.isfinite(float(ts)) else float(ts)
    v_ts = max(0.0, t_s - SETTLING_LIMIT) / SETTLING_LIMIT
    # strict "< 0.5 %": exactly at the limit already counts (as a tiny violation)
    v_os = 0.0
    if float(os_) >= OVERSHOOT_LIMIT:
        v_os = (float(os_) - OVERSHOOT_LIMIT) / OVERSHOOT_LIMIT + 1e-9
    return v_ts + v_os


def meets(metrics: Mapping[str, Any]) -> bool:
    """The claim: settled within 2.5 s and overshoot < 0.5 % (violation 0)."""
    return metrics.get("settling_time") is not None and violation(metrics, math.inf) == 0.0


def objective_key(
    metrics: Mapping[str, Any], duration: float, peak_floor: float = 0.0
) -> tuple[float, float, float, float]:
    """Lexicographic objective (smaller is better): violation, peak |u|, TV_ss, e3 RMS.

    ``peak_floor`` [N·m]: peaks below it count as equal to it (module doc; the search
    uses (1 + PEAK_TOLERANCE)·:func:`feedforward_peak`).
    """

    def num(name: str) -> float:
        v = metrics.get(name)
        x = math.inf if v is None else float(v)
        return x if math.isfinite(x) else math.inf

    v = violation(metrics, duration)
    peak = max(num("peak_effort"), float(peak_floor))
    peak_r = round(peak / PEAK_RESOLUTION) * PEAK_RESOLUTION if math.isfinite(peak) else peak
    return (v, peak_r, num("effort_tv_ss"), num("e3_rms"))


def feedforward_peak(scenario: FJMScenario, duration: float) -> float:
    """max |u_ff| over [0, duration], u_ff = (ẋ2d − f1(x1d, x2d, x3d))/g [N·m].

    The torque the reference itself demands (SPEC §1.1): a lower bound, up to the
    tracking error, on the peak torque of any controller that tracks it.
    """
    p = scenario.params
    t = np.arange(int(round(duration / scenario.run.dt)) + 1) * scenario.run.dt
    r = reference(t, p, scenario.controller.reference)
    u_ff = (np.asarray(r.x2d_dot) - np.asarray(f1(r.x1d, r.x2d, r.x3d, p))) / p.input_gain
    return float(np.max(np.abs(u_ff)))


def _gains_dict(g: FJMControllerGains) -> dict[str, float]:
    return {
        "c1": float(g.c[0]),
        "c2": float(g.c[1]),
        "lambda1": float(g.lam[0]),
        "lambda2": float(g.lam[1]),
        "alpha": float(g.alpha),
        "beta": float(g.beta),
        "k1": float(g.k1),
        "k2": float(g.k2),
    }


def gains_from(base: FJMControllerGains, values: Mapping[str, float]) -> FJMControllerGains:
    """``base`` with the searched gains replaced (names of :data:`GAIN_NAMES`)."""
    return dataclasses.replace(
        base,
        c=(float(values["c1"]), float(values["c2"])),
        lam=(float(values["lambda1"]), float(values["lambda2"])),
        alpha=float(values["alpha"]),
        beta=float(values["beta"]),
        k1=float(values["k1"]),
        k2=float(values["k2"]),
    )


def precheck(scenario: FJMScenario, gains: FJMControllerGains) -> dict[str, Any]:
    """The SPEC §5 pre-checks of one candidate: boundary layer and sliding dynamics.

    ``passed`` iff the discrete boundary layer is stable (ρ < 2) and the linearised
    sliding dynamics are stable over the reference (401 samples of one period; the
    sliding check is skipped, and reported as None, when the boundary layer fails).
    """
    bl = boundary_layer(gains, float(scenario.run.dt))
    out: dict[str, Any] = {
        "passed": False,
        "sliding_stable": None,
        "slowest_decay_rate": None,
        "boundary_ratio": float(bl["ratio"]),
        "boundary_stable": bool(bl["stable"]),
    }
    if not bl["stable"]:
        return out
    sd = sliding_dynamics(dataclasses.replace(scenario, controller=gains), samples=401)
    out["sliding_stable"] = bool(sd["stable"])
    out["slowest_decay_rate"] = float(sd["slowest_decay_rate"])
    out["passed"] = bool(sd["stable"])
    return out


def _summary(m: Mapping[str, Any], i: int | None = None) -> dict[str, float | None]:
    out: dict[str, float | None] = {}
    for k in SUMMARY_KEYS:
        v = m[k]
        out[k] = _f(v if i is None else np.asarray(v, dtype=float)[i])
    return out


def _evaluate(
    scenario: FJMScenario, gains: Sequence[FJMControllerGains], duration: float
) -> list[dict[str, float | None]]:
    """Metrics (SPEC §4, no disturbance) of a batch of controllers."""
    with np.errstate(all="ignore"):
        res = simulate_batch(
            scenario, controllers=list(gains), duration=duration, disturbance="none"
        )
        m = fjm_metrics(res.signals, float(scenario.controller.phi))
    return [_summary(m, i) for i in range(len(gains))]


def _check_space(space: Mapping[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
    out: dict[str, tuple[float, float]] = {}
    for name in GAIN_NAMES:
        if name not in space:
            raise ValueError(f"search space lacks {name!r} (needs {', '.join(GAIN_NAMES)})")
        lo, hi = (float(v) for v in space[name])
        if not (0.0 < lo <= hi and math.isfinite(hi)):
            raise ValueError(f"search space {name}: need 0 < low <= high, got ({lo}, {hi})")
        out[name] = (lo, hi)
    extra = set(space) - set(GAIN_NAMES)
    if extra:
        raise ValueError(f"search space: unknown gains {sorted(extra)}")
    return out


def _draw(
    rng: np.random.Generator, space: Mapping[str, tuple[float, float]], n: int
) -> list[dict[str, float]]:
    lo = np.log(np.array([space[k][0] for k in GAIN_NAMES]))
    hi = np.log(np.array([space[k][1] for k in GAIN_NAMES]))
    u = rng.random((n, len(GAIN_NAMES)))
    vals = np.exp(lo + u * (hi - lo))
    # 4 significant digits: what a parameter file would hold, so a found gain set
    # written to YAML reproduces the evaluated one exactly.
    return [{k: float(f"{v:.4g}") for k, v in zip(GAIN_NAMES, row)} for row in vals]


def search_fjm_gains(
    scenario: FJMScenario,
    *,
    n_candidates: int,
    seed: int,
    duration: float = 30.0,
    screen_duration: float | None = 12.0,
    n_confirm: int = 16,
    max_confirm_rounds: int = 4,
    batch_size: int = 512,
    space: Mapping[str, tuple[float, float]] | None = None,
    max_draws_per_candidate: int = 200,
    progress: bool = True,
) -> SearchResult:
    """Random search for FJM controller gains that meet Table 2's claim (module doc).

    Parameters
    ----------
    scenario : FJMScenario
        Plant, observer (kept), controller (φ, kind, σ, reference kept) and dt.
    n_candidates : int
        Candidates to evaluate (draws that pass the pre-checks).
    seed : int
        Seed of ``numpy.random.default_rng``.
    duration : float
        Full run length T [s] of the confirmation and of the reported metrics.
    screen_duration : float or None
        Screening run length [s]; ``None`` or ``>= duration`` evaluates every
        candidate over ``duration`` directly (single stage).
    n_confirm : int
        Candidates confirmed over ``duration`` per round, best screened first;
        rounds continue until a confirmed candidate meets the claim or
        ``max_confirm_rounds`` is reached.
    batch_size : int
        Closed loops per ``simulate_batch`` call (memory ~3 MB per run and second).
    space : mapping of name to (low, high), optional
        Log-uniform bounds; default :data:`DEFAULT_SPACE`.
    max_draws_per_candidate : int
        Give up (ValueError) if the pre-checks reject this many draws per candidate.
    progress : bool
        tqdm bar over batches.

    Returns
    -------
    SearchResult
    """
    if n_candidates < 1:
        raise ValueError("n_candidates must be >= 1")
    if batch_size < 1:
        raise ValueError("batch_size must be >= 1")
    sp = _check_space(DEFAULT_SPACE if space is None else space)
    t_start = time.perf_counter()
    timings: dict[str, float] = {}
    rng = np.random.default_rng(seed)
    base = scenario.controller

    two_stage = screen_duration is not None and screen_duration < duration
    d_screen = float(screen_duration) if two_stage and screen_duration else float(duration)
    n_batches = math.ceil(n_candidates / batch_size)
    bar: Any = None
    if progress:
        from tqdm import tqdm

        # steps: pre-checks, screening batches, confirmation, nominal run
        bar = tqdm(
            total=1 + n_batches + (1 if two_stage else 0) + 1,
            desc="fjm gain search",
            unit="step",
        )
        bar.set_postfix_str(f"pre-checking draws for {n_candidates} candidates")

    # 1. draws that pass the pre-checks (boundary layer first: it is cheap)
    t0 = time.perf_counter()
    cands: list[FJMControllerGains] = []
    checks: list[dict[str, Any]] = []
    n_drawn = 0
    chunk = 64
    while len(cands) < n_candidates:
        if n_drawn >= max_draws_per_candidate * n_candidates:
            raise ValueError(
                f"the pre-checks rejected {n_drawn - len(cands)} of {n_drawn} draws: "
                "widen the search space"
            )
        for values in _draw(rng, sp, chunk):
            n_drawn += 1
            g = gains_from(base, values)
            chk = precheck(scenario, g)
            if chk["passed"]:
                cands.append(g)
                checks.append(chk)
                if len(cands) == n_candidates:
                    break
    timings["precheck_s"] = time.perf_counter() - t0
    if bar is not None:
        bar.set_postfix(drawn=n_drawn, rejected=n_drawn - n_candidates)
        bar.update(1)

    floor = (1.0 + PEAK_TOLERANCE) * feedforward_peak(scenario, duration)
    floor_screen = (1.0 + PEAK_TOLERANCE) * feedforward_peak(scenario, d_screen)

    # 2. screening
    t0 = time.perf_counter()
    screen: list[dict[str, float | None]] = []
    for s in range(0, n_candidates, batch_size):
        screen += _evaluate(scenario, cands[s : s + batch_size], d_screen)
        if bar is not None:
            n_ok = sum(meets(m) for m in screen)
            bar.set_postfix(evaluated=len(screen), meeting_claim=n_ok)
            bar.update(1)
    timings["screen_s"] = time.perf_counter() - t0

    # 3. confirmation over the full duration
    t0 = time.perf_counter()
    confirm: list[dict[str, float | None] | None] = [None] * n_candidates
    if two_stage:
        order = sorted(
            range(n_candidates), key=lambda i: objective_key(screen[i], d_screen, floor_screen)
        )
        for r in range(max_confirm_rounds):
            idx = order[r * n_confirm : (r + 1) * n_confirm]
            if not idx:
                break
            for i, m in zip(idx, _evaluate(scenario, [cands[i] for i in idx], duration)):
                confirm[i] = m
            if any(meets(confirm[i] or {}) for i in idx):
                break
        if bar is not None:
            bar.update(1)
    else:
        confirm = list(screen)
    timings["confirm_s"] = time.perf_counter() - t0

    # 4. the best among the confirmed, and its nominal-disturbance run
    rows: list[dict[str, Any]] = []
    for i, g in enumerate(cands):
        final = confirm[i]
        key = objective_key(final, duration, floor) if final is not None else None
        rows.append(
            {
                "index": i,
                "gains": _gains_dict(g),
                "precheck": checks[i],
                "screen": screen[i],
                "screen_duration": d_screen,
                "confirm": final,
                "violation": None if key is None else _f(key[0]),
                "key": None if key is None else [_f(k) for k in key],
                "feasible": bool(final is not None and meets(final)),
            }
        )
    confirmed = [i for i in range(n_candidates) if confirm[i] is not None]
    best_i = min(confirmed, key=lambda i: objective_key(confirm[i] or {}, duration, floor))
    best = cands[best_i]
    t0 = time.perf_counter()
    with np.errstate(all="ignore"):
        nres = simulate(
            dataclasses.replace(scenario, controller=best),
            duration=duration,
            disturbance="nominal",
        )
        nominal = _summary(fjm_metrics(nres.signals, float(best.phi)))
    timings["nominal_s"] = time.perf_counter() - t0
    if bar is not None:
        bar.update(1)
        bar.close()
    best_metrics = dict(confirm[best_i] or {})
    return SearchResult(
        best=best,
        best_index=best_i,
        best_metrics=best_metrics,
        nominal_metrics=dict(nominal),
        meets_claim=meets(best_metrics),
        table=tuple(rows),
        seed=int(seed),
        n_candidates=int(n_candidates),
        duration=float(duration),
        screen_duration=d_screen,
        batch_size=int(batch_size),
        n_drawn=n_drawn,
        n_rejected=n_drawn - n_candidates,
        space=dict(sp),
        elapsed_s=time.perf_counter() - t_start,
        peak_floor=floor,
        timings=timings,
        objective=OBJECTIVE_TEXT,
    )


def _m(v: float | None, fmt: str = ".4g", unit: str = "") -> str:
    return "not settled" if v is None else f"{v:{fmt}}{unit}"


def render_search(result: SearchResult) -> str:
    """Person-readable summary of a :class:`SearchResult`."""
    g = _gains_dict(result.best)
    bm, nm = result.best_metrics, result.nominal_metrics
    n_feasible = sum(1 for r in result.table if r["feasible"])
    n_screen_ok = sum(1 for r in result.table if meets(r["screen"]))
    n_conf = sum(1 for r in result.table if r["confirm"] is not None)
    lines = [
        "FJM controller gain search (ums_control.core.tuning.search_fjm_gains)",
        f"  seed {result.seed}, {result.n_candidates} candidates evaluated "
        f"({result.n_drawn} drawn, {result.n_rejected} rejected by the SPEC §5 pre-checks: "
        "sliding dynamics stable, boundary-layer ratio < 2)",
        f"  screening over {result.screen_duration:g} s, confirmation over "
        f"{result.duration:g} s ({n_conf} confirmed), batches of {result.batch_size}; "
        f"{result.elapsed_s:.1f} s wall clock",
        f"  objective: {result.objective}",
        f"  {n_screen_ok} candidates met the claim in screening, {n_feasible} confirmed",
        "",
        f"best candidate #{result.best_index}: "
        + ("MEETS the claim" if result.meets_claim else "does NOT meet the claim (closest)"),
        "  c = [{c1:.4g}, {c2:.4g}], lambda = [{lambda1:.4g}, {lambda2:.4g}], alpha = {alpha:.4g},"
        " beta = {beta:.4g}, k1 = {k1:.4g}, k2 = {k2:.4g} (phi = {phi:g} kept)".format(
            **g, phi=float(result.best.phi)
        ),
    ]
    for label, m in (("no disturbance", bm), ("nominal disturbance", nm)):
        lines.append(
            f"  {label:>19} ({result.duration:g} s): "
            f"settling {_m(m.get('settling_time'), '.3f', ' s')}, "
            f"overshoot {_m(m.get('overshoot_pct'), '.3g', ' %')}, "
            f"peak |u| {_m(m.get('peak_effort'), '.3f', ' N m')}, "
            f"TV_ss {_m(m.get('effort_tv_ss'), '.4g')}, "
            f"e3 RMS {_m(m.get('e3_rms'), '.3g', ' rad')}"
        )
    lines.append(
        f"  (peaks up to {result.peak_floor:.3f} N m = (1 + {PEAK_TOLERANCE:g}) x the "
        "reference's feed-forward peak tie; chattering TV_ss decides among them)"
    )
    lines.append("")
    ranked = sorted(
        (r for r in result.table if r["key"] is not None), key=lambda r: tuple(r["key"])
    )[:5]
    lines.append("top confirmed candidates (violation, peak |u|, TV_ss, e3 RMS):")
    for r in ranked:
        gd, cm = r["gains"], r["confirm"]
        lines.append(
            f"  #{r['index']:<5} v={r['key'][0]:.3g} peak={_m(cm['peak_effort'])} "
            f"TV_ss={_m(cm['effort_tv_ss'])} ts={_m(cm['settling_time'], '.3f')} "
            f"os={_m(cm['overshoot_pct'], '.3g')}%"
        )
        lines.append(
            f"         c=[{gd['c1']:.4g}, {gd['c2']:.4g}] lambda=[{gd['lambda1']:.4g}, "
            f"{gd['lambda2']:.4g}] alpha={gd['alpha']:.4g} beta={gd['beta']:.4g} "
            f"k1={gd['k1']:.4g} k2={gd['k2']:.4g}"
        )
    return "\n".join(lines) + "\n"
