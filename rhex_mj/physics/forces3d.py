"""The added forces for the 3D robot (torso on a free joint): ``ForceModel3D``.

``physics.forces.ForceModel`` writes its forces straight onto the planar root's four joints, so
it cannot take a free-joint model. ``ForceModel3D`` is a subclass that keeps its interface (the
``throttle`` array, ``thrust_n``/``drag_n``/``resistance_n``/``ground_contact`` read-backs,
``on_contact_begin``, ``set_thrust_scale``, ``installed``), so ``Simulation`` drives it the same
way, and applies, every step, through the same passive-force callback:

- thrust along each thruster site's +z at the site, reaction torque about that axis
  (``forces.reaction_torque_nm``), as the planar model; a contra-rotating pair
  (``yaw_pairs[i] > 0``) can split its thrust between its two rotors, ``yaw_split[i]`` in
  [-1, 1]: upper rotor u (1 + s) T/2, lower u (1 - s) T/2, each capped at its full T/2, and a
  yaw torque k (T_upper - T_lower) about the axis. A split costs thrust only where a rotor
  reaches its cap: the total is T_upper + T_lower;
- ground resistance on the horizontal velocity, vertical drag, lateral and frontal drag on the
  air velocity relative to the wind (``physics.aero``);
- exit vanes (``ExitVanes``): a side force k T delta at the vanes' site, along the body's y
  (roll vanes) and x (pitch vanes), where T is the thrust through the duct and delta each
  vane pair's deflection, which follows its command through a first-order lag
  (1 - exp(-dt/tau) per step) and is limited to +/- the deflection limit. A positive roll
  deflection rolls the body positive (about +x: left side up), a positive pitch deflection
  pitches it nose up (the vanes sit below the centre of mass).

Every force is summed into one force and one torque about the torso's origin and applied with
one ``mj_applyFT`` (every thruster and vane site must be on the torso).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from rhex_mj.errors import ModelError
from rhex_mj.physics.aero import (BODY_FRONT_M2, BODY_SIDE_M2, SIDE_DRAG_COEFFICIENT, Wind,
                                  horizontal_resistance_n)
from rhex_mj.physics.forces import ForceModel
from rhex_mj.physics.model3d import RobotIndex3D


@dataclass(frozen=True)
class ExitVanes:
    """Vanes in the duct's exit jet: ``site`` (their centre of pressure, on the torso), side
    force ``gain_per_rad`` x thrust x deflection, deflection within +/-``limit_rad``, first-order
    servo lag ``time_constant_s``."""

    site: str
    gain_per_rad: float
    limit_rad: float
    time_constant_s: float

    def __post_init__(self) -> None:
        if not (self.gain_per_rad >= 0 and self.limit_rad > 0 and self.time_constant_s > 0):
            raise ModelError(f"exit vanes at {self.site!r}: gain >= 0, limit > 0 and time "
                             "constant > 0 needed")


@dataclass
class Air3D:
    """The 3D air's coefficients beyond the planar ``AirAndGround``: the side and front plates."""

    side_area_m2: float = BODY_SIDE_M2
    front_area_m2: float = BODY_FRONT_M2
    cd: float = SIDE_DRAG_COEFFICIENT


@dataclass
class ForceModel3D(ForceModel):
    """Every added force on the free-joint robot (module docstring); MuJoCo's passive callback.

    ``vane_command`` (rad, [roll, pitch]) and ``yaw_split`` (per thruster) are inputs like
    ``throttle``; ``vane_deflection`` is the vanes' state. Read-backs of the last step, for
    logging: ``thrust_n``, ``drag_n`` (vertical), ``side_drag_n``, ``front_drag_n``,
    ``resistance_n`` (magnitude), ``vane_force_n`` ([roll, pitch] side forces), ``wind_mps``."""

    air: Air3D = field(default_factory=Air3D)
    wind: Wind = field(default_factory=Wind)
    vanes: ExitVanes | None = None
    yaw_pairs: Sequence[float] = ()

    def __post_init__(self) -> None:
        m = self.model
        self.index = RobotIndex3D.of(m)
        torso = self.index.torso
        self._site_ids = []
        for t in self.thrusters:
            self._site_ids.append(self._torso_site(t.site, "thruster"))
        self._site_body = [torso] * len(self._site_ids)
        self._vane_site = self._torso_site(self.vanes.site, "vane") if self.vanes else -1
        self._max = [t.max_thrust_n for t in self.thrusters]
        self._reaction = [t.reaction_nm_per_n for t in self.thrusters]
        pairs = list(self.yaw_pairs) or [0.0] * len(self.thrusters)
        if len(pairs) != len(self.thrusters):
            raise ModelError(f"yaw_pairs has {len(pairs)} entries for {len(self.thrusters)} thrusters")
        self._pairs = pairs
        self.throttle = np.zeros(len(self.thrusters))
        self.yaw_split = np.zeros(len(self.thrusters))
        self.vane_command = np.zeros(2)
        self.vane_deflection = np.zeros(2)
        self.vane_force_n = np.zeros(2)
        self._k_drag = self.env.drag_coefficient
        self._k_side = 0.5 * self.env.rho * self.air.cd * self.air.side_area_m2
        self._k_front = 0.5 * self.env.rho * self.air.cd * self.air.front_area_m2
        dt = float(m.opt.timestep)
        self._vane_alpha = 1.0 - math.exp(-dt / self.vanes.time_constant_s) if self.vanes else 0.0
        self._force = np.zeros(3)
        self._torque = np.zeros(3)
        self._data: mujoco.MjData | None = None
        self._previous = None
        self._n_thrusters = len(self.thrusters)
        self.thrust_n = self.drag_n = self.side_drag_n = self.front_drag_n = 0.0
        self.resistance_n = 0.0
        self.wind_mps = (0.0, 0.0)
        self.ground_contact = False
        self.on_contact_begin = None

    def _torso_site(self, name: str, what: str) -> int:
        m = self.model
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)
        if sid < 0:
            raise ModelError(f"{what} site {name!r} is not in the model")
        if int(m.site_bodyid[sid]) != self.index.torso:
            raise ModelError(f"{what} site {name!r} is not on the torso")
        return sid

    def bind(self, d: mujoco.MjData) -> None:
        """Attach to the data stepped with this model."""
        self._data = d
        self._bind_throttle()

    def _bind_throttle(self) -> None:
        self._throttle_array = self.throttle

    def __call__(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        if m is not self.model:  # another model stepped in this process: not ours to touch
            if self._previous is not None:
                self._previous(m, d)
            return
        if d is not self._data:
            self.bind(d)
        idx = self.index
        v0 = idx.dof_x
        qvel = d.qvel
        vx, vy, vz = float(qvel[v0]), float(qvel[v0 + 1]), float(qvel[v0 + 2])
        o = d.xpos[idx.torso]
        ox, oy, oz = float(o[0]), float(o[1]), float(o[2])
        r = d.xmat[idx.torso]  # row-major: body x = (r0, r3, r6), y = (r1, r4, r7), z = (r2, r5, r8)
        wind = self.wind
        wx, wy = (0.0, 0.0) if wind.calm else wind.velocity(float(d.time))
        self.wind_mps = (wx, wy)
        ax, ay, az = vx - wx, vy - wy, vz
        # vertical drag (thesis eq. 23) on the vertical air velocity
        drag = -self._k_drag * az * abs(az)
        fx, fy, fz = 0.0, 0.0, drag
        # side and front plates on the horizontal air velocity's parts along the body's y and x
        yx, yy, yz = float(r[1]), float(r[4]), float(r[7])
        xx, xy, xz = float(r[0]), float(r[3]), float(r[6])
        vs = ax * yx + ay * yy
        side = -self._k_side * vs * abs(vs)
        vf = ax * xx + ay * xy
        front = -self._k_front * vf * abs(vf)
        fx += side * yx + front * xx
        fy += side * yy + front * xy
        fz += side * yz + front * xz
        self.drag_n, self.side_drag_n, self.front_drag_n = drag, side, front
        if d.ncon > 0:
            if not self.ground_contact and self.on_contact_begin is not None:
                self.on_contact_begin(m, d)
            self.ground_contact = True
            rx, ry = horizontal_resistance_n(vx, vy)
            fx += rx
            fy += ry
            self.resistance_n = math.hypot(rx, ry)
        else:
            self.ground_contact = False
            self.resistance_n = 0.0
        tx = ty = tz = 0.0
        total = 0.0
        throttle, split = self.throttle, self.yaw_split
        for i in range(self._n_thrusters):
            u = float(throttle[i])
            if u <= 0.0:
                continue
            full = self._max[i]
            k_pair = self._pairs[i]
            s = float(split[i])
            if k_pair > 0.0 and s != 0.0:
                upper = min(u * (1.0 + s), 1.0) * 0.5 * full
                lower = min(u * (1.0 - s), 1.0) * 0.5 * full
                thrust = upper + lower
                spin = k_pair * (upper - lower)
            else:
                thrust = (u if u < 1.0 else 1.0) * full
                spin = 0.0
            total += thrust
            k = self._reaction[i] * thrust + spin
            sid = self._site_ids[i]
            sm, sp = d.site_xmat[sid], d.site_xpos[sid]
            zx, zy, zz = float(sm[2]), float(sm[5]), float(sm[8])
            px, py, pz = float(sp[0]) - ox, float(sp[1]) - oy, float(sp[2]) - oz
            f1, f2, f3 = thrust * zx, thrust * zy, thrust * zz
            fx += f1
            fy += f2
            fz += f3
            tx += py * f3 - pz * f2 + k * zx
            ty += pz * f1 - px * f3 + k * zy
            tz += px * f2 - py * f1 + k * zz
        self.thrust_n = total
        if self.vanes is not None:
            vanes = self.vanes
            cmd, dfl, alpha, lim = self.vane_command, self.vane_deflection, self._vane_alpha, vanes.limit_rad
            for j in range(2):
                c = float(cmd[j])
                c = lim if c > lim else -lim if c < -lim else c
                dfl[j] += alpha * (c - dfl[j])
            f_roll = vanes.gain_per_rad * total * float(dfl[0])  # along the body's y
            f_pitch = vanes.gain_per_rad * total * float(dfl[1])  # along the body's x
            self.vane_force_n[0], self.vane_force_n[1] = f_roll, f_pitch
            f1 = f_roll * yx + f_pitch * xx
            f2 = f_roll * yy + f_pitch * xy
            f3 = f_roll * yz + f_pitch * xz
            sp = d.site_xpos[self._vane_site]
            px, py, pz = float(sp[0]) - ox, float(sp[1]) - oy, float(sp[2]) - oz
            fx += f1
            fy += f2
            fz += f3
            tx += py * f3 - pz * f2
            ty += pz * f1 - px * f3
            tz += px * f2 - py * f1
        f, tq = self._force, self._torque
        f[0], f[1], f[2] = fx, fy, fz
        tq[0], tq[1], tq[2] = tx, ty, tz
        mujoco.mj_applyFT(m, d, f, tq, o, idx.torso, d.qfrc_passive)
