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

The callback runs in every physics step, so, as for the planar model, what MuJoCo calls is a
plain function made for the ``MjData`` being stepped (``ForceModel.bind`` ->
``_step_function``): a closure over memoryviews, indices, coefficients and the steady wind,
with no loop for the designs' one duct and no numpy on these few numbers. It does the same
floating-point operations in the same order as the straightforward sum, so a run's numbers
are the same bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from rhex_mj.errors import ModelError
from rhex_mj.physics.aero import (BODY_FRONT_M2, BODY_SIDE_M2, SIDE_DRAG_COEFFICIENT, Wind,
                                  horizontal_resistance_n)
from rhex_mj.physics.forces import ForceModel
from rhex_mj.physics.model3d import RobotIndex3D
from rhex_mj.physics.steps3d import SAMEFRAME_BODY, central_step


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
        self._step = self._elsewhere
        self._bound_wind: Wind | None = None
        self._previous = None
        self._n_thrusters = len(self.thrusters)
        self.thrust_n = self.drag_n = self.side_drag_n = self.front_drag_n = 0.0
        self.resistance_n = 0.0
        self.wind_mps = (0.0, 0.0)
        self.ground_contact = False
        self.on_contact_begin = None
        self._init_hip_work()

    # The vane and split inputs: arrays written in place by ``Simulation3D.apply``; a new array
    # assigned to one is seen by the step function at its next call (one tuple of views, read
    # per step, replaced by these setters, as ``ForceModel.throttle``).
    @property
    def yaw_split(self) -> np.ndarray:
        """Each thruster's split between its two rotors, -1..1 (pairs only)."""
        return self._yaw_split

    @yaw_split.setter
    def yaw_split(self, value) -> None:
        self._yaw_split = np.ascontiguousarray(value, dtype=np.float64)
        self._view_vane_inputs()

    @property
    def vane_command(self) -> np.ndarray:
        """The vanes' commanded deflections, rad: [roll, pitch]."""
        return self._vane_command

    @vane_command.setter
    def vane_command(self, value) -> None:
        self._vane_command = np.ascontiguousarray(value, dtype=np.float64)
        self._view_vane_inputs()

    @property
    def vane_deflection(self) -> np.ndarray:
        """The vanes' deflections (their state), rad: [roll, pitch]."""
        return self._vane_deflection

    @vane_deflection.setter
    def vane_deflection(self, value) -> None:
        self._vane_deflection = np.ascontiguousarray(value, dtype=np.float64)
        self._view_vane_inputs()

    @property
    def vane_force_n(self) -> np.ndarray:
        """The last step's vane side forces, N: [roll (along body y), pitch (along body x)]."""
        return self._vane_force_n

    @vane_force_n.setter
    def vane_force_n(self, value) -> None:
        self._vane_force_n = np.ascontiguousarray(value, dtype=np.float64)
        self._view_vane_inputs()

    def _view_vane_inputs(self) -> None:
        names = ("_yaw_split", "_vane_command", "_vane_deflection", "_vane_force_n")
        if all(hasattr(self, n) for n in names):  # __post_init__ assigns them one by one
            self._vane_inputs = tuple(memoryview(getattr(self, n)) for n in names)

    def _elsewhere(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """``ForceModel._elsewhere``, and a new ``wind``: the step function is made again."""
        if m is self.model and self.wind is not self._bound_wind:
            self._data = None
        super()._elsewhere(m, d)

    def _torso_site(self, name: str, what: str) -> int:
        m = self.model
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)
        if sid < 0:
            raise ModelError(f"{what} site {name!r} is not in the model")
        if int(m.site_bodyid[sid]) != self.index.torso:
            raise ModelError(f"{what} site {name!r} is not on the torso")
        return sid

    def _step_function(self, data: mujoco.MjData) -> Callable[[mujoco.MjModel, mujoco.MjData],
                                                                None]:
        """The step function for ``data``: ``_central_step`` for the 3D designs' one duct whose
        site is the torso's own frame (MuJoCo copies the torso's pose to such a site: its
        lever arm is exactly zero), ``_general_step`` for any other layout. Both give the same
        numbers (tests/test_aero.py)."""
        ids = self._site_ids
        if len(ids) == 1 and int(self.model.site_sameframe[ids[0]]) == SAMEFRAME_BODY:
            return self._central_step(data)
        return self._general_step(data)

    def _general_step(self, data: mujoco.MjData) -> Callable[[mujoco.MjModel, mujoco.MjData],
                                                               None]:
        """The forces of one step on ``data`` (module docstring), as a closure over what stays
        fixed while it is stepped, as ``ForceModel._step_function``: flat memoryviews on
        MuJoCo's arrays (indexing one gives a Python float: the same IEEE operations as numpy's,
        several times cheaper), indices, coefficients, the vanes' constants and, without gusts,
        the wind's one vector. Read from the object at each call: the throttle and thrusts (one
        tuple), the split and vane arrays (one tuple), ``wind`` (a new one: the function is made
        again), ``on_contact_begin``; the read-backs are written to it.

        The summed force F (world) at the torso's origin and torque tau (world) about it go
        straight into the free joint's generalized force: F on its three slides, R^T tau on its
        three body-frame rotations (the torso's Jacobian at its own origin; nothing below the
        torso is moved by a force on the torso). Equal to mj_applyFT at the origin
        (tests/test_aero.py). Every operation is the one the sum needs, in the same order
        whichever branch is taken, so a run's numbers do not depend on these shortcuts."""
        fm, model = self, self.model
        flat = lambda a: memoryview(a).cast("B").cast("d")  # noqa: E731
        qvel, qfrc = memoryview(data.qvel), memoryview(data.qfrc_passive)
        xpos, xmat = flat(data.xpos), flat(data.xmat)
        site_xpos, site_xmat = flat(data.site_xpos), flat(data.site_xmat)
        wind = self._bound_wind = self.wind
        gusty = bool(wind.gust_mps)
        wind_at = wind.velocity
        steady = (0.0, 0.0) if gusty else wind.velocity(0.0)  # no gusts: one vector for the run
        if not gusty:
            self.wind_mps = steady
        v0 = self.index.dof_x
        v1, v2, v3, v4, v5 = v0 + 1, v0 + 2, v0 + 3, v0 + 4, v0 + 5
        j3, j9 = 3 * self.index.torso, 9 * self.index.torso
        neg_k_drag, neg_k_side, neg_k_front = -self._k_drag, -self._k_side, -self._k_front
        thrusters = tuple((i, 9 * sid, 3 * sid, self._reaction[i], self._pairs[i])
                          for i, sid in enumerate(self._site_ids))
        lone = len(thrusters) == 1  # the 3D designs' one duct: no loop
        _, lone_a, lone_b, lone_reaction, lone_pair = thrusters[0] if lone else (0, 0, 0, 0.0,
                                                                                 0.0)
        vanes = self.vanes
        alpha = self._vane_alpha
        vane_lim = vanes.limit_rad if vanes else 0.0
        neg_vane_lim = -vane_lim
        vane_gain = vanes.gain_per_rad if vanes else 0.0
        vb = 3 * self._vane_site
        contact_begin = fm._contact_begin

        def step(m: mujoco.MjModel, d: mujoco.MjData) -> None:
            if d is not data or m is not model or fm.wind is not wind:
                fm._elsewhere(m, d)
                return
            vx, vy, vz = qvel[v0], qvel[v1], qvel[v2]
            ox, oy, oz = xpos[j3], xpos[j3 + 1], xpos[j3 + 2]
            # row-major: body x = (r0, r3, r6), y = (r1, r4, r7), z = (r2, r5, r8)
            xx, yx, zx_b, xy, yy, zy_b, xz, yz, zz_b = xmat[j9:j9 + 9]
            if gusty:
                wx, wy = wind_at(d.time)
                fm.wind_mps = (wx, wy)
            else:
                wx, wy = steady
            ax, ay = vx - wx, vy - wy
            # vertical drag (thesis eq. 23) on the vertical air velocity: -k v|v|
            drag = neg_k_drag * vz * (vz if vz >= 0.0 else -vz)
            # side and front plates on the horizontal air velocity's parts along the body's y, x
            vs = ax * yx + ay * yy
            side = neg_k_side * vs * (vs if vs >= 0.0 else -vs)
            vf = ax * xx + ay * xy
            front = neg_k_front * vf * (vf if vf >= 0.0 else -vf)
            fx = side * yx + front * xx
            fy = side * yy + front * xy
            fz = drag + side * yz + front * xz
            fm.drag_n, fm.side_drag_n, fm.front_drag_n = drag, side, front
            if d.ncon > 0:
                if not fm.ground_contact:
                    contact_begin(m, d)
                rx, ry = horizontal_resistance_n(vx, vy)
                fx += rx
                fy += ry
                fm.resistance_n = math.hypot(rx, ry)
            elif fm.ground_contact:  # the first step clear (after it, both are as written)
                fm.ground_contact = False
                fm.resistance_n = 0.0
            tx = ty = tz = 0.0
            total = 0.0
            throttle, full = fm._thrust_inputs
            split, cmd, dfl, vane_force = fm._vane_inputs
            if lone:  # one thruster: the body of the loop below, without the loop
                u = throttle[0]
                if not u <= 0.0:  # the loop's test: no thrust at or below zero (NaN goes on)
                    s = split[0]
                    if lone_pair > 0.0 and s != 0.0:
                        upper = u * (1.0 + s)
                        upper = (1.0 if upper > 1.0 else upper) * 0.5 * full[0]
                        lower = u * (1.0 - s)
                        lower = (1.0 if lower > 1.0 else lower) * 0.5 * full[0]
                        thrust = upper + lower
                        spin = lone_pair * (upper - lower)
                    else:
                        thrust = (u if u < 1.0 else 1.0) * full[0]
                        spin = 0.0
                    total += thrust
                    k = lone_reaction * thrust + spin
                    zx, zy, zz = site_xmat[lone_a + 2], site_xmat[lone_a + 5], site_xmat[lone_a + 8]
                    px = site_xpos[lone_b] - ox
                    py = site_xpos[lone_b + 1] - oy
                    pz = site_xpos[lone_b + 2] - oz
                    f1, f2, f3 = thrust * zx, thrust * zy, thrust * zz
                    fx += f1
                    fy += f2
                    fz += f3
                    tx += py * f3 - pz * f2 + k * zx
                    ty += pz * f1 - px * f3 + k * zy
                    tz += px * f2 - py * f1 + k * zz
            else:
                for i, a, b, reaction, k_pair in thrusters:
                    u = throttle[i]
                    if u <= 0.0:
                        continue
                    s = split[i]
                    if k_pair > 0.0 and s != 0.0:
                        upper = u * (1.0 + s)
                        upper = (1.0 if upper > 1.0 else upper) * 0.5 * full[i]
                        lower = u * (1.0 - s)
                        lower = (1.0 if lower > 1.0 else lower) * 0.5 * full[i]
                        thrust = upper + lower
                        spin = k_pair * (upper - lower)
                    else:
                        thrust = (u if u < 1.0 else 1.0) * full[i]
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
            fm.thrust_n = total
            if vanes is not None:
                c = cmd[0]
                c = vane_lim if c > vane_lim else neg_vane_lim if c < neg_vane_lim else c
                d0 = dfl[0]
                d0 += alpha * (c - d0)
                c = cmd[1]
                c = vane_lim if c > vane_lim else neg_vane_lim if c < neg_vane_lim else c
                d1 = dfl[1]
                d1 += alpha * (c - d1)
                dfl[0], dfl[1] = d0, d1
                f_roll = vane_gain * total * d0  # along the body's y
                f_pitch = vane_gain * total * d1  # along the body's x
                vane_force[0], vane_force[1] = f_roll, f_pitch
                f1 = f_roll * yx + f_pitch * xx
                f2 = f_roll * yy + f_pitch * xy
                f3 = f_roll * yz + f_pitch * xz
                px, py, pz = site_xpos[vb] - ox, site_xpos[vb + 1] - oy, site_xpos[vb + 2] - oz
                fx += f1
                fy += f2
                fz += f3
                tx += py * f3 - pz * f2
                ty += pz * f1 - px * f3
                tz += px * f2 - py * f1
            qfrc[v0] += fx
            qfrc[v1] += fy
            qfrc[v2] += fz
            qfrc[v3] += xx * tx + xy * ty + xz * tz  # R^T tau: the torque in the body's frame
            qfrc[v4] += yx * tx + yy * ty + yz * tz
            qfrc[v5] += zx_b * tx + zy_b * ty + zz_b * tz

        return step

    def _central_step(self, data: mujoco.MjData) -> Callable[[mujoco.MjModel, mujoco.MjData],
                                                               None]:
        """``physics.steps3d.central_step`` for this force model and ``data``."""
        return central_step(self, data)

    def _contact_begin(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """A step in contact after one without: ``on_contact_begin`` (if set), then the flag."""
        if self.on_contact_begin is not None:
            self.on_contact_begin(m, d)
        self.ground_contact = True
