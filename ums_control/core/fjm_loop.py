"""The FJM's :class:`~ums_control.core.joint_loop.JointLoop`: what its nodes run.

The very objects of the offline FJM run (:func:`~ums_control.core.fjm_run.run_fjm`):
the plant of the scenario's engine (:func:`~ums_control.core.steppers.make_fjm_plant`),
:class:`~ums_control.core.steppers.FJMObserver` and
:class:`~ums_control.core.integral.FJMController` (``fjm_control`` with the integral
surface's state, when that extension is on).
"""

from __future__ import annotations

from ._ops import Real
from .commanded import fjm_desired
from .controllers import FJMControlOutput
from .disturbances import Disturbance, NominalFJM, make_disturbance
from .integral import FJMController
from .joint_loop import JointController, JointObserver, JointPlant, retune
from .plants import FJMPlant
from .references import Derivatives
from .scenario import FJMScenario
from .steppers import FJMObserver, make_fjm_plant

__all__ = ["FJM_JOINT_NAMES", "FJMLoop", "FJMLoopController"]

FJM_JOINT_NAMES = ("motor", "link")
"""The FJM's joints on ``joint_states`` (``interface.JOINT_NAMES``)."""


class FJMLoopController(FJMController):
    """:class:`~ums_control.core.integral.FJMController` of an :class:`FJMScenario`, taking
    a commanded reference's derivatives as the node receives them."""

    def __init__(self, scenario: FJMScenario, dt: float) -> None:
        super().__init__(scenario.controller, scenario.params, dt)
        self.reference_kind = scenario.controller.reference

    def control(  # type: ignore[override]
        self,
        xh: tuple[Real, Real, Real, Real],
        t: Real,
        reference: Derivatives | None = None,
        d_hat: tuple[Real, Real] | None = None,
        interval: float | None = None,
    ) -> FJMControlOutput:
        """:func:`~ums_control.core.controllers.fjm_control` (with z, if on).

        ``reference``: x3d and four derivatives of a commanded reference at ``t``
        (:class:`~ums_control.core.commanded.CommandedReference`), fed forward by
        :func:`~ums_control.core.commanded.fjm_desired`; None: the paper's.
        ``d_hat``: the extended observer's (d̂_m, d̂_l) [N·m] (extension,
        docs/design.md §1.6), as the estimate's effort carries them.
        ``interval``: the measured time since the previous sample [s] (None: ``dt``).
        """
        if reference is None:
            return super().control(xh, t, d_hat=d_hat, interval=interval)
        desired = fjm_desired(reference, self.params, self.reference_kind)
        return super().control(xh, t, desired, d_hat, interval)


class FJMLoop:
    """Plant, observer and controller of an :class:`FJMScenario` (Eq. 48)."""

    def __init__(self, scenario: FJMScenario) -> None:
        self.scenario = scenario

    @property
    def joint_names(self) -> tuple[str, str]:
        """``(motor, link)``."""
        return FJM_JOINT_NAMES

    @property
    def engine(self) -> str:
        """``builtin`` or ``mujoco``."""
        return self.scenario.engine

    def disturbance(self) -> Disturbance:
        """``make_disturbance`` with the FJM's nominal torques (as ``run_fjm``)."""
        run = self.scenario.run
        return make_disturbance(
            run.disturbance,
            2,
            nominal=NominalFJM,
            system="Flexible-joint manipulator",
            scale=run.disturbance_scale,
            seed=run.seed,
        )

    def plant(self, disturbance: Disturbance, dt: float) -> FJMPlant:
        """:func:`make_fjm_plant` of the scenario's engine at x(0)."""
        scn = self.scenario
        x0 = [float(v) for v in scn.initial_state]
        return make_fjm_plant(scn.engine, scn.params, disturbance, x0, dt)

    def observer(self, dt: float) -> FJMObserver:
        """:class:`FJMObserver` at x̂(0)."""
        scn = self.scenario
        return FJMObserver(scn.observer, scn.params, [float(v) for v in scn.initial_estimate], dt)

    def controller(self, dt: float, previous: JointController | None = None) -> FJMLoopController:
        """:class:`FJMLoopController` of the scenario's gains, z from ``previous`` (or 0)."""
        ctl = FJMLoopController(self.scenario, dt)
        if previous is not None:
            ctl.z = previous.z
            ctl.d_prev = getattr(previous, "d_prev", None)  # d̂_l of the last sample (§1.6)
            ctl.d_rate = getattr(previous, "d_rate", 0.0)
        return ctl

    def retune_plant(self, plant: JointPlant) -> None:
        """New model parameters for the plant (one this loop built)."""
        retune(plant, FJMPlant, params=self.scenario.params)

    def retune_observer(self, observer: JointObserver) -> None:
        """New gains and model parameters for the observer (one this loop built)."""
        retune(observer, FJMObserver, gains=self.scenario.observer, params=self.scenario.params)
