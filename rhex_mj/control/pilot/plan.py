"""The pilot's inputs as typed values: where to fly (``FlightPlan``) and how (``Gains``).

A mission builds both from its file (the route from the obstacle's geometry, the gains and
thresholds from its ``[pilot]`` and ``[battery]`` sections); the defaults here are the numbers
the pilot has always flown with, so a file that leaves a key out flies as before.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class FlightPlan:
    """Where to go, from the mission's geometry (world frame, body-centre heights)."""

    takeoff: str  # one of phases.TAKEOFFS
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
    """The ``[pilot]`` section's numbers (units in the names), and the battery check's.

    The names are the mission file's keys (``pilot.<name>``; the last four are ``battery.``
    keys), so a mission can fill this from its parsed file field by field."""

    # -- gains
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
    # -- thresholds (when a phase ends, how long a glide takes)
    liftoff_height_m: float = 0.04  # lift-off: no contact and the body this much above standing
    liftoff_events: int = 2  # ... for this many control events in a row
    liftoff_timeout_s: float = 3.0  # failed if not off the ground this long after the thrust ramp
    settle_speed_mps: float = 0.02  # standing counts as still below this |vx| and |vz|
    stand_trim_s: float = 0.5  # a standing start glides the legs to the trim over this
    halt_trim_s: float = 0.4  # a halt at the take-off point glides the legs to the trim over this
    refused_stop_before_m: float = 0.4  # a refused flight stops walking this far before take-off
    hover_tolerance_m: float = 0.15  # hover-landing: descend once this close to the landing point
    hover_speed_tolerance_mps: float = 0.15  # ... and slower than this
    brake_fraction: float = 0.5  # the descent plans on braking with this share of the spare thrust
    climb_trim_limit_g: float = 0.25  # the climb-rate integral makes up at most this (in g)
    tab_min_thrust_to_weight: float = 0.3  # the tabs steer only above this thrust/weight
    stand_up_s: float = 1.0  # after touchdown the legs stand up over this
    pair_up_tolerance_rad: float = 0.3  # a pair's legs further apart are joined before standing up
    slow_loop_every: int = 10  # flywheel and tab loops run every this-many flight events
    ground_loop_every: int = 4  # on the ground the pilot looks every this-many control intervals
    # -- the battery check before take-off ([battery] keys)
    reserve_fraction: float = 0.15
    battery_check: bool = True  # False: fly even if the estimate says the charge will not do
    estimate_margin_factor: float = 1.1  # the estimated flight's charge times this must be there
