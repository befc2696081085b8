"""The planners told the course before the start: ``oracle`` (the yardstick) and ``walk``.

``oracle`` is **the yardstick, not a planner a robot could run**: it reads the generator's
obstacle records (only it and the judge may) and chooses the mode sequence of least charge by
dynamic programming (``least_charge``). Each obstacle is walked (only if ``walkable_by_legs``)
or lies inside a flight; a flight covers a run of consecutive obstacles, taking off
``pilot.takeoff_before_edge_m`` before the first and landing ``pilot.land_beyond_edge_m`` past
the last, and a flight may begin or end only where there is ``pilot.min_flat_between_m`` of
flat ground on its outer side (room to land, and to walk up to the next take-off). A flight
costs the charge ``cost.ChargeModel`` estimates for its ``flight_plan``, less the walking it
saves; walking costs ``cost.ChargeModel.walk`` a metre. With best[i] the least charge to stand
past obstacle i - 1:

    best[0] = 0
    best[i + 1] <- best[i]                      if obstacle i is walkable
    best[j + 1] <- best[i] + fly(i..j) - walk(flown length)   for every run i..j that may fly

and the plan is the argmin path to best[n] (plus walking the whole course). If even that plan
needs more than the charge left above the reserve, the oracle says so and stops before the
first flight the charge cannot pay (``OraclePlan.stop``).

``walk`` never flies. Each returns an ``OraclePlan`` whose flights (``Flight``: obstacle index
ranges) ``flight_plan`` turns into one ``FlightPlan`` each; ``missions.course.mission`` runs
them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rhex_mj.control.pilot import FlightPlan
from rhex_mj.missions.course.cost import ChargeModel
from rhex_mj.missions.course.planner import Decision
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
    cross; every other run is walked (the fewest flights, not the least charge: ``least_charge``
    starts from these and may join them)."""
    obs = course.obstacles
    return [run for run in clusters(course, min_flat_between_m)
            if any(not obs[i].walkable_by_legs for i in range(run.first, run.last + 1))]


@dataclass(frozen=True)
class OraclePlan:
    """The told planners' plan: the flights, each one's estimated share of the charge, the
    estimated total (flights and walking), and ``stop``: the index of the first flight the
    charge cannot pay above the reserve (None: it can pay them all), with ``note`` in words."""

    flights: tuple[Flight, ...]
    shares: tuple[float, ...]
    total_share: float
    stop: int | None = None
    note: str = ""


def _flat_before(course: Course, i: int) -> float:
    obs = course.obstacles
    return obs[i].x0_m - (obs[i - 1].x1_m if i > 0 else 0.0)


def _flat_after(course: Course, j: int) -> float:
    obs = course.obstacles
    return (obs[j + 1].x0_m if j + 1 < len(obs) else course.length_m) - obs[j].x1_m


def least_charge(course: Course, spec: MissionSpec, model: ChargeModel, reach_m: float,
                 charge_left: float) -> OraclePlan:
    """The mode sequence of least charge (module doc): the flights, their estimates, and
    whether the charge left above the reserve pays for them."""
    obs, p = course.obstacles, spec.pilot
    n, room = len(obs), p.min_flat_between_m
    inf = float("inf")
    best = [0.0] + [inf] * n
    came: list[tuple[int, Flight | None] | None] = [None] * (n + 1)
    flight_share: dict[Flight, float] = {}
    for i in range(n):
        if best[i] == inf:
            continue
        if obs[i].walkable_by_legs and best[i] < best[i + 1]:
            best[i + 1], came[i + 1] = best[i], (i, None)
        if _flat_before(course, i) < room and i > 0:
            continue  # no room to land before it and walk up to a take-off
        for j in range(i, n):
            if _flat_after(course, j) < room and j + 1 < n:
                continue  # no room to land after it: the flight goes on
            f = Flight(i, j)
            plan = flight_plan(course, f, spec, reach_m)
            share = model.flight(plan).share
            flight_share[f] = share
            cost = best[i] + share - model.walk(plan.descent_x_m - plan.takeoff_x_m)
            if cost < best[j + 1]:
                best[j + 1], came[j + 1] = cost, (i, f)
    if best[n] == inf:  # cannot happen on a laid course (the last obstacle has the finish flat)
        raise ValueError("no mode sequence crosses this course")
    flights, k = [], n
    while k > 0:
        i, f = came[k]
        if f is not None:
            flights.append(f)
        k = i
    flights.reverse()
    shares = tuple(flight_share[f] for f in flights)
    total = best[n] + model.walk(course.length_m - spec.start.x_m)
    have = charge_left - spec.battery.reserve_fraction
    stop, note, spent = None, "", 0.0
    margin = spec.battery.estimate_margin_factor
    for k, (f, share) in enumerate(zip(flights, shares)):
        walked = model.walk(obs[f.first].x0_m - spec.start.x_m)
        if spent + walked + margin * share > have:
            names = ", ".join(obs[i].describe() for i in range(f.first, f.last + 1))
            stop = k
            note = (f"stop before the {names}: the flight needs about {100 * margin * share:.0f} %"
                    f" of the charge (with the {margin:g} estimate margin), only"
                    f" {100 * max(have - spent - walked, 0.0):.0f} % is left above the"
                    f" {100 * spec.battery.reserve_fraction:.0f} % reserve")
            break
        spent += share
    return OraclePlan(tuple(flights), shares, total, stop, note)


def walk_plan(course: Course, spec: MissionSpec, model: ChargeModel, reach_m: float,
              charge_left: float) -> OraclePlan:
    """``walk``: no flight."""
    return OraclePlan((), (), model.walk(course.length_m - spec.start.x_m))


def told_decisions(course: Course, told: OraclePlan, spec: MissionSpec) -> list[Decision]:
    """The told plan in words, one line a flight ("fly over the pond 3.15 m wide at x = 3.0 m:
    about 9 % charge"), and the stop if there is one; said at t = 0 at the take-off point."""
    out = []
    for k, (f, share) in enumerate(zip(told.flights, told.shares)):
        if k == told.stop:
            break
        names = ", ".join(course.obstacles[i].describe() for i in range(f.first, f.last + 1))
        x = course.obstacles[f.first].x0_m - spec.pilot.takeoff_before_edge_m
        out.append(Decision(0.0, x, f"fly over the {names}: about {100 * share:.0f} % charge"))
    if told.stop is not None:
        x = course.obstacles[told.flights[told.stop].first].x0_m
        out.append(Decision(0.0, x, told.note))
    return out


PLANNERS = {"oracle": least_charge, "walk": walk_plan}
"""``pilot.planner`` -> its plan before the start, (course, spec, charge model, reach, charge
left) -> ``OraclePlan`` (spec.PLANNERS names the same)."""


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
