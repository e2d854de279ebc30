"""Scenario dataclasses: everything one closed-loop run needs (docs/design.md §6).

Built and validated from the ROS 2 parameter files by :mod:`ums_control.config`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from .commanded import ReferenceSettings
from .controllers import FJMControllerGains
from .fjm import FJMParams
from .observers import ObserverGains
from .usv import LinePath, USVControllerGains, USVParams
from .usv_path import PathSettings

Model = Literal["fjm", "usv"]


@dataclass(frozen=True)
class RunSettings:
    """Discretisation and disturbance of a run (docs/design.md §3).

    Attributes
    ----------
    dt : float
        Sample period [s] (1 ms by default).
    duration : float
        Simulated time T [s].
    disturbance : {"none", "nominal", "uniform", "replay"}
    disturbance_scale : float
        Multiplies every channel.
    seed : int
        Seed of the ``uniform`` generator.
    """

    dt: float = 0.001
    duration: float = 30.0
    disturbance: str = "none"
    disturbance_scale: float = 1.0
    seed: int = 0

    @property
    def steps(self) -> int:
        """Number of plant steps N = round(T/dt); samples are k = 0..N."""
        return int(round(self.duration / self.dt))


PlantEngine = Literal["builtin", "mujoco"]
PLANT_ENGINES: tuple[str, ...] = ("builtin", "mujoco")


@dataclass(frozen=True)
class FJMScenario:
    """FJM plant, observer, controller and initial conditions.

    ``engine`` integrates the plant: ``builtin`` (our RK4 of Eq. 48,
    :class:`~ums_control.core.plants.FJMPlant`) or ``mujoco`` (MuJoCo's RK4 of the
    shipped MJCF model, :mod:`ums_control.core.mujoco_fjm`). ``reference`` says where the
    link reference comes from (the paper's sinusoid by default; docs/design.md §1.4).
    """

    name: str = "fjm"
    params: FJMParams = field(default_factory=FJMParams)
    observer: ObserverGains = field(default_factory=ObserverGains)
    controller: FJMControllerGains = field(default_factory=FJMControllerGains)
    initial_state: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    initial_estimate: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    run: RunSettings = field(default_factory=RunSettings)
    model: Model = "fjm"
    engine: PlantEngine = "builtin"
    reference: ReferenceSettings = field(default_factory=ReferenceSettings)


@dataclass(frozen=True)
class USVScenario:
    """USV plant, controller (full state, no observer) and initial conditions."""

    name: str = "usv"
    params: USVParams = field(default_factory=USVParams)
    controller: USVControllerGains = field(default_factory=USVControllerGains)
    initial_state: tuple[float, ...] = (2.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    path: LinePath = field(default_factory=LinePath)
    run: RunSettings = field(default_factory=lambda: RunSettings(duration=100.0))
    model: Model = "usv"
    path_reference: PathSettings = field(default_factory=PathSettings)
    """``paper``: follow ``path``; ``path``: the commanded waypoints (docs/design.md §1.4)."""


Scenario = FJMScenario | USVScenario
