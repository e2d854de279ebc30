"""The FJM gain sets that hold a plant-only m and K error (docs/design.md §5, FJM only).

:func:`model_error_region` — the fastest sliding dynamics any linear-σ gain set may have
while it holds the m and K errors within a first-command budget, with S held at 0 or in a
boundary layer (the loop of :mod:`.gain_model_loop`; docs/notes/model-error.md).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from .controllers import FJMControllerGains, fjm_control
from .fjm import FJMParams, reference
from .gain_model_error import MODEL_ERROR
from .gain_model_loop import (
    MODEL_PARAMETERS,
    REFERENCE_FREQUENCIES,
    ModelParameter,
    _error_drifts,
    _error_sides,
    _layer_coupling,
    _spring_deflection,
    _switching_need,
    link_share,
)
from .gain_sliding import REFERENCE_PERIOD, max_real_parts
from .integral import refuse_integral
from .metrics import SETTLING_BAND
from .scenario import FJMScenario

LAYER_RATES = tuple(float(v) for v in np.geomspace(0.1, 1e4, 11))
"""Boundary-layer rates κ = α(k1 + k2)/φ [1/s] check-gains' layer scan searches (two a decade)."""

LAYER_POINTS = 64
"""Grid size per axis (a, b, β/α) of check-gains' layer scan."""

REGION_COLUMNS = ("a", "b", "beta_over_alpha", "layer_rate", "link_error", "first_command", "k")
"""Columns of :func:`model_error_region`'s ``points`` (units as its ``fastest``)."""
_COL = {name: i for i, name in enumerate(REGION_COLUMNS)}

_PHI_BELOW_S0 = 1e-9
"""Boundary layer of :func:`model_error_region`'s first command: below any |S(0)| [rad/s]."""
__all__ = ["LAYER_POINTS", "LAYER_RATES", "REGION_COLUMNS", "model_error_region"]


def model_error_region(
    scenario: FJMScenario,
    peak: float,
    rel: float = MODEL_ERROR,
    parameters: Sequence[ModelParameter] = MODEL_PARAMETERS,
    *,
    points: int = 160,
    t_points: int = 65,
    layer_rates: Sequence[float] = (math.inf,),
    return_points: bool = False,
) -> dict[str, Any]:
    """The fastest sliding dynamics any PBHSMC gain set may have under plant model errors.

    Linear σ (slopes a = c1, b = c2), β/α = r and k = k1 + k2 are searched on a
    logarithmic grid of ``points``³ (a, b, r) times ``layer_rates`` (κ = α k/φ, the
    boundary layer's rate of :func:`boundary_layer`; inf: S held at 0, φ below |S0|), k
    set to the least that keeps S in the boundary layer against every error in
    ``parameters`` (the largest ``switching_needed`` of :func:`model_error`; m: r·D, K:
    ΔK·max|x1d − x3d|·|1/J − r/I|) and φ = α k/κ. A point is kept when, as in
    :func:`model_error` and :func:`sliding_dynamics` (linearised, true states): a > b
    (Routh); for every error in ``parameters`` and both of its signs, the link error
    |H(jω)|·|δ(t)| (:func:`link_share`, with the layer's term) is within the 2 % band at
    the reference's frequencies (G, K and δ of the true plant, at ``t_points`` times over a
    period and where |δ| peaks); and the first command on the scenario's initial estimate,
    u_0 = −J[(f̂1 − ẋ2d) + r(f̂2 − ẋ4d) + a e2 + r b e4 + k sat(S0/φ)], is at most ``peak``
    (a wide layer, φ > |S0|, pays k|S0|/φ = κ|S0|/α instead of k). Sampling t can only miss
    a peak, so the kept set contains every grid point that meets these conditions. For
    the kept points the slowest decay rate over G is computed: that of the sliding
    dynamics (at most a/3: the three roots sum to −a), or κ if it is slower; fastest first.

    Parameters
    ----------
    scenario : FJMScenario
        Nominal model and initial estimate; the motor reference is the feed-forward one
        (the scenario's gains, its reference kind included, are not used).
    peak : float
        Budget for |u_0| [N·m], > 0.
    rel : float
        Relative error, in (0, 1).
    parameters : sequence of {"m", "K"}
        The errors to hold, each at ±rel (one at a time, as the tuner's conditions);
        must include ``m`` (its switching need bounds β/α).
    points, t_points : int
        Grid sizes.
    layer_rates : sequence of float
        The κ values searched [1/s], > 0; inf for S held at 0.
    return_points : bool
        Also return every kept point, ``points``: an array of shape (kept, 7), columns
        :data:`REGION_COLUMNS` (not JSON-ready; for :mod:`ums_control.studies.region`).

    Returns
    -------
    dict
        ``peak``, ``rel``, ``parameters``, ``points``, ``layer_rates``, ``kept`` (number
        of grid points kept), ``max_a``, ``min_layer_rate`` (the least κ kept),
        ``fastest`` ({``a``, ``b``, ``beta_over_alpha``, ``k``, ``layer_rate`` (κ),
        ``phi``, ``first_command`` [N·m], ``link_error`` [rad], ``decay_rate`` [1/s]} or
        None), ``band`` [rad].
    """
    refuse_integral(scenario.controller, "the model-error region (docs/design.md §5)")
    if not peak > 0.0:
        raise ValueError(f"peak {peak!r}: expected > 0 N·m")
    if not 0.0 < rel < 1.0:
        raise ValueError(f"model error {rel!r}: expected a fraction in (0, 1)")
    chosen = tuple(dict.fromkeys(parameters))
    if "m" not in chosen or not set(chosen) <= set(MODEL_PARAMETERS):
        raise ValueError(f"parameters {parameters!r}: expected 'm' and optionally 'K'")
    rates = np.asarray(sorted(float(v) for v in layer_rates), dtype=float)
    if rates.size == 0 or not np.all(rates > 0.0):
        raise ValueError(f"layer rates {layer_rates!r}: expected at least one, each > 0 1/s")
    p: FJMParams = scenario.params
    k_over_i = p.K / p.I
    fine = np.linspace(0.0, REFERENCE_PERIOD, 4001)
    ref = reference(fine, p)  # the feed-forward reference
    x3d, qdd = np.asarray(ref.x3d, dtype=float), np.asarray(ref.x4d_dot, dtype=float)
    band = SETTLING_BAND * float(np.max(np.abs(x3d)))
    spring = _spring_deflection(p, x3d, qdd)
    coarse = np.linspace(0, fine.size - 1, t_points).round().astype(int)
    # (error, factor, K_t/I, w(t), δ(t), x3d(t)) of each condition, at the coarse times
    # and where |δ| peaks
    conditions = []
    for name in chosen:
        for factor, kt_i, w, delta in _error_sides(p, name, rel, x3d, qdd, np.asarray(ref.x1d)):
            idx = np.union1d(coarse, [int(np.argmax(delta))])
            conditions.append((name, factor, kt_i, w[idx], delta[idx], x3d[idx]))
    # the grid; β/α is bounded by the m error's need r·D alone, which u_0 pays for
    drift = float(_switching_need(p, "m", rel, 1.0, 1.0, x3d, spring))
    scale = 1.0 / p.input_gain
    x_hat0 = tuple(float(v) for v in scenario.initial_estimate)
    e2 = x_hat0[1] - float(reference(0.0, p).x2d)
    a_max = peak / (scale * abs(e2)) if e2 != 0.0 else 100.0
    a_grid = np.geomspace(1e-2, a_max, points)
    b_grid = np.geomspace(1e-3, a_max, points)[:, None, None]
    r_grid = np.geomspace(1e-2, peak / (scale * drift), points)[None, :, None]
    kappa = rates[None, None, :]
    k = np.max([_switching_need(p, q, rel, 1.0, r_grid, x3d, spring) for q in chosen], axis=0)
    phi = np.where(np.isinf(kappa), _PHI_BELOW_S0, k / np.where(np.isinf(kappa), 1.0, kappa))
    kept: list[npt.NDArray[np.float64]] = []
    for a in a_grid:
        # Eq. 43 at t = 0 on the initial estimate
        gains = FJMControllerGains(
            kind="pbhsmc",
            sigma="linear",
            c=(a, b_grid),
            lam=(1.0, 1.0),
            alpha=1.0,
            beta=r_grid,
            k1=k,
            k2=0.0,
            phi=phi,
        )
        u0 = np.asarray(fjm_control(x_hat0, 0.0, gains, p).u)  # type: ignore[arg-type]
        ok = (np.abs(u0) <= peak) & (b_grid < a)
        if not ok.any():
            continue
        bi, ri, ki = np.nonzero(ok)
        bb, rr, kk, ka = b_grid[bi, 0, 0], r_grid[0, ri, 0], k[0, ri, 0], rates[ki]
        err = np.zeros(bb.shape)
        for name, factor, kt_i, w, shift, x3 in conditions:
            coupling = _layer_coupling(p, name, rr)[:, None]
            q1, q2 = _error_drifts(p, name, factor, rr[:, None], x3[None, :])
            for om in REFERENCE_FREQUENCIES:
                h = link_share(
                    a,
                    bb[:, None],
                    rr[:, None],
                    kt_i,
                    w[None, :],
                    om,
                    ka[:, None],
                    coupling,
                    q1,
                    q2,
                )
                err = np.maximum(err, np.max(h * shift[None, :], axis=1))
        inside = err <= band
        if inside.any():
            cols = {
                "a": np.full(int(inside.sum()), a),
                "b": bb[inside],
                "beta_over_alpha": rr[inside],
                "layer_rate": ka[inside],
                "link_error": err[inside],
                "first_command": np.abs(u0[ok])[inside],
                "k": kk[inside],
            }
            kept.append(np.column_stack([cols[c] for c in REGION_COLUMNS]))
    result: dict[str, Any] = {
        "peak": float(peak),
        "rel": float(rel),
        "parameters": list(chosen),
        "points": int(points),
        "layer_rates": [float(v) for v in rates],
        "band": band,
        "kept": 0,
        "max_a": None,
        "min_layer_rate": None,
        "fastest": None,
    }
    if not kept:
        if return_points:
            result["points"] = np.zeros((0, len(REGION_COLUMNS)))
        return result
    rows = np.concatenate(kept)
    rows = rows[np.argsort(-rows[:, _COL["a"]])]
    if return_points:
        result["points"] = rows
    g_nominal = (p.m * p.g * p.L / p.I) * np.cos(x3d)  # the sliding dynamics' own G
    g_range = np.linspace(float(g_nominal.min()), float(g_nominal.max()), 9)
    best_rate, best_row = -math.inf, rows[0]
    for start in range(0, rows.shape[0], 4096):
        chunk = rows[start : start + 4096]
        ca, cb, cr = (chunk[:, _COL[c]] for c in ("a", "b", "beta_over_alpha"))
        if ca[0] / 3.0 <= best_rate:
            break  # the roots sum to -a: no later (smaller a) row can be faster
        rate = chunk[:, _COL["layer_rate"]].copy()  # S's own decay in the layer
        for G in g_range:
            rate = np.minimum(rate, -max_real_parts(ca, cb, k_over_i, cr, G))
        i = int(np.argmax(rate))
        if rate[i] > best_rate:
            best_rate, best_row = float(rate[i]), chunk[i]
    best = {c: float(v) for c, v in zip(REGION_COLUMNS, best_row)}
    kap_best = best["layer_rate"]
    result.update(
        kept=int(rows.shape[0]),
        max_a=float(rows[0, _COL["a"]]),
        min_layer_rate=float(rows[:, _COL["layer_rate"]].min()),
        fastest={
            **best,
            "phi": _PHI_BELOW_S0 if math.isinf(kap_best) else best["k"] / kap_best,
            "decay_rate": best_rate,
        },
    )
    return result
