"""The batched vessel step of a study compiled with numba: same numbers, fewer calls.

A step of :func:`ums_control.core.montecarlo.run_batch` on the vessel is the controller
(Eqs. 54-61) and an RK4 step of Eq. 50 on arrays of shape (B,). In numpy that is about
two hundred ufunc calls a step, each paying a fixed cost of about a microsecond, so a
500-run batch spent most of its time in call overhead (``ums-control benchmark
--montecarlo``). Here the arithmetic of a step runs in seven compiled loops over the
batch, and every transcendental function (cos, sin, tanh) stays a numpy call between
them. What makes the result bit for bit the numpy loop's (tested on every potential
kind, per-run parameters, effort limits and disturbance scales):

* the loops do only +, −, ×, ÷ and comparisons, in the numpy code's order of operations
  (no reassociation, no fast-math, no fused multiply-add: numba's defaults), and these
  are correctly rounded IEEE operations on every machine;
* cos, sin and tanh are numpy's own calls on the same arguments (numpy's ``tanh`` is
  not libm's: it differs from ``math.tanh`` in the last bit on a quarter of the values
  here, so a compiled ``tanh`` would not be bit-identical);
* sat and the effort limits pass NaN through as ``np.minimum(np.maximum())`` and
  ``np.clip`` do; a division by zero gives ±inf or NaN (``error_model="numpy"``).

:func:`available` says whether numba is importable (it is in the ``studies`` extra); a
study without it runs the numpy loop, with the same numbers, slower.

numba is imported when present; nothing here imports another layer.
"""

from __future__ import annotations

import importlib.util
from typing import Any

import numpy as np
import numpy.typing as npt

from .potentials import sigma_with_slope
from .usv import USVControlOutput

Array = npt.NDArray[np.float64]


# Rows of the parameter matrix P (n_params, B) given to the loops.
PLANT_ROWS = 0  # m11, m22, m33, d11, d22, d33 of the plant (Eq. 50)
MODEL_ROWS = 6  # the same six of the controller's model (Eqs. 55-61)
GAIN_ROWS = 12  # alpha, beta, k1, k2, k3, k4, phi, tau_u limit, tau_r limit
SIGMA_ROWS = 21  # c1, c2, c3, lambda1, lambda2, lambda3 of the potentials (27 rows in all)

# Rows of the work matrix W (N_WORK, B) that _errors fills.
Z1, Z2, Z1E, Z2E, Z3E, Z1_RATE, Z2_RATE, Z1E_DOT, Z2E_DOT = range(9)
N_WORK = 9

# Rows of the output matrix O (N_OUT, B) that _control fills.
TAU_U, TAU_R, TAU_U_RAW, TAU_R_RAW, S1, S2 = range(6)
N_OUT = 6


def available() -> bool:
    """True when numba is importable (the compiled step can run)."""
    return importlib.util.find_spec("numba") is not None


def _clip(v: float, lo: float, hi: float) -> float:
    # NaN fails both comparisons and passes through, as in np.clip / minimum(maximum()).
    if v > hi:
        return hi
    if v < lo:
        return lo
    return v


def _limit(v: float, lim: float) -> float:
    # usv._limit: clamp to |v| <= lim when lim > 0, else unlimited.
    if lim > 0.0:
        return _clip(v, -lim, lim)
    return v


def _errors(s: Array, c: Array, sn: Array, ref: Array, w: Array) -> None:
    """z, z_e and their rates of ``usv_control`` (Eq. 51) into ``w``; ``ref`` (z1d, ż1d,
    z̈1d, z2d, ż2d, z̈2d, ψ_d)."""
    for j in range(s.shape[1]):
        x, y, psi, u, v, r = s[0, j], s[1, j], s[2, j], s[3, j], s[4, j], s[5, j]
        z1 = x * c[j] + y * sn[j]
        z2 = -x * sn[j] + y * c[j]
        z1_rate = u + z2 * r
        z2_rate = v - z1 * r
        w[Z1, j] = z1
        w[Z2, j] = z2
        w[Z1E, j] = z1 - ref[0]
        w[Z2E, j] = z2 - ref[3]
        w[Z3E, j] = psi - ref[6]
        w[Z1_RATE, j] = z1_rate
        w[Z2_RATE, j] = z2_rate
        w[Z1E_DOT, j] = z1_rate - ref[1]
        w[Z2E_DOT, j] = z2_rate - ref[4]


def _tanh_arguments(w: Array, p: Array, arg: Array) -> None:
    """λ·e of the three tanh potentials (σ1(z2e), σ2(z3e), σ3(z1e)) into ``arg``."""
    for j in range(w.shape[1]):
        arg[0, j] = p[SIGMA_ROWS + 3, j] * w[Z2E, j]
        arg[1, j] = p[SIGMA_ROWS + 4, j] * w[Z3E, j]
        arg[2, j] = p[SIGMA_ROWS + 5, j] * w[Z1E, j]


def _tanh_potentials(th: Array, p: Array, sig: Array) -> None:
    """potentials.sigma_with_slope's tanh case from th = tanh(λ·e): σ = c·th,
    ζ = c·λ·(1 − th²), rows (σ1, ζ1, σ2, ζ2, σ3, ζ3)."""
    for j in range(th.shape[1]):
        for i in range(3):
            c, lam, t = p[SIGMA_ROWS + i, j], p[SIGMA_ROWS + 3 + i, j], th[i, j]
            sig[2 * i, j] = c * t
            sig[2 * i + 1, j] = c * lam * (1.0 - t * t)


def _rhs(p: Array, j: int, x: Array, c: float, sn: float, acc: Array, out: Array) -> None:
    """Eq. 50 at column ``j`` of the stage state ``x`` (usv.rhs_accel), into ``out[:, j]``."""
    m11, m22, m33 = p[PLANT_ROWS, j], p[PLANT_ROWS + 1, j], p[PLANT_ROWS + 2, j]
    d11, d22, d33 = p[PLANT_ROWS + 3, j], p[PLANT_ROWS + 4, j], p[PLANT_ROWS + 5, j]
    u, v, r = x[3, j], x[4, j], x[5, j]
    out[0, j] = u * c - v * sn
    out[1, j] = u * sn + v * c
    out[2, j] = r
    out[3, j] = (m22 / m11) * v * r - (d11 / m11) * u + acc[0, j]
    out[4, j] = -(m11 / m22) * u * r - (d22 / m22) * v + acc[1, j]
    out[5, j] = ((m11 - m22) / m33) * u * v - (d33 / m33) * r + acc[2, j]


def _control(
    s: Array,
    c: Array,
    sn: Array,
    w: Array,
    sig: Array,
    p: Array,
    ref: Array,
    dist: Array,
    h2: float,
    o: Array,
    acc: Array,
    k1: Array,
    x2: Array,
) -> None:
    """usv_control's wrench (Eqs. 54-61) into ``o``, the held input accelerations into
    ``acc``, and the first RK4 stage: ``k1`` = Eq. 50 at ``s``, ``x2 = s + h2·k1``.

    ``sig`` rows are (σ1, ζ1, σ2, ζ2, σ3, ζ3) from numpy; ``dist`` (d_u, d_v, d_r).
    """
    z1d_ddot, z2d_ddot = ref[2], ref[5]
    for j in range(s.shape[1]):
        u, v, r = s[3, j], s[4, j], s[5, j]
        m11, m22, m33 = p[MODEL_ROWS, j], p[MODEL_ROWS + 1, j], p[MODEL_ROWS + 2, j]
        d11, d22, d33 = p[MODEL_ROWS + 3, j], p[MODEL_ROWS + 4, j], p[MODEL_ROWS + 5, j]
        a, b = p[GAIN_ROWS, j], p[GAIN_ROWS + 1, j]
        g1, g2, g3, g4 = (
            p[GAIN_ROWS + 2, j],
            p[GAIN_ROWS + 3, j],
            p[GAIN_ROWS + 4, j],
            p[GAIN_ROWS + 5, j],
        )
        phi, lu, lr = p[GAIN_ROWS + 6, j], p[GAIN_ROWS + 7, j], p[GAIN_ROWS + 8, j]
        z1, z2 = w[Z1, j], w[Z2, j]
        z1_rate, z2_rate = w[Z1_RATE, j], w[Z2_RATE, j]
        z1e_dot, z2e_dot, z3e_dot = w[Z1E_DOT, j], w[Z2E_DOT, j], r
        sig1, zeta1, sig2, zeta2, sig3, zeta3 = (
            sig[0, j],
            sig[1, j],
            sig[2, j],
            sig[3, j],
            sig[4, j],
            sig[5, j],
        )
        big_s1 = a * (z2e_dot + sig1) + b * (z3e_dot + sig2)
        big_s2 = z1e_dot + sig3
        fr = ((m11 - m22) / m33) * u * v - (d33 / m33) * r
        big_a = (
            a
            * ((-(m11 / m22) * u * r - (d22 / m22) * v) - z1_rate * r - z2d_ddot + zeta1 * z2e_dot)
            + b * zeta2 * z3e_dot
        )
        tau_r_raw = m33 / (a * z1 - b) * (
            big_a + g2 * big_s1 + g1 * _clip(big_s1 / phi, -1.0, 1.0)
        ) - (m33 * fr)
        tau_r = _limit(tau_r_raw, lr)
        tau_u_raw = -m11 * (
            (m22 / m11) * v * r
            - (d11 / m11) * u
            + z2 * (fr + tau_r / m33)
            + z2_rate * r
            - z1d_ddot
            + zeta3 * z1e_dot
        ) - m11 * (g4 * big_s2 + g3 * _clip(big_s2 / phi, -1.0, 1.0))
        tau_u = _limit(tau_u_raw, lu)
        o[TAU_U, j], o[TAU_R, j] = tau_u, tau_r
        o[TAU_U_RAW, j], o[TAU_R_RAW, j] = tau_u_raw, tau_r_raw
        o[S1, j], o[S2, j] = big_s1, big_s2
        # usv.input_accelerations with the plant's m11, m33
        acc[0, j] = tau_u / p[PLANT_ROWS, j] + dist[0, j]
        acc[1, j] = dist[1, j]
        acc[2, j] = tau_r / p[PLANT_ROWS + 2, j] + dist[2, j]
        _rhs(p, j, s, c[j], sn[j], acc, k1)
        for i in range(6):
            x2[i, j] = s[i, j] + h2 * k1[i, j]


def _stage(
    s: Array,
    x: Array,
    c: Array,
    sn: Array,
    acc: Array,
    p: Array,
    h: float,
    k: Array,
    x_next: Array,
) -> None:
    """A middle RK4 stage: ``k`` = Eq. 50 at ``x``, ``x_next = s + h·k``."""
    for j in range(s.shape[1]):
        _rhs(p, j, x, c[j], sn[j], acc, k)
        for i in range(6):
            x_next[i, j] = s[i, j] + h * k[i, j]


def _final(
    s: Array,
    x4: Array,
    c: Array,
    sn: Array,
    acc: Array,
    p: Array,
    dt6: float,
    k1: Array,
    k2: Array,
    k3: Array,
    k4: Array,
    s_next: Array,
) -> None:
    """The last stage and the RK4 combination ``s + dt/6·(k1 + 2(k2 + k3) + k4)``."""
    for j in range(s.shape[1]):
        _rhs(p, j, x4, c[j], sn[j], acc, k4)
        for i in range(6):
            s_next[i, j] = s[i, j] + dt6 * (k1[i, j] + 2.0 * (k2[i, j] + k3[i, j]) + k4[i, j])


_COMPILED = False


def _compile() -> None:
    """Replace the loops above by their numba versions (once; numba imported only here,
    so a process that runs no vessel batch, a Dask client say, does not pay its memory)."""
    global _COMPILED, _clip, _limit, _rhs, _errors, _tanh_arguments, _tanh_potentials
    global _control, _stage, _final
    if _COMPILED:
        return
    import numba

    def jit(fn: Any) -> Any:
        # cached in __pycache__ or numba's user cache; where neither is writable (a
        # read-only install, no home), compiled per process instead
        try:
            return numba.njit(cache=True, error_model="numpy")(fn)
        except RuntimeError:
            return numba.njit(cache=False, error_model="numpy")(fn)

    _clip, _limit, _rhs = jit(_clip), jit(_limit), jit(_rhs)
    _errors, _tanh_arguments = jit(_errors), jit(_tanh_arguments)
    _tanh_potentials, _control = jit(_tanh_potentials), jit(_control)
    _stage, _final = jit(_stage), jit(_final)
    _COMPILED = True


def parameter_matrix(plant: Any, model: Any, gains: Any, batch: int) -> Array:
    """P (27, B) from the plant's and the controller's USVParams and the gains (each a
    float or an array of shape (B,))."""
    names = ("m11", "m22", "m33", "d11", "d22", "d33")
    rows = [getattr(plant, n) for n in names] + [getattr(model, n) for n in names]
    lu, lr = gains.effort_limit
    rows += [gains.alpha, gains.beta, gains.k1, gains.k2, gains.k3, gains.k4, gains.phi, lu, lr]
    rows += [*gains.c, *gains.lam]
    return np.array([np.broadcast_to(np.asarray(v, dtype=float), (batch,)) for v in rows])


class USVStepper:
    """One compiled closed-loop step of a vessel batch (the module doc).

    Parameters
    ----------
    plant, model : USVParams
        What the plant simulates and what the controller assumes (fields floats or
        arrays of shape (B,)).
    gains : USVControllerGains
    batch : int
        B.
    dt : float
        Sample period [s].
    """

    def __init__(self, plant: Any, model: Any, gains: Any, batch: int, dt: float) -> None:
        _compile()
        self.p = parameter_matrix(plant, model, gains, batch)
        self.gains = gains
        self.dt, self.h2, self.dt6 = dt, 0.5 * dt, dt / 6.0
        b = batch
        self.w = np.empty((N_WORK, b))
        self.sig = np.empty((6, b))
        self.arg, self.th = np.empty((3, b)), np.empty((3, b))
        self.out = np.empty((N_OUT, b))
        self.acc = np.empty((3, b))
        self.dist = np.zeros((3, b))
        self.k = [np.empty((6, b)) for _ in range(4)]
        self.x = [np.empty((6, b)) for _ in range(3)]
        self.c, self.sn = np.empty(b), np.empty(b)

    def step(self, s: Array, ref: Array, dist: tuple[Any, ...]) -> Array:
        """The wrench at ``s`` (6, B) into :attr:`out` and :attr:`w`, and s_{k+1}.

        ``ref`` (z1d, ż1d, z̈1d, z2d, ż2d, z̈2d, ψ_d) at t_k; ``dist`` the held (d_u, d_v,
        d_r), floats or rows of shape (B,). cos ψ and sin ψ of ``s`` serve the controller
        and the first RK4 stage (as in the numpy loop).
        """
        c, sn = self._heading(s)
        w, g = self.w, self.gains
        _errors(s, c, sn, ref, w)
        if g.sigma == "tanh":  # numpy's tanh between two compiled loops (module doc)
            _tanh_arguments(w, self.p, self.arg)
            _tanh_potentials(np.tanh(self.arg, out=self.th), self.p, self.sig)
        else:
            (c1, c2, c3), (l1, l2, l3) = g.c, g.lam
            for i, (e, cc, ll) in enumerate(
                ((w[Z2E], c1, l1), (w[Z3E], c2, l2), (w[Z1E], c3, l3))
            ):
                self.sig[2 * i], self.sig[2 * i + 1] = sigma_with_slope(e, cc, ll, g.sigma)
        for i in range(3):
            self.dist[i] = dist[i]
        k1, k2, k3, k4 = self.k
        x2, x3, x4 = self.x
        _control(
            s, c, sn, w, self.sig, self.p, ref, self.dist, self.h2, self.out, self.acc, k1, x2
        )
        _stage(s, x2, *self._heading(x2), self.acc, self.p, self.h2, k2, x3)
        _stage(s, x3, *self._heading(x3), self.acc, self.p, self.dt, k3, x4)
        s_next = np.empty_like(s)
        _final(s, x4, *self._heading(x4), self.acc, self.p, self.dt6, k1, k2, k3, k4, s_next)
        return s_next

    def _heading(self, x: Array) -> tuple[Array, Array]:
        # numpy's cos and sin (module doc), into buffers the next call overwrites
        return np.cos(x[2], out=self.c), np.sin(x[2], out=self.sn)

    @property
    def ze(self) -> tuple[Array, Array, Array]:
        """(z1e, z2e, z3e) of the last :meth:`step` (views, overwritten by the next)."""
        return self.w[Z1E], self.w[Z2E], self.w[Z3E]

    def output(self, s: Array) -> USVControlOutput:
        """The last step's controller output as ``usv_control`` returns it (copies)."""
        o, w = self.out, self.w
        return USVControlOutput(
            o[TAU_U].copy(),
            o[TAU_R].copy(),
            o[S1].copy(),
            o[S2].copy(),
            (w[Z1E].copy(), w[Z2E].copy(), w[Z3E].copy()),
            (w[Z1E_DOT].copy(), w[Z2E_DOT].copy(), s[5].copy()),
            (w[Z1].copy(), w[Z2].copy(), s[2].copy()),
            (o[TAU_U_RAW].copy(), o[TAU_R_RAW].copy()),
        )
