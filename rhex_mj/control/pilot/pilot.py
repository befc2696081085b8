"""The hybrid controller: walk or stand, take off, climb, cruise, descend, land, walk or stand again.

One ``Pilot`` is the mission's only controller (it drives the gait on the ground itself). It
reads the robot through the simulation's accessors (``sim.body_height()``, ``sim.in_contact()``
...) and returns, at each of its events, a ``Command`` (throttle, hip set-angles and set-speeds)
that the simulation applies. Phases (``Phase``) switch on the robot's state (height, speed,
contact, x against the mission's geometry), never on the clock alone; each has one method here.
In flight, at ``control_hz``:

- **thrust**: height -> climb-rate command -> vertical-acceleration command (proportional, plus
  an integral that learns a mass or thrust the model has wrong) ->
  T = (M (g + a_z) + drag) / cos(pitch), clipped to the thrust the design has;
- **x**: position -> forward-speed command -> acceleration a_x -> pitch target -atan(a_x / g)
  (nose down pushes forward: the thrust axis is the body z), limited to ``max_pitch_deg``;
- **pitch**: a PD on pitch gives a body torque tau = kp e - kd pitch_rate (kp = I w^2,
  kd = 2 zeta w I from the model's pitch inertia I); the front legs' hip motors apply it. A hip
  torque spins its leg one way and the body the other (thesis §4.1), so tau over one control
  interval is an angular-momentum step tau dt, which the legs take as a speed step
  tau dt / (2 I_leg). The legs are speed servos.

Four facts about flying with legs as reaction wheels shape the leg patterns (``legs``), all
computed from the model rather than typed in:

- **trim**: with the legs standing the CoM is ~1 mm ahead of the thrust line; at full thrust that
  pitches the nose down. Before take-off the legs go to the angle that puts the CoM on the thrust
  line (``Airframe.trim``: each leg's CoM straight below its hip for a central thruster).
- **pairs half a turn apart**: a spinning pair's combined CoM stays on its hip axis, so the body
  feels only the motors' torque (``legs.Pairs``).
- **momentum**: only thrust through a CoM offset changes the robot's angular momentum in the
  air; tab pairs steer it to zero, so the wheel legs neither run away to their speed limit nor
  land spinning (``legs.FlightLegs``).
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
from dataclasses import replace

from rhex_mj.control.gait import TWO_PI, BuehlerClock, Gait, nearest_turn
from rhex_mj.control.pilot import preflight
from rhex_mj.control.pilot.airframe import Airframe, AngularMomentumY, as_slice, robot_bodies
from rhex_mj.control.pilot.legs import FlightLegs, Glide, paired_up
from rhex_mj.control.pilot.phases import ON_GROUND, TAKEOFFS, Phase
from rhex_mj.control.pilot.plan import FlightPlan, Gains
from rhex_mj.errors import RhexError
from rhex_mj.hardware.charge import Charge
from rhex_mj.physics.forces import GRAVITY_MPS2
from rhex_mj.physics.model import LEGS
from rhex_mj.physics.sim import Command

MIN_TILT_COS = 0.5
"""The thrust's tilt correction 1 / cos(pitch) is capped at 2 (beyond 60 deg it asks too much)."""


class Pilot:
    """The mission's controller (module doc); ``walk``, its ground gait, defaults to Gait(clock).

    What a mission reads back: ``phase`` (a ``Phase``), ``refusal`` and ``failure`` (sentences or
    None), ``touchdown`` and ``collision`` (dicts of the control event that saw them, or None),
    ``liftoff_t``, ``phase_times`` (first time in each phase, by label), ``done_at``, and the
    flight's figures ``max_leg_speed``, ``flywheel_speed``, ``momentum``, ``trim_residual_m``."""

    def __init__(self, plan: FlightPlan, gains: Gains, airframe: Airframe, battery: Charge,
                 clock: BuehlerClock, ramp_s: float = 0.3, walk: Gait | None = None):
        if plan.takeoff not in TAKEOFFS:
            raise RhexError(f"pilot.takeoff must be one of {', '.join(TAKEOFFS)}, got {plan.takeoff!r}")
        self.plan, self.gains, self.air, self.battery, self.clock = plan, gains, airframe, battery, clock
        w = TWO_PI * gains.pitch_natural_hz
        self.kp = airframe.pitch_inertia * w * w  # N m / rad
        self.kd = 2.0 * gains.pitch_damping_ratio * w * airframe.pitch_inertia  # N m s / rad
        # what a mission reads back
        self.phase = Phase.STAND
        self.refusal: str | None = self.preflight()
        self.failure: str | None = None
        self.throttle = 0.0  # what the pilot last asked of every thruster, 0..1
        self.pitch_target = 0.0  # rad
        self._pitch_limit = math.radians(gains.max_pitch_deg)  # |pitch_target| at most, rad
        self.touchdown: dict | None = None  # first contact seen descending: t, x, z, vz, vx, pitch, legs
        self.liftoff_t: float | None = None
        self.collision: dict | None = None  # first contact while climbing or cruising
        self.phase_times: dict[str, float] = {}
        self.done_at: float | None = None  # when the robot went into its last phase
        self.max_leg_speed = 0.0  # the front (wheel) legs' fastest set-speed in flight, rad/s
        self.flywheel_speed = 0.0  # the spinning pairs' speed just after lift-off, rad/s
        self.momentum = 0.0  # the robot's angular momentum about the pitch axis (+y), N m s
        self.trim_residual_m = 0.0
        self.command: Command | None = None  # the last command made, at step command_step
        self.command_step: int | None = None
        # set by start(): the control rate and the model's parts
        self.ctrl_dt = 0.0
        self._every = self._ground_every = 1  # steps between events (in flight, on the ground)
        self._bodies = None  # the robot's bodies, a slice of body ids (for its angular momentum)
        self._momentum = None  # () -> the robot's angular momentum now (``angular_momentum_y``)
        self._torso = 0
        self._next = 0
        self._out = Command()  # this event's command, being filled
        # the legs
        self._walk = walk if walk is not None else Gait(clock, ramp_s=ramp_s)  # or a steered one
        self._gait: Gait | None = None  # the gait while it drives the legs
        self._legs: Glide | FlightLegs | None = None
        self._paired_up = False  # landing: the wheel pair's raised leg has joined its partner
        # phase bookkeeping
        self._phase_t = 0.0  # when the present phase began
        self._skip_wait = False  # set by next_phase(): take off now, not at the planned point
        self._airborne_events = 0  # control events in a row that saw the robot clear
        self._takeoff_x = 0.0  # where the take-off began, m
        self._vx_takeoff = 0.0  # the forward speed then, m/s
        self._land_throttle = 0.0  # the throttle the landing ramps down from
        # the vertical loop
        self._a_z_trim = 0.0  # integral of the climb-rate error, m/s^2
        self._a_z_trim_max = gains.climb_trim_limit_g * GRAVITY_MPS2
        spare = (airframe.max_thrust_n - airframe.weight_n) / airframe.mass_kg
        self._brake_mps2 = gains.brake_fraction * max(spare, 0.0)  # deceleration the descent plans on
        self._hover = airframe.weight_n / airframe.max_thrust_n  # hover throttle
        self._last_battery_t = self._t = 0.0  # the battery's last draw, this event's time (s)
        self._mass, self._max_thrust = airframe.mass_kg, airframe.max_thrust_n  # read per event

    # -- before flying ------------------------------------------------------------------------
    def preflight(self) -> str | None:
        """Why the robot must not take off (in words), or None: thrust, balance and battery."""
        return preflight.refusal(self.air, self.gains, self.plan, self.battery)

    def estimated_flight_s(self) -> float:
        """The planned flight's length, s."""
        return preflight.flight_seconds(self.air, self.gains, self.plan)

    def estimated_flight_share(self) -> float:
        """Share of the usable charge the planned flight draws (with the estimate's margin)."""
        return preflight.flight_share(self.air, self.gains, self.plan, self.battery)

    @property
    def phase_name(self) -> str:
        """The present phase's label ("take-off"), for captions and the viewer."""
        return self.phase.label

    def next_phase(self, sim) -> str:
        """Skip ahead now (the live viewer's 'next phase' key); returns the phase's label.
        Before the flight: take off here, trimmed, without walking on or settling. Climbing:
        cruise at this height (in front of a wall: into it). Cruising: descend here. Descent
        and landing finish by themselves."""
        phase = self.phase
        if phase in (Phase.WALK, Phase.STAND) and self.touchdown is None and self.refusal is None:
            self._skip_wait = True
        elif phase == Phase.CLIMB:
            self.plan = replace(self.plan, cruise_z_m=float(sim.body_pos()[2]))
            self._set_phase(sim, Phase.CRUISE)
        elif phase == Phase.CRUISE:
            self.plan = replace(self.plan, descent_x_m=float(sim.body_pos()[0]))
            self._set_phase(sim, Phase.DESCEND)
        return self.phase.label

    # -- controller protocol ------------------------------------------------------------------
    def start(self, sim) -> None:
        """Begin the mission: walking toward the take-off point, or standing to trim. The legs'
        first commands go out with the first ``update`` (at this step)."""
        self._every = max(1, round(1.0 / (self.gains.control_hz * sim.dt)))
        self.ctrl_dt = self._every * sim.dt
        self._ground_every = self._every * self.gains.ground_loop_every
        self._torso = sim.index.torso
        self._bodies = as_slice(robot_bodies(sim.model, self._torso))
        self._momentum = AngularMomentumY(sim.model, sim.data, self._bodies, self._torso)
        self._airborne_events = 0
        self._a_z_trim = 0.0
        self._last_battery_t = sim.time
        self._out = Command()
        if self.plan.takeoff != "stand":
            self._set_phase(sim, Phase.WALK)
            self._gait = self._walk
            self._gait.start(sim)
        else:
            self._set_phase(sim, Phase.STAND)
            self._glide(sim, [self.air.trim_angle] * 6, self.gains.stand_trim_s)
        self._next = sim.step

    def next_event(self, step: int) -> int | None:
        nxt = self._next
        if self._gait is not None:
            g = self._gait.next_event(step)
            if g is not None and g < nxt:
                return g
        return nxt

    def update(self, sim, step: int) -> Command | None:
        """Run the gait's and the pilot's events due at ``step``; return what they command."""
        out = self._out
        gait = self._gait
        if gait is not None:
            g = gait.next_event(step)
            if g is not None and g <= step:
                gait.command(sim, step, out)
        if step >= self._next:
            self._control(sim, out)
            # on the ground the pilot only watches (the gait drives the legs): a slower beat
            slow = ON_GROUND[self.phase] and not isinstance(self._legs, FlightLegs)
            self._next = step + (self._ground_every if slow else self._every)
        self._out = Command()
        if out.throttle is None and not out.hips:
            return None
        self.command, self.command_step = out, step
        return out

    # -- one control event --------------------------------------------------------------------
    def _set_phase(self, sim, phase: Phase) -> None:  # (the first time in it is kept)
        self.phase = phase
        self.phase_times.setdefault(phase.label, sim.time)
        self._phase_t = sim.time

    def _finish(self, sim, phase: Phase) -> None:  # the robot's last phase
        self._set_phase(sim, phase)
        self.done_at = sim.time

    def _control(self, sim, out: Command) -> None:
        """One control event: the battery pays for the last interval (at the throttle then set),
        then the phase's method runs."""
        self._t = t = sim.time
        if self.throttle > 0.0:
            self.battery.draw(self.throttle, t - self._last_battery_t, t)
            if self.battery.exhausted and self.phase is not _FAILED:
                x = sim.body_x()
                self.failure = (f"battery exhausted at t = {self.battery.exhausted_at_s:.2f} s, "
                                f"{sim.body_height() - self.plan.surface(x) - self.air.reach_m:.1f} m "
                                f"above the ground at x = {x:.1f} m: the fans stopped")
                self._set_throttle(out, 0.0)
                self._hold(sim)
                self._finish(sim, Phase.FAILED)
        self._last_battery_t = t
        method = _PHASE_METHODS[self.phase]
        if method is not None:  # failed: nothing more to do
            method(self, sim, out)

    # -- on the ground, before flying and after landing -------------------------------------------
    def _ground_legs(self, sim, out: Command) -> None:  # a glide, if on (all a refusal does)
        if isinstance(self._legs, Glide) and self._legs.command(
                out, sim.time, self.ctrl_dt * self.gains.ground_loop_every):
            self._legs = None

    def _walk_phase(self, sim, out: Command) -> None:
        """Walking: on to the take-off point (then take off, or halt to take off standing);
        after landing, walk on once the legs have stood up."""
        self._ground_legs(sim, out)
        plan, g = self.plan, self.gains
        if self.touchdown is not None:  # landed: walk on once the legs stand
            if self._legs is None and self._gait is None:
                self._gait = self._walk
                self._gait.start(sim)
                self._gait.command(sim, sim.step, out)
            return
        x = sim.body_x()
        stop_x = plan.takeoff_x_m - (g.refused_stop_before_m if self.refusal is not None else 0.0)
        if x < stop_x and not self._skip_wait:
            return
        if self.refusal is not None or plan.takeoff == "halt":
            self._gait.stop()  # stop at the edge and stand (trimmed, to take off)
            self._gait = None
            trim = self.air.trim_angle if self.refusal is None else 0.0
            self._glide(sim, self._nearest(sim, [trim] * 6), g.halt_trim_s)
            if self.refusal is not None:
                self._finish(sim, Phase.REFUSED)
            else:
                self._set_phase(sim, Phase.STAND)
            return
        self._begin_takeoff(sim, out)

    def _stand(self, sim, out: Command) -> None:
        """Standing: once trimmed and still (``settle_s``), take off; after landing, stay."""
        self._ground_legs(sim, out)
        if self.touchdown is not None:
            return
        vx, vz = sim.body_velocity()
        still = (abs(vx) < self.gains.settle_speed_mps and abs(vz) < self.gains.settle_speed_mps
                 and sim.time - self._phase_t >= self.plan.settle_s)
        if not (self._legs is None and (self._skip_wait or still)):
            return  # standing: wait until trimmed and still
        if self.refusal is not None:
            self._finish(sim, Phase.REFUSED)
            return
        self._begin_takeoff(sim, out)

    def _begin_takeoff(self, sim, out: Command) -> None:
        self._set_phase(sim, Phase.TAKEOFF)
        self._takeoff_x, self._vx_takeoff = sim.body_x(), sim.body_velocity()[0]
        self._take_off(sim, out)

    # -- lift-off, the flight, touchdown ----------------------------------------------------------
    def _take_off(self, sim, out: Command) -> None:
        """Thrust ramps up to take the weight off the legs; lift-off once the robot is clear of
        the ground for ``liftoff_events`` events in a row (then climbing, at once)."""
        g = self.gains
        x, z, vx, vz = sim.body_state()
        clear = not sim.in_contact() and z > self.plan.surface(x) + self.air.reach_m + g.liftoff_height_m
        self._airborne_events = self._airborne_events + 1 if clear else 0
        if self._airborne_events >= g.liftoff_events:
            self.liftoff_t = sim.time
            self._begin_flight_legs(sim, out)
            self._set_phase(sim, Phase.CLIMB)
            self._climb(sim, out, watch=False)
            return
        if sim.time - self._phase_t > g.liftoff_timeout_s + g.takeoff_ramp_s:
            self.failure = (f"did not lift off within {g.liftoff_timeout_s:g} s of take-off thrust")
            self._set_throttle(out, 0.0)
            self._finish(sim, Phase.FAILED)
            return
        self._thrust(sim, out, self._height_rate(z), vz, ramp=True)
        self._steer(sim, out, vx, vx)  # keep the speed there is

    def _climb(self, sim, out: Command, watch: bool = True) -> None:
        """Up to the safe height (then cruising), holding x (standing take-off) or the speed
        the walk had (walking take-off)."""
        if watch:
            self._watch_for_collision(sim)
        plan, g = self.plan, self.gains
        x, z, vx, vz = sim.body_state()
        self._thrust(sim, out, self._height_rate(z), vz)
        vx_cmd = (self._vx_takeoff if plan.takeoff == "walk"
                  else g.position_gain_per_s * (self._takeoff_x - x))
        if z >= plan.safe_z_m:
            self._set_phase(sim, Phase.CRUISE)
        self._steer(sim, out, vx_cmd, vx)

    def _cruise(self, sim, out: Command) -> None:
        """At cruise height to the landing point: hover over it (then descending), or, with a
        landing speed, descend once past it."""
        self._watch_for_collision(sim)
        plan, g = self.plan, self.gains
        x, z, vx, vz = sim.body_state()
        self._thrust(sim, out, self._height_rate(z), vz)
        if plan.landing_speed_mps <= 0.0:
            err = plan.descent_x_m - x
            vx_cmd = max(-g.cruise_speed_mps, min(g.cruise_speed_mps, g.position_gain_per_s * err))
            if abs(err) < g.hover_tolerance_m and abs(vx) < g.hover_speed_tolerance_mps:
                self._set_phase(sim, Phase.DESCEND)
        else:
            vx_cmd = g.cruise_speed_mps
            if x >= plan.descent_x_m:
                self._set_phase(sim, Phase.DESCEND)
        self._steer(sim, out, vx_cmd, vx)

    def _descend(self, sim, out: Command) -> None:
        """Sink to the ground, slower the nearer it is; the first contact is the touchdown
        (then landing, at once)."""
        plan, g = self.plan, self.gains
        x, z, vx, vz = sim.body_state()
        if sim.in_contact():
            self.touchdown = {"t": sim.time, "x": x, "z": z, "vz": vz, "vx": vx,
                              "pitch_deg": math.degrees(sim.pitch),
                              "legs": tuple(leg for leg, on in zip(LEGS, sim.legs_in_contact()) if on)}
            self._set_phase(sim, Phase.LAND)
            # on the ground no more than the weight: the braking thrust would push it over
            self._land_throttle = min(self.throttle, self._hover)
            self._paired_up = False
            self._hold(sim)  # the wheel legs stop where they are (slow by now: momentum ~0)
            self._land(sim, out)
            return
        h = max(0.0, z - plan.surface(x) - self.air.reach_m)
        sink = min(g.descent_rate_mps, max(g.touchdown_rate_mps, g.descent_gain_per_s * h))
        # never sink faster than the planned share of the spare thrust can brake to the
        # touchdown rate by the ground
        v_td = g.touchdown_rate_mps
        v_cmd = -min(sink, math.sqrt(v_td * v_td + 2.0 * self._brake_mps2 * h))
        self._thrust(sim, out, v_cmd, vz)
        vx_cmd = (g.position_gain_per_s * (plan.descent_x_m - x) if plan.landing_speed_mps <= 0.0
                  else plan.landing_speed_mps)
        self._steer(sim, out, vx_cmd, vx)

    def _land(self, sim, out: Command) -> None:
        """Thrust down while the legs stand up; then walk on or stay standing."""
        g = self.gains
        t = sim.time
        ramp = 1.0 - (t - self._phase_t) / g.land_ramp_s
        self._set_throttle(out, max(0.0, self._land_throttle * ramp))
        if isinstance(self._legs, Glide) and self._legs.command(out, t, self.ctrl_dt):
            self._legs = None
        if ramp <= 0.0 and self._legs is None:  # the weight is on the legs: stand up
            if not self._paired_up:  # first the wheel pair's raised leg joins its partner
                self._paired_up = True
                self._glide(sim, paired_up(self._set_angles(sim), g.pair_up_tolerance_rad),
                            g.stand_up_s / 2)
            else:  # then every leg straight down, each pair's two legs turning together
                self._glide(sim, self._nearest(sim, [0.0] * 6), g.stand_up_s)
                self._finish(sim, Phase.WALK if self.plan.walk_on else Phase.STAND)

    def _watch_for_collision(self, sim) -> None:
        """Touching anything while flying to the landing point is not a landing."""
        if self.collision is None and sim.in_contact():
            self.collision = {"t": sim.time, "x": sim.body_x(), "z": sim.body_height(),
                              "phase": self.phase.label}

    # -- the flight laws ------------------------------------------------------------------------
    def _height_rate(self, z: float) -> float:
        """Climb-rate command from height ``z`` toward the cruise height, m/s."""
        g = self.gains
        return max(-g.descent_rate_mps,
                   min(g.climb_rate_mps, g.altitude_gain_per_s * (self.plan.cruise_z_m - z)))

    def _thrust(self, sim, out: Command, v_cmd: float, vz: float, ramp: bool = False) -> None:
        """Vertical: climb-rate command (``vz`` the climb rate now) -> acceleration -> throttle.
        ``ramp`` (take-off): the weight comes off the legs slowly (module doc: yaw); otherwise
        the integral learns."""
        err = v_cmd - vz
        a_z = self.gains.climb_rate_gain_per_s * err + self._a_z_trim
        thrust = ((self._mass * (GRAVITY_MPS2 + a_z) + self.air.drag_k * vz * abs(vz))
                  / max(MIN_TILT_COS, math.cos(sim.pitch)))
        u = thrust / self._max_thrust
        if ramp:
            u = min(u, self._hover * (self._t - self._phase_t) / self.gains.takeoff_ramp_s)
        elif 0.0 < u < 1.0:  # learn what the model of mass and thrust gets wrong (not while saturated)
            trim = self._a_z_trim + self.gains.climb_rate_integral_per_s2 * err * self.ctrl_dt
            self._a_z_trim = max(-self._a_z_trim_max, min(self._a_z_trim_max, trim))
        self._set_throttle(out, min(1.0, max(0.0, u)))

    def _steer(self, sim, out: Command, vx_cmd: float, vx: float) -> None:
        """Horizontal: speed command (``vx`` the speed now) -> acceleration -> pitch target;
        then the legs hold it."""
        g = self.gains
        a_x = g.speed_gain_per_s * (vx_cmd - vx)
        limit = self._pitch_limit
        self.pitch_target = max(-limit, min(limit, -math.atan(a_x / GRAVITY_MPS2)))
        legs = self._legs
        if isinstance(legs, FlightLegs):
            self._fly_legs(sim, out, legs)
        elif isinstance(legs, Glide):
            legs.command(out, self._t, self.ctrl_dt)

    def _fly_legs(self, sim, out: Command, legs: FlightLegs) -> None:
        """One event of the flight pattern: the pitch PD's torque tau = kp e - kd rate, through
        the legs (``legs.FlightLegs``)."""
        tau = self.kp * (self.pitch_target - sim.pitch) - self.kd * sim.pitch_rate()
        w = legs.event(out, self._t, self.ctrl_dt, tau, sim.yaw, self.throttle * self._max_thrust,
                       self._momentum)
        if abs(w) > self.max_leg_speed:
            self.max_leg_speed = abs(w)
        if legs.momentum is not None:
            self.momentum = legs.momentum

    # -- throttle ---------------------------------------------------------------------------------
    def _set_throttle(self, out: Command, u: float) -> None:
        if self.battery.exhausted:
            u = 0.0
        self.throttle = u
        out.throttle = u

    # -- leg pattern changes ----------------------------------------------------------------------
    def _set_angles(self, sim) -> list[float]:
        """Each hip's set-angle as of this event's commands (those not yet applied included)."""
        now = sim.hip_set_angles()
        for leg, (angle, _) in self._out.hips.items():
            now[leg] = angle
        return now

    def _nearest(self, sim, angles) -> list[float]:
        """``angles`` shifted by whole turns to be nearest each leg's present set-angle."""
        return [nearest_turn(a, q) for a, q in zip(angles, self._set_angles(sim))]

    def _glide(self, sim, target, seconds: float) -> None:
        self._legs = Glide(sim.time, self._set_angles(sim), target, seconds)
        self._legs.command(self._out, sim.time, self.ctrl_dt)

    def _hold(self, sim) -> None:
        """Every leg stops where it is (the gait too)."""
        if self._gait is not None:
            self._gait.stop()
            self._gait = None
        now = self._set_angles(sim)
        self._legs = Glide(sim.time, now, now, 0.0)
        self._legs.command(self._out, sim.time, self.ctrl_dt)

    def _begin_flight_legs(self, sim, out: Command) -> None:
        """At lift-off: the gait stops, the legs go into the flight pattern (``legs.FlightLegs``)."""
        walking = self._gait is not None
        if walking:
            self._gait.stop()
            self._gait = None
        self.momentum = h0 = self._momentum()
        self._legs = legs = FlightLegs(sim.time, self._set_angles(sim), walking, self.air,
                                       self.gains, h0)
        self.flywheel_speed, self.trim_residual_m = legs.flywheel_speed, legs.trim_residual_m
        self._fly_legs(sim, out, legs)


_METHOD_OF = {
    Phase.STAND: Pilot._stand,
    Phase.WALK: Pilot._walk_phase,
    Phase.REFUSED: Pilot._ground_legs,
    Phase.TAKEOFF: Pilot._take_off,
    Phase.CLIMB: Pilot._climb,
    Phase.CRUISE: Pilot._cruise,
    Phase.DESCEND: Pilot._descend,
    Phase.LAND: Pilot._land,
}
"""Each phase's method for one control event (failed: nothing more to do)."""
_PHASE_METHODS = tuple(_METHOD_OF.get(p) for p in Phase)  # by value: an index, not a hash
_FAILED = Phase.FAILED  # read per event: a constant is cheaper than an enum attribute
