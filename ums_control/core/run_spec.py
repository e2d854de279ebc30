"""One closed loop of a study: :class:`RunSpec` (a seed, a scale, per-node models and gains).

What :func:`ums_control.core.montecarlo.run_batch` runs, one per run of the batch, and
what :mod:`ums_control.core.batch_records` labels a recorded run with. Re-exported by
:mod:`ums_control.core.montecarlo`, whose public API it is part of.
"""

from __future__ import annotations

from dataclasses import dataclass

from .controllers import FJMControllerGains
from .fjm import FJMParams
from .observers import ObserverGains
from .perturbation import Perturbation
from .usv import USVControllerGains, USVParams

__all__ = ["RunSpec"]


@dataclass(frozen=True)
class RunSpec:
    """One closed loop of a study; ``None`` fields take the scenario's value.

    Attributes
    ----------
    seed : int
        Seed of the ``uniform`` disturbance.
    disturbance_scale : float or None
        Multiplies every disturbance channel.
    plant : FJMParams or USVParams or tuple of float or None
        Parameters the plant simulates (a model error when they differ from the
        controller's); for a class-(1) scenario its true constants, in the order of
        ``system.constants``.
    observer_model : FJMParams or None
        Model the FJM observer uses (f1, f2, g of Eqs. 22-24).
    controller_model : FJMParams or USVParams or None
        Model the controller uses (f̂, g, the feed-forward reference; Eqs. 43, 55-61).
    observer : ObserverGains or None
    controller : FJMControllerGains or USVControllerGains or None
    perturbation : Perturbation or None
        Measurement and effort noise, effort delay, a push (extension, not in the paper:
        :mod:`ums_control.core.perturbation`); None perturbs nothing.
    """

    seed: int = 0
    disturbance_scale: float | None = None
    plant: FJMParams | USVParams | tuple[float, ...] | None = None
    observer_model: FJMParams | None = None
    controller_model: FJMParams | USVParams | None = None
    observer: ObserverGains | None = None
    controller: FJMControllerGains | USVControllerGains | None = None
    perturbation: Perturbation | None = None
