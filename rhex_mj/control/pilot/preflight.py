"""The checks that refuse a design before take-off, and the battery estimate behind one of them.

A refusal is a sentence a user reads (why, in numbers, and that the robot stayed on the ground):

- **thrust**: full thrust below ``min_thrust_to_weight`` times the weight: it cannot lift off;
- **balance**: with every leg trimmed the CoM still sits more than ``max_trim_offset_mm`` off
  the thrust line: the thrust would flip it at lift-off;
- **battery**: the planned flight (climb, cruise, descent, touchdown, integrated as flown) needs
  more of the charge than is there above the reserve.
"""

from __future__ import annotations

import math

from rhex_mj.control.pilot.airframe import Airframe
from rhex_mj.control.pilot.plan import FlightPlan, Gains
from rhex_mj.hardware.charge import Charge, current_share
from rhex_mj.physics.forces import GRAVITY_MPS2


def refusal(air: Airframe, gains: Gains, plan: FlightPlan, battery: Charge) -> str | None:
    """Why the robot must not take off (in words), or None: thrust, balance and battery."""
    g = gains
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
    need = flight_share(air, gains, plan, battery)
    have = battery.remaining - g.reserve_fraction
    if need > have and g.battery_check:
        hover = air.weight_n / air.max_thrust_n
        return (f"not enough battery: {plan.description} needs about {100 * need:.0f} % of the "
                f"charge ({flight_seconds(air, gains, plan):.0f} s of flight; the battery lasts "
                f"{battery.endurance_s / current_share(hover, battery.exponent):.0f} s "
                f"at hover) but only {100 * max(have, 0):.0f} % is there above the "
                f"{100 * g.reserve_fraction:.0f} % reserve, so it stayed on the ground")
    return None


def flight_segments(air: Airframe, gains: Gains, plan: FlightPlan) -> list[tuple[float, float]]:
    """(seconds, throttle) of the planned flight: climb, cruise, descent, touchdown."""
    g = gains
    hover = air.weight_n / air.max_thrust_n
    z0 = plan.surface(plan.takeoff_x_m) + air.reach_m
    climb = max(0.0, plan.cruise_z_m - z0)
    v = g.climb_rate_mps
    climb_u = min(1.0, (air.weight_n + air.drag_k * v * v) / air.max_thrust_n)
    dist = abs(plan.descent_x_m - plan.takeoff_x_m)
    tilt = 1.0 / math.cos(math.radians(g.max_pitch_deg) / 2)
    sink = max(0.0, plan.cruise_z_m - plan.surface(plan.descent_x_m) - air.reach_m)
    brake = g.brake_fraction * max(0.0, (air.max_thrust_n - air.weight_n) / air.mass_kg)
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


def flight_seconds(air: Airframe, gains: Gains, plan: FlightPlan) -> float:
    """The planned flight's length, s."""
    return sum(t for t, _ in flight_segments(air, gains, plan))


def flight_share(air: Airframe, gains: Gains, plan: FlightPlan, battery: Charge) -> float:
    """Share of the usable charge the planned flight draws (with ``estimate_margin_factor``)."""
    return gains.estimate_margin_factor * sum(battery.share_for(min(u, 1.0), t)
                                              for t, u in flight_segments(air, gains, plan))
