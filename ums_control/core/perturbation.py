"""What a robustness score does to a closed loop besides model error: :class:`Perturbation`.

Extension (not in the paper): the perturbations of a robustness leaderboard (the
dfki-ric-underactuated-lab ``double_pendulum`` one: measurement noise, torque noise,
delays, pushes), carried by :class:`~ums_control.core.run_spec.RunSpec` and applied by
the batch kernels (:mod:`ums_control.core.montecarlo`,
:mod:`ums_control.core.class1_batch`) at the sample instants of docs/design.md §3:

* measurement noise: y_k = C x_k + σ_y ⊙ n_k, what the observer (FJM, class 1) or the
  controller (USV: the full state) receives; the metrics judge the true state;
* effort noise and delay: the plant is driven by u_k^p = u_{k−d} + σ_u ⊙ w_k (u_j = 0
  for j < 0, held over the sample); the observer keeps the commanded u_k (it does not know
  the actuator), and the measured peak |u| is the commanded one;
* a push: the unactuated velocity (the FJM's link rate x4, a class-(1) x4, the USV's
  sway v) jumps by ``push`` at the sample nearest ``push_time``, as an impulse would.

n_k, w_k are standard normal, drawn per run from ``np.random.default_rng((seed, stream))``
(stream 1: measurement, 2: effort) in blocks of :data:`NOISE_BLOCK` rows, so a run's
noise does not depend on the block size nor on which other runs share its batch. A batch
whose every run has ``perturbation=None`` never builds a :class:`BatchPerturbation`, so
its numbers are those of the unperturbed kernels bit for bit (tested).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = [
    "NOISE_BLOCK",
    "BatchPerturbation",
    "Perturbation",
    "PerturbationScales",
    "batch_perturbation",
]

Array = npt.NDArray[np.float64]

NOISE_BLOCK = 512
"""Noise rows drawn at a time per run (the stream does not depend on it; memory does)."""

MEASUREMENT_STREAM, EFFORT_STREAM = 1, 2


@dataclass(frozen=True)
class Perturbation:
    """One run's perturbations (module doc); the defaults perturb nothing.

    Attributes
    ----------
    measurement_noise : tuple of float
        σ per measured output, in the order of the system's ``measured`` (FJM: q_m, q_l
        [rad]; USV: x, y [m], ψ [rad], u, v [m/s], r [rad/s]; class 1: x1, x3); () none.
    effort_noise : tuple of float
        σ per effort channel (FJM, class 1: u; USV: τu [N], τr [N·m]); () none.
    delay : int
        Effort delay d [samples] (d·dt seconds).
    push_time : float or None
        When the push happens [s] (None: no push).
    push : float
        The jump of the unactuated velocity [its unit].
    """

    measurement_noise: tuple[float, ...] = ()
    effort_noise: tuple[float, ...] = ()
    delay: int = 0
    push_time: float | None = None
    push: float = 0.0

    def __post_init__(self) -> None:
        if int(self.delay) != self.delay or self.delay < 0:
            raise ValueError(f"perturbation delay {self.delay!r}: a whole number of samples >= 0")
        for name in ("measurement_noise", "effort_noise"):
            if any(not np.isfinite(s) or s < 0 for s in getattr(self, name)):
                raise ValueError(f"perturbation {name}: every sigma finite and >= 0")


@dataclass(frozen=True)
class PerturbationScales:
    """The largest perturbation of each kind a robustness score applies to a system's file.

    What :mod:`ums_control.studies.leaderboard` sweeps (docs/robustness.md "The
    perturbation set"): the levels of each kind are fractions of these.

    Attributes
    ----------
    constants : tuple of str
        Model constants scaled one at a time (the plant's; observer and controller keep
        the nominal model).
    measurement_noise : tuple of float
        Largest σ per measured output (:attr:`Perturbation.measurement_noise`).
    effort_noise : tuple of float
        Largest σ per effort channel.
    push : float
        Largest jump of the unactuated velocity.
    push_time : float
        When the push happens [s].
    duration : float
        Length of every run [s].
    disturbance : str
        The disturbance every run has (``none``, ``nominal``, ``uniform``).
    """

    constants: tuple[str, ...]
    measurement_noise: tuple[float, ...]
    effort_noise: tuple[float, ...]
    push: float
    push_time: float
    duration: float
    disturbance: str


class _Noise:
    """σ ⊙ n_k for B runs and ``channels`` outputs, drawn per run in blocks (module doc)."""

    def __init__(self, sigmas: list[tuple[float, ...]], seeds: list[int], stream: int) -> None:
        self.channels = max((len(s) for s in sigmas), default=0)
        b = len(sigmas)
        self.sigma = np.zeros((self.channels, b))
        for j, s in enumerate(sigmas):
            self.sigma[: len(s), j] = s
        # each run draws its own channels only: its stream does not depend on the batch
        self._gens = {
            j: (np.random.default_rng((int(seeds[j]), stream)), len(s))
            for j, s in enumerate(sigmas)
            if any(v > 0 for v in s)
        }
        self._block = np.zeros((NOISE_BLOCK, self.channels, b))
        self._start = -NOISE_BLOCK

    def row(self, k: int) -> Array:
        """σ ⊙ n_k, shape (channels, B) (k increasing by one per call or repeated)."""
        if k >= self._start + NOISE_BLOCK:
            self._start = k
            for j, (gen, n) in self._gens.items():
                self._block[:, :n, j] = gen.standard_normal((NOISE_BLOCK, n))
        out: Array = self._block[k - self._start] * self.sigma
        return out


class BatchPerturbation:
    """The perturbations of a batch of B runs (module doc); ``None`` runs get none."""

    def __init__(
        self,
        perturbations: Sequence[Perturbation | None],
        seeds: Sequence[int],
        dt: float,
        efforts: int,
        push_index: int,
    ) -> None:
        perts = [p or Perturbation() for p in perturbations]
        b = len(perts)
        seeds = [int(s) for s in seeds]
        self._meas = _Noise([p.measurement_noise for p in perts], seeds, MEASUREMENT_STREAM)
        self._eff = _Noise([p.effort_noise for p in perts], seeds, EFFORT_STREAM)
        if self._eff.channels > efforts:
            raise ValueError(f"perturbation effort_noise: {efforts} effort channel(s)")
        self._delay = np.array([int(p.delay) for p in perts])
        self._hist = np.zeros((int(self._delay.max()) + 1, efforts, b))
        self._cols = np.arange(b)
        self._push_at = np.array(
            [-1 if p.push_time is None else int(round(p.push_time / dt)) for p in perts]
        )
        self._push = np.array([p.push for p in perts], dtype=float)
        self._push_index = push_index

    def measure(self, k: int, y: Sequence[Any]) -> tuple[Any, ...]:
        """The measured outputs of sample k: ``y`` (true values) plus the noise."""
        if self._meas.channels == 0:
            return tuple(y)
        if len(y) < self._meas.channels:
            raise ValueError(f"perturbation measurement_noise: {len(y)} measured output(s)")
        n = self._meas.row(k)
        return tuple(v + n[i] if i < self._meas.channels else v for i, v in enumerate(y))

    def effort(self, k: int, u: Sequence[Any]) -> tuple[Array, ...]:
        """What drives the plant over sample k: u_{k−d} + σ ⊙ w_k per channel."""
        slots = self._hist.shape[0]
        for c, v in enumerate(u):
            self._hist[k % slots, c] = v
        out = self._hist[(k - self._delay) % slots, :, self._cols].T  # (channels, B)
        if self._eff.channels:
            out[: self._eff.channels] += self._eff.row(k)
        return tuple(out[c] for c in range(len(u)))

    def push(self, k: int, x: Array) -> Array:
        """The state of sample k: ``x`` with the unactuated velocity jumped where pushed."""
        hit = self._push_at == k
        if not hit.any():
            return x
        x = x.copy()
        x[self._push_index] = x[self._push_index] + np.where(hit, self._push, 0.0)
        return x


def batch_perturbation(
    runs: Sequence[Any], dt: float, efforts: int, push_index: int
) -> BatchPerturbation | None:
    """The :class:`BatchPerturbation` of ``runs`` (RunSpecs), None when no run has one."""
    perts = [r.perturbation for r in runs]
    if all(p is None for p in perts):
        return None
    return BatchPerturbation(perts, [r.seed for r in runs], dt, efforts, push_index)
