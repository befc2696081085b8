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

Every force is summed into one force and one torque about the torso's origin and written into
the free joint's generalized force (every thruster and vane site must be on the torso).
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
            raise ModelError(f"yaw_pairs has {len(pairs)} entries for "
                             f"{len(self.thrusters)} thrusters")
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
        self._data: mujoco.MjData | None = None
        self._bound_wind: Wind | None = None
        self._previous = None
        self._n_thrusters = len(self.thrusters)
        self.thrust_n = self.drag_n = self.side_drag_n = self.front_drag_n = 0.0
        self.resistance_n = 0.0
        self.wind_mps = (0.0, 0.0)
        self.ground_contact = False
        self.on_contact_begin = None

    def set_thrust_scale(self, scale: float) -> None:
        """``ForceModel.set_thrust_scale``; the callback re-reads the thrusts at its next call."""
        super().set_thrust_scale(scale)
        self._data = None

    def _torso_site(self, name: str, what: str) -> int:
        m = self.model
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)
        if sid < 0:
            raise ModelError(f"{what} site {name!r} is not in the model")
        if int(m.site_bodyid[sid]) != self.index.torso:
            raise ModelError(f"{what} site {name!r} is not on the torso")
        return sid

    def bind(self, d: mujoco.MjData) -> None:
        """Attach to the data stepped with this model: flat memoryviews on what the callback
        reads and writes (indexing one gives a Python float: scalar code, no numpy scalars)."""
        self._data = d
        flat = lambda a: memoryview(a).cast("B").cast("d")  # noqa: E731
        self._views = (memoryview(d.qvel), memoryview(d.qfrc_passive), flat(d.xpos), flat(d.xmat),
                       flat(d.site_xpos), flat(d.site_xmat))
        wind = self._bound_wind = self.wind
        steady = None if wind.gust_mps else wind.velocity(0.0)  # no gusts: one vector for the run
        thrusters = tuple((i, 9 * sid, 3 * sid, self._max[i], self._reaction[i], self._pairs[i])
                          for i, sid in enumerate(self._site_ids))
        self._hot = (self.index.dof_x, 3 * self.index.torso, 9 * self.index.torso, steady,
                     self._k_drag, self._k_side, self._k_front, thrusters)
        self._bind_throttle()

    def _bind_throttle(self) -> None:
        self._throttle_array = self.throttle
        self._inputs = (memoryview(self.throttle), memoryview(self.yaw_split),
                        memoryview(self.vane_command), memoryview(self.vane_deflection),
                        memoryview(self.vane_force_n))

    def __call__(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        # Runs every step: plain scalar code on cached memoryviews. The summed force F (world)
        # at the torso's origin and torque tau (world) about it go straight into the free
        # joint's generalized force: F on its three slides, R^T tau on its three body-frame
        # rotations (the torso's Jacobian at its own origin; nothing below the torso is moved
        # by a force on the torso). Equal to mj_applyFT at the origin (tests/test_aero.py).
        if m is not self.model:  # another model stepped in this process: not ours to touch
            if self._previous is not None:
                self._previous(m, d)
            return
        if d is not self._data or self.wind is not self._bound_wind:
            self.bind(d)
        if self.throttle is not self._throttle_array:  # the array was replaced: view the new one
            self._bind_throttle()
        qvel, qfrc, xpos, xmat, site_xpos, site_xmat = self._views
        v0, j3, j9, steady, k_drag, k_side, k_front, thrusters = self._hot
        vx, vy, vz = qvel[v0], qvel[v0 + 1], qvel[v0 + 2]
        ox, oy, oz = xpos[j3], xpos[j3 + 1], xpos[j3 + 2]
        # row-major: body x = (r0, r3, r6), y = (r1, r4, r7), z = (r2, r5, r8)
        xx, yx, zx_b, xy, yy, zy_b, xz, yz, zz_b = xmat[j9:j9 + 9]
        wx, wy = steady if steady is not None else self.wind.velocity(d.time)
        self.wind_mps = (wx, wy)
        ax, ay, az = vx - wx, vy - wy, vz
        # vertical drag (thesis eq. 23) on the vertical air velocity
        drag = -k_drag * az * abs(az)
        # side and front plates on the horizontal air velocity's parts along the body's y and x
        vs = ax * yx + ay * yy
        side = -k_side * vs * abs(vs)
        vf = ax * xx + ay * xy
        front = -k_front * vf * abs(vf)
        fx = side * yx + front * xx
        fy = side * yy + front * xy
        fz = drag + side * yz + front * xz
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
        throttle, split, cmd, dfl, vane_force = self._inputs
        for i, a, b, full, reaction, k_pair in thrusters:
            u = throttle[i]
            if u <= 0.0:
                continue
            s = split[i]
            if k_pair > 0.0 and s != 0.0:
                upper = min(u * (1.0 + s), 1.0) * 0.5 * full
                lower = min(u * (1.0 - s), 1.0) * 0.5 * full
                thrust = upper + lower
                spin = k_pair * (upper - lower)
            else:
                thrust = (u if u < 1.0 else 1.0) * full
                spin = 0.0
            total += thrust
            k = reaction * thrust + spin
            zx, zy, zz = site_xmat[a + 2], site_xmat[a + 5], site_xmat[a + 8]
            px, py, pz = site_xpos[b] - ox, site_xpos[b + 1] - oy, site_xpos[b + 2] - oz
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
            alpha, lim = self._vane_alpha, vanes.limit_rad
            for n in range(2):
                c = cmd[n]
                c = lim if c > lim else -lim if c < -lim else c
                dfl[n] += alpha * (c - dfl[n])
            f_roll = vanes.gain_per_rad * total * dfl[0]  # along the body's y
            f_pitch = vanes.gain_per_rad * total * dfl[1]  # along the body's x
            vane_force[0], vane_force[1] = f_roll, f_pitch
            f1 = f_roll * yx + f_pitch * xx
            f2 = f_roll * yy + f_pitch * xy
            f3 = f_roll * yz + f_pitch * xz
            b = 3 * self._vane_site
            px, py, pz = site_xpos[b] - ox, site_xpos[b + 1] - oy, site_xpos[b + 2] - oz
            fx += f1
            fy += f2
            fz += f3
            tx += py * f3 - pz * f2
            ty += pz * f1 - px * f3
            tz += px * f2 - py * f1
        qfrc[v0] += fx
        qfrc[v0 + 1] += fy
        qfrc[v0 + 2] += fz
        qfrc[v0 + 3] += xx * tx + xy * ty + xz * tz  # R^T tau: the torque in the body's frame
        qfrc[v0 + 4] += yx * tx + yy * ty + yz * tz
        qfrc[v0 + 5] += zx_b * tx + zy_b * ty + zz_b * tz
