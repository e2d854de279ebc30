"""The extended PBSMO: the observer of Eqs. 4 / 22-24 plus the lumped disturbances d̂1, d̂2.

Extension (not in the paper; docs/design.md §1.6). With ``disturbance_gain`` ℓ = (ℓ1, ℓ2)
≠ 0 the observer carries two more states, estimates of the lumped disturbances of Eq. 1
(the accelerations d1, d2 that the nominal model misses: the disturbance torques over J
and I, and the model error f_true − f_nominal along the motion), in the manner of Han's
extended state observer:

- x̂̇2 = (§1.2's right-hand side) + d̂1, x̂̇4 = (§1.2's right-hand side) + d̂2;
- d̂̇1 = ℓ1·x̃1, d̂̇2 = ℓ2·x̃3 (integrators of the measured output errors).

Linearised, each channel's error (x̃1, x̃2, d̃1) has the characteristic polynomial
s³ + η1 s² + η2 s + ℓ1 (and s³ + η3 s² + η4 s + ℓ2 for the link): Hurwitz iff
η1·η2 > ℓ1 (η3·η4 > ℓ2), a triple pole at −ω for η1 = 3ω, η2 = 3ω², ℓ1 = ω³.

The estimates leave the observer as torques, d̂_m = J·d̂1 and d̂_l = I·d̂2 [N·m] with the
nominal J, I (:func:`disturbance_torques`): the effort field of ``joint_states/estimate``
carries them to the controller node, and the offline run passes the very same numbers, so a
lock-step run still equals the offline run bit for bit. Discretisation: explicit Euler
together with x̂ (docs/design.md §3, step 3).
"""

from __future__ import annotations

from ._ops import Real
from .controllers import FJMControllerGains
from .fjm import FJMParams
from .observers import Estimate, ObserverGains, observer_rhs

__all__ = [
    "DISTURBANCE_LABEL",
    "DisturbanceEstimate",
    "check_compensation",
    "disturbance_accelerations",
    "disturbance_torques",
    "dob_observer_step",
    "extended_euler_step",
]

DISTURBANCE_LABEL = "disturbance observer, extension (not in the paper)"
"""How reports, figures and files name a run with the extension on (issue 24, item 4)."""

DisturbanceEstimate = tuple[Real, Real]
"""(d̂1, d̂2) [rad/s²], or their torques (d̂_m, d̂_l) [N·m]."""


def dob_observer_step(
    xh: Estimate,
    dh: DisturbanceEstimate,
    y1: Real,
    y3: Real,
    u: Real,
    t: float,
    dt: float,
    gains: ObserverGains,
    p: FJMParams,
) -> tuple[Estimate, DisturbanceEstimate]:
    """One explicit-Euler step of the extended observer (module docstring).

    Parameters
    ----------
    xh : tuple of 4
        x̂_k.
    dh : tuple of 2
        (d̂1, d̂2)_k [rad/s²].
    y1, y3 : float or ndarray
        Measured motor and link angles [rad].
    u : float or ndarray
        Effort applied over the sample [N·m].
    t, dt : float
        Sample time and step [s].
    gains : ObserverGains
        The observer's gains with ``disturbance_gain`` ℓ [1/s³].
    p : FJMParams
        The observer's (nominal) model.

    Returns
    -------
    tuple
        (x̂_{k+1}, (d̂1, d̂2)_{k+1}).
    """
    return extended_euler_step(observer_rhs(xh, y1, y3, u, t, gains, p), xh, dh, y1, y3, dt, gains)


def extended_euler_step(
    f: Estimate,
    xh: Estimate,
    dh: DisturbanceEstimate,
    y1: Real,
    y3: Real,
    dt: float,
    gains: ObserverGains,
) -> tuple[Estimate, DisturbanceEstimate]:
    """The Euler step of the extended observer given the paper's right-hand side ``f``
    (Eqs. 22-24, of the FJM or of a class-(1) model): d̂ enters ẋ̂2, ẋ̂4, and
    d̂' = ℓ·(output error) (docs/design.md §1.6, §9.2)."""
    l1, l2 = gains.disturbance_gain
    d1, d2 = dh
    xh_next = (
        xh[0] + dt * f[0],
        xh[1] + dt * (f[1] + d1),
        xh[2] + dt * f[2],
        xh[3] + dt * (f[3] + d2),
    )
    return xh_next, (d1 + dt * (l1 * (y1 - xh[0])), d2 + dt * (l2 * (y3 - xh[2])))


def disturbance_torques(dh: DisturbanceEstimate, p: FJMParams) -> DisturbanceEstimate:
    """(d̂_m, d̂_l) = (J·d̂1, I·d̂2) [N·m], with the observer's nominal J, I."""
    return (p.J * dh[0], p.I * dh[1])


def disturbance_accelerations(dt_: DisturbanceEstimate, p: FJMParams) -> DisturbanceEstimate:
    """(d̂1, d̂2) = (d̂_m/J, d̂_l/I) [rad/s²] for the controller, with its nominal J, I."""
    return (dt_[0] / p.J, dt_[1] / p.I)


def check_compensation(observer: ObserverGains, controller: FJMControllerGains) -> None:
    """Fail closed: compensation needs the observer's estimates.

    Raises
    ------
    ValueError
        ``controller.disturbance_compensation`` with ``observer.disturbance_gain`` = 0
        (one line; the nodes refuse such an estimate instead, it carries no effort).
    """
    if controller.disturbance_compensation and not observer.disturbance:
        raise ValueError(
            "controller.disturbance_compensation: true needs the disturbance observer "
            "(observer.disturbance_gain > 0; extension, not in the paper, docs/design.md §1.6)"
        )
