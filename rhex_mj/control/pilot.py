"""The hybrid controller: walk or stand, take off, climb, cruise, descend, land, walk or stand again.

One ``Pilot`` is the mission's only controller (it drives the gait on the ground itself). Phases
switch on the robot's state (height, speed, contact, x against the mission's geometry), never on
the clock alone. In flight, at ``control_hz``:

- **thrust**: height -> climb-rate command -> vertical-acceleration command (proportional, plus
  an integral that learns a mass or thrust the model has wrong) ->
  T = (M (g + a_z) + drag) / cos(pitch), clipped to the thrust the design has;
- **x**: position -> forward-speed command -> acceleration a_x -> pitch target -atan(a_x / g)
  (nose down pushes forward: the thrust axis is the body z), limited to ``max_pitch_deg``;
- **pitch**: a PD on pitch gives a body torque tau = kp e - kd pitch_rate (kp = I w^2,
  kd = 2 zeta w I from the model's pitch inertia I); the front legs' hip motors apply it. A hip
  torque spins its leg one way and the body the other (thesis §4.1), so tau over one control
  interval is an angular-momentum step tau dt, which the legs take as a speed step
  tau dt / (2 I_leg). The legs are speed servos (``gait.command_hip``).

Four facts about flying with legs as reaction wheels (``shared/FLIGHT-NOTES.md``, and what this
simulator showed) shape the leg patterns, all computed from the model rather than typed in:

- **trim**: with the legs standing the CoM is ~1 mm ahead of the thrust line; at full thrust that
  pitches the nose down. Before take-off the legs go to the angle that puts the CoM on the thrust
  line (``Airframe.trim``: each leg's CoM straight below its hip for a central thruster).
- **pairs half a turn apart**: a spinning leg is a pendulum under thrust, and its swinging CoM
  torques the body. The two legs of the wheel pair (front left and right) fly half a turn
  apart, so their combined CoM stays on the hip axis whatever their common angle: the body feels
  no torque from their spinning, only the motors' torque.
- **momentum**: only thrust acting through a CoM offset can change the robot's angular momentum
  in the air. The middle and rear pairs are *tabs*: tilted a little off the trim they move the
  CoM off the thrust line and the thrust torques the body, which steers the robot's angular
  momentum about its CoM to zero: the wheel legs neither run away (pitfall 2) nor
  land spinning (pitfall 5). A take-off from a walk first catches the gait's leg momentum in the
  front and middle pairs (spinning on at the speed that stops the body's pitch rate).
- **yaw**: the fans' torques cancel and no force in the air has a yaw arm, so a yaw rate the
  robot has at lift-off stays for the whole flight, and a yawed body's legs pitch it by only
  cos(yaw) (the PD divides by it). Standing, the robot lifts off without one; walking, the
  tripod gait's last ground forces leave ~0.1-0.4 rad/s however slowly the thrust takes the
  weight off (``takeoff_ramp_s``), enough to turn it tens of degrees over the pond. So the pond
  mission walks to its take-off point, stops, and takes off standing (``takeoff = "halt"``);
  ``"walk"`` is the thesis's fans-on-while-walking, kept for study. Either way the robot lands
  standing, hovering over its landing point, and walks on once its legs have stood up.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import mujoco
import numpy as np

from rhex_mj.hardware.charge import Battery, current_share
from rhex_mj.errors import RhexError
from rhex_mj.physics.forces import GRAVITY_MPS2, ForceModel
from rhex_mj.control.gait import TWO_PI, BuehlerClock, Gait, command_hip, nearest_turn
from rhex_mj.physics.model import RobotIndex

PHASES = ("stand", "walk", "take-off", "climb", "cruise", "descend", "land", "refused", "failed")
"""Phase names; the log's ``phase`` column holds the index into this tuple."""
STAND, WALK, TAKEOFF, CLIMB, CRUISE, DESCEND, LAND, REFUSED, FAILED = range(len(PHASES))

TAKEOFFS = ("walk", "halt", "stand")
"""walk: the fans come on while walking; halt: walk, stop at the take-off point, take off from
standing; stand: the mission starts standing."""

STAND_UP_S = 1.0
"""Once the thrust is off after touchdown the legs stand up over this long (the wheel pair's
raised leg first joins its partner in half of it)."""

SLOW_BEAT = 10
"""In flight the flywheel and tab loops run every SLOW_BEAT-th event (10 Hz); the PD every event."""

GROUND_BEAT = 4
"""On the ground the pilot runs every GROUND_BEAT-th control interval (its glides are at constant
speed, so they are exact at any beat)."""

A_Z_TRIM_MAX = 0.25 * GRAVITY_MPS2
"""The climb-rate integral may make up for a mass or thrust that is off by up to a quarter."""

LIFT_M = 0.04
"""Lift-off: no contact and the body this much above its standing height (a walking robot's
own short hops stay lower)."""

PAIRS = ((0, 1), (2, 3), (4, 5))
"""Left/right leg pairs (indices into LEGS): front, middle, rear."""
FRONT = 0


def smoothstep(s: float) -> float:
    """0 -> 1 with zero slope at both ends (for glides without a jolt)."""
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return s * s * (3.0 - 2.0 * s)


# -- what the model says about flying ------------------------------------------------------------

@dataclass(frozen=True)
class Airframe:
    """Mass, thrust, inertias and trims of one compiled design (all read from the model)."""

    mass_kg: float
    max_thrust_n: float
    pitch_inertia: float  # the whole robot about the pitch axis, kg m^2
    leg_inertia: float  # one leg about its hip, kg m^2
    reach_m: float  # body centre above the lowest robot point, standing
    drag_k: float  # vertical drag F = -k v|v|
    leg_mass: tuple[float, ...]  # per leg (LEGS order), kg
    leg_com: tuple[tuple[float, float], ...]  # each leg's CoM (x, z) from its hip at angle 0, m
    com_need: float  # sum of m x' the legs' CoMs must make (from their hips) for a CoM on the thrust line

    @property
    def weight_n(self) -> float:
        return self.mass_kg * GRAVITY_MPS2

    @property
    def thrust_to_weight(self) -> float:
        return self.max_thrust_n / self.weight_n

    @property
    def trim_angle(self) -> float:
        """All six legs at this angle put the CoM on the thrust line (the take-off pose)."""
        return self.trim(range(6))[0]

    def trim(self, legs) -> tuple[float, float]:
        """The common angle of ``legs`` that puts the CoM on the thrust line, the others' CoMs
        sitting on their hips (pairs half a turn apart), and the CoM offset left (m, 0 if it can).

        A leg's CoM at angle a lies x' = x cos a + z sin a ahead of its hip (it turns about +y);
        solving sum m x' = need gives two angles: the one nearest straight down is taken."""
        legs = list(legs)
        a = sum(self.leg_mass[i] * self.leg_com[i][0] for i in legs)
        b = sum(self.leg_mass[i] * self.leg_com[i][1] for i in legs)
        r, beta = math.hypot(a, b), math.atan2(b, a)
        c = max(-1.0, min(1.0, self.com_need / r)) if r > 0 else 0.0
        roots = (beta + math.acos(c), beta - math.acos(c))
        angle = min((math.remainder(x, TWO_PI) for x in roots), key=abs)
        got = a * math.cos(angle) + b * math.sin(angle)
        return angle, (self.com_need - got) / self.mass_kg

    def com_slope(self, legs, angle: float) -> float:
        """d(CoM x)/d(angle) when ``legs`` turn together about ``angle``, m/rad."""
        return sum(self.leg_mass[i] * (-self.leg_com[i][0] * math.sin(angle)
                                       + self.leg_com[i][1] * math.cos(angle))
                   for i in legs) / self.mass_kg

    @classmethod
    def of(cls, model: mujoco.MjModel, forces: ForceModel) -> "Airframe":
        idx = RobotIndex.of(model)
        d = mujoco.MjData(model)
        key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "stand")
        if key >= 0:
            mujoco.mj_resetDataKeyframe(model, d, key)
        mujoco.mj_forward(model, d)
        full = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, d, full)
        torso_pos = d.xpos[idx.torso].copy()
        mass = float(model.body_subtreemass[idx.torso])
        # CoM x in the torso frame (the keyframe's torso is level): fixed parts + legs(angles)
        legs = set(int(b) for b in idx.leg_bodies)
        fixed_mx = sum(model.body_mass[b] * (d.xipos[b][0] - torso_pos[0])
                       for b in range(1, model.nbody)
                       if b not in legs and _in_subtree(model, b, idx.torso))
        leg_m = [float(model.body_mass[b]) for b in idx.leg_bodies]
        hip_mx = sum(m * model.body_pos[b][0] for m, b in zip(leg_m, idx.leg_bodies))
        need = mass * _thrust_line_x(model, d, forces, torso_pos) - fixed_mx - hip_mx
        return cls(mass_kg=mass, max_thrust_n=forces.max_thrust_n,
                   pitch_inertia=float(full[idx.dof_pitch, idx.dof_pitch]),
                   leg_inertia=float(full[idx.hip_dof[0], idx.hip_dof[0]]),
                   reach_m=float(torso_pos[2] - _lowest_point(model, d, idx)),
                   drag_k=forces.env.drag_coefficient, leg_mass=tuple(leg_m),
                   leg_com=tuple((float(model.body_ipos[b][0]), float(model.body_ipos[b][2]))
                                 for b in idx.leg_bodies),
                   com_need=float(need))


def _in_subtree(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = int(model.body_parentid[body])
    return False


def _thrust_line_x(model, d, forces: ForceModel, torso_pos) -> float:
    """x (torso frame) of the thrust's line: the thrust-weighted mean of the thruster sites."""
    total = sum(t.max_thrust_n for t in forces.thrusters)
    if total <= 0:
        return 0.0
    x = 0.0
    for t in forces.thrusters:
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, t.site)
        x += t.max_thrust_n * (d.site_xpos[sid][0] - torso_pos[0])
    return x / total


def _lowest_point(model, d, idx: RobotIndex) -> float:
    """World z of the lowest point of the robot's colliding geoms (their bounding boxes)."""
    return float(geom_bounds(model, d, idx.robot_geoms)[:, 2].min())


def geom_bounds(model, d, geoms: np.ndarray) -> np.ndarray:
    """World-aligned bounding boxes of ``geoms``: rows (x_lo, x_hi, z_lo, z_hi)."""
    aabb = model.geom_aabb[geoms]  # centre (3) and half sizes (3) in the geom frame
    rot = d.geom_xmat[geoms].reshape(-1, 3, 3)
    centre = d.geom_xpos[geoms] + np.einsum("gij,gj->gi", rot, aabb[:, :3])
    half = np.einsum("gij,gj->gi", np.abs(rot), aabb[:, 3:])
    return np.stack([centre[:, 0] - half[:, 0], centre[:, 0] + half[:, 0],
                     centre[:, 2] - half[:, 2], centre[:, 2] + half[:, 2]], axis=1)


def angular_momentum_y(model, d, bodies: np.ndarray, torso: int) -> float:
    """The robot's angular momentum about its CoM, world y component (+y; pitch is about -y).

    MuJoCo's ``subtree_angmom`` gives the same but relies on the masses summed at compile time
    (``body_subtreemass``), so a model whose masses were edited afterwards (a sweep's mass
    scatter) reads wrong there; this sums the bodies' own masses and velocities. ``d.cvel`` is
    each body's spatial velocity about the tree's reference point ``subtree_com[torso]``."""
    cvel = d.cvel[bodies]
    w = cvel[:, :3]
    x = d.xipos[bodies]
    dr = x - d.subtree_com[torso]
    vx = cvel[:, 3] + w[:, 1] * dr[:, 2] - w[:, 2] * dr[:, 1]  # CoM velocities (x, z)
    vz = cvel[:, 5] + w[:, 0] * dr[:, 1] - w[:, 1] * dr[:, 0]
    mass = model.body_mass[bodies]
    com = mass @ x / mass.sum()
    rot = d.ximat[bodies].reshape(-1, 3, 3)
    spin = np.einsum("bji,bj->bi", rot, w) * model.body_inertia[bodies]  # I R^T w, body frames
    return float(np.einsum("bj,bj->", rot[:, 1, :], spin)
                 + mass @ ((x[:, 2] - com[2]) * vx - (x[:, 0] - com[0]) * vz))


def robot_bodies(model, torso: int) -> np.ndarray:
    """The torso and every body in its tree (legs, fans, packs, payload)."""
    return np.array([b for b in range(1, model.nbody) if model.body_rootid[b] == torso])


# -- the plan and the gains ----------------------------------------------------------------------

@dataclass(frozen=True)
class FlightPlan:
    """Where to go, from the mission's geometry (world frame, body-centre heights)."""

    takeoff: str  # one of TAKEOFFS
    takeoff_x_m: float  # walk/halt: the fans come on (or the robot stops) here
    safe_z_m: float  # climb until the body is this high before flying on
    cruise_z_m: float
    descent_x_m: float  # hover here and sink (or, with a landing speed, sink once past here)
    landing_speed_mps: float  # forward speed through the descent (0: hover-land)
    surface: Callable[[float], float]  # ground height under x (what the robot lands on)
    description: str = "the flight"  # said in a refusal: "the flight over the 7 m wall"
    settle_s: float = 0.8  # stand: hold the trimmed pose this long, still, before take-off
    walk_on: bool = False  # after landing: walk on (the gait) or stand


@dataclass(frozen=True)
class Gains:
    """The ``[pilot]`` section's numbers (units in the names)."""

    cruise_speed_mps: float = 1.0
    climb_rate_mps: float = 2.0
    descent_rate_mps: float = 1.0
    touchdown_rate_mps: float = 0.25
    descent_gain_per_s: float = 0.8
    altitude_gain_per_s: float = 1.2
    climb_rate_gain_per_s: float = 4.0
    climb_rate_integral_per_s2: float = 1.5
    position_gain_per_s: float = 0.6
    speed_gain_per_s: float = 1.0
    max_pitch_deg: float = 17.0
    pitch_natural_hz: float = 0.8
    pitch_damping_ratio: float = 0.9
    max_leg_speed_rad_s: float = 70.0
    control_hz: float = 200.0
    takeoff_ramp_s: float = 0.5
    blend_s: float = 0.25
    land_ramp_s: float = 0.6
    share_s: float = 1.0
    momentum_gain_per_s: float = 1.0
    max_tab_rad: float = 1.0
    tab_speed_rad_s: float = 8.0
    min_thrust_to_weight: float = 1.05
    max_trim_offset_mm: float = 0.5  # CoM left off the thrust line by the best leg trim, at most
    reserve_fraction: float = 0.15
    battery_check: bool = True  # False: fly even if the estimate says the charge will not do


# -- leg patterns --------------------------------------------------------------------------------
# Each pattern commands the hip servos at the pilot's events: the set-angle where the pattern is
# now and the set-speed that carries it to where the pattern is at the next event, so MuJoCo's
# intvelocity servo integrates the motion exactly in between.

class Glide:
    """Every leg from its set-angle to ``target`` at constant speed, then held (on the ground)."""

    def __init__(self, t0: float, start, target, seconds: float):
        self.t0, self.span = t0, seconds
        self.start = [float(a) for a in start]
        self.target = [float(a) for a in target]

    def command(self, sim, t: float, dt: float) -> bool:
        """Command the legs; True once the glide is over (the legs then hold still)."""
        s0 = min(1.0, (t - self.t0) / self.span) if self.span > 0 else 1.0
        s1 = min(1.0, (t + dt - self.t0) / self.span) if self.span > 0 else 1.0
        for leg, (a, b) in enumerate(zip(self.start, self.target)):
            command_hip(sim, leg, a + s0 * (b - a), (s1 - s0) * (b - a) / dt)
        return s0 >= 1.0


WHEEL, FLYWHEEL, TAB = "wheel", "flywheel", "tab"


class Pairs:
    """The flight pattern: each left/right pair about a common angle, in one of three roles.

    - ``wheel`` (the front pair): half a turn apart; its common speed is the pitch PD's;
    - ``flywheel``: half a turn apart, spinning to hold momentum the legs had (walking take-off);
    - ``tab``: both legs together at a set angle near the trim, moving the CoM a little off the
      thrust line so that the thrust torques the body: the one way to change the robot's
      angular momentum in the air (the pilot uses it to steer the legs' speeds where it wants).

    A pair's half-split (half the angle between its legs) glides from its value at the switch to
    pi/2 + k pi (spinning pairs: equal and opposite moves, no net momentum) or to 0 (tabs). Every
    pair's common angle is integrated event by event at the speed set for the interval."""

    def __init__(self, t0: float, angles, roles: tuple[str, str, str], blend_s: float):
        self.t0, self.blend_s, self.roles = t0, blend_s, roles
        self.t = t0
        self.common, self.split0, self.split1 = [], [], []
        for (left, right), role in zip(PAIRS, roles):
            c, s = 0.5 * (angles[left] + angles[right]), 0.5 * (angles[left] - angles[right])
            self.common.append(c)
            self.split0.append(s)
            self.split1.append(math.pi * round(s / math.pi) if role == TAB else  # legs together
                               math.pi / 2 + math.pi * round((s - math.pi / 2) / math.pi))
        self.speed = [0.0, 0.0, 0.0]

    def advance(self, t: float) -> None:
        """Carry every common angle to time t at the speeds it ran since."""
        dt = t - self.t
        for p in range(3):
            self.common[p] += self.speed[p] * dt
        self.t = t

    def steer(self, pair: int, angle: float, dt: float, max_speed: float) -> None:
        """Set a pair's speed so its common angle reaches ``angle`` in ``dt`` (speed-limited)."""
        v = (angle - self.common[pair]) / dt
        self.speed[pair] = max(-max_speed, min(max_speed, v))

    def pair_angles(self, p: int, t: float) -> tuple[float, float]:
        """(left, right) angles of pair p at time t."""
        w = smoothstep((t - self.t0) / self.blend_s)
        c = self.common[p] + self.speed[p] * (t - self.t)
        s = self.split0[p] + w * (self.split1[p] - self.split0[p])
        return c + s, c - s

    def angles(self, t: float) -> list[float]:
        out = [0.0] * 6
        for p, (left, right) in enumerate(PAIRS):
            out[left], out[right] = self.pair_angles(p, t)
        return out

    def blending(self, t: float) -> bool:
        return t - self.t0 < self.blend_s + 1e-9

    def command(self, sim, t: float, dt: float, pairs=(0, 1, 2)) -> None:
        """Command the legs of ``pairs`` (a pair not commanded turns on at its last speed, as
        ``advance`` assumes)."""
        for p in pairs:
            (l0, r0), (l1, r1) = self.pair_angles(p, t), self.pair_angles(p, t + dt)
            left, right = PAIRS[p]
            command_hip(sim, left, l0, (l1 - l0) / dt)
            command_hip(sim, right, r0, (r1 - r0) / dt)


# -- the pilot -----------------------------------------------------------------------------------

class Pilot:
    """The mission's controller: phases, thrust, pitch, legs and battery (see the module doc)."""

    def __init__(self, plan: FlightPlan, gains: Gains, airframe: Airframe, battery: Battery,
                 clock: BuehlerClock, ramp_s: float = 0.3):
        if plan.takeoff not in TAKEOFFS:
            raise RhexError(f"pilot.takeoff must be one of {', '.join(TAKEOFFS)}, got {plan.takeoff!r}")
        self.plan, self.gains, self.air, self.battery, self.clock = plan, gains, airframe, battery, clock
        w = TWO_PI * gains.pitch_natural_hz
        self.kp = airframe.pitch_inertia * w * w  # N m / rad
        self.kd = 2.0 * gains.pitch_damping_ratio * w * airframe.pitch_inertia  # N m s / rad
        self._walk = Gait(clock, ramp_s=ramp_s)
        self._gait: Gait | None = None
        self._legs = None  # Glide | Pairs | None
        self.phase = STAND
        self.refusal = self.preflight()
        self.failure: str | None = None
        self.throttle = 0.0
        self.pitch_target = 0.0
        self.touchdown: dict | None = None  # first contact after flying: t, x, z, vz, vx, pitch
        self.liftoff_t: float | None = None
        self.collision: dict | None = None  # first contact while climbing or cruising
        self.phase_times: dict[str, float] = {}
        self.done_at: float | None = None  # when the robot went into its last phase
        self.max_leg_speed = 0.0  # the front (wheel) legs' fastest set-speed in flight, rad/s
        self.flywheel_speed = 0.0  # the spinning pairs' speed just after lift-off, rad/s
        self.momentum = 0.0  # the robot's angular momentum about the pitch axis (+y), N m s
        self.trim_residual_m = 0.0
        self._tab_slope = 0.0
        self._skip_wait = False  # set by next_phase(): take off now, not at the planned point

    # -- before flying ------------------------------------------------------------------------
    def preflight(self) -> str | None:
        """Why the robot must not take off (in words), or None: thrust and battery, up front."""
        air, g, plan = self.air, self.gains, self.plan
        if air.thrust_to_weight < g.min_thrust_to_weight:
            return (f"not enough thrust: full thrust is {air.max_thrust_n:.1f} N "
                    f"({air.max_thrust_n / GRAVITY_MPS2:.2f} kgf) for a {air.mass_kg:.2f} kg robot "
                    f"({air.weight_n:.1f} N), thrust/weight {air.thrust_to_weight:.2f} < "
                    f"{g.min_thrust_to_weight:g}: it cannot lift off, so it stayed on the ground")
        _, offset_m = air.trim(range(6))
        if abs(offset_m) * 1000 > g.max_trim_offset_mm:
            return (f"cannot balance: with every leg trimmed the centre of mass still sits "
                    f"{abs(offset_m) * 1000:.1f} mm {'ahead of' if offset_m < 0 else 'behind'} the "
                    f"thrust line (at most {g.max_trim_offset_mm:g} mm flies): the thrust would "
                    f"flip it at lift-off, so it stayed on the ground (place the parts "
                    f"symmetrically, e.g. an even number of packs)")
        need = self.estimated_flight_share()
        have = self.battery.remaining - g.reserve_fraction
        if need > have and g.battery_check:
            hover = air.weight_n / air.max_thrust_n
            return (f"not enough battery: {plan.description} needs about {100 * need:.0f} % of the "
                    f"charge ({self.estimated_flight_s():.0f} s of flight; the battery lasts "
                    f"{self.battery.endurance_s / current_share(hover, self.battery.exponent):.0f} s "
                    f"at hover) but only {100 * max(have, 0):.0f} % is there above the "
                    f"{100 * g.reserve_fraction:.0f} % reserve, so it stayed on the ground")
        return None

    def _flight_segments(self) -> list[tuple[float, float]]:
        """(seconds, throttle) of the planned flight, for the battery estimate."""
        air, g, plan = self.air, self.gains, self.plan
        hover = air.weight_n / air.max_thrust_n
        z0 = plan.surface(plan.takeoff_x_m) + air.reach_m
        climb = max(0.0, plan.cruise_z_m - z0)
        v = g.climb_rate_mps
        climb_u = min(1.0, (air.weight_n + air.drag_k * v * v) / air.max_thrust_n)
        dist = abs(plan.descent_x_m - plan.takeoff_x_m)
        tilt = 1.0 / math.cos(math.radians(g.max_pitch_deg) / 2)
        sink = max(0.0, plan.cruise_z_m - plan.surface(plan.descent_x_m) - air.reach_m)
        brake = 0.5 * max(0.0, (air.max_thrust_n - air.weight_n) / air.mass_kg)
        t_sink, h = 0.0, sink  # the descent's rate shrinks with height: integrate it (as flown)
        while h > 0.0:
            rate = min(g.descent_rate_mps, max(g.touchdown_rate_mps, g.descent_gain_per_s * h),
                       math.sqrt(g.touchdown_rate_mps ** 2 + 2.0 * brake * h))
            t_sink += 0.01
            h -= rate * 0.01
        settle = 2.0 / g.altitude_gain_per_s + 2.0 / g.position_gain_per_s  # closing in on targets
        return [(g.takeoff_ramp_s + climb / v, climb_u),
                (dist / g.cruise_speed_mps + settle, hover * tilt),
                (t_sink, hover), (g.land_ramp_s / 2, hover)]

    def estimated_flight_s(self) -> float:
        return sum(t for t, _ in self._flight_segments())

    def estimated_flight_share(self) -> float:
        """Share of the usable charge the planned flight draws (10 % margin on top)."""
        return 1.1 * sum(self.battery.share_for(min(u, 1.0), t) for t, u in self._flight_segments())

    def next_phase(self, sim) -> str:
        """Skip ahead now (the live viewer's 'next phase' key); returns the phase's name.

        Walking or standing before the flight: take off here, without walking on to the planned
        point or waiting out the settle time (the legs still trim first). Climbing: cruise at
        this height (on toward the landing point: in front of a wall that means into it).
        Cruising: descend here. Descent and landing finish by themselves.
        """
        phase = self.phase
        if phase in (WALK, STAND) and self.touchdown is None and self.refusal is None:
            self._skip_wait = True
        elif phase == CLIMB:
            z = float(sim.data.xpos[self._idx.torso][2])
            self.plan = replace(self.plan, cruise_z_m=z)
            self._set_phase(sim, CRUISE)
        elif phase == CRUISE:
            x = float(sim.data.xpos[self._idx.torso][0])
            self.plan = replace(self.plan, descent_x_m=x)
            self._set_phase(sim, DESCEND)
        return PHASES[self.phase]

    # -- controller protocol ------------------------------------------------------------------
    def start(self, sim) -> None:
        """Begin the mission: walking toward the take-off point, or standing to trim."""
        self._every = max(1, round(1.0 / (self.gains.control_hz * sim.dt)))
        self.ctrl_dt = self._every * sim.dt
        self._forces = sim.forces
        self._idx = sim.index
        self._bodies = robot_bodies(sim.model, sim.index.torso)
        self._airborne_events = 0
        self._a_z_trim = 0.0  # integral of the climb-rate error, m/s^2
        spare = (self.air.max_thrust_n - self.air.weight_n) / self.air.mass_kg
        self._brake_mps2 = 0.5 * max(spare, 0.0)  # deceleration the descent may plan on
        self._last_battery_t = sim.time
        # the root slides measure from the torso's place in the XML: world = joint + offset
        pos = sim.data.xpos[self._idx.torso]
        self._x_off = float(pos[0] - sim.data.qpos[self._idx.qpos_x])
        self._z_off = float(pos[2] - sim.data.qpos[self._idx.qpos_z])
        if self.plan.takeoff != "stand":
            self._set_phase(sim, WALK)
            self._gait = self._walk
            self._gait.start(sim)
        else:
            self._set_phase(sim, STAND)
            self._glide(sim, [self.air.trim_angle] * 6, 0.5)
        self._next = sim.step

    def next_event(self, step: int) -> int | None:
        nxt = self._next
        if self._gait is not None:
            g = self._gait.next_event(step)
            if g is not None and g < nxt:
                return g
        return nxt

    def update(self, sim, step: int) -> None:
        gait = self._gait
        if gait is not None:
            g = gait.next_event(step)
            if g is not None and g <= step:
                gait.update(sim, step)
        if step >= self._next:
            self._control(sim)
            # on the ground the pilot only watches (the gait drives the legs): a slower beat
            slow = self.phase in (WALK, STAND, REFUSED, FAILED) and not isinstance(self._legs, Pairs)
            self._next = step + (self._every * GROUND_BEAT if slow else self._every)

    # -- one control event --------------------------------------------------------------------
    def _set_phase(self, sim, phase: int) -> None:
        self.phase = phase
        self.phase_times.setdefault(PHASES[phase], sim.time)
        self._phase_t = sim.time

    def _finish(self, sim, phase: int) -> None:
        self._set_phase(sim, phase)
        self.done_at = sim.time

    def _control(self, sim) -> None:
        d, idx = sim.data, self._idx
        t = sim.time
        qpos, qvel = d.qpos, d.qvel
        x, z = qpos[idx.qpos_x] + self._x_off, qpos[idx.qpos_z] + self._z_off
        vx, vz = qvel[idx.dof_x], qvel[idx.dof_z]
        contact = self._forces.ground_contact
        plan, g = self.plan, self.gains

        # The battery pays for the last interval at the throttle then set.
        if self.throttle > 0.0:
            self.battery.draw(self.throttle, t - self._last_battery_t, t)
            if self.battery.exhausted and self.phase != FAILED:
                self.failure = (f"battery exhausted at t = {self.battery.exhausted_at_s:.2f} s, "
                                f"{z - plan.surface(x) - self.air.reach_m:.1f} m above the ground at "
                                f"x = {x:.1f} m: the fans stopped")
                self._set_throttle(0.0)
                self._hold(sim)
                self._finish(sim, FAILED)
        self._last_battery_t = t
        phase = self.phase
        if phase == FAILED:
            return

        # -- on the ground, before flying and after landing ---------------------------------
        if phase in (WALK, STAND, REFUSED):
            if isinstance(self._legs, Glide) and self._legs.command(sim, t, self.ctrl_dt * GROUND_BEAT):
                self._legs = None
            if phase == REFUSED:
                return
            if self.touchdown is not None:  # landed: walk on once the legs stand
                if phase == WALK and self._legs is None and self._gait is None:
                    self._gait = self._walk
                    self._gait.start(sim)
                return
            if phase == WALK:
                stop_x = plan.takeoff_x_m - (0.4 if self.refusal is not None else 0.0)
                if x < stop_x and not self._skip_wait:
                    return
                if self.refusal is not None or plan.takeoff == "halt":
                    self._gait.stop()  # stop at the edge and stand (trimmed, to take off)
                    self._gait = None
                    trim = self.air.trim_angle if self.refusal is None else 0.0
                    self._glide(sim, self._nearest(sim, [trim] * 6), 0.4)
                    if self.refusal is not None:
                        self._finish(sim, REFUSED)
                    else:
                        self._set_phase(sim, STAND)
                    return
            elif not (self._legs is None and (self._skip_wait or (
                    abs(vx) < 0.02 and abs(vz) < 0.02 and t - self._phase_t >= plan.settle_s))):
                return  # standing: wait until trimmed and still
            elif self.refusal is not None:
                self._finish(sim, REFUSED)
                return
            self._set_phase(sim, TAKEOFF)
            self._takeoff_x, self._vx_takeoff = x, vx
            phase = TAKEOFF

        # -- lift-off and touchdown ----------------------------------------------------------
        if phase == TAKEOFF:
            clear = not contact and z > plan.surface(x) + self.air.reach_m + LIFT_M
            self._airborne_events = self._airborne_events + 1 if clear else 0
            if self._airborne_events >= 2:
                self.liftoff_t = t
                self._begin_flight_legs(sim)
                self._set_phase(sim, CLIMB)
                phase = CLIMB
            elif t - self._phase_t > 3.0 + g.takeoff_ramp_s:
                self.failure = "did not lift off within 3 s of take-off thrust"
                self._set_throttle(0.0)
                self._finish(sim, FAILED)
                return
        elif phase in (CLIMB, CRUISE) and contact and self.collision is None:
            # touching anything while flying to the landing point is not a landing
            self.collision = {"t": t, "x": float(x), "z": float(z), "phase": PHASES[phase]}
        elif phase == DESCEND and contact:
            self.touchdown = {"t": t, "x": float(x), "z": float(z), "vz": float(vz),
                              "vx": float(vx), "pitch_deg": math.degrees(qpos[idx.qpos_pitch])}
            self._set_phase(sim, LAND)
            # on the ground no more than the weight: the braking thrust would push it over
            self._land_throttle = min(self.throttle, self.air.weight_n / self.air.max_thrust_n)
            self._paired_up = False
            self._hold(sim)  # the wheel legs stop where they are (slow by now: momentum ~0)
            phase = LAND

        if phase == LAND:  # thrust down while the legs stand up; then walk on or stay
            ramp = 1.0 - (t - self._phase_t) / g.land_ramp_s
            self._set_throttle(max(0.0, self._land_throttle * ramp))
            if isinstance(self._legs, Glide) and self._legs.command(sim, t, self.ctrl_dt):
                self._legs = None
            if ramp <= 0.0 and self._legs is None:  # the weight is on the legs: stand up
                if not self._paired_up:  # first the wheel pair's raised leg joins its partner
                    self._paired_up = True
                    self._glide(sim, self._pair_up(sim), STAND_UP_S / 2)
                else:  # then every leg straight down, each pair's two legs turning together
                    self._glide(sim, self._nearest(sim, [0.0] * 6), STAND_UP_S)
                    self._finish(sim, WALK if plan.walk_on else STAND)
            return

        # -- vertical: height -> climb rate -> thrust ----------------------------------------
        pitch = qpos[idx.qpos_pitch]
        if phase == DESCEND:
            h = max(0.0, z - plan.surface(x) - self.air.reach_m)
            sink = min(g.descent_rate_mps, max(g.touchdown_rate_mps, g.descent_gain_per_s * h))
            # never sink faster than half the spare thrust can brake to the touchdown rate by the ground
            v_td = g.touchdown_rate_mps
            v_cmd = -min(sink, math.sqrt(v_td * v_td + 2.0 * self._brake_mps2 * h))
        else:
            v_cmd = max(-g.descent_rate_mps,
                        min(g.climb_rate_mps, g.altitude_gain_per_s * (plan.cruise_z_m - z)))
        err = v_cmd - vz
        a_z = g.climb_rate_gain_per_s * err + self._a_z_trim
        thrust = ((self.air.mass_kg * (GRAVITY_MPS2 + a_z) + self.air.drag_k * vz * abs(vz))
                  / max(0.5, math.cos(pitch)))
        u = thrust / self.air.max_thrust_n
        if phase == TAKEOFF:  # the weight comes off the legs slowly (module doc: yaw)
            hover = self.air.weight_n / self.air.max_thrust_n
            u = min(u, hover * (t - self._phase_t) / g.takeoff_ramp_s)
        elif 0.0 < u < 1.0:  # learn what the model of mass and thrust gets wrong (not while saturated)
            trim = self._a_z_trim + g.climb_rate_integral_per_s2 * err * self.ctrl_dt
            self._a_z_trim = max(-A_Z_TRIM_MAX, min(A_Z_TRIM_MAX, trim))
        self._set_throttle(min(1.0, max(0.0, u)))

        # -- horizontal: x -> speed -> acceleration -> pitch target ---------------------------
        hover_land = plan.landing_speed_mps <= 0.0
        if phase == CLIMB:
            vx_cmd = (self._vx_takeoff if plan.takeoff == "walk"
                      else g.position_gain_per_s * (self._takeoff_x - x))
            if z >= plan.safe_z_m:
                self._set_phase(sim, CRUISE)
        elif phase == CRUISE:
            if hover_land:
                err = plan.descent_x_m - x
                vx_cmd = max(-g.cruise_speed_mps, min(g.cruise_speed_mps, g.position_gain_per_s * err))
                if abs(err) < 0.15 and abs(vx) < 0.15:
                    self._set_phase(sim, DESCEND)
            else:
                vx_cmd = g.cruise_speed_mps
                if x >= plan.descent_x_m:
                    self._set_phase(sim, DESCEND)
        elif phase == DESCEND:
            vx_cmd = (g.position_gain_per_s * (plan.descent_x_m - x) if hover_land
                      else plan.landing_speed_mps)
        else:  # take-off: keep the speed there is
            vx_cmd = vx
        a_x = g.speed_gain_per_s * (vx_cmd - vx)
        limit = math.radians(g.max_pitch_deg)
        self.pitch_target = max(-limit, min(limit, -math.atan(a_x / GRAVITY_MPS2)))

        # -- pitch: PD torque through the front pair; momentum through the tabs; the legs -----
        legs = self._legs
        if isinstance(legs, Pairs):
            self._fly_legs(sim, legs, pitch, qvel[idx.dof_pitch])
        elif isinstance(legs, Glide):
            legs.command(sim, t, self.ctrl_dt)

    def _fly_legs(self, sim, legs: Pairs, pitch: float, pitch_rate: float) -> None:
        """One event of the flight pattern.

        PD: the body torque tau = kp e - kd rate is an angular-momentum step tau dt that the
        front pair's hip motors give the legs (and the opposite to the body): the pair's speed
        steps by tau dt / (2 I_leg). Flywheel pairs follow the front pair's speed slowly, sharing
        what it takes up. Tabs: the robot's angular momentum H about its CoM
        (``angular_momentum_y``) is steered to ``_h_target`` by tilting the tab pairs off the trim angle, which
        moves the CoM off the thrust line: thrust x offset is the only external torque there is."""
        g, air, dt = self.gains, self.air, self.ctrl_dt
        legs.advance(sim.time)
        tau = self.kp * (self.pitch_target - pitch) - self.kd * pitch_rate
        cap = g.max_leg_speed_rad_s
        # the legs turn about the body's y axis; yawed by phi, only cos(phi) of their torque pitches
        yaw_cos = max(0.5, math.cos(sim.data.qpos[self._idx.qpos_yaw]))
        w = legs.speed[FRONT] + tau * dt / (2.0 * air.leg_inertia * yaw_cos)
        legs.speed[FRONT] = w = max(-cap, min(cap, w))
        if abs(w) > self.max_leg_speed:
            self.max_leg_speed = abs(w)
        self._beat += 1
        if self._beat < SLOW_BEAT and not legs.blending(sim.time):
            legs.command(sim, sim.time, dt, (FRONT,))
            return
        # every SLOW_BEAT-th event: the flywheel and the tabs (slow loops), all legs commanded
        self._beat = 0
        span = dt * SLOW_BEAT
        share = min(1.0, span / g.share_s)
        thrust = self.throttle * air.max_thrust_n
        tilt = 0.0
        if self._tab_slope and thrust > 0.3 * air.weight_n:
            self.momentum = h = angular_momentum_y(sim.model, sim.data, self._bodies, self._idx.torso)
            tilt = g.momentum_gain_per_s * (self._h_target - h) / (thrust * self._tab_slope)
            tilt = max(-g.max_tab_rad, min(g.max_tab_rad, tilt))
        for p, role in enumerate(legs.roles):
            if role == FLYWHEEL:
                legs.speed[p] += (w - legs.speed[p]) * share
            elif role == TAB:
                legs.steer(p, self._tab_base[p] + tilt, span, g.tab_speed_rad_s)
        legs.command(sim, sim.time, dt)

    # -- throttle ---------------------------------------------------------------------------------
    def _set_throttle(self, u: float) -> None:
        if self.battery.exhausted:
            u = 0.0
        self.throttle = u
        self._forces.throttle[:] = u

    # -- leg pattern changes ----------------------------------------------------------------------
    def _set_angles(self, sim) -> list[float]:
        return [float(a) for a in sim.data.act[self._idx.hip_act_state]]

    def _nearest(self, sim, angles) -> list[float]:
        """``angles`` shifted by whole turns to be nearest each leg's present set-angle."""
        return [nearest_turn(a, q) for a, q in zip(angles, self._set_angles(sim))]

    def _pair_up(self, sim) -> list[float]:
        """Each pair's raised leg (of two half a turn apart) onto its partner's angle.

        Standing both up at once would send them opposite ways, and with the lower toe on the
        ground that is a yaw couple; the raised leg moves in the air alone instead."""
        now = self._set_angles(sim)
        out = list(now)
        for left, right in PAIRS:
            if abs(math.remainder(now[left] - now[right], TWO_PI)) > 0.3:
                down, up = sorted((left, right), key=lambda i: abs(math.remainder(now[i], TWO_PI)))
                out[up] = nearest_turn(now[down], now[up])
        return out

    def _glide(self, sim, target, seconds: float) -> None:
        self._legs = Glide(sim.time, self._set_angles(sim), target, seconds)
        self._legs.command(sim, sim.time, self.ctrl_dt)

    def _hold(self, sim) -> None:
        """Every leg stops where it is (the gait too)."""
        if self._gait is not None:
            self._gait.stop()
            self._gait = None
        now = self._set_angles(sim)
        self._legs = Glide(sim.time, now, now, 0.0)
        self._legs.command(sim, sim.time, self.ctrl_dt)

    def _begin_flight_legs(self, sim) -> None:
        """At lift-off: the legs into the flight pattern (see ``Pairs``).

        Standing take-off: the front pair splits about the trim angle and becomes the wheel, the
        others are tabs (the split moves the CoM not at all at that angle). Walking take-off:
        the gait stops; the front and middle pairs spin on at the common speed that holds the
        robot's angular momentum with the body's pitch rate brought to 0 (they catch it); the
        rear pair is the tab. Either way the momentum is then steered to 0, so the legs are
        slow when the robot lands."""
        d, idx, air = sim.data, self._idx, self.air
        walking = self._gait is not None
        if walking:
            self._gait.stop()
            self._gait = None
        roles = (WHEEL, FLYWHEEL, TAB) if walking else (WHEEL, TAB, TAB)
        legs = Pairs(sim.time, self._set_angles(sim), roles, self.gains.blend_s)
        self.momentum = h0 = angular_momentum_y(sim.model, d, self._bodies, idx.torso)
        spinning = [p for p, r in enumerate(roles) if r != TAB]
        tabs = [p for p, r in enumerate(roles) if r == TAB]
        speed = h0 / (2 * len(spinning) * air.leg_inertia)
        for p in spinning:
            legs.speed[p] = speed
        self.flywheel_speed = speed
        tab_legs = [leg for p in tabs for leg in PAIRS[p]]
        trim, self.trim_residual_m = air.trim(tab_legs)
        # a tab's legs sit together at common angle + half-split (a half-split of pi puts both
        # half a turn from the common angle): aim the common angle so the legs sit at the trim
        self._tab_base = {p: nearest_turn(trim - legs.split1[p], legs.common[p]) for p in tabs}
        self._tab_slope = air.com_slope(tab_legs, trim)
        self._h_target = 0.0  # land with the legs slow (FLIGHT-NOTES pitfall 5)
        self._legs = legs
        self._beat = SLOW_BEAT
        self._fly_legs(sim, legs, float(d.qpos[idx.qpos_pitch]), float(d.qvel[idx.dof_pitch]))
