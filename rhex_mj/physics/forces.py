"""The forces MuJoCo does not make itself: thrust, rotor reaction torque, ground resistance, drag.

Thesis chapter 3 (eq. 6-7 and 23). Each force is one small pure function (tested against its
formula); ``ForceModel`` applies them all, every step, through one mechanism: MuJoCo's
passive-force callback (``mjcb_passive``), which adds them to ``qfrc_passive``. Callbacks are
global to a process, so
``installed()`` sets it for the duration of a ``with`` block and restores whatever was there
before, on exit and on exceptions; and the callback only acts on the model it was made for
(any other model stepped meanwhile is passed on to the previous callback untouched).

Where we follow the thesis and where not:
- ground resistance R(v) = sign(v) 0.15 v^2 + 0.15 v along world x, only while some robot geom
  touches the world (the ground phase); the thesis has no resistance in the air;
- vertical drag 1/2 rho C_d A v_z|v_z| on the body, always (eq. 23); no drag along x in flight,
  as in the thesis;
- thrust along each thruster site's +z, at the site; reaction torque about the same axis,
  proportional to thrust (tau_rated / T_rated per newton), opposite to the rotor's spin.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from rhex_mj.errors import ModelError
from rhex_mj.physics.model import RobotIndex

GRAVITY_MPS2 = 9.81
KGF_N = 9.81  # the thesis converts kgf with g = 9.81

AIR_DENSITY_KGPM3 = 1.225
PLATE_DRAG_COEFFICIENT = 2.17  # flat plate normal to the flow (Munson), thesis eq. 23
BODY_PLANFORM_M2 = 0.25 * 0.12  # the body's top area, the plate the vertical flow sees

RESISTANCE_QUADRATIC_NS2PM2 = 0.15  # thesis eq. 6-7
RESISTANCE_LINEAR_NSPM = 0.15


def ground_resistance_n(v_mps: float, quadratic: float = RESISTANCE_QUADRATIC_NS2PM2,
                        linear: float = RESISTANCE_LINEAR_NSPM) -> float:
    """R(v) = sign(v) a v^2 + b v: the resistance's magnitude, signed like v (it acts as -R)."""
    return quadratic * v_mps * abs(v_mps) + linear * v_mps


def vertical_drag_n(vz_mps: float, rho: float = AIR_DENSITY_KGPM3,
                    cd: float = PLATE_DRAG_COEFFICIENT, area_m2: float = BODY_PLANFORM_M2) -> float:
    """F = -sign(v_z) 1/2 rho v_z^2 C_d A: the force on the body, opposing vertical motion."""
    return -0.5 * rho * cd * area_m2 * vz_mps * abs(vz_mps)


def reaction_torque_nm(thrust_n: float, torque_per_newton_m: float) -> float:
    """The body's torque about the thrust axis: proportional to thrust (tau_rated / T_rated)."""
    return torque_per_newton_m * thrust_n


def terminal_speed_mps(mass_kg: float, rho: float = AIR_DENSITY_KGPM3,
                       cd: float = PLATE_DRAG_COEFFICIENT, area_m2: float = BODY_PLANFORM_M2,
                       g: float = GRAVITY_MPS2) -> float:
    """Speed at which drag balances weight: sqrt(2 m g / (rho C_d A))."""
    return math.sqrt(2.0 * mass_kg * g / (rho * cd * area_m2))


@dataclass(frozen=True)
class Thruster:
    """One thrust source at a site: a rotor, a tandem rotor, or a contra-rotating pair as a unit.

    ``reaction_nm_per_n`` is the torque on the body about the site's +z per newton of thrust:
    -tau_rated/T_rated for a rotor spinning about +z, 0 for a matched contra-rotating pair.
    """

    site: str
    max_thrust_n: float
    reaction_nm_per_n: float = 0.0
    name: str = ""

    def __post_init__(self) -> None:
        if not (self.max_thrust_n >= 0 and math.isfinite(self.max_thrust_n)):
            raise ModelError(f"thruster {self.name or self.site!r}: max thrust must be >= 0 N")


@dataclass
class AirAndGround:
    """Coefficients of the environment forces (defaults: the thesis's)."""

    rho: float = AIR_DENSITY_KGPM3
    cd: float = PLATE_DRAG_COEFFICIENT
    area_m2: float = BODY_PLANFORM_M2
    resistance_quadratic: float = RESISTANCE_QUADRATIC_NS2PM2
    resistance_linear: float = RESISTANCE_LINEAR_NSPM

    @property
    def drag_coefficient(self) -> float:
        """k in F = -k v|v|."""
        return 0.5 * self.rho * self.cd * self.area_m2


@dataclass
class ForceModel:
    """All added forces for one compiled model; call it as MuJoCo's passive callback.

    ``throttle[i]`` (0..1) is thruster i's input: ``Simulation.apply`` sets it from the
    controllers' commands. Read back ``thrust_n``, ``drag_n``, ``resistance_n`` and
    ``ground_contact`` for logging; values are those of the last step. ``on_contact_begin``, if
    set, is called as ``(model, data)`` in the step in which contact begins after a step with
    none (``physics.touchdown``).
    """

    model: mujoco.MjModel
    thrusters: Sequence[Thruster] = ()
    env: AirAndGround = field(default_factory=AirAndGround)

    def __post_init__(self) -> None:
        m = self.model
        self.index = RobotIndex.of(m)
        self._site_ids = []
        for t in self.thrusters:
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, t.site)
            if sid < 0:
                raise ModelError(f"thruster site {t.site!r} is not in the model")
            self._site_ids.append(sid)
        self._site_body = [int(m.site_bodyid[s]) for s in self._site_ids]
        # A thruster at the torso's origin, along its z (single and coaxial units): its
        # generalized force is T z_x, T z_z on the root's slides (world x and z) and k T on its
        # yaw hinge (about the body z): three adds instead of a Jacobian; any other placement
        # goes through mj_applyFT.
        idx = self.index
        root_ok = (_near(m.jnt_axis[m.dof_jntid[idx.dof_x]], [1, 0, 0])
                   and _near(m.jnt_axis[m.dof_jntid[idx.dof_z]], [0, 0, 1])
                   and _near(m.jnt_axis[m.dof_jntid[idx.dof_pitch]], [0, -1, 0])
                   and _near(m.jnt_axis[m.dof_jntid[idx.dof_yaw]], [0, 0, 1])
                   and _near(m.jnt_pos[m.dof_jntid[idx.dof_pitch]], 0)
                   and _near(m.jnt_pos[m.dof_jntid[idx.dof_yaw]], 0)
                   and _near(m.body_quat[idx.torso], [1, 0, 0, 0])
                   and int(m.body_parentid[idx.torso]) == 0)
        self._at_origin = [root_ok and b == idx.torso and _near(m.site_pos[s], 0)
                           and _near(m.site_quat[s], [1, 0, 0, 0])
                           for s, b in zip(self._site_ids, self._site_body)]
        self._max = [t.max_thrust_n for t in self.thrusters]
        self._reaction = [t.reaction_nm_per_n for t in self.thrusters]
        self.throttle = np.zeros(len(self.thrusters))
        self._force = np.zeros(3)
        self._torque = np.zeros(3)
        self._k_drag = self.env.drag_coefficient
        self._res_quadratic = self.env.resistance_quadratic
        self._res_linear = self.env.resistance_linear
        self._dof_x, self._dof_z = self.index.dof_x, self.index.dof_z
        self._dof_pitch, self._dof_yaw = self.index.dof_pitch, self.index.dof_yaw
        self._n_thrusters = len(self.thrusters)
        self._data: mujoco.MjData | None = None
        self._previous = None
        self.thrust_n = 0.0
        self.drag_n = 0.0
        self.resistance_n = 0.0
        self.ground_contact = False
        self.on_contact_begin: Callable[[mujoco.MjModel, mujoco.MjData], None] | None = None

    def set_thrust_scale(self, scale: float) -> None:
        """Every thruster's full-throttle thrust = its rating x ``scale`` (a thrust scatter or a
        worn fan; the reaction torque follows, being proportional to thrust)."""
        if not (scale >= 0 and math.isfinite(scale)):
            raise ModelError(f"thrust scale must be >= 0, got {scale}")
        self._max = [t.max_thrust_n * scale for t in self.thrusters]

    @property
    def max_thrust_n(self) -> float:
        """The sum of every thruster's full-throttle thrust (after any ``set_thrust_scale``)."""
        return float(sum(self._max))

    def thrusts_n(self) -> np.ndarray:
        """Each thruster's thrust at the current throttle (throttle clipped to 0..1)."""
        return np.clip(self.throttle, 0.0, 1.0) * np.asarray(self._max)

    def bind(self, d: mujoco.MjData) -> None:
        """Attach to the data stepped with this model (views cached for a tight callback).

        The callback reads and writes through flat memoryviews: indexing one gives a Python
        float, and float arithmetic is several times cheaper than numpy scalars' (the same IEEE
        operations, so the same numbers). What it needs is packed in one tuple, unpacked in one
        go at each call."""
        self._data = d
        self._qfrc_array = d.qfrc_passive  # for mj_applyFT
        self._site_xpos = d.site_xpos
        # per thruster: its index, where its site's z axis sits in xmat (row-major 3x3: column
        # 2), its reaction per newton, whether it acts at the body's origin, its site
        thrusters = tuple((i, 9 * sid + 2, 9 * sid + 5, 9 * sid + 8, self._reaction[i],
                           self._at_origin[i], sid) for i, sid in enumerate(self._site_ids))
        xmat = memoryview(d.site_xmat).cast("B").cast("d") if self._site_ids else None
        self._hot = (memoryview(d.qvel), memoryview(d.qfrc_passive), xmat, self._dof_x,
                     self._dof_z, self._dof_pitch, self._dof_yaw, self._k_drag,
                     self._res_quadratic, self._res_linear, thrusters)
        self._bind_throttle()

    def _bind_throttle(self) -> None:
        self._throttle_array = self.throttle
        self._throttle = memoryview(self.throttle)

    def __call__(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        # Runs every step: plain scalar code on cached memoryviews and ints, no numpy scalars.
        if m is not self.model:  # another model stepped in this process: not ours to touch
            if self._previous is not None:
                self._previous(m, d)
            return
        if d is not self._data:
            self.bind(d)
        qvel, qfrc, xmat, dx, dz, dpitch, dyaw, k_drag, r_quad, r_lin, thrusters = self._hot
        vz = qvel[dz]
        drag = -k_drag * vz * abs(vz)
        qfrc[dz] += drag
        self.drag_n = drag
        if d.ncon > 0:
            if not self.ground_contact and self.on_contact_begin is not None:
                self.on_contact_begin(m, d)
            self.ground_contact = True
            vx = qvel[dx]
            r = r_quad * vx * abs(vx) + r_lin * vx
            qfrc[dx] -= r
            self.resistance_n = r
        else:
            self.ground_contact = False
            self.resistance_n = 0.0
        if not thrusters:
            self.thrust_n = 0.0
            return
        if self.throttle is not self._throttle_array:  # the array was replaced: view the new one
            self._bind_throttle()
        throttle, full = self._throttle, self._max
        total = 0.0
        for i, jx, jy, jz, reaction, at_origin, sid in thrusters:
            u = throttle[i]
            if u <= 0.0:
                continue
            thrust = (u if u < 1.0 else 1.0) * full[i]
            total += thrust
            k = reaction * thrust
            ax, ay, az = xmat[jx], xmat[jy], xmat[jz]  # the site's z axis, world frame
            if at_origin:
                qfrc[dx] += thrust * ax
                qfrc[dz] += thrust * az
                qfrc[dpitch] -= k * ay  # the torque's part about the pitch axis, -y
                qfrc[dyaw] += k
                continue
            f, tq = self._force, self._torque
            f[0], f[1], f[2] = thrust * ax, thrust * ay, thrust * az
            tq[0], tq[1], tq[2] = k * ax, k * ay, k * az
            mujoco.mj_applyFT(m, d, f, tq, self._site_xpos[sid], self._site_body[i], self._qfrc_array)
        self.thrust_n = total


def _near(values, target) -> bool:
    """``np.allclose`` (|a - b| <= 1e-8 + 1e-5 |b|) for a few numbers, without its overhead."""
    a = np.ravel(values).tolist()
    b = np.ravel(target).tolist()
    b = b * len(a) if len(b) == 1 else b
    return len(a) == len(b) and all(abs(x - y) <= 1e-8 + 1e-5 * abs(y) for x, y in zip(a, b))


class installed:
    """Install ``forces`` as the process's passive callback for a ``with`` block, then restore
    whatever was there before (on exit and on exceptions). A class rather than a generator:
    it is entered at every ``Simulation.advance``, and this costs less."""

    __slots__ = ("forces", "previous")

    def __init__(self, forces: ForceModel):
        self.forces = forces
        self.previous = None

    def __enter__(self) -> ForceModel:
        self.previous = mujoco.get_mjcb_passive()
        self.forces._previous = self.previous
        mujoco.set_mjcb_passive(self.forces)
        return self.forces

    def __exit__(self, *exc) -> None:
        mujoco.set_mjcb_passive(self.previous)
        self.forces._previous = None
