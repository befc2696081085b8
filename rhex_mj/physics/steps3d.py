"""The 3D force model's step function for its usual case, apart: ``central_step``.

``physics.forces3d.ForceModel3D`` computes every added force in MuJoCo's passive callback, once
per physics step. Its ``_general_step`` is the sum for any layout of thrusters and vanes on the
torso; the 3D designs carry one duct whose site is the torso's own frame, and for it this module
makes a function with fewer operations per step and the same numbers to the bit
(tests/test_model3d.py compares the two over random states). It reads the force model's inputs
and coefficients (its private fields: this module is its other half) and writes its read-backs,
as the general one does; once the hips are metered it sums their work inline, as the planar
step does (``physics.hipwork``), where the general step is wrapped.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable

import mujoco

from rhex_mj.physics.forces import RESISTANCE_LINEAR_NSPM, RESISTANCE_QUADRATIC_NS2PM2

SAMEFRAME_BODY = 1
"""``MjModel.site_sameframe``'s value for a site whose frame is its body's (mjSAMEFRAME_BODY):
MuJoCo copies the body's position and rotation to it."""
_THREE, _SIX = struct.Struct("3d"), struct.Struct("6d")


def central_step(fm, data: mujoco.MjData) -> Callable[[mujoco.MjModel, mujoco.MjData], None]:
    """``ForceModel3D._general_step`` for one thruster in the torso's own frame, with fewer
    operations per step and the same numbers (the same operations in the same order on what
    is not known to be zero):

    - the thrust's lever arm is zero (the site's pose is the torso's, copied), so its torque
      about the origin is the reaction k z alone and its axis is the torso's z;
    - MuJoCo's arrays are read through views on the few numbers needed (one ``tolist`` for
      the velocity, one for the rotation, one for the vanes' site) and the free joint's six
      generalized forces written with one ``pack_into``;
    - with the thrust off (or no vanes' thrust) the vanes push nothing and no torque is
      added: the torque rows are left as they are (the general sum adds zeros to them).
    """
    model = fm.model
    flat = lambda a: memoryview(a).cast("B").cast("d")  # noqa: E731
    v0, j3, j9 = fm.index.dof_x, 3 * fm.index.torso, 9 * fm.index.torso
    velocity = memoryview(data.qvel)[v0:v0 + 3]
    rotation = flat(data.xmat)[j9:j9 + 9]
    origin = flat(data.xpos)[j3:j3 + 3]
    qfrc_now = memoryview(data.qfrc_passive)[v0:v0 + 6]
    qfrc_bytes = memoryview(data.qfrc_passive).cast("B")
    at = 8 * v0
    put3, put6 = _THREE.pack_into, _SIX.pack_into
    wind = fm._bound_wind = fm.wind
    gusty = bool(wind.gust_mps)
    wind_at = wind.velocity
    wx, wy = (0.0, 0.0) if gusty else wind.velocity(0.0)  # no gusts: one vector for the run
    if not gusty:
        fm.wind_mps = (wx, wy)
    neg_k_drag, neg_k_side, neg_k_front = -fm._k_drag, -fm._k_side, -fm._k_front
    reaction, pair = fm._reaction[0], fm._pairs[0]
    vanes = fm.vanes
    has_vanes = vanes is not None
    alpha = fm._vane_alpha
    vane_lim = vanes.limit_rad if has_vanes else 0.0
    neg_vane_lim = -vane_lim
    vane_gain = vanes.gain_per_rad if has_vanes else 0.0
    vane_at = flat(data.site_xpos)[3 * fm._vane_site:3 * fm._vane_site + 3] \
        if has_vanes else None
    contact_begin = fm._contact_begin
    r_quad, r_lin = RESISTANCE_QUADRATIC_NS2PM2, RESISTANCE_LINEAR_NSPM  # as aero's
    hypot = math.hypot
    # the hips' work once metered (``physics.hipwork``), as the planar step sums it inline
    metering = fm._meter_hips and len(fm._hips) == 6
    h0, h1, h2, h3, h4, h5 = fm._hips if metering else (0,) * 6
    hw, tau, qvel = fm.hip_work, memoryview(data.qfrc_actuator), memoryview(data.qvel)
    dt = float(model.opt.timestep)

    def step(m: mujoco.MjModel, d: mujoco.MjData) -> None:
        if d is not data or m is not model or fm.wind is not wind:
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
        vx, vy, vz = velocity.tolist()
        # row-major: body x = (xx, xy, xz), y = (yx, yy, yz), z = (zx, zy, zz)
        xx, yx, zx, xy, yy, zy, xz, yz, zz = rotation.tolist()
        if gusty:
            gx, gy = wind_at(d.time)
            fm.wind_mps = (gx, gy)
            ax, ay = vx - gx, vy - gy
        else:
            ax, ay = vx - wx, vy - wy
        drag = neg_k_drag * vz * (vz if vz >= 0.0 else -vz)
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
            # aero.horizontal_resistance_n, inlined (the same operations): R(|v_h|) = a s^2
            # + b s opposing the horizontal velocity (s >= 0: |s| is s)
            speed = hypot(vx, vy)
            if speed == 0.0:
                fm.resistance_n = 0.0
            else:
                r = (r_quad * speed * speed + r_lin * speed) / speed
                rx, ry = -r * vx, -r * vy
                fx += rx
                fy += ry
                fm.resistance_n = hypot(rx, ry)
        elif fm.ground_contact:
            fm.ground_contact = False
            fm.resistance_n = 0.0
        throttle, full = fm._thrust_inputs
        split, cmd, dfl, vane_force = fm._vane_inputs
        u = throttle[0]
        on = not u <= 0.0  # the general sum's test (NaN goes on)
        if on:
            s = split[0]
            if pair > 0.0 and s != 0.0:
                upper = u * (1.0 + s)
                upper = (1.0 if upper > 1.0 else upper) * 0.5 * full[0]
                lower = u * (1.0 - s)
                lower = (1.0 if lower > 1.0 else lower) * 0.5 * full[0]
                thrust = upper + lower
                k = reaction * thrust + pair * (upper - lower)
            else:
                thrust = (u if u < 1.0 else 1.0) * full[0]
                k = reaction * thrust + 0.0
            fx += thrust * zx
            fy += thrust * zy
            fz += thrust * zz
            tx, ty, tz = k * zx, k * zy, k * zz
            fm.thrust_n = thrust
        else:
            fm.thrust_n = 0.0
        if has_vanes:
            c = cmd[0]
            c = vane_lim if c > vane_lim else neg_vane_lim if c < neg_vane_lim else c
            d0 = dfl[0]
            d0 += alpha * (c - d0)
            c = cmd[1]
            c = vane_lim if c > vane_lim else neg_vane_lim if c < neg_vane_lim else c
            d1 = dfl[1]
            d1 += alpha * (c - d1)
            dfl[0], dfl[1] = d0, d1
            if on:
                f_roll = vane_gain * thrust * d0  # along the body's y
                f_pitch = vane_gain * thrust * d1  # along the body's x
                vane_force[0], vane_force[1] = f_roll, f_pitch
                f1 = f_roll * yx + f_pitch * xx
                f2 = f_roll * yy + f_pitch * xy
                f3 = f_roll * yz + f_pitch * xz
                sx, sy, sz = vane_at.tolist()
                ox, oy, oz = origin.tolist()
                px, py, pz = sx - ox, sy - oy, sz - oz
                fx += f1
                fy += f2
                fz += f3
                tx += py * f3 - pz * f2
                ty += pz * f1 - px * f3
                tz += px * f2 - py * f1
            else:
                vane_force[0] = vane_force[1] = 0.0
        q0, q1, q2, q3, q4, q5 = qfrc_now.tolist()
        if on:  # R^T tau: the torque in the body's frame
            put6(qfrc_bytes, at, q0 + fx, q1 + fy, q2 + fz,
                 q3 + (xx * tx + xy * ty + xz * tz), q4 + (yx * tx + yy * ty + yz * tz),
                 q5 + (zx * tx + zy * ty + zz * tz))
        else:
            put3(qfrc_bytes, at, q0 + fx, q1 + fy, q2 + fz)

    step.meters_hips = metering
    return step
