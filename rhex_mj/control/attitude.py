"""A 3D hover and attitude controller for the free-joint robot: it returns actuator commands.

The planar pilot (``control.pilot``) controls pitch with the front legs and has no roll to care
about. In 3D the body must also be held level about its roll axis and kept on its line against
the wind. ``AttitudeController`` is a cascade, run every ``period_s`` as a ``Simulation``
controller (``next_event`` / ``update`` returning a ``physics.sim3d.Command3D``):

- height: thrust = M (g + k_p e_z - k_d (v_z - v*_z) + k_i int e_z) / (cos roll cos pitch),
  within 0..full (v* the target's own velocity, zero for a fixed target);
- horizontal position: a desired acceleration a = k_p e - k_d (v - v*) + k_i int e per world axis
  (the wind's steady push is what the integral learns), less the vanes' own side force (last
  commands' k T delta low-passed over ``PUSH_FILTER_S``, over M: holding a roll torque pushes
  the body sideways), turned into attitude targets roll* = atan(-a_y' / g) and
  pitch* = atan(-a_x' / g) in the heading frame (a positive roll, left side up, tilts the thrust
  toward -y; nose up tilts it toward -x), each within ``max_tilt_deg`` (10 deg: room below a
  15 deg roll limit for the attitude loop's overshoot);
- roll and pitch: a PD with integral on the angle error, as a torque demand I (k_p e - k_d omega
  + k_i int e) (I from the model's mass matrix; no integration while the actuator is at its
  limit in the error's direction); carried out by the design's roll actuator:
  exit vanes (deflection = torque / (k T h), both axes), a battery slider (roll only: set-point
  = torque M / (T m_packs), low-passed, moved at most at the slider's speed; its own, slower
  gains: ``slider_gains``) or nothing ("none": no command; the torque demand is still
  computed, for the log);
- yaw: a PD as a torque demand, carried out by the contra-rotating pair's thrust split
  s = torque / (k T) (its thrust cost is ``ForceModel3D``'s: a rotor at its cap).

Pitch with "none" or the slider is left to the legs (the planar pilot's job, not done here).

``RollKeeper`` is the same cascade's roll, yaw and lateral part alone, for a pilot that flies
x, z and pitch itself (the planar ``control.pilot.Pilot`` on the 3D robot, in the pond and wall
missions): it runs beside that pilot as a second controller, never touches the throttle or the
legs, and commands only the roll vanes (or the slider) and the yaw split, while the robot is in
the air with thrust on.

On the ground, ``SteeredGait`` holds the heading and the line by RHex's own means: a different
stance sweep on the left and right legs.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from rhex_mj.control.gait import BuehlerClock, SplitGait
from rhex_mj.hardware.design3d import Build3D
from rhex_mj.physics.forces import GRAVITY_MPS2
from rhex_mj.physics.model3d import roll_yaw_from_quat
from rhex_mj.physics.sim3d import Command3D


PUSH_FILTER_S = 1.0
"""The vanes' side-force feed-forward is low-passed over this long: slower than the attitude
loop, so the tilt does not chase the vanes' own transients, only their steady push."""


@dataclass(frozen=True)
class AttitudeGains:
    """Loop gains as natural frequencies (rad/s) with a damping ratio, and an integral rate;
    the attitude loop's 12 rad/s sits below the vanes' 0.03 s servo lag (33 rad/s)."""

    attitude_radps: float = 12.0
    yaw_radps: float = 4.0
    height_radps: float = 3.0
    position_radps: float = 1.2
    damping: float = 0.8
    integral_per_s: float = 0.5
    attitude_integral_per_s: float = 2.0
    max_tilt_deg: float = 10.0
    period_s: float = 0.005


SLIDER_SWING_RAD = math.radians(15.0)
"""The roll swing a battery slider's loop must be able to follow at its speed: the missions'
in-flight roll limit (``success.max_roll_deg``'s default)."""


def slider_gains(speed_mps: float, packs_kg: float, roll_inertia: float,
                 base: AttitudeGains | None = None, g: float = GRAVITY_MPS2) -> AttitudeGains:
    """``base`` (the vanes' gains) with the roll loop made as fast as a battery slider can follow.

    The slider's torque is T m s / M, so its speed caps the torque's rate at m g v at hover. A
    roll swing phi sin(w t) held by a loop at w needs a torque I phi w^2 sin(w t), whose rate
    peaks at I phi w^3: the loop is w = (m g v / (I phi))^(1/3) for phi = ``SLIDER_SWING_RAD``
    (4.9 rad/s for the catalog's 40 mm/s slider and the selected design's packs; the vanes'
    16 rad/s asked the 40 mm/s slider for a torque rate it could not give, and the set-point's
    lag turned into a growing oscillation: a roll-over within 2 s of lift-off). The integral
    and the line follow that loop (a quarter and a fifth of it) so they do not outrun it."""
    base = base or AttitudeGains()
    w = (packs_kg * g * speed_mps / (roll_inertia * SLIDER_SWING_RAD)) ** (1.0 / 3.0)
    return dataclasses.replace(base, attitude_radps=w, attitude_integral_per_s=w / 4.0,
                               position_radps=min(base.position_radps, w / 5.0))


class AttitudeController:
    """Hold ``target`` (x, y, z, m) and ``heading`` (rad) with the design's actuators (module
    docstring). ``sim`` must be a ``Simulation3D`` of ``built``'s model. Without ``gains``: the
    class's ``default_gains``, or for a battery slider ``slider_gains`` made from them."""

    default_gains = AttitudeGains()

    def __init__(self, sim, built: Build3D, target: tuple[float, float, float],
                 heading: float = 0.0, gains: AttitudeGains | None = None):
        m = sim.model
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, sim.data, full)
        r = sim.index.dof_roll
        self.inertia = (float(full[r, r]), float(full[r + 1, r + 1]), float(full[r + 2, r + 2]))
        self._packs_kg = sum(b.mass for b in built.spec.bodies if b.name.startswith("battery_"))
        part = built.part
        if gains is None and part is not None and part.kind == "slider":
            gains = slider_gains(part.speed_mmps / 1000.0, self._packs_kg, self.inertia[0],
                                 self.default_gains)
        self.built, self.gains = built, gains or self.default_gains
        self.target = np.array(target, dtype=float)
        self.target_velocity = np.zeros(3)
        """The target's own velocity (a moving target: ``control.waypoints.WaypointPilot``), m/s,
        world."""
        self.heading = heading
        self.mass_kg = float(m.body_subtreemass[sim.index.torso])
        self.part = built.part
        self.every = max(1, round(self.gains.period_s / sim.dt))
        self.dt = self.every * sim.dt
        self._next = sim.step
        self._int_pos = [0.0, 0.0, 0.0]
        self._int_att = [0.0, 0.0]
        self._saturated = [0, 0]  # roll, pitch: +1 / -1 while the actuator is at its limit
        self._slider = 0.0
        self._slider_want = 0.0  # the set-point the torque demand asks for, low-passed
        self._vane_push: tuple[float, float] | None = None  # (y, x) body-frame side forces, N
        self.torque_demand = (0.0, 0.0, 0.0)
        self.targets_rad = (0.0, 0.0)
        k = built.yaw_pairs[0] if built.yaw_pairs else 0.0
        self._yaw_k = k
        self._vanes_of = None  # the Build3D whose vane constants _vane_values holds

    def next_event(self, step: int) -> int:
        return self._next

    def update(self, sim, step: int) -> Command3D:
        self._next = step + self.every
        g, dt, gains = GRAVITY_MPS2, self.dt, self.gains
        # plain floats throughout: this runs at 200 Hz and numpy's small-array calls would cost
        # more than the physics
        position = sim.body_pos()
        velocity = sim.body_velocity3()
        roll, pitch, yaw = sim.attitude()
        wx, wy, wz = sim.body_rates()
        zeta = gains.damping
        # horizontal position and height: desired accelerations (world)
        wp, wh = gains.position_radps, gains.height_radps
        target, tv, integral = self.target, self.target_velocity, self._int_pos
        acc = [0.0, 0.0, 0.0]
        for i, w in ((0, wp), (1, wp), (2, wh)):
            e = float(target[i]) - float(position[i])
            integral[i] = max(-2.0, min(2.0, integral[i] + e * dt))
            acc[i] = (w * w * e - 2 * zeta * w * (velocity[i] - float(tv[i]))
                      + gains.integral_per_s * w * w * integral[i])
        cr, cp = math.cos(roll), math.cos(pitch)
        full = sim.forces.max_thrust_n
        thrust = self.mass_kg * (g + acc[2]) / max(0.5, cr * cp)
        throttle = min(1.0, max(0.0, thrust / full)) if full > 0 else 0.0
        # attitude targets in the heading frame
        ch, sh = math.cos(yaw), math.sin(yaw)
        ax_h = ch * acc[0] + sh * acc[1]
        ay_h = -sh * acc[0] + ch * acc[1]
        if self._vane_push:  # the vanes' own side force pushes the body (low-passed: the
            ay_h -= self._vane_push[0] / self.mass_kg  # tilt loop must not chase its own vanes)
            ax_h -= self._vane_push[1] / self.mass_kg
        tilt = math.radians(gains.max_tilt_deg)
        roll_t = max(-tilt, min(tilt, math.atan2(-ay_h, g)))
        pitch_t = max(-tilt, min(tilt, math.atan2(-ax_h, g)))
        self.targets_rad = (roll_t, pitch_t)
        wa = gains.attitude_radps
        e_att = (roll_t - roll, pitch_t - pitch)
        ia, held = self._int_att, self._saturated
        for n in range(2):  # no integration into a saturated actuator (anti-windup)
            if held[n] == 0 or (held[n] > 0) != (e_att[n] > 0):
                ia[n] = max(-0.5, min(0.5, ia[n] + e_att[n] * dt))
        ki = gains.attitude_integral_per_s
        roll_acc = wa * wa * (e_att[0] + ki * self._int_att[0]) - 2 * zeta * wa * wx
        pitch_acc = wa * wa * (e_att[1] + ki * self._int_att[1]) - 2 * zeta * wa * (-wy)
        wyaw = gains.yaw_radps
        e_yaw = math.remainder(self.heading - yaw, 2 * math.pi)
        yaw_acc = wyaw * wyaw * e_yaw - 2 * zeta * wyaw * wz
        tau = (self.inertia[0] * roll_acc, self.inertia[1] * pitch_acc, self.inertia[2] * yaw_acc)
        self.torque_demand = tau
        out = Command3D(throttle=throttle)
        self.allocate(tau, throttle * full, out)
        return out

    def allocate(self, torque_nm: tuple[float, float, float], thrust_n: float,
                 out: Command3D) -> Command3D:
        """Turn a body torque demand (roll, pitch nose up, yaw; N m) at ``thrust_n`` into the
        design's actuator commands, written into ``out``: the yaw split of the contra-rotating
        pair, and the vanes' deflections or the slider's set-point (nothing for "none"). A
        pilot with its own attitude laws (the planar pilot's pitch through the legs, say) can
        call this alone for the roll it cannot make."""
        # plain floats and conditional expressions (what max/min would return, the same
        # comparisons): this runs at every attitude event
        dt = self.dt
        yaw_k = self._yaw_k
        if thrust_n > 0 and yaw_k > 0:
            s = torque_nm[2] / (yaw_k * thrust_n)
            s = s if s < 1.0 else 1.0
            out.yaw_split = s if s > -1.0 else -1.0
        part = self.part
        if part is None or thrust_n <= 0:
            return out
        if part.kind == "vanes":
            if self.built is not self._vanes_of:
                self._take_vanes()
            # gain, the lever from the torso origin (where the torque demand acts), the limit
            gain, lever, lim = self._vane_values
            per_rad = gain * thrust_n * lever
            want_roll, want_pitch = torque_nm[0] / per_rad, torque_nm[1] / per_rad
            roll = want_roll if want_roll < lim else lim
            roll = roll if roll > -lim else -lim
            pitch = want_pitch if want_pitch < lim else lim
            pitch = pitch if pitch > -lim else -lim
            out.vanes = (roll, pitch)
            self._saturated = [0 if -lim <= want_roll <= lim else (1 if want_roll > 0 else -1),
                               0 if -lim <= want_pitch <= lim else (1 if want_pitch > 0 else -1)]
            k_t = gain * thrust_n
            a = dt / PUSH_FILTER_S
            old = self._vane_push or (0.0, 0.0)
            self._vane_push = (old[0] + a * (k_t * roll - old[0]),
                               old[1] + a * (k_t * pitch - old[1]))
        elif part.kind == "slider":
            travel = part.travel_mm / 1000.0
            # a positive roll torque wants the centre of mass toward -y: the packs to -y
            want = -torque_nm[0] * self.mass_kg / (thrust_n * self._packs_kg)
            # low-passed at twice the roll loop: the legs' spin rocks the body faster than the
            # slider can follow, and chasing it only saturates the slider's speed
            a = 1.0 - math.exp(-2.0 * self.gains.attitude_radps * dt)
            self._slider_want += a * (want - self._slider_want)
            want = self._slider_want
            step_m = part.speed_mmps / 1000.0 * dt
            self._slider += max(-step_m, min(step_m, want - self._slider))
            self._slider = max(-travel, min(travel, self._slider))
            out.slider_m = self._slider
            # no integration past the travel's end (anti-windup, as for the vanes; the sign is
            # the torque's, which is the set-point's opposite)
            self._saturated = [0 if -travel <= want <= travel else (-1 if want > 0 else 1), 0]
        return out

    def _take_vanes(self) -> None:
        """The vanes' gain, lever arm and limit as one tuple of floats (made again if ``built``
        is replaced)."""
        built = self._vanes_of = self.built
        self._vane_values = (built.vanes.gain_per_rad, built.part.below_centre_m,
                             built.vanes.limit_rad)


KEEPER_GAINS = AttitudeGains(attitude_radps=16.0, attitude_integral_per_s=4.0)
"""``RollKeeper``'s gains: the cascade's, with a stiffer roll loop (16 rad/s, still under the
vanes' 33 rad/s lag) and a faster integral: at lift-off a CoM offset's torque arrives at once
(the legs held it until then); at 12 rad/s and 2 /s a 5 mm offset rolled the pond's 3D robot to
14.9 deg in flight against the 15 deg limit, at 16 and 4 /s to 13.8 deg (40 random worlds)."""

FLIGHT_S = 1.0
"""A contact after this long in the air is a landing (a take-off's bounce is not)."""


class RollKeeper(AttitudeController):
    """Roll level (tilted to hold the line ``line_y_m`` against the wind: with
    ``line_at_liftoff``, the y where the robot left the ground, so a walk's drift is not
    corrected at full tilt just after lift-off), heading held by the pair's split; x, z and
    pitch are another pilot's (module docstring). With no thrust it commands the vanes straight
    and the split even (nothing, once they are), and forgets its integrals. On the ground with
    thrust on (the take-off and landing ramps, and any bounce after a landing) the roll loop's
    PD alone holds the body level: no line, no integrals, the split even (a CoM offset would
    roll the body as the legs unload and it would leave the ground tilted and sliding
    sideways)."""

    default_gains = KEEPER_GAINS

    def __init__(self, sim, built: Build3D, line_y_m: float = 0.0, heading: float = 0.0,
                 gains: AttitudeGains | None = None, line_at_liftoff: bool = True):
        super().__init__(sim, built, target=(0.0, line_y_m, 0.0), heading=heading,
                         gains=gains)
        self.line_y_m = line_y_m
        self.line_at_liftoff = line_at_liftoff
        self._airborne = False
        self._landing = False
        self._air_s = 0.0  # time in the air since the thrust came on
        self._gains_of = self._sim_of = self._idle_of = None

    def update(self, sim, step: int) -> Command3D:
        self._next = step + self.every
        thrust = sim.forces.thrust_n
        # with no thrust the answer below does not depend on the contacts: not looked up
        grounded = thrust <= 0.0 or sim.in_contact()
        if grounded and self._air_s >= FLIGHT_S:
            self._landing = True  # down after a flight: a bounce is not a new flight
        if thrust <= 0.0 or grounded or self._landing:
            self._airborne = False
            self._int_pos[1] = 0.0
            self._int_att[0] = 0.0
            self._vane_push = None
            self.torque_demand = (0.0, 0.0, 0.0)
            if thrust <= 0.0:
                self._landing = False
                self._air_s = 0.0
                if self._straight_and_even(sim.forces):
                    return None  # already so (walking, standing): nothing to command
                return Command3D(vanes=(0.0, 0.0), yaw_split=0.0)
            roll = sim.attitude()[0]
            wa, zeta = self.gains.attitude_radps, self.gains.damping
            tau = (self.inertia[0] * (-wa * wa * roll - 2 * zeta * wa * sim.body_rates()[0]),
                   0.0, 0.0)
            self.torque_demand = tau
            return self.allocate(tau, thrust, Command3D(yaw_split=0.0))
        g, dt = GRAVITY_MPS2, self.dt
        self._air_s += dt
        if self.gains is not self._gains_of:
            self._take_gains()
        zeta, wp, ki_pos, tilt, wa, ki_att, wyaw = self._gain_values
        if sim is not self._sim_of:
            self._take_views(sim)
        qpos, qvel, xpos, iq, iv, ir, iy = self._views
        y = xpos[iy]
        if not self._airborne:
            self._airborne = True
            if self.line_at_liftoff:
                self.line_y_m = y
        vy = qvel[iv + 1]
        roll, yaw = roll_yaw_from_quat(qpos[iq], qpos[iq + 1], qpos[iq + 2], qpos[iq + 3])
        wx, wz = qvel[ir], qvel[ir + 2]
        e = self.line_y_m - y
        i_y = self._int_pos[1] + e * dt
        i_y = i_y if i_y < 2.0 else 2.0
        i_y = self._int_pos[1] = i_y if i_y > -2.0 else -2.0
        a_y = wp * wp * e - 2 * zeta * wp * vy + ki_pos * wp * wp * i_y
        ay_h = math.cos(yaw) * a_y  # the heading frame's y (x is the other pilot's)
        if self._vane_push:
            ay_h -= self._vane_push[0] / self.mass_kg
        roll_t = math.atan2(-ay_h, g)
        roll_t = roll_t if roll_t < tilt else tilt
        roll_t = roll_t if roll_t > -tilt else -tilt
        self.targets_rad = (roll_t, 0.0)
        e_roll = roll_t - roll
        held = self._saturated[0]
        if held == 0 or (held > 0) != (e_roll > 0):
            i_roll = self._int_att[0] + e_roll * dt
            i_roll = i_roll if i_roll < 0.5 else 0.5
            self._int_att[0] = i_roll if i_roll > -0.5 else -0.5
        roll_acc = wa * wa * (e_roll + ki_att * self._int_att[0]) - 2 * zeta * wa * wx
        e_yaw = math.remainder(self.heading - yaw, 2 * math.pi)
        yaw_acc = wyaw * wyaw * e_yaw - 2 * zeta * wyaw * wz
        tau = (self.inertia[0] * roll_acc, 0.0, self.inertia[2] * yaw_acc)
        self.torque_demand = tau
        return self.allocate(tau, thrust, Command3D())

    def _straight_and_even(self, forces) -> bool:
        """Whether the vanes are commanded straight and every split even already (read through
        views on the force model's arrays, made again if one is replaced)."""
        arrays = (forces.vane_command, forces.yaw_split)
        if self._idle_of is None or arrays[0] is not self._idle_of[0] \
                or arrays[1] is not self._idle_of[1]:
            self._idle_of = arrays
            self._idle_views = (memoryview(arrays[0]), memoryview(arrays[1]))
        vanes, split = self._idle_views
        return vanes[0] == 0.0 and vanes[1] == 0.0 and not any(split)

    def _take_gains(self) -> None:
        """The gains the flight branch uses, as one tuple of floats (made again if ``gains`` is
        replaced)."""
        gains = self._gains_of = self.gains
        self._gain_values = (gains.damping, gains.position_radps, gains.integral_per_s,
                             math.radians(gains.max_tilt_deg), gains.attitude_radps,
                             gains.attitude_integral_per_s, gains.yaw_radps)

    def _take_views(self, sim) -> None:
        """Flat memoryviews on ``sim``'s state and the addresses the flight branch reads: the
        free joint's quaternion (as ``Simulation3D.attitude``), the torso's velocity and body
        rates, and its world y as ``body_pos`` has it (``xpos``)."""
        self._sim_of = sim
        d, idx = sim.data, sim.index
        self._views = (memoryview(d.qpos), memoryview(d.qvel),
                       memoryview(d.xpos).cast("B").cast("d"), idx.qpos_quat, idx.dof_x,
                       idx.dof_roll, 3 * idx.torso + 1)


@dataclass(frozen=True)
class SteeringGains:
    """Heading and line keeping on the ground: sweep difference per radian of heading error, the
    heading target per metre off the line, and their limits."""

    sweep_per_rad: float = 1.0
    max_sweep_difference_rad: float = 0.3
    heading_per_m: float = 0.5
    max_heading_rad: float = math.radians(15.0)


class SteeredGait(SplitGait):
    """RHex's way of steering: the Buehler clock with a different stance sweep on each side.

    Two ``control.gait.Gait`` clocks with the same period and duty factor run in step, one for
    the left legs and one for the right; the left sweep is s - delta, the right s + delta, so the
    side with the larger sweep pushes farther each stride and the robot turns toward the other
    (delta > 0 turns it left, toward +yaw). delta = k_psi (psi* - psi) (within its limit),
    psi* = psi_0 - k_y (y - y*) (within its limit): the
    heading is held and the line y* kept. delta changes only at the clock's segment boundaries
    (where the gait commands anyway). A ``Simulation3D`` controller; ``start(sim)`` arms it.

    It has ``control.gait.Gait``'s interface too (``start``, ``stop``, ``next_event``,
    ``command(sim, step, out)``), so a pilot that drives a ``Gait`` itself can drive this one
    instead (the pond and wall missions on the 3D robot: ``missions.hybrid``)."""

    COMMAND = Command3D

    def __init__(self, clock: BuehlerClock | None = None, line_y_m: float = 0.0,
                 heading: float = 0.0, gains: SteeringGains | None = None,
                 ramp_s: float = 0.3):
        super().__init__(clock, ramp_s)
        self.gains = gains or SteeringGains()
        self.line_y_m, self.heading = line_y_m, heading

    def sweep_difference_for(self, sim) -> float:
        g = self.gains
        wanted = -g.heading_per_m * (sim.body_y() - self.line_y_m)
        wanted = self.heading + max(-g.max_heading_rad, min(g.max_heading_rad, wanted))
        error = math.remainder(wanted - sim.yaw, 2 * math.pi)
        return max(-g.max_sweep_difference_rad,
                   min(g.max_sweep_difference_rad, g.sweep_per_rad * error))
