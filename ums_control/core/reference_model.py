"""A setpoint through a critically damped 5th-order prefilter (issue 26; docs/design.md §1.1).

The filter ω⁵/(s + ω)⁵ (bandwidth ω [rad/s]) turns a setpoint r into a reference x3d whose
derivatives up to the 4th are its state, in companion form z = (x3d, ẋ3d, ẍ3d, x3d''', x3d''''):

    z⁽⁵⁾ = ω⁵(r − x3d) − 5ω⁴ẋ3d − 10ω³ẍ3d − 10ω²x3d''' − 5ω x3d'''',   ż = A z + B r.

Critically damped: the impulse response h(t) = ω⁵t⁴e^{−ωt}/4! is ≥ 0 with unit area, so a
step is followed monotonically (no overshoot), reaching 98 % at ω·t = 10.58.

Input. The filter's input r(t) is the setpoint passed through a rate limiter, linear within a
sample: over [t_k, t_k + dt], r = u_k + ρ_k·(t − t_k), with ρ_k = (r* − u_k)/dt when the
remaining distance can be covered in one sample, else ±R. Unlimited (R = ∞), a step of the
setpoint becomes a ramp over one sample. Because r is continuous and piecewise linear,
z⁽⁵⁾ is continuous too: x3d has five continuous derivatives, a change of setpoint included.

Limits. ẋ3d = h * ṙ and ẍ3d = h' * ṙ (h(0) = 0), so |ẋ3d| ≤ ‖h‖₁·max|ṙ| = R and
|ẍ3d| ≤ ‖h'‖₁·R = 2·h_max·R, h_max = ω·4⁴e⁻⁴/4! ≈ 0.1954 ω. The rate is therefore
R = min(v_max, a_max/(2·h_max)): both limits hold exactly in continuous time (from rest), the
acceleration's conservatively (one ramp reaches only half of a_max; a reversal reaches it).

Exact discretisation: A + ωI = N is nilpotent (N⁵ = 0, Cayley-Hamilton on (s + ω)⁵), so
e^{Aτ} = e^{−ωτ}·Σ_{k<5} N^k τ^k/k! exactly; with the ramp's particular solution
p(τ) = (u + ρ(τ − 5/ω), ρ, 0, 0, 0), z(τ) = e^{Aτ}(z_k − p(0)) + p(τ). Φ = e^{A·dt} is
precomputed; no scipy is needed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import numpy.typing as npt

from ._ops import Real

ORDER = 5
H_PEAK = 4.0**4 * math.exp(-4.0) / math.factorial(4)
"""max_t h(t)/ω of ω⁵t⁴e^{−ωt}/4! (at ω·t = 4)."""

SETTLING_98 = 10.580383770652338
"""ω·t at which the step response reaches 98 % (1 − e^{−x}Σ_{k<5} x^k/k! = 0.98)."""


@dataclass(frozen=True)
class FilterState:
    """State of the prefilter at a sample.

    Attributes
    ----------
    z : tuple of 5 floats
        (x3d, ẋ3d, ẍ3d, x3d''', x3d'''') [rad, rad/s, ..., rad/s⁴].
    u : float
        The rate-limited input r at the sample [rad].
    """

    z: tuple[float, float, float, float, float]
    u: float


@dataclass(frozen=True)
class ReferenceModel:
    """Critically damped 5th-order prefilter ω⁵/(s + ω)⁵ with optional rate limits.

    Attributes
    ----------
    bandwidth : float
        ω [rad/s], > 0.
    dt : float
        Sample period [s], > 0.
    max_velocity : float
        Limit on |ẋ3d| [rad/s]; ``inf`` for none.
    max_acceleration : float
        Limit on |ẍ3d| [rad/s²]; ``inf`` for none.
    """

    bandwidth: float
    dt: float
    max_velocity: float = math.inf
    max_acceleration: float = math.inf

    def __post_init__(self) -> None:
        for name in ("bandwidth", "dt"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"reference model: {name} = {v} must be finite and > 0")
        for name in ("max_velocity", "max_acceleration"):
            v = getattr(self, name)
            if math.isnan(v) or v <= 0.0:
                raise ValueError(f"reference model: {name} = {v} must be > 0 (inf for none)")

    @cached_property
    def rate(self) -> float:
        """R = min(v_max, a_max/(2·h_max)) [rad/s], the input's rate limit (module docstring)."""
        return min(self.max_velocity, self.max_acceleration / (2.0 * H_PEAK * self.bandwidth))

    @cached_property
    def nilpotent_powers(self) -> npt.NDArray[np.float64]:
        """N^k/k! for k = 0..4, N = A + ωI; shape (5, 5, 5)."""
        w = self.bandwidth
        a = np.zeros((ORDER, ORDER))
        a[np.arange(ORDER - 1), np.arange(1, ORDER)] = 1.0
        a[-1] = [-(w**5), -5.0 * w**4, -10.0 * w**3, -10.0 * w**2, -5.0 * w]
        n = a + w * np.eye(ORDER)
        out = np.empty((ORDER, ORDER, ORDER))
        p = np.eye(ORDER)
        for k in range(ORDER):
            out[k] = p / math.factorial(k)
            p = p @ n
        return out

    def transition(self, tau: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """e^{Aτ} for τ [s] of any shape: shape (*τ.shape, 5, 5)."""
        ta = np.asarray(tau, dtype=float)
        powers = ta[..., None] ** np.arange(ORDER)  # (..., 5)
        m: npt.NDArray[np.float64] = np.einsum("...k,kij->...ij", powers, self.nilpotent_powers)
        decay: npt.NDArray[np.float64] = np.exp(-self.bandwidth * ta)[..., None, None]
        return decay * m

    @cached_property
    def phi(self) -> npt.NDArray[np.float64]:
        """Φ = e^{A·dt}, precomputed; shape (5, 5)."""
        return self.transition(self.dt)

    def at_rest(self, position: float) -> FilterState:
        """The filter at rest on ``position`` [rad] (the measured one at activation)."""
        if not math.isfinite(position):
            raise ValueError(f"reference model: initial position {position} rad is not finite")
        return FilterState((float(position), 0.0, 0.0, 0.0, 0.0), float(position))

    def input_rate(self, u: float, setpoint: float) -> float:
        """ρ [rad/s] of the input over the next sample, toward ``setpoint`` [rad]."""
        remaining = setpoint - u
        if abs(remaining) <= self.rate * self.dt:
            return remaining / self.dt
        return math.copysign(self.rate, remaining)

    def step(self, state: FilterState, setpoint: float) -> FilterState:
        """The state one sample dt later, the input moving toward ``setpoint`` [rad] (exact).

        Raises
        ------
        ValueError
            If ``setpoint`` is not finite.
        """
        if not math.isfinite(setpoint):
            raise ValueError(f"reference model: setpoint {setpoint} rad is not finite")
        rho = self.input_rate(state.u, setpoint)
        z = self._propagate(np.asarray(state.z), state.u, rho, self.phi, self.dt)
        reached = abs(setpoint - state.u) <= self.rate * self.dt
        u_next = float(setpoint) if reached else state.u + rho * self.dt
        return FilterState(
            (float(z[0]), float(z[1]), float(z[2]), float(z[3]), float(z[4])), u_next
        )

    def _propagate(
        self,
        z: npt.NDArray[np.float64],
        u: npt.ArrayLike,
        rho: npt.ArrayLike,
        phi: npt.NDArray[np.float64],
        tau: npt.ArrayLike,
    ) -> npt.NDArray[np.float64]:
        """z(τ) = e^{Aτ}(z − p(0)) + p(τ) for the input u + ρ·τ (broadcast over leading axes)."""
        ua, ra, ta = np.asarray(u, float), np.asarray(rho, float), np.asarray(tau, float)
        lag = 5.0 / self.bandwidth
        p0 = np.zeros(np.broadcast(ua, ra).shape + (ORDER,))
        p0[..., 0] = ua - ra * lag
        p0[..., 1] = ra
        pt = p0.copy()
        pt[..., 0] = ua + ra * (ta - lag)
        out: npt.NDArray[np.float64] = np.einsum("...ij,...j->...i", phi, z - p0) + pt
        return out


@dataclass(frozen=True, eq=False)
class SetpointReference:
    """Setpoints sampled through a :class:`ReferenceModel`, as a :class:`.references.Reference`.

    A command (time, value) takes effect from the first sample at or after its time (samples
    at t0 + k·dt), as a controller stepping the filter once per sample applies it; between
    samples the value and derivatives are the filter's exact continuous solution. Before t0
    the initial position is held; after ``horizon`` the reference is not defined (refused).

    Build with :meth:`build`.
    """

    model: ReferenceModel
    t0: float
    states: npt.NDArray[np.float64] = field(repr=False)  # (K + 1, 5)
    inputs: npt.NDArray[np.float64] = field(repr=False)  # (K + 1,)
    rates: npt.NDArray[np.float64] = field(repr=False)  # (K,)

    @classmethod
    def build(
        cls,
        model: ReferenceModel,
        position: float,
        commands: Sequence[tuple[float, float]],
        horizon: float,
        t0: float = 0.0,
    ) -> SetpointReference:
        """Run the filter from rest on ``position`` [rad] at ``t0`` [s] to ``horizon`` [s].

        ``commands`` are (time [s], setpoint [rad]); the setpoint before the first is
        ``position``.
        """
        if not (math.isfinite(t0) and math.isfinite(horizon) and horizon >= t0):
            raise ValueError(f"setpoint horizon [{t0}, {horizon}] s is not a finite interval")
        cmds = sorted((float(t), float(v)) for t, v in commands)
        for t, v in cmds:
            if not (math.isfinite(t) and math.isfinite(v)):
                raise ValueError(f"setpoint command ({t}, {v}) is not finite")
        k_end = int(math.ceil((horizon - t0) / model.dt - 1e-9))
        state = model.at_rest(position)
        states = np.empty((k_end + 1, ORDER))
        inputs = np.empty(k_end + 1)
        rates = np.empty(k_end)
        states[0], inputs[0] = state.z, state.u
        target, j = float(position), 0
        for k in range(k_end):
            tk = t0 + k * model.dt
            while j < len(cmds) and cmds[j][0] <= tk + 1e-9 * model.dt:
                target = cmds[j][1]
                j += 1
            rates[k] = model.input_rate(state.u, target)
            state = model.step(state, target)
            states[k + 1], inputs[k + 1] = state.z, state.u
        for a in (states, inputs, rates):
            a.flags.writeable = False
        return cls(model, float(t0), states, inputs, rates)

    @property
    def horizon(self) -> float:
        """Last sample time [s]."""
        return self.t0 + float(self.states.shape[0] - 1) * self.model.dt

    def derivatives(self, t: Real) -> tuple[Real, Real, Real, Real, Real]:
        """(x3d, ẋ3d, ẍ3d, x3d''', x3d'''') at ``t`` [s]: floats, or arrays of t's shape (n,).

        Raises
        ------
        ValueError
            If some t lies after the horizon or is not finite.
        """
        if np.ndim(t) == 0:
            return self._state(float(t))
        ta = np.asarray(t, dtype=float).reshape(-1)
        dt = self.model.dt
        if not np.all(np.isfinite(ta)) or np.any(ta > self.horizon + 1e-9 * dt):
            raise ValueError(
                f"setpoint reference is defined on t <= {self.horizon:g} s; asked for "
                f"t up to {float(np.max(ta)):g} s"
            )
        n_seg = self.rates.shape[0]
        k = np.clip(np.floor((ta - self.t0) / dt).astype(int), 0, max(n_seg - 1, 0))
        before = ta < self.t0
        if n_seg == 0:
            out = np.repeat(self.states[:1], ta.shape[0], axis=0)
        else:
            tau = np.clip(ta - (self.t0 + k * dt), 0.0, dt)
            out = self.model._propagate(
                self.states[k],
                self.inputs[k],
                self.rates[k],
                self.model.transition(tau),
                tau,
            )
        out[before] = self.states[0]
        return (out[:, 0], out[:, 1], out[:, 2], out[:, 3], out[:, 4])

    def _state(self, t: float) -> tuple[float, float, float, float, float]:
        """The same as :meth:`derivatives` at a scalar t, without the batched einsum's cost."""
        model, dt = self.model, self.model.dt
        if not math.isfinite(t) or t > self.horizon + 1e-9 * dt:
            raise ValueError(
                f"setpoint reference is defined on t <= {self.horizon:g} s; asked for t = {t:g} s"
            )
        n_seg = self.rates.shape[0]
        if t < self.t0 or n_seg == 0:
            z = self.states[0]
        else:
            k = min(max(int(math.floor((t - self.t0) / dt)), 0), n_seg - 1)
            tau = min(max(t - (self.t0 + k * dt), 0.0), dt)
            powers = tau ** np.arange(ORDER)
            phi = math.exp(-model.bandwidth * tau) * (
                powers @ model.nilpotent_powers.reshape(ORDER, -1)
            ).reshape(ORDER, ORDER)
            z = model._propagate(self.states[k], self.inputs[k], self.rates[k], phi, tau)
        return (float(z[0]), float(z[1]), float(z[2]), float(z[3]), float(z[4]))
