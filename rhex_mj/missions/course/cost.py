"""The charge a course's flights and walks take, estimated before they happen: one model that
both course planners price their choices with (the oracle's dynamic programme, ``auto``'s
walk / fly / stop), so the yardstick and the robot count charge the same way.

**Flying** (``ChargeModel.flight``). The fans draw I_pack = I_full u^(3/2) at throttle u
(``hardware.charge``: the ideal-rotor law), so a second at throttle u takes u^(3/2) /
endurance_s of the usable charge. The pilot (``control.pilot``) holds the hover throttle
u_h = W / T_max through most of a flight: its thrust law is T = M (g + a_z) + drag, the drag at
1.5 m/s is 0.2 % of the weight, and T^(3/2) does not depend on the climb speed, so a flight's
charge is, to first order, its airborne time at hover. Phase by phase, as the pilot flies them
(h = the heights, v = the ``[pilot]`` rates, k = its gains; ``Gains`` names each):

- take-off: the thrust ramps as u = u_h t / T_r (``takeoff_ramp_s``) and keeps rising past
  hover until the body is ``liftoff_height_m`` clear; rising with acceleration g (t - T_r) / T_r
  it is clear after t_lo = T_r + (6 T_r h_lo / g)^(1/3) (+ ``liftoff_events`` control events),
  drawing u_h^1.5 t_lo^2.5 / (2.5 T_r^1.5) endurance-seconds;
- climb: from standing (body at ground + reach + h_lo) to ``safe_z_m`` at the climb rate,
  t = dz / v_climb + 1 / k_climb (the climb-rate loop's lag); the rest of the way to the cruise
  height is climbed while the cruise has begun;
- cruise: the position loop v_x = clip(k_x e, +-v_cruise) closes on the landing point and the
  descent starts once |e| < ``hover_tolerance_m``: t = max(d - v/k_x, 0) / v + ln(min(d, v/k_x)
  / tol) / k_x for a distance d (0 under tol), at hover. The speed loop and the pitch lag
  behind it, so the robot overshoots the landing point by about a tolerance; where it passes
  it (measured: 1.4 m flights over cliffs, 1 in 2) it comes back, about 1.1 s more, which the
  estimate leaves out (``OVERSHOOT_S``);
- descent: the sink rate min(v_descent, max(v_touch, k_d h), sqrt(v_touch^2 + 2 b h)) of the
  pilot's ``_descend``, integrated over the height from cruise to the landing ground, at hover;
- landing: the thrust ramps from hover to 0 over T_l (``land_ramp_s``): u_h^1.5 T_l / 2.5.

Checked against simulated single flights (``tests/test_course_planner.py``): the estimate is
within ``FLIGHT_TOLERANCE`` of the charge the simulated pilot draws.

**Walking** (``ChargeModel.walk``): the hips' electrical power (``hardware.charge.HipMeter``,
tau omega / eta while driving) over the course gait's speed is ``WALK_J_PER_M`` joules a metre on
flat ground, measured (the test measures it again); its share is that over the packs' usable
energy. A metre walked costs about 1/80 of a second of hover: walking is nearly free, a flight
is paid by the second.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

from rhex_mj.control.pilot import Airframe, FlightPlan, Gains
from rhex_mj.hardware.charge import Charge
from rhex_mj.physics.forces import GRAVITY_MPS2

WALK_J_PER_M = 41.0
"""The hips' electrical energy per metre walked on flat ground with the course's gait and
design (``missions/course.toml``: 4.76 kg, period 0.25 s, duty 0.55, sweep 1.2 rad): 32.8 W at
0.80 m/s, measured over 10 s of steady walking (``tests/test_course_planner.py`` re-measures)."""
FLIGHT_TOLERANCE = 0.08
"""A single flight's estimated charge is within this share of the simulated one, where the
cruise does not overshoot its landing point (measured: 1-6 % over ponds, walls, ravines, gaps
and steps, the estimate high by the descent's last centimetres)."""
OVERSHOOT_S = 1.3
"""... and where it overshoots, the simulated flight takes at most this much more hover
(measured: 1.1-1.2 s; the estimate then is 13-15 % low)."""
DESCENT_STEP_S = 0.005
"""The descent's rate is integrated in steps this long."""



@dataclass(frozen=True)
class FlightEstimate:
    """One flight's estimate: seconds in each phase and the share of the usable charge."""

    phases: tuple[tuple[str, float, float], ...]  # (phase, seconds, share of the charge)

    @property
    def seconds(self) -> float:
        return sum(t for _, t, _ in self.phases)

    @property
    def share(self) -> float:
        return sum(s for _, _, s in self.phases)


@lru_cache(maxsize=4096)
def descent_s(sink_m: float, gains: Gains, brake_mps2: float) -> float:
    """Seconds the pilot's descent law takes to sink ``sink_m`` (module doc): the commanded
    rate, followed with the climb-rate loop's first-order lag (1 / ``climb_rate_gain_per_s``)."""
    g = gains
    t, h, v, k = 0.0, max(sink_m, 0.0), 0.0, g.climb_rate_gain_per_s
    while h > 0.0:
        rate = min(g.descent_rate_mps, max(g.touchdown_rate_mps, g.descent_gain_per_s * h),
                   math.sqrt(g.touchdown_rate_mps ** 2 + 2.0 * brake_mps2 * h))
        v += k * (rate - v) * DESCENT_STEP_S
        t += DESCENT_STEP_S
        h -= v * DESCENT_STEP_S
    return t


def cruise_s(distance_m: float, gains: Gains) -> float:
    """Seconds the position loop takes to close ``distance_m`` on the landing point."""
    d, v, k, tol = abs(distance_m), gains.cruise_speed_mps, gains.position_gain_per_s, \
        gains.hover_tolerance_m
    if d <= tol:
        return 0.0
    linear = v / k  # beyond this the speed command is saturated
    return max(d - linear, 0.0) / v + math.log(min(d, linear) / tol) / k


@dataclass(frozen=True)
class ChargeModel:
    """The course's charge model (module doc) for one design, pilot and battery."""

    hover_throttle: float
    endurance_s: float
    exponent: float
    usable_energy_j: float
    reach_m: float
    mass_kg: float
    max_thrust_n: float
    gains: Gains
    walk_j_per_m: float = WALK_J_PER_M

    @classmethod
    def of(cls, air: Airframe, gains: Gains, battery: Charge) -> "ChargeModel":
        return cls(air.weight_n / air.max_thrust_n, battery.endurance_s, battery.exponent,
                   battery.usable_energy_j or math.inf, air.reach_m, air.mass_kg,
                   air.max_thrust_n, gains)

    def _share(self, throttle_s: float) -> float:
        """Share of the charge that ``throttle_s`` endurance-seconds (u^1.5 s) take."""
        return throttle_s / self.endurance_s

    def liftoff_s(self) -> float:
        g = self.gains
        ramp = g.takeoff_ramp_s
        return (ramp + (6.0 * ramp * g.liftoff_height_m / GRAVITY_MPS2) ** (1.0 / 3.0)
                + g.liftoff_events / g.control_hz)

    def flight_between(self, takeoff_ground_z: float, safe_z: float, cruise_z: float,
                       distance_m: float, landing_ground_z: float) -> FlightEstimate:
        """A flight from ground at ``takeoff_ground_z`` climbing to ``safe_z`` then ``cruise_z``
        (body centre), ``distance_m`` along, down to ground at ``landing_ground_z``."""
        g, uh, n = self.gains, self.hover_throttle, self.exponent
        hover = uh ** n
        t_lo = self.liftoff_s()
        ramp = g.takeoff_ramp_s
        takeoff = hover * t_lo ** (n + 1.0) / ((n + 1.0) * ramp ** n)
        z_lift = takeoff_ground_z + self.reach_m + g.liftoff_height_m
        t_climb = max(safe_z - z_lift, 0.0) / g.climb_rate_mps + 1.0 / g.climb_rate_gain_per_s
        t_rest = max(cruise_z - max(safe_z, z_lift), 0.0) / g.climb_rate_mps
        t_cruise = max(cruise_s(distance_m, g), t_rest)
        brake = g.brake_fraction * max(0.0, (self.max_thrust_n / self.mass_kg - GRAVITY_MPS2))
        sink = max(cruise_z, safe_z) - landing_ground_z - self.reach_m
        t_desc = descent_s(round(sink, 3), g, brake)
        land = hover * g.land_ramp_s / (n + 1.0)
        return FlightEstimate((
            ("take-off", t_lo, self._share(takeoff)),
            ("climb", t_climb, self._share(hover * t_climb)),
            ("cruise", t_cruise, self._share(hover * t_cruise)),
            ("descend", t_desc, self._share(hover * t_desc)),
            ("land", g.land_ramp_s, self._share(land))))

    def flight(self, plan: FlightPlan) -> FlightEstimate:
        """The estimate for a ``FlightPlan`` (its surface gives the take-off and landing ground)."""
        return self.flight_between(plan.surface(plan.takeoff_x_m), plan.safe_z_m,
                                   plan.cruise_z_m, plan.descent_x_m - plan.takeoff_x_m,
                                   plan.surface(plan.descent_x_m))

    def walk(self, metres: float) -> float:
        """Share of the charge walking ``metres`` on flat ground takes."""
        return max(metres, 0.0) * self.walk_j_per_m / self.usable_energy_j

    def hover_share_per_s(self) -> float:
        """Share of the charge one second of hover takes."""
        return self._share(self.hover_throttle ** self.exponent)
