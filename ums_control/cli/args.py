"""Argument types of ``ums-control``: one per kind of number, checked before anything starts.

Each is an argparse ``type``: a value that is not a number, not finite, or outside the
kind's range is a usage error — argparse prints one line naming the option and exits
with status 2 (docs/offline.md, "Exit codes"). Every numeric option of every
sub-command uses one of these (``test/cli/test_exit_codes.py`` walks the parser to check).

:func:`at_least_one_sample` is the one check that needs the scenario: a duration shorter
than one sample period simulates nothing.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from ..config import ConfigError

__all__ = [
    "at_least_one_sample",
    "cma_seed",
    "count",
    "cpu_list",
    "domain_id",
    "duration",
    "error_fraction",
    "factor",
    "interval",
    "niceness",
    "peak",
    "popsize",
    "priority_or_off",
    "rate",
    "seed",
    "sigma",
    "size",
    "speed",
    "wait",
    "workers",
]


def _number(valid: Callable[[float], bool], expected: str) -> Callable[[str], float]:
    """A finite float for which ``valid`` holds, else ``ArgumentTypeError`` (exit 2)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not (math.isfinite(value) and valid(value)):
            raise argparse.ArgumentTypeError(f"must be {expected}, got {text!r}")
        return value

    parse.__name__ = expected  # argparse names the type in "invalid <name> value"
    return parse


def _integer(valid: Callable[[int], bool], expected: str) -> Callable[[str], int]:
    """A whole number for which ``valid`` holds, else ``ArgumentTypeError`` (exit 2)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
        if not valid(value):
            raise argparse.ArgumentTypeError(f"must be {expected}, got {text!r}")
        return value

    parse.__name__ = expected
    return parse


duration = _number(lambda v: v > 0.0, "a positive duration in s")
"""Simulated or wall time [s]: ``--duration``, ``--screen-duration``, ``--horizon``, ..."""
interval = _number(lambda v: v > 0.0, "a positive interval in s")
"""A sample or hold interval [s]: ``--dt``, ``--hold``."""
wait = _number(lambda v: v >= 0.0, "a time >= 0 in s")
"""A delay [s] that may be zero: ``replay --delay``."""
rate = _number(lambda v: v > 0.0, "a positive rate in Hz")
"""A sample rate [Hz]: ``check-gains --rate``, ``replay --clock-rate``."""
speed = _number(lambda v: v > 0.0, "a positive speed factor")
"""A playback speed (1: recorded timing): ``replay --rate``."""
factor = _number(lambda v: v >= 0.0, "a factor >= 0")
"""A scale factor: ``--disturbance-scale``."""
error_fraction = _number(lambda v: 0.0 < v < 1.0, "a fraction in (0, 1) (0.2: ±20 %)")
"""A relative model error: ``check-gains --model-error``."""
peak = _number(lambda v: v > 0.0, "a positive torque in N·m")
"""A torque budget [N·m]: ``--model-error-region``, ``region --peak``."""
sigma = _number(lambda v: v > 0.0, "a positive step (log coordinates)")
"""CMA-ES's initial step: ``tune --sigma0``."""

seed = _integer(lambda v: v >= 0, "a seed >= 0")
"""A random seed: ``--seed``, ``--design-seed``, ``--seed-start``."""
cma_seed = _integer(lambda v: v >= 1, "a seed >= 1 (CMA-ES reads 0 as 'from the clock')")
"""``tune --seed``."""
count = _integer(lambda v: v >= 1, "a whole number >= 1")
"""How many of something, at least one: ``--seeds``, ``--generations``, ``--runs``, ..."""
size = _integer(lambda v: v >= 0, "a whole number >= 0")
"""How many of something, possibly none: ``--keep-runs``."""
popsize = _integer(lambda v: v >= 2, "a population of at least 2")
"""``tune --popsize``."""
workers = _integer(lambda v: v >= 0, "a number of workers >= 0 (0: in process)")
"""``--workers``."""
domain_id = _integer(lambda v: 0 <= v <= 232, "a ROS domain id in 0..232")
"""``--domain-id``."""
priority_or_off = _integer(lambda v: 0 <= v <= 99, "a SCHED_FIFO priority in 0..99 (0: off)")
"""``--realtime-priority`` of ``run`` and ``benchmark``."""
niceness = _integer(lambda v: -20 <= v <= 19, "a niceness in -20..19")
"""``run --nice`` and ``--recorder-nice``."""


def cpu_list(text: str) -> tuple[int, ...]:
    """A CPU affinity, ``0`` or ``0,1``: CPU numbers >= 0, comma-separated, none twice."""
    try:
        cpus = tuple(int(t) for t in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a list of CPU numbers (0,1): {text!r}") from None
    if not cpus or min(cpus) < 0 or len(set(cpus)) != len(cpus):
        raise argparse.ArgumentTypeError(f"must be CPU numbers >= 0, each once, got {text!r}")
    return cpus


cpu_list.__name__ = "CPU list"


def at_least_one_sample(
    source: str, option: str, value: float | None, dt: float | None, file_dt: float
) -> None:
    """Refuse a duration ``value`` [s] shorter than one sample period.

    ``dt`` is the ``--dt`` given (or None), ``file_dt`` the scenario's sample period [s].

    Raises
    ------
    ConfigError
        ``value`` < the sample period: the run would have no step (exit 2).
    """
    step = file_dt if dt is None else dt
    if value is not None and value < step:
        raise ConfigError(
            f"{source}: {option} {value:g}: shorter than one sample period (dt = {step:g} s)"
        )
