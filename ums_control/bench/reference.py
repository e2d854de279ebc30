"""``simulate`` against a plain-numpy loop: what the package costs beside the obvious code.

:func:`reference_fjm` is the closed loop of docs/design.md §3 for the FJM with PBSMO and PBHSMC
(tanh potentials, feed-forward motor reference, no disturbance) written out here the
way a newcomer would write it with numpy, one sample at a time, a state vector as an
``ndarray(4)`` and numpy's functions on scalars — not calling the core:

1. controller on the estimate x̂_k at t_k (Eq. 43, sgn → sat(S/φ); reference of
   docs/design.md §1.1, x1d = x3d + (I ẍ3d + m g L sin x3d)/K);
2. observer by explicit Euler, x̂_{k+1} = x̂_k + dt·F(x̂_k, y_k, u_k, t_k) (Eqs. 22-24);
3. plant by classical RK4 over [t_k, t_{k+1}] with u_k held (Eq. 48).

:func:`simulate_vs_reference` times, in one benchmark, the whole process of
``ums-control simulate SCENARIO --duration T --json -`` (interpreter start-up and
imports included, as a user waits for it) and this loop in the benchmark's process
(its imports already done), and reports the ratio reference / simulate.
``test/analysis/test_benchmark_readme.py`` checks that the loop computes the same closed loop as
:func:`ums_control.core.simulate.simulate`.
"""

from __future__ import annotations

import subprocess
import sys
import time
from typing import Any

import numpy as np

__all__ = ["reference_fjm", "simulate_vs_reference"]


def reference_fjm(scenario: Any, duration: float) -> np.ndarray[Any, Any]:
    """The FJM closed loop of ``scenario`` (PBSMO + PBHSMC, tanh), plain numpy.

    Parameters
    ----------
    scenario : FJMScenario
        Read for its numbers only (parameters, gains, dt, initial state and estimate).
    duration : float
        Simulated time T [s]; N = T/dt steps.

    Returns
    -------
    ndarray, shape (N + 1, 9)
        Per sample: x (4), x̂ (4), u.
    """
    p, obs, ctl = scenario.params, scenario.observer, scenario.controller
    if (obs.kind, ctl.kind, ctl.sigma, ctl.reference) != (
        "pbsmo",
        "pbhsmc",
        "tanh",
        "feedforward",
    ):
        raise ValueError("the reference loop is PBSMO + PBHSMC with tanh and feed-forward")
    L, I, m, K, B, J, g = p.L, p.I, p.m, p.K, p.B_m, p.J, p.g
    dt = scenario.run.dt
    n = int(round(duration / dt))
    eta, mu = np.array(obs.eta), np.array(obs.mu)
    v_gain = np.array(obs.w_bar) + np.array(obs.gamma)
    r_amp = np.array(obs.r_amplitude)
    c, lam = np.array(ctl.c), np.array(ctl.lam)
    ba = ctl.beta / ctl.alpha

    def drift(x: np.ndarray[Any, Any]) -> tuple[Any, Any]:
        f1 = K / J * (x[2] - x[0]) - B / J * x[1]
        f2 = K / I * (x[0] - x[2]) - m * g * L / I * np.sin(x[2])
        return f1, f2

    def plant(x: np.ndarray[Any, Any], u: float) -> np.ndarray[Any, Any]:
        f1, f2 = drift(x)
        return np.array([x[1], f1 + u / J, x[3], f2])

    x = np.array(scenario.initial_state, dtype=float)
    xh = np.array(scenario.initial_estimate, dtype=float)
    out = np.empty((n + 1, 9))
    for k in range(n + 1):
        t = k * dt
        # reference: x3d = 0.5 sin t + sin 0.5t and the flat motor reference
        q = 0.5 * np.sin(t) + np.sin(0.5 * t)
        qd = 0.5 * np.cos(t) + 0.5 * np.cos(0.5 * t)
        qdd = -0.5 * np.sin(t) - 0.25 * np.sin(0.5 * t)
        q3 = -0.5 * np.cos(t) - 0.125 * np.cos(0.5 * t)
        q4 = 0.5 * np.sin(t) + 0.0625 * np.sin(0.5 * t)
        x1d = q + (I * qdd + m * g * L * np.sin(q)) / K
        x2d = qd + (I * q3 + m * g * L * np.cos(q) * qd) / K
        x2d_dot = qdd + (I * q4 + m * g * L * (np.cos(q) * qdd - np.sin(q) * qd**2)) / K
        # PBHSMC (Eq. 43) on the estimate
        e = xh - np.array([x1d, x2d, q, qd])
        th = np.tanh(lam * e[[0, 2]])
        sig, zeta = c * th, c * lam * (1.0 - th**2)
        s = e[[1, 3]] + sig
        S = ctl.alpha * s[0] + ctl.beta * s[1]
        f1h, f2h = drift(xh)
        u = -J * (
            (f1h - x2d_dot)
            + ba * (f2h - qdd)
            + zeta[0] * e[1]
            + ba * zeta[1] * e[3]
            + (ctl.k1 + ctl.k2) * np.clip(S / ctl.phi, -1.0, 1.0)
        )
        out[k, :4], out[k, 4:8], out[k, 8] = x, xh, u
        if k == n:
            break
        # PBSMO (Eqs. 22-24), explicit Euler
        err = np.array([x[0] - xh[0], x[2] - xh[2]])
        v = -v_gain * np.sign(err) + r_amp * np.sin(t)
        e_rep, v_rep = np.repeat(err, 2), np.repeat(v, 2)
        model = np.array([xh[1], f1h + u / J, xh[3], f2h])
        xh = xh + dt * (model + eta * e_rep - mu * v_rep)
        # plant, RK4 with u held
        k1 = plant(x, u)
        k2 = plant(x + 0.5 * dt * k1, u)
        k3 = plant(x + 0.5 * dt * k2, u)
        k4 = plant(x + dt * k3, u)
        x = x + dt / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)
    return out


def simulate_vs_reference(
    scenario: str = "fjm_pbsmo_pbhsmc", duration: float = 30.0, repeats: int = 3
) -> dict[str, Any]:
    """Whole-process ``simulate`` against :func:`reference_fjm`, best of ``repeats`` each.

    Returns
    -------
    dict
        ``simulate_process_..._s`` (wall time of the ``ums-control simulate ... --json -``
        process), ``reference_numpy_loop_..._s`` and their ratio
        ``reference_over_simulate_process_...`` (> 1: simulate is faster).
    """
    from ..config import load_scenario

    scn = load_scenario(scenario).scenario
    cmd = [sys.executable, "-m", "ums_control.cli", "simulate", scenario]
    cmd += ["--duration", f"{duration:g}", "--json", "-", "-q"]
    process = reference = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        process = min(process, time.perf_counter() - t0)
        t0 = time.perf_counter()
        reference_fjm(scn, duration)
        reference = min(reference, time.perf_counter() - t0)
    tag = f"fjm_{duration:g}s_{scenario}"
    return {
        f"simulate_process_{tag}_s": round(process, 3),
        f"reference_numpy_loop_{tag}_s": round(reference, 3),
        f"reference_over_simulate_process_{tag}": round(reference / process, 2),
    }
