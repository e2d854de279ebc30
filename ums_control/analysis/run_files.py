"""Reading a recorded run: an ``.npz`` or a rosbag2 directory, checked (design.md §8).

:func:`load_run` reads an ``.npz`` written by :meth:`SimResult.save_npz` (the offline
simulator) or a rosbag2 directory (read by :func:`ums_control.bag.signals.signals_from_bag`,
imported only when a bag is read); :func:`check_run` refuses a run without a known model
or its signals, with one line naming the path; :func:`incomplete` says why a bag's run
holds less than its run.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from ..core.sim_result import SimResult
from ..systems import SYSTEMS, ConfigError, system_for

REQUIRED_SIGNALS = {s.name: s.required_signals for s in SYSTEMS.values()}
"""Signals a run needs for its metrics and figures."""


class RunLoadError(ValueError):
    """A run file or directory cannot be read (one line naming the path)."""


def load_run(path: str | Path) -> SimResult:
    """Read one run: an ``.npz`` from :meth:`SimResult.save_npz` or a rosbag2 directory.

    Raises
    ------
    FileNotFoundError
        ``path`` does not exist.
    RunLoadError (a ValueError)
        Not an ``.npz`` written by ``save_npz``, not a rosbag2 directory, bag
        support (:mod:`ums_control.bag.signals`) unavailable, or signals missing.
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{p}: no such file or directory")
    if p.is_dir() or p.suffix == ".mcap":
        result = _load_bag(p)
    else:
        result = _load_npz(p)
    check_run(result, str(p))
    return result


def _load_npz(p: Path) -> SimResult:
    try:
        with p.open("rb") as fh:
            magic = fh.read(4)
    except OSError as exc:
        raise RunLoadError(f"{p}: cannot read: {exc.strerror}") from None
    if magic != b"PK\x03\x04":
        raise RunLoadError(
            f"{p}: not an .npz archive (expected a file written by SimResult.save_npz "
            "or a rosbag2 directory)"
        )
    try:
        return SimResult.load_npz(p)
    except KeyError as exc:
        raise RunLoadError(
            f"{p}: .npz without the {exc.args[0]!r} entry: not written by SimResult.save_npz"
        ) from None
    except (ValueError, OSError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        raise RunLoadError(f"{p}: cannot read as a SimResult .npz: {exc}") from None


def _load_bag(p: Path) -> SimResult:
    bag = p
    if p.is_file():  # an .mcap file inside a rosbag2 directory
        bag = p.parent
    if not (bag / "metadata.yaml").is_file() and not any(bag.glob("*.mcap")):
        raise RunLoadError(f"{bag}: not a rosbag2 directory (no metadata.yaml or .mcap file)")
    try:
        from ..bag.signals import signals_from_bag
    except ImportError as exc:
        raise RunLoadError(
            f"{bag}: reading rosbag2 directories needs ums_control.bag.signals "
            f"(signals_from_bag), which is not available: {exc}"
        ) from exc
    result = signals_from_bag(bag)
    if not isinstance(result, SimResult):
        raise RunLoadError(
            f"{bag}: signals_from_bag returned {type(result).__name__}, not a SimResult"
        )
    return result


def check_run(result: SimResult, source: str = "<run>") -> None:
    """Raise :class:`RunLoadError` unless ``result`` has a known model and its signals."""
    try:
        required = system_for(result.model).required_signals
    except ConfigError as exc:
        raise RunLoadError(f"{source}: {exc}") from None
    missing = [k for k in required if k not in result.signals]
    if missing:
        raise RunLoadError(
            f"{source}: {result.model.upper()} run lacks the signals {', '.join(missing)}"
        )
    n = np.asarray(result.signals["t"]).shape[0]
    if n < 2:
        raise RunLoadError(f"{source}: a run needs at least two samples")
    short = [k for k in required if np.asarray(result.signals[k]).shape[0] != n]
    if short:
        raise RunLoadError(f"{source}: signals {', '.join(short)} do not match t ({n} samples)")


def incomplete(result: SimResult) -> list[str]:
    """Why a run is incomplete (``meta["incomplete"]`` of a bag's run), else ``[]``.

    A bag that loads but holds less than its run (salvaged, samples missing, ended
    before its planned duration) says so here; :func:`report` writes the reasons into
    ``metrics.json``, ``table.md`` and ``report.md``, and ``ums-control report``
    prints them as ``incomplete: ...`` lines.
    """
    reasons = result.meta.get("incomplete")
    if not reasons:
        return []
    if isinstance(reasons, str):
        return [reasons]
    return [str(r) for r in reasons]
