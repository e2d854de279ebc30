"""Disturbance generators (docs/design.md §1 and §2; the paper gives none for the FJM).

A disturbance returns one value per *channel*: torques (d_m, d_l) [N·m] for the
FJM, accelerations (d_u, d_v, d_r) [m/s², m/s², rad/s²] for the USV (the paper adds
d_u, d_v, d_r straight to u̇, v̇, ṙ, Eq. 50). ``value(t, k)`` is evaluated inside
the integrator: time functions use ``t``, sample-held sequences use the sample
index ``k`` (held over [t_k, t_{k+1})).

For a batch of runs every channel is an array of shape ``(B,)``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Literal, Protocol

import numpy as np
import numpy.typing as npt

from ._ops import Real, sin

DisturbanceKind = Literal["none", "nominal", "uniform", "replay"]
DISTURBANCE_KINDS: tuple[str, ...] = ("none", "nominal", "uniform", "replay")


class Disturbance(Protocol):
    """Anything with ``channels`` and ``value(t, k)``."""

    channels: int

    def value(self, t: float, k: int) -> tuple[Real, ...]:
        """Disturbance on every channel at time ``t`` [s] within sample ``k``."""
        ...


class NoDisturbance:
    """Zero on every channel."""

    def __init__(self, channels: int) -> None:
        self.channels = channels
        self._zeros: tuple[Real, ...] = (0.0,) * channels

    def value(self, t: float, k: int) -> tuple[Real, ...]:
        """Zeros."""
        return self._zeros


class PerRunScale:
    """A batch's disturbance ``base`` multiplied per run by ``scale`` (shape (B,))."""

    def __init__(self, base: Disturbance, scale: npt.NDArray[np.float64]) -> None:
        self.base, self.scale = base, scale
        self.channels = base.channels

    def value(self, t: float, k: int) -> tuple[Real, ...]:
        """``scale`` times the base's value on every channel."""
        return tuple(self.scale * v for v in self.base.value(t, k))


class NominalFJM:
    """d_m = 0.1 sin 2t N·m (matched), d_l = 0.2 sin 3t N·m (unmatched), times ``scale``.

    docs/design.md §1 (our choice: the paper names d_m, d_l but never gives them).
    """

    channels = 2

    def __init__(self, scale: float = 1.0) -> None:
        self.scale = float(scale)

    def value(self, t: float, k: int) -> tuple[Real, ...]:
        """(d_m, d_l) [N·m] at time ``t``."""
        return (self.scale * 0.1 * sin(2.0 * t), self.scale * 0.2 * sin(3.0 * t))


class UniformHeld:
    """Each channel drawn independently from U[-1, 1]·scale once per sample and held.

    The paper's ``2(-0.5 + rand)`` (Sec. 5.2), from ``numpy.random.default_rng(seed)``.
    With a sequence of seeds the values are arrays of shape ``(B,)``, one generator per
    seed, so a batched run equals the loop of single runs (draws are made in blocks,
    which yields the same stream as one draw per sample).

    Parameters
    ----------
    channels : int
    seed : int or sequence of int
    scale : float
    block : int
        Samples drawn at a time per generator.
    """

    def __init__(
        self, channels: int, seed: int | Sequence[int], scale: float = 1.0, block: int = 4096
    ) -> None:
        self.channels = channels
        self.scale = float(scale)
        self._batched = not isinstance(seed, (int, np.integer))
        seeds: Sequence[int] = [int(seed)] if isinstance(seed, (int, np.integer)) else seed
        self._seeds = [int(s) for s in seeds]
        self._block = int(block)
        self._reset()

    def _reset(self) -> None:
        self._rngs = [np.random.default_rng(s) for s in self._seeds]
        self._start = 0
        self._buf = self._draw()

    def _draw(self) -> npt.NDArray[np.float64]:
        # shape (block, channels, B): a channel of one sample is contiguous over the batch
        blocks = [r.uniform(-1.0, 1.0, size=(self._block, self.channels)) for r in self._rngs]
        return np.stack(blocks, axis=2) * self.scale

    def _rows(self, k: int) -> npt.NDArray[np.float64]:
        """Held values of sample ``k``, shape (channels, B)."""
        if k < self._start:
            self._reset()
        while k >= self._start + self._block:
            self._start += self._block
            self._buf = self._draw()
        rows: npt.NDArray[np.float64] = self._buf[k - self._start]
        return rows

    def sample(self, k: int) -> npt.NDArray[np.float64]:
        """Held values of sample ``k``: shape (channels,) or (B, channels)."""
        rows = self._rows(k)
        return rows.T if self._batched else rows[:, 0]

    def value(self, t: float, k: int) -> tuple[Real, ...]:
        """Values held over sample ``k`` (``t`` unused)."""
        rows = self._rows(k)
        if self._batched:
            return tuple(rows[i] for i in range(self.channels))
        return tuple(float(v) for v in rows[:, 0])


class Replay:
    """Replay of a recorded sequence, held per sample (zero past its end).

    Parameters
    ----------
    sequence : array_like, shape (N, channels)
        Sample k's disturbance in row k (already in the model's units).
    scale : float
    """

    def __init__(self, sequence: npt.ArrayLike, scale: float = 1.0) -> None:
        seq = np.asarray(sequence, dtype=float)
        if seq.ndim != 2:
            raise ValueError(f"replay sequence must have shape (N, channels), got {seq.shape}")
        if not np.all(np.isfinite(seq)):
            raise ValueError("replay sequence holds non-finite values")
        self.sequence = seq * float(scale)
        self.channels = seq.shape[1]
        self._zeros: tuple[Real, ...] = (0.0,) * self.channels

    def value(self, t: float, k: int) -> tuple[Real, ...]:
        """Row ``k`` of the sequence."""
        if 0 <= k < self.sequence.shape[0]:
            return tuple(float(v) for v in self.sequence[k])
        return self._zeros


def make_disturbance(
    kind: str,
    channels: int,
    *,
    nominal: Callable[[float], Disturbance] | None = None,
    scale: float = 1.0,
    seed: int | Sequence[int] = 0,
    sequence: npt.ArrayLike | None = None,
    system: str = "this system",
) -> Disturbance:
    """Build a disturbance by name, of ``channels`` channels.

    ``nominal`` builds the system's ``nominal`` disturbance from the scale (the FJM's
    :class:`NominalFJM`); a system's description passes its own
    (:meth:`ums_control.systems.SystemDescription.make_disturbance`).

    Raises
    ------
    ValueError
        Unknown kind, ``nominal`` for a system without one (``system`` names it), or
        ``replay`` without a sequence.
    """
    if kind == "none":
        return NoDisturbance(channels)
    if kind == "nominal":
        if nominal is None:
            raise ValueError(f"disturbance 'nominal' is not defined for the {system}")
        return nominal(scale)
    if kind == "uniform":
        return UniformHeld(channels, seed, scale)
    if kind == "replay":
        if sequence is None:
            raise ValueError("disturbance 'replay' needs a recorded sequence")
        return Replay(sequence, scale)
    raise ValueError(f"unknown disturbance {kind!r}; expected one of {DISTURBANCE_KINDS}")
