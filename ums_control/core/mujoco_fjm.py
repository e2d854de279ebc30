"""The FJM integrated by MuJoCo, a physics engine we did not write (docs/design.md §1, §3).

A second plant engine, an independent check of our own :class:`FJMPlant`: the
shipped MJCF model ``resource/mjcf/fjm.xml`` (installed as
``share/ums_control/mjcf/fjm.xml``) is two hinges about the world y axis coupled by
a spring, which is Eq. 48:

    J q̈_m + B_m q̇_m + K (q_m − q_l) = u + d_m
    I q̈_l + K (q_l − q_m) + m g L sin q_l = d_l

How the scenario's parameters reach the model: the file gives the structure (joints,
tendon, actuator, viewing geoms); the numbers are set on the loaded ``MjModel`` fields
(not by generating MJCF), so ``ros2 param set`` of a model parameter applies at once:

===========  ================================================================
J            ``dof_armature`` of hinge ``motor`` (rotor body inertia set to 0)
B_m          ``dof_damping`` of hinge ``motor``
K            ``tendon_stiffness`` of the fixed tendon ``spring`` (q_m − q_l),
             rest length 0
m, L         ``body_mass`` of body ``link``, its centre of mass at
             ``body_ipos`` = (0, 0, −L) (q_l = 0 hangs down)
I            the link's inertia about the hinge m L² + I_c: ``body_inertia`` of
             ``link`` about the axis is I_c = I − m L² (parallel-axis theorem),
             so I ≥ m L² is required (Table 1: I = m L² = 2 kg m², I_c = 0)
g            ``opt.gravity`` = (0, 0, −g)
===========  ================================================================

Integration: MuJoCo's own classical RK4 (``mjINT_RK4``) with ``opt.timestep`` = dt;
the torque u is the actuator ``u``'s control, held over the step (zero-order hold);
the disturbance torques (d_m, d_l) enter ``qfrc_applied`` from MuJoCo's control
callback, which MuJoCo calls at every RK4 stage with that stage's time, so they are
functions of t inside the integrator as docs/design.md §1 requires. The callback is global to
the ``mujoco`` module: it is installed for the duration of one ``mj_step`` only, so
run one MuJoCo plant per thread.

``mujoco`` (the optional extra ``ums_control[mujoco]``) is imported only when a
plant is built; this module imports neither it nor rclpy at import time.
"""

from __future__ import annotations

import importlib
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

from .disturbances import Disturbance, NoDisturbance
from .fjm import FJMParams
from .integrators import State
from .plants import FJMPlant

MJCF_FILE = "fjm.xml"
MAX_VALUE = 1e10
"""MuJoCo's ``mjMAXVAL``: larger controls, positions, velocities count as diverged."""
INSTALL_HINT = "pip install 'ums_control[mujoco]'"


class MuJoCoUnavailableError(ValueError):
    """The MuJoCo engine was selected but the ``mujoco`` package cannot be imported.

    A configuration error (a :class:`ValueError`): the message says what to install.
    """


def import_mujoco() -> ModuleType:
    """The ``mujoco`` module.

    Raises
    ------
    MuJoCoUnavailableError
        ``mujoco`` is not installed (or fails to import).
    """
    try:
        mujoco = importlib.import_module("mujoco")
    except ImportError as exc:
        raise MuJoCoUnavailableError(
            f"plant engine 'mujoco' needs the mujoco package ({_one_line(exc)}): {INSTALL_HINT}"
        ) from None
    return mujoco


def mjcf_dirs() -> list[Path]:
    """Where the shipped MJCF model is looked up, in order.

    The share directory of every prefix in ``$AMENT_PREFIX_PATH`` (colcon),
    ``<sys.prefix>/share/ums_control/mjcf`` (pip), the source tree's ``resource/mjcf``.
    """
    dirs = [
        Path(prefix) / "share" / "ums_control" / "mjcf"
        for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep))
    ]
    dirs.append(Path(sys.prefix) / "share" / "ums_control" / "mjcf")
    dirs.append(Path(__file__).resolve().parents[2] / "resource" / "mjcf")
    return dirs


def mjcf_path(name: str = MJCF_FILE) -> Path:
    """The shipped MJCF model ``name`` (first match of :func:`mjcf_dirs`).

    Raises
    ------
    FileNotFoundError
        Not found (the message lists where it looked).
    """
    for d in mjcf_dirs():
        if (d / name).is_file():
            return d / name
    looked = ", ".join(str(d) for d in mjcf_dirs())
    raise FileNotFoundError(f"MJCF model {name} not found (looked in {looked})")


def link_inertia_makeup(p: FJMParams) -> float:
    """I_c = I − m L² [kg·m²], the link's inertia about its centre of mass.

    Raises
    ------
    ValueError
        I < m L²: no link of mass m with its centre of mass at L has that inertia.
    """
    point = p.m * p.L * p.L
    makeup = p.I - point
    if makeup < -1e-12 * max(p.I, point):
        raise ValueError(
            f"the MuJoCo engine needs I >= m L^2 = {point:g} kg m^2 (a link of mass m with its "
            f"centre of mass at L), got I = {p.I:g}"
        )
    return max(makeup, 0.0)


class MuJoCoFJMPlant(FJMPlant):
    """FJM plant whose step is MuJoCo's RK4 of the shipped MJCF model (Eq. 48).

    The interface of :class:`FJMPlant` (``state``, ``measure()``, ``advance(u, k)``,
    assignable ``params`` and ``disturbance``), so the offline simulator and
    plant_node step it unchanged. Single runs only (floats, no batch).

    Parameters
    ----------
    params : FJMParams
        Set on the loaded model (see the module docstring); I ≥ m L².
    disturbance : Disturbance
        Torques (d_m, d_l) [N·m] into ``qfrc_applied`` at every RK4 stage.
    x0 : sequence of 4 floats
        (q_m, q̇_m, q_l, q̇_l) [rad, rad/s].
    dt : float
        Step [s] (``opt.timestep``).
    model_path : path, optional
        An MJCF file with the same names (default :func:`mjcf_path`).

    Raises
    ------
    MuJoCoUnavailableError
        ``mujoco`` is not installed.
    FileNotFoundError
        No MJCF model.
    ValueError
        The model cannot be loaded or lacks the joints ``motor``, ``link``, the body
        ``rotor``, ``link``, the tendon ``spring`` or the actuator ``u``; I < m L²;
        ``x0`` not four finite floats.
    """

    def __init__(
        self,
        params: FJMParams,
        disturbance: Disturbance,
        x0: Sequence[float],
        dt: float,
        model_path: str | Path | None = None,
    ) -> None:
        mj = import_mujoco()
        self._mj = mj
        path = Path(model_path) if model_path is not None else mjcf_path()
        try:
            self.model: Any = mj.MjModel.from_xml_path(str(path))
        except ValueError as exc:
            raise ValueError(f"{path}: MuJoCo cannot load it: {_one_line(exc)}") from None
        self.data: Any = mj.MjData(self.model)
        self.model_path = path
        try:
            motor, link = self.model.joint("motor"), self.model.joint("link")
            self._rotor, self._link = self.model.body("rotor").id, self.model.body("link").id
            self._tendon = self.model.tendon("spring").id
            self._act = self.model.actuator("u").id
        except KeyError as exc:
            raise ValueError(f"{path}: not an FJM model: missing {_one_line(exc)}") from None
        self._qm, self._ql = int(motor.qposadr[0]), int(link.qposadr[0])
        self._vm, self._vl = int(motor.dofadr[0]), int(link.dofadr[0])
        self._k = 0
        self._warnings = self.data.warning.number  # live view of MuJoCo's warning counters
        self.dt = float(dt)
        self.model.opt.timestep = self.dt
        self.model.opt.integrator = mj.mjtIntegrator.mjINT_RK4
        # no contacts; no automatic reset on divergence (it would hide it, and it clears
        # the warning counters): advance() raises instead
        off = mj.mjtDisableBit
        self.model.opt.disableflags = int(off.mjDSBL_CONTACT) | int(off.mjDSBL_AUTORESET)
        if len(x0) != 4 or not all(isinstance(v, float) and math.isfinite(v) for v in x0):
            raise ValueError(f"the MuJoCo plant needs x0 = 4 finite floats, got {list(x0)!r}")
        super().__init__(params, disturbance, x0, dt)

    # ------------------------------------------------------------------ parameters

    @property
    def params(self) -> FJMParams:
        """Eq. 48's parameters; assigning them sets the MjModel fields."""
        return self._params

    @params.setter
    def params(self, p: FJMParams) -> None:
        makeup = link_inertia_makeup(p)
        m, mj = self.model, self._mj
        m.dof_armature[self._vm] = p.J
        m.dof_damping[self._vm] = p.B_m
        m.dof_armature[self._vl] = 0.0
        m.dof_damping[self._vl] = 0.0
        for v in (self._vm, self._vl):
            m.dof_frictionloss[v] = 0.0
        m.jnt_stiffness[:] = 0.0
        m.tendon_stiffness[self._tendon] = p.K
        m.tendon_damping[self._tendon] = 0.0
        m.tendon_lengthspring[self._tendon] = (0.0, 0.0)
        m.body_mass[self._rotor] = 0.0
        m.body_inertia[self._rotor] = (0.0, 0.0, 0.0)
        m.body_mass[self._link] = p.m
        m.body_ipos[self._link] = (0.0, 0.0, -p.L)
        m.body_inertia[self._link] = (makeup, makeup, makeup)
        m.opt.gravity = (0.0, 0.0, -p.g)
        # derived constants (subtree masses, ...) for the new numbers; keeps the state
        d = self.data
        qpos, qvel, time = d.qpos.copy(), d.qvel.copy(), d.time
        mj.mj_setConst(m, d)
        d.qpos[:], d.qvel[:], d.time = qpos, qvel, time
        self._params = p

    @property
    def disturbance(self) -> Disturbance:
        """Torques (d_m, d_l) [N·m], evaluated at every RK4 stage."""
        return self._disturbance

    @disturbance.setter
    def disturbance(self, dist: Disturbance) -> None:
        self._disturbance = dist
        self._value = dist.value
        self._constant_zero = isinstance(dist, NoDisturbance)

    # ------------------------------------------------------------------ state

    @property
    def state(self) -> State:
        """(q_m, q̇_m, q_l, q̇_l) [rad, rad/s] from ``MjData.qpos``, ``qvel``."""
        q, v = self.data.qpos, self.data.qvel
        return (float(q[self._qm]), float(v[self._vm]), float(q[self._ql]), float(v[self._vl]))

    @state.setter
    def state(self, x: State) -> None:
        d = self.data
        d.qpos[self._qm], d.qvel[self._vm] = x[0], x[1]
        d.qpos[self._ql], d.qvel[self._vl] = x[2], x[3]

    # ------------------------------------------------------------------ step

    def _apply_disturbance(self, model: Any, data: Any) -> None:
        d_m, d_l = self._value(data.time, self._k)
        data.qfrc_applied[self._vm] = d_m
        data.qfrc_applied[self._vl] = d_l

    def advance(self, u: Any, k: int) -> None:
        """``mj_step`` from t_k = k·dt to t_{k+1} holding the torque ``u`` [N·m].

        Raises
        ------
        FloatingPointError
            ``u`` is not finite or beyond MuJoCo's limit ``mjMAXVAL`` = 1e10 (MuJoCo
            would apply zero instead); MuJoCo warned of a non-finite or huge (> 1e10)
            state or acceleration; the new state is not finite. The state is then
            undefined: assign ``state`` to go on.
        """
        mj, d = self._mj, self.data
        if not abs(float(u)) <= MAX_VALUE:
            raise FloatingPointError(
                f"MuJoCo: torque {u!r} is not finite or beyond its limit {MAX_VALUE:g} N m"
            )
        d.time = k * self.dt
        d.ctrl[self._act] = u
        self._k = k
        before = self._warnings.tolist()
        warnings: list[str] = []
        control = None if self._constant_zero else self._apply_disturbance
        if control is None:
            d.qfrc_applied[:] = 0.0
        # both callbacks are process-global: installed for this step only, then restored
        old_control, old_warning = mj.get_mjcb_control(), mj.get_mju_user_warning()
        mj.set_mjcb_control(control)
        mj.set_mju_user_warning(warnings.append)  # not to stdout and MUJOCO_LOG.TXT
        try:
            mj.mj_step(self.model, d)
        finally:
            mj.set_mjcb_control(old_control)
            mj.set_mju_user_warning(old_warning)
        if (
            self._warnings.tolist() != before
            or warnings
            or not all(math.isfinite(v) for v in self.state)
        ):
            said = f": {' '.join(' '.join(warnings).split())}" if warnings else ""
            raise FloatingPointError(
                f"MuJoCo: the FJM state diverged at t = {k * self.dt:g} s (torque {u!r}){said}"
            )


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def open_loop_difference(
    params: FJMParams,
    disturbance: Disturbance,
    *,
    duration: float = 5.0,
    dt: float = 0.001,
    x0: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
) -> float:
    """max over k and states of |x_k(MuJoCo) − x_k(our RK4)| under u = 2 + 5 sin 1.3t.

    Both plants start at ``x0`` and are stepped with the same zero-order-hold torque
    u_k = 2 + 5 sin(1.3 t_k) N·m and the same ``disturbance`` for N = duration/dt
    steps [rad, rad/s].
    """
    x = [float(v) for v in x0]
    ours = FJMPlant(params, disturbance, x, dt)
    theirs = MuJoCoFJMPlant(params, disturbance, x, dt)
    worst = 0.0
    for k in range(int(round(duration / dt))):
        u = 2.0 + 5.0 * math.sin(1.3 * k * dt)
        ours.advance(u, k)
        theirs.advance(u, k)
        worst = max(worst, *(abs(float(a) - float(b)) for a, b in zip(ours.state, theirs.state)))
    return worst


OTHER_PARAMS = FJMParams(L=0.7, I=1.3, m=1.5, K=25.0, B_m=0.2, J=0.3, g=9.6)
"""Non-default parameters with I > m L² (I_c = 0.565 kg·m²), for the agreement checks."""
OTHER_X0 = (0.3, -0.5, -0.2, 0.4)
