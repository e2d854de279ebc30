"""What a closed-loop run returns: :class:`SimResult` and its signal names (docs/design.md §3).

Samples k = 0..N are recorded (N = T/dt), so every signal has N + 1 rows; a batch of B
runs records shape (N + 1, B). :func:`stack_dataclasses` stacks B gain sets into one
batched gain set; :func:`map_runs` applies a function to each run of a batch result.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

FJM_STATE_NAMES = ("q_m", "dq_m", "q_l", "dq_l")
FJM_ESTIMATE_NAMES = tuple(f"{n}_hat" for n in FJM_STATE_NAMES)
FJM_REFERENCE_NAMES = tuple(f"{n}_ref" for n in FJM_STATE_NAMES)
USV_STATE_NAMES = ("x", "y", "psi", "surge", "sway", "yaw_rate")

T = TypeVar("T")
Signal = npt.NDArray[Any]
"""A recorded signal: shape (N+1,) or (N+1, B)."""


@dataclass
class SimResult:
    """Time series of one run (or a batch) with self-describing names.

    Attributes
    ----------
    model : {"fjm", "usv"}
    signals : dict of str to ndarray
        ``t`` has shape (N+1,); every other signal (N+1,) or (N+1, B).
    meta : dict
        Scenario name, dt, duration, disturbance, seed(s), gains, scheme.
    """

    model: str
    signals: dict[str, Signal]
    meta: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> Signal:
        return self.signals[name]

    def save_npz(self, path: str | Path) -> None:
        """Write every signal and a JSON ``meta`` entry to an .npz file."""
        meta = json.dumps({"model": self.model, **self.meta}, default=_json_default)
        arrays: dict[str, Any] = {"meta": np.array(meta), **self.signals}
        np.savez_compressed(Path(path), **arrays)

    @classmethod
    def load_npz(cls, path: str | Path) -> SimResult:
        """Read a file written by :meth:`save_npz`."""
        with np.load(Path(path), allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            signals = {k: np.asarray(data[k]) for k in data.files if k != "meta"}
        return cls(model=str(meta.pop("model")), signals=signals, meta=meta)

    def select(self, index: int) -> SimResult:
        """Run ``index`` of a batch as a single-run result."""
        sig = {k: (v[:, index] if v.ndim == 2 else v) for k, v in self.signals.items()}
        meta = dict(self.meta)
        if isinstance(meta.get("seed"), list):
            meta["seed"] = meta["seed"][index]
        return SimResult(self.model, sig, meta)


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if dataclasses.is_dataclass(o) and not isinstance(o, type):
        return dataclasses.asdict(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def stack_dataclasses(items: Sequence[T]) -> T:
    """Stack equal-typed frozen dataclasses into one whose numeric fields are arrays.

    Numeric fields become arrays of shape (B,); tuples of numbers become tuples of
    arrays; strings must agree across the batch.

    Raises
    ------
    ValueError
        When a non-numeric field differs between items.
    """
    first = items[0]
    values: dict[str, Any] = {}
    for f in dataclasses.fields(first):  # type: ignore[arg-type]
        vals = [getattr(it, f.name) for it in items]
        v0 = vals[0]
        if isinstance(v0, bool) or isinstance(v0, str):
            if any(v != v0 for v in vals):
                raise ValueError(f"field {f.name!r} must be equal across a batch")
            values[f.name] = v0
        elif isinstance(v0, (int, float, np.ndarray)):
            values[f.name] = np.asarray(vals, dtype=float)
        elif isinstance(v0, tuple):
            values[f.name] = tuple(np.asarray(col, dtype=float) for col in zip(*vals))
        else:
            if any(v != v0 for v in vals):
                raise ValueError(f"field {f.name!r} must be equal across a batch")
            values[f.name] = v0
    return dataclasses.replace(first, **values)  # type: ignore[type-var]


def map_runs(fn: Callable[[SimResult], T], result: SimResult) -> list[T]:
    """Apply ``fn`` to each run of a batch result."""
    first = next((v for k, v in result.signals.items() if k != "t" and v.ndim == 2), None)
    if first is None:
        return [fn(result)]
    return [fn(result.select(i)) for i in range(first.shape[1])]
