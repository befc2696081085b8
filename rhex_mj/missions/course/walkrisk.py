"""Pricing a walk for the ``auto`` sensing planner (issue 12): how far a sensed feature is
toward the legs' measured limit (``limit_ratio``), the chance that walking it fails on a
course (``failure_chance``), and walk, fly or wait (``walk_or_fly``). ``planner`` decides with
these; split out of it so the risk model reads on its own.

A walk's price is its expected cost of failure: the chance that a feature ``ratio`` of its
measured walkable limit (``terrain.WALKABLE``: a step, a gap, a bump, a slope) fails, a
logistic in the ratio, times ``FAILURE_COST`` (a failed walk ends the mission: the whole
charge); a flight's is its estimated charge. It walks when the walk's risk is below the
flight's charge: at a short flight's 5.5 % that is within about ``WALK_MARGIN`` of a limit
(``EDGE_MARGIN`` for steps and ramps up), a dearer flight walks a little closer to it.
"""

from __future__ import annotations

import math

from rhex_mj.missions.course import sensing
from rhex_mj.missions.course.mapread import slope_deg
from rhex_mj.missions.course.terrain import Walkable

WALK_MARGIN = 0.85
"""``auto`` walks a size only within about this share of its measured limit (at the reference
flight's charge): the limits were measured walking straight at a feature from flat ground, and
on a course the robot arrives pitched and yawed by what came before."""
EDGE_MARGIN = 0.95
"""... but steps (up or down, no back-down seen) and ramps up are walked within this share: on
the development survey (seeds 100-159 at difficulty 0.25, 0.5 and 0.75) the oracle walked 29 of
them at 0.85-1.0 of their limits and none failed, while of those kinds at that share one slope
down in 9, one gap in 22 and one rough patch in 16 failed (turned away, fell)."""
FAILURE_COST = 1.0
"""A failed walk (a fall, a leg pair in a gap) ends the mission: it costs the whole charge."""
REFERENCE_FLIGHT_SHARE = 0.055
"""The charge of a short flight over one obstacle (``cost.ChargeModel``: about 5 s aloft at
hover, 5-6 %): the walk's risk is priced against it where no estimate is given."""
RISK_WIDTH = (WALK_MARGIN - 1.0) / math.log(REFERENCE_FLIGHT_SHARE / FAILURE_COST
                                              / (1.0 - REFERENCE_FLIGHT_SHARE / FAILURE_COST))
"""The failure chance's logistic width in the size/limit ratio (``failure_chance``): 0.053, so
the chance is 5.5 % at 0.85 of a limit, 0.7 % at 0.75, 12 % at 0.9 and 50 % at the limit."""

def limit_ratio(det: sensing.Detection, tmap: sensing.TerrainMap, level: float,
                limits: Walkable) -> tuple[float, bool, float] | None:
    """The sensed size over the measured limit it must be walked within (``terrain.WALKABLE``,
    unmargined), whether that figure is final (False: only a lower bound, a face whose top or
    a hole whose bottom is not seen yet) and the share of the limit the kind is walked within
    at the reference flight's charge (``WALK_MARGIN`` or ``EDGE_MARGIN``); None: not sized
    enough yet to say which limit.
    ``tmap`` None: the detection as an edge (a step, a bump, a gap), never a ramp."""
    angle = slope_deg(tmap, det, level) if tmap is not None else None
    if angle is not None and math.isnan(angle):  # maybe a ramp: too little seen to tell
        as_edge = limit_ratio(det, None, level, limits)
        # a ramp whose whole rise (or fall) is a step the legs take is no harder than that step
        return as_edge if as_edge[1] and as_edge[0] <= 1.0 else None
    if angle is not None:
        return (angle / (limits.slope_up_deg if det.up else limits.slope_down_deg), True,
                EDGE_MARGIN if det.up else WALK_MARGIN)
    if det.up:
        back_down = det.width_m is not None
        bump = det.height_complete and back_down and det.width_m < 0.4
        return (det.height_m / (limits.bump_m if bump else limits.step_up_m), det.height_complete,
                WALK_MARGIN if back_down else EDGE_MARGIN)
    if det.width_m is not None:  # a hole or dip, its far side seen: spanned (or not) by width
        span, depth = det.width_m / limits.gap_m, -det.height_m
        # its bottom seen: or walked down into and out of (a rough patch's 3-4 cm trough, flown
        # as a 0.25 m gap: 0.5/141, 142 took off pitched on the bumps and fell)
        return (min(span, max(depth / limits.step_down_m, depth / limits.step_up_m))
                if det.height_complete else span), True, WALK_MARGIN
    return -det.height_m / limits.step_down_m, det.height_complete, EDGE_MARGIN


def failure_chance(ratio: float) -> float:
    """The chance that walking a feature ``ratio`` of its measured limit fails on a course: a
    logistic in the ratio, 1/2 at the limit, its width ``RISK_WIDTH`` set so that the
    reference flight's charge buys the walk exactly at ``WALK_MARGIN`` (module doc)."""
    z = (ratio - 1.0) / RISK_WIDTH
    return 1.0 / (1.0 + math.exp(-z)) if z > -700 else 0.0


def walk_risk(ratio: float, margin: float = WALK_MARGIN) -> float:
    """The expected charge a walk's failure costs: its chance times ``FAILURE_COST``; a kind
    walked within ``margin`` of its limit (``EDGE_MARGIN``) has its ratio scaled to price
    ``margin`` as ``WALK_MARGIN`` is priced."""
    return failure_chance(ratio * WALK_MARGIN / margin) * FAILURE_COST


def walk_or_fly(sized: tuple[float, bool] | None, fly_share: float,
                patient: bool = True) -> bool | None:
    """True (walk), False (fly), None (wait): walk when the walk's expected cost of failure is
    below the flight's charge; a bound that already prices the walk above it flies once it is
    beyond the legs' limit (``patient``: a face up seen from the ground, where ``BOUND_WAIT_M``
    leaves time to see its top) or at once (not ``patient``: a drop's depth, a fly-on decided in
    the air); other bounds wait."""
    if sized is None:
        return None
    ratio, final = sized[0], sized[1]
    cheaper = walk_risk(ratio, sized[2] if len(sized) > 2 else WALK_MARGIN) < fly_share
    if final:
        return cheaper
    return False if not cheaper and (ratio > 1.0 or not patient) else None


def walkable(det: sensing.Detection, tmap: sensing.TerrainMap, level: float,
             limits: Walkable, fly_share: float | None = None) -> bool | None:
    """``auto``'s rule: True (walk), False (fly), None (not sized enough yet). With the
    reference flight's charge (``fly_share`` None: ``REFERENCE_FLIGHT_SHARE``) sizes are held to
    ``WALK_MARGIN`` of ``limits``; a dearer flight walks a little closer to them."""
    return walk_or_fly(limit_ratio(det, tmap, level, limits),
                       REFERENCE_FLIGHT_SHARE if fly_share is None else fly_share)
