"""The forces MuJoCo does not make itself: thrust, rotor reaction torque, ground resistance, drag.

Thesis chapter 3 (eq. 6-7 and 23). Each force is one small pure function (tested against its
formula); ``ForceModel`` applies them all, every step, through one mechanism: MuJoCo's
passive-force callback (``mjcb_passive``), which adds them to ``qfrc_passive``. Callbacks are
global to a process, so ``installed()`` sets it for the duration of a ``with`` block and
restores whatever was there before, on exit and on exceptions; and the callback only acts on
the model it was made for (any other model stepped meanwhile is passed on to the previous
callback untouched).

The callback runs in every physics step, so what MuJoCo calls is a plain function made for
the ``MjData`` being stepped (``ForceModel.bind``): a closure over memoryviews, indices and
coefficients, with no loop for the usual one thruster at the body's centre. Calling into
Python costs about 0.6 us a step whatever the callback does; the forces themselves cost
about as much again.

Where we follow the thesis and where not:
- ground resistance R(v) = sign(v) 0.15 v^2 + 0.15 v along world x, only while some robot geom
  touches the world (the ground phase); the thesis has no resistance in the air;
- vertical drag 1/2 rho C_d A v_z|v_z| on the body, always (eq. 23); no drag along x in flight,
  as in the thesis;
- thrust along each thruster site's +z, at the site; reaction torque about the same axis,
  proportional to thrust (tau_rated / T_rated per newton), opposite to the rotor's spin;
- a contra-rotating pair (``yaw_pairs[i] = k > 0``, k = tau_rated / T_rated of each rotor) can
  split its thrust between its two rotors, ``yaw_split[i] = s`` in [-1, 1], the same law as
  the 3D robot's (``physics.forces3d``): upper rotor u (1 + s) T/2, lower u (1 - s) T/2, each
  capped at its full T/2; thrust T_upper + T_lower (a split costs thrust only where a rotor
  reaches its cap), and a yaw torque k (T_upper - T_lower) about the thrust axis, added to the
  reaction torque. With s = 0 (the default, and whenever nothing commands a split: the pond,
  the wall, the ground) the step does exactly what it did without the pair.

Once ``meter_hips`` is on, the callback also sums the hips' positive shaft work at every step
(``physics.hipwork``: what the battery pays for walking, issue 12).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from rhex_mj.errors import ModelError
from rhex_mj.physics.hipwork import HipWork, metered, positive_power_w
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
    """All added forces for one compiled model; MuJoCo's passive callback (``installed``
    hands it ``passive_callback()``; calling the object directly does the same).

    ``throttle[i]`` (0..1) is thruster i's input: ``Simulation.apply`` sets it from the
    controllers' commands. Read back ``thrust_n``, ``drag_n``, ``resistance_n`` and
    ``ground_contact`` for logging; values are those of the last step. ``on_contact_begin``, if
    set, is called as ``(model, data)`` in the step in which contact begins after a step with
    none (``physics.touchdown``).
    """

    model: mujoco.MjModel
    thrusters: Sequence[Thruster] = ()
    env: AirAndGround = field(default_factory=AirAndGround)
    yaw_pairs: Sequence[float] = ()
    """Per thruster: k (N m per N of rotor-thrust difference) of a contra-rotating pair that
    can split (module docstring), 0 for one that cannot; empty: none can."""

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
        # Which thrusters sit at the torso's origin, along its z, on a planar root whose
        # axes are the world's (``_step_function`` applies those without a Jacobian).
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
        pairs = [float(k) for k in self.yaw_pairs] or [0.0] * len(self.thrusters)
        if len(pairs) != len(self.thrusters) or not all(k >= 0 and math.isfinite(k)
                                                        for k in pairs):
            raise ModelError(f"yaw_pairs must be one k >= 0 per thruster ({len(self.thrusters)}),"
                             f" got {list(self.yaw_pairs)}")
        self._pairs = pairs
        self.yaw_split = np.zeros(len(self.thrusters))
        self._force = np.zeros(3)
        self._torque = np.zeros(3)
        self._k_drag = self.env.drag_coefficient
        self._res_quadratic = self.env.resistance_quadratic
        self._res_linear = self.env.resistance_linear
        self._dof_x, self._dof_z = self.index.dof_x, self.index.dof_z
        self._dof_pitch, self._dof_yaw = self.index.dof_pitch, self.index.dof_yaw
        self.throttle = np.zeros(len(self.thrusters))
        self._data: mujoco.MjData | None = None
        self._step: Callable[[mujoco.MjModel, mujoco.MjData], None] = self._elsewhere
        self._previous = None
        self.thrust_n = 0.0
        self.drag_n = 0.0
        self.resistance_n = 0.0
        self.ground_contact = False
        self.on_contact_begin: Callable[[mujoco.MjModel, mujoco.MjData], None] | None = None
        self._init_hip_work()

    def _init_hip_work(self) -> None:
        """The hips' work, not metered until ``meter_hips`` (a subclass's ``__post_init__``
        calls this too)."""
        self._meter_hips = False
        self.hip_work = HipWork()
        self._hips = tuple(int(h) for h in self.index.hip_dof)
        self._hip_data: mujoco.MjData | None = None

    @property
    def throttle(self) -> np.ndarray:
        """Each thruster's throttle, 0..1 (written in place by ``Simulation.apply``)."""
        return self._throttle_now

    @throttle.setter
    def throttle(self, value) -> None:
        # a new array: the step function reads it through a fresh view from now on
        self._throttle_now = np.ascontiguousarray(value, dtype=np.float64)
        self._thrust_inputs = (memoryview(self._throttle_now), self._max)

    @property
    def yaw_split(self) -> np.ndarray:
        """Each pair's split between its rotors, -1..1 (written in place by ``Simulation.apply``;
        ignored for a thruster that is not a pair)."""
        return self._yaw_split

    @yaw_split.setter
    def yaw_split(self, value) -> None:
        # a new array: the step function reads it through a fresh view from now on
        self._yaw_split = np.ascontiguousarray(value, dtype=np.float64)
        self._split_view = memoryview(self._yaw_split)

    def set_thrust_scale(self, scale: float) -> None:
        """Every thruster's full-throttle thrust = its rating x ``scale`` (a thrust scatter or a
        worn fan; the reaction torque follows, being proportional to thrust)."""
        if not (scale >= 0 and math.isfinite(scale)):
            raise ModelError(f"thrust scale must be >= 0, got {scale}")
        self._max = [t.max_thrust_n * scale for t in self.thrusters]
        self._thrust_inputs = (memoryview(self._throttle_now), self._max)

    @property
    def max_thrust_n(self) -> float:
        """The sum of every thruster's full-throttle thrust (after any ``set_thrust_scale``)."""
        return float(sum(self._max))

    def thrusts_n(self) -> np.ndarray:
        """Each thruster's thrust at the current throttle (throttle clipped to 0..1)."""
        return np.clip(self.throttle, 0.0, 1.0) * np.asarray(self._max)

    def bind(self, d: mujoco.MjData) -> None:
        """Attach to the data stepped with this model: make the step function for it (with the
        hips' work once ``meter_hips`` is on: inline in the planar step, around any other)."""
        self._data = d
        if d is not self._hip_data:  # other data: its first call only notes the time
            self.hip_work.last_t = math.inf
            self._hip_data = d
            # what ``hip_work_j`` reads (flat views: a Python float per index)
            self._hip_views = (memoryview(d.qfrc_actuator), memoryview(d.qvel),
                               float(self.model.opt.timestep))
        step = self._step_function(d)
        if self._meter_hips and not getattr(step, "meters_hips", False):
            step = metered(step, self.model, d, self.hip_work, self._hips)
        self._step = step

    def meter_hips(self) -> Callable[[], float]:
        """Sum the hips' positive shaft work at every step from now on (``physics.hipwork``);
        returns ``hip_work_j``. A step function already made is made again."""
        if not self._meter_hips:
            self._meter_hips = True
            if self._data is not None:
                self.bind(self._data)  # the same data: the time of its last call is kept
        return self.hip_work_j

    def hip_work_j(self) -> float:
        """The hips' positive shaft work over every step so far, J: the callbacks' sum and the
        last step's term (whose callback is the next step's), by the same operations in the
        same order as that callback will make them."""
        hw, d = self.hip_work, self._hip_data
        if d is None or not d.time > hw.last_t:
            return hw.joules
        tau, speed, dt = self._hip_views
        return hw.joules + positive_power_w(tau, speed, self._hips) * dt

    def passive_callback(self) -> Callable[[mujoco.MjModel, mujoco.MjData], None]:
        """What ``installed`` hands MuJoCo: the step function made for the data this model was
        last bound to (a plain function: MuJoCo calls it for less than it calls an object), or,
        where a subclass computes its forces in its own ``__call__``, the object itself."""
        if type(self).__call__ is not ForceModel.__call__:
            return self
        return self._step

    def __call__(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        self._step(m, d)

    def _elsewhere(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """A call the step function was not made for: another model stepped in this process
        (not ours to touch: passed on to the callback that was there before), or another
        ``MjData`` of ours (bound to it, then stepped)."""
        if m is not self.model:
            if self._previous is not None:
                self._previous(m, d)
            return
        if d is not self._data:
            self.bind(d)
        self._step(m, d)

    def _step_function(self, data: mujoco.MjData) -> Callable[[mujoco.MjModel, mujoco.MjData],
                                                                  None]:
        """The forces of one step on ``data``, as a closure over everything that stays fixed
        while it is stepped: flat memoryviews on MuJoCo's arrays (indexing one gives a Python
        float; float arithmetic costs several times less than numpy scalars', with the same
        IEEE operations, so the same numbers), the DOF and site indices, the coefficients.
        What may change between steps is read from the object: the throttle and the thrusts
        (one tuple, replaced when either is), ``on_contact_begin``; the read-backs are written
        to it."""
        fm, model = self, self.model
        qvel, qfrc = memoryview(data.qvel), memoryview(data.qfrc_passive)
        xmat = memoryview(data.site_xmat).cast("B").cast("d") if self._site_ids else None
        dx, dz, dpitch, dyaw = self._dof_x, self._dof_z, self._dof_pitch, self._dof_yaw
        k_drag, r_quad, r_lin = self._k_drag, self._res_quadratic, self._res_linear
        # A thruster at the torso's origin, along its z (single and coaxial units): its
        # generalized force is T z_x, T z_z on the root's slides (world x and z) and its
        # reaction k T on the yaw hinge (about the body z) and -k T z_y on the pitch hinge
        # (about -y): a few adds instead of a Jacobian; a matched pair (k = 0) skips those
        # two. Where the site's z axis sits in xmat (row-major 3x3: column 2).
        central = tuple((i, 9 * sid + 2, 9 * sid + 5, 9 * sid + 8, self._reaction[i],
                         self._pairs[i])
                        for i, sid in enumerate(self._site_ids) if self._at_origin[i])
        # Any other placement goes through mj_applyFT (force at the site, torque about its z).
        general = tuple((i, 9 * sid + 2, 9 * sid + 5, 9 * sid + 8, self._reaction[i], sid,
                         self._site_body[i], self._pairs[i])
                        for i, sid in enumerate(self._site_ids) if not self._at_origin[i])
        force, torque = self._force, self._torque
        site_xpos, qfrc_array = data.site_xpos, data.qfrc_passive
        apply_ft = mujoco.mj_applyFT
        # one thruster at the origin (a single rotor, coaxial rotors, contra-rotating fans: every
        # layout but the tandem): no loop
        lone = len(central) == 1 and not general
        _, lone_x, lone_y, lone_z, lone_reaction, lone_pair = (central[0] if lone
                                                               else (0, 0, 0, 0, 0.0, 0.0))
        # the hips' work (``physics.hipwork``), written out for the robot's six hips: the sum
        # of ``positive_power_w`` in its order (adding 0.0 for a braking hip changes no bit)
        metering = self._meter_hips and len(self._hips) == 6
        h0, h1, h2, h3, h4, h5 = self._hips if metering else (0,) * 6
        hw, tau, dt = self.hip_work, memoryview(data.qfrc_actuator), float(model.opt.timestep)

        def step(m: mujoco.MjModel, d: mujoco.MjData) -> None:
            if d is not data or m is not model:
                fm._elsewhere(m, d)
                return
            if metering:
                t = d.time
                if t > hw.last_t:
                    w = 0.0
                    w += 0.0 if (p := tau[h0] * qvel[h0]) <= 0.0 else p
                    w += 0.0 if (p := tau[h1] * qvel[h1]) <= 0.0 else p
                    w += 0.0 if (p := tau[h2] * qvel[h2]) <= 0.0 else p
                    w += 0.0 if (p := tau[h3] * qvel[h3]) <= 0.0 else p
                    w += 0.0 if (p := tau[h4] * qvel[h4]) <= 0.0 else p
                    w += 0.0 if (p := tau[h5] * qvel[h5]) <= 0.0 else p
                    hw.joules += w * dt
                hw.last_t = t
            vz = qvel[dz]
            drag = -k_drag * vz * abs(vz)
            qfrc[dz] += drag
            fm.drag_n = drag
            if d.ncon > 0:
                if not fm.ground_contact and fm.on_contact_begin is not None:
                    fm.on_contact_begin(m, d)
                fm.ground_contact = True
                vx = qvel[dx]
                r = r_quad * vx * abs(vx) + r_lin * vx
                qfrc[dx] -= r
                fm.resistance_n = r
            elif fm.ground_contact:  # the first step clear (after it, both are as written)
                fm.ground_contact = False
                fm.resistance_n = 0.0
            throttle, full = fm._thrust_inputs
            if lone:
                u = throttle[0]
                if u <= 0.0:
                    fm.thrust_n = 0.0
                    return
                if lone_pair > 0.0 and fm._split_view[0] != 0.0:  # a split pair: own branch
                    s = fm._split_view[0]
                    upper = u * (1.0 + s)
                    upper = (1.0 if upper > 1.0 else upper) * 0.5 * full[0]
                    lower = u * (1.0 - s)
                    lower = (1.0 if lower > 1.0 else lower) * 0.5 * full[0]
                    thrust = upper + lower
                    k = lone_reaction * thrust + lone_pair * (upper - lower)
                    qfrc[dx] += thrust * xmat[lone_x]
                    qfrc[dz] += thrust * xmat[lone_z]
                    qfrc[dpitch] -= k * xmat[lone_y]
                    qfrc[dyaw] += k
                    fm.thrust_n = thrust
                    return
                thrust = (u if u < 1.0 else 1.0) * full[0]
                qfrc[dx] += thrust * xmat[lone_x]
                qfrc[dz] += thrust * xmat[lone_z]
                if lone_reaction:
                    k = lone_reaction * thrust
                    qfrc[dpitch] -= k * xmat[lone_y]
                    qfrc[dyaw] += k
                fm.thrust_n = thrust
                return
            total = 0.0
            split = fm._split_view
            for i, jx, jy, jz, reaction, pair in central:
                u = throttle[i]
                if u <= 0.0:
                    continue
                thrust, spin = _split_thrust(u, full[i], pair, split[i])
                total += thrust
                qfrc[dx] += thrust * xmat[jx]
                qfrc[dz] += thrust * xmat[jz]
                if reaction or spin:
                    k = reaction * thrust + spin
                    qfrc[dpitch] -= k * xmat[jy]  # the torque's part about the pitch axis, -y
                    qfrc[dyaw] += k
            for i, jx, jy, jz, reaction, sid, body, pair in general:
                u = throttle[i]
                if u <= 0.0:
                    continue
                thrust, spin = _split_thrust(u, full[i], pair, split[i])
                total += thrust
                k = reaction * thrust + spin
                ax, ay, az = xmat[jx], xmat[jy], xmat[jz]  # the site's z axis, world frame
                force[0], force[1], force[2] = thrust * ax, thrust * ay, thrust * az
                torque[0], torque[1], torque[2] = k * ax, k * ay, k * az
                apply_ft(m, d, force, torque, site_xpos[sid], body, qfrc_array)
            fm.thrust_n = total

        step.meters_hips = metering
        return step


def split_thrust_n(throttle: float, full_n: float, k_pair: float, split: float
                   ) -> tuple[float, float]:
    """(thrust, yaw torque) of a contra-rotating pair at ``throttle`` (> 0) split by ``split``:
    upper u (1 + s) T/2, lower u (1 - s) T/2, each capped at T/2; thrust their sum, torque
    k (T_upper - T_lower). Not a pair (k = 0) or no split: (min(u, 1) T, 0)."""
    return _split_thrust(throttle, full_n, k_pair, split)


def _split_thrust(u: float, full: float, pair: float, s: float) -> tuple[float, float]:
    if pair > 0.0 and s != 0.0:
        upper = u * (1.0 + s)
        upper = (1.0 if upper > 1.0 else upper) * 0.5 * full
        lower = u * (1.0 - s)
        lower = (1.0 if lower > 1.0 else lower) * 0.5 * full
        return upper + lower, pair * (upper - lower)
    return (u if u < 1.0 else 1.0) * full, 0.0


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
        mujoco.set_mjcb_passive(self.forces.passive_callback())
        return self.forces

    def __exit__(self, *exc) -> None:
        mujoco.set_mjcb_passive(self.previous)
        self.forces._previous = None
