"""The planners told the course before the start: ``oracle`` (the yardstick) and ``walk``.

``oracle`` reads the generator's obstacle records (only it and the judge may) and flies every
obstacle the legs cannot cross (``walkable_by_legs`` false), obstacles with less than
``pilot.min_flat_between_m`` of flat between them in one flight; it walks everything else.
``walk`` never flies. Each returns the flights (``Flight``: obstacle index ranges) that
``flight_plan`` turns into one ``FlightPlan`` each; ``missions.course.mission`` runs them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rhex_mj.control.pilot import FlightPlan
from rhex_mj.missions.course.terrain import Course
from rhex_mj.missions.spec import MissionSpec

@dataclass(frozen=True)
class Flight:
    """One planned flight: the obstacles it crosses (indices into the course's records)."""

    first: int
    last: int


def clusters(course: Course, min_flat_between_m: float) -> list[Flight]:
    """The course's obstacles in runs with less than ``min_flat_between_m`` of flat between
    neighbours (no room to land and take off again inside a run)."""
    out: list[Flight] = []
    for i, ob in enumerate(course.obstacles):
        if out and ob.x0_m - course.obstacles[out[-1].last].x1_m < min_flat_between_m:
            out[-1] = Flight(out[-1].first, i)
        else:
            out.append(Flight(i, i))
    return out


def oracle_flights(course: Course, min_flat_between_m: float) -> list[Flight]:
    """One flight over each run of close obstacles (``clusters``) holding one the legs cannot
    cross; every other run is walked."""
    obs = course.obstacles
    return [run for run in clusters(course, min_flat_between_m)
            if any(not obs[i].walkable_by_legs for i in range(run.first, run.last + 1))]


PLANNERS = {"oracle": lambda course, p: oracle_flights(course, p.min_flat_between_m),
            "walk": lambda course, p: []}
"""``pilot.planner`` -> the flights it plans before the start (spec.PLANNERS names the same)."""


def flight_plan(course: Course, flight: Flight, spec: MissionSpec, reach_m: float) -> FlightPlan:
    """The route of one flight: take off ``takeoff_before_edge_m`` before its first obstacle,
    climb clear of the highest ground it crosses, cruise ``cruise_height_m`` above it, land
    ``land_beyond_edge_m`` past its last obstacle."""
    p = spec.pilot
    first, last = course.obstacles[flight.first], course.obstacles[flight.last]
    takeoff_x = first.x0_m - p.takeoff_before_edge_m
    landing_x = last.x1_m + p.land_beyond_edge_m
    xs = np.linspace(takeoff_x, landing_x + spec.success.landing_margin_m, 400)
    top = float(np.max(course.surface(xs)))
    safe = top + reach_m + p.clearance_m
    cruise = top + reach_m + p.cruise_height_m
    names = ", ".join(course.obstacles[i].describe() for i in range(flight.first, flight.last + 1))
    return FlightPlan(takeoff=p.takeoff, takeoff_x_m=takeoff_x, safe_z_m=safe,
                      cruise_z_m=max(cruise, safe), descent_x_m=landing_x,
                      landing_speed_mps=p.landing_speed_mps, surface=course.surface,
                      description=f"the flight over {names}", settle_s=p.settle_s, walk_on=True)
