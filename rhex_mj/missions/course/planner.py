"""The sensing planners of the course (issue 12): ``auto`` and ``fly``, deciding from the
rangefinders and the robot's own state (its pose, its charge) alone.

``SensingPlanner`` is a controller. At each scan (the rangefinders' 50 Hz) it takes a
``sensing.SensorView`` (a frozen copy of sensordata) and passes it to the decision code, which
reads nothing else: it adds the scan to its own ``TerrainMap``, finds the obstacle ahead
(``detect_ahead``), reads it (``mapread``) and decides, pricing each choice in charge with the
course's charge model (``cost.ChargeModel``, the oracle's too):

- ``fly``: every obstacle it detects is flown;
- ``auto``: walk, fly or stop by expected charge, risk and reserve. A walk's price is its
  expected cost of failure, a flight's its estimated charge (``walkrisk``: it walks when the
  walk's risk is below the flight's charge). While a size is only a bound (a face whose top is
  not seen yet) it waits, and decides on the bound once the obstacle is ``COMMIT_M`` away
  (``BOUND_WAIT_M`` for a face up within the legs' limits). An
  obstacle first judged within ``LATE_TAKEOFF_M`` leaves no room to halt before it: its flight
  carries ``LATE_TAKEOFF_RISK`` too, so what is within the legs' limits is walked. A ramp
  being walked stays that ramp when, seen from on it, its profile no longer reads as one (for
  ``RAMP_RUN_M`` past its near edge). A
  cliff whose foot no ray reaches yet is flown from its shadow (``mapread.shadow_drop``).
- either: ``stop`` where the flight's estimate (times ``battery.estimate_margin_factor``) is
  more than the charge left above the reserve: the robot halts before the obstacle and the
  mission fails, saying why in charge ("needs about 8 %, only 5 % is left above the 15 %
  reserve").

Each decision says its estimate: "wall 0.90 m 1.1 m ahead: fly (about 6 % charge)".

A flight is a ``Pilot`` made for it (one pilot flies one ``FlightPlan``): take off
``pilot.takeoff_before_edge_m`` before the near edge (at once, if that is behind), climb clear of
the highest ground seen, and land on the first flat stretch seen beyond the obstacle long
enough to land on. The plan is re-made at every scan as the map grows (the climb lets the rays
see over a wall and down a cliff): ``Pilot.plan`` is read by the pilot at each of its events.
The ground the pilot lands on (``FlightPlan.surface``) is the map's (``MapSurface``).

- Where it lands is ``landing.landing_point``'s: until the landing patch is seen the pilot
  heads for the likely one, closing in slowly, and lower ground past a cliff is told from
  water by the course's legend (``landing``'s doc).
- ``auto`` flies on (``_fly_on``): with the landing patch seen, if the next obstacle beyond it
  is one to fly and one flight over both is estimated cheaper than landing, walking up to it
  and taking off again, the flight goes on over it (said: "fly on (one flight about 11 %,
  landing and taking off again about 14 %)").

Why ``auto`` cost 1.28 times the oracle's charge with the same flights (seed 7, difficulty
0.6, before this): not the cruise height or the take-off, but the cruise. With the landing
unseen the landing point ran 1 m ahead of the last ground seen, so the pilot cruised at full
speed, passed the true landing point before its 1.3 m patch was seen (by the ray 0.7 m ahead
of the body) and came back: 3-4 s more hover on three flights in seven. A landing patch also
had to be seen bin by bin, and a pitching body's rays skip a bin or two.

What it does not do: go around (the course is planar: there is no around).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from rhex_mj.control.pilot import FlightPlan, Phase, Pilot
from rhex_mj.hardware.charge import Charge
from rhex_mj.missions.course import sensing
from rhex_mj.missions.course.cost import ChargeModel
from rhex_mj.missions.course.landing import landing_point
from rhex_mj.missions.course.mapread import (FLAT_TOLERANCE_M, LOW_PATCH_M,  # noqa: F401
                                             UNSEEN_IN_PATCH_M, MapSurface, describe,
                                             landing_patch, last_seen_x, shadow_drop,
                                             slope_deg)
from rhex_mj.missions.course.terrain import Walkable
from rhex_mj.missions.course.walkrisk import (EDGE_MARGIN, FAILURE_COST,  # noqa: F401
                                              REFERENCE_FLIGHT_SHARE, RISK_WIDTH, WALK_MARGIN,
                                              failure_chance, limit_ratio, walk_or_fly,
                                              walk_risk, walkable)

DECIDE_M = 1.2
"""Obstacles are looked at once their near edge is this close to the body centre."""
COMMIT_M = 0.75
"""... and decided on what is known by this distance (take-off 0.6 m before the edge)."""
COMMIT_RAMP_M = 0.35
"""Something that may be a ramp (``slope_deg`` NaN: too little seen) is waited for until this
close; a ramp's near edge (3 cm up or down) is half a metre into it, so the robot is on it."""
LATE_TAKEOFF_M = 0.5
LATE_TAKEOFF_RISK = 0.3
"""An obstacle first judged closer than this to the body centre leaves no room to halt before
its edge (the walk carries the robot on 0.3-0.4 m while it stops: seed 6 at difficulty 0.6 stood
up with its front legs in a 9 cm gap and fell): a flight from there is priced with this chance
of failing too, so a feature within the legs' limits is walked rather than taken off from."""
BOUND_WAIT_M = LATE_TAKEOFF_M
"""A face up whose top is not seen yet, its height (a bound) within the legs' limits, is
waited on until this close, not flown at ``COMMIT_M`` (nor at once where the bound is past
``WALK_MARGIN``): a low step's face is first seen 0.6-0.7 m ahead and its top a scan or few
later (seed 114 at difficulty 0.25: a 3.6 cm step seen as "0.04 m+" 0.65 m ahead and flown,
final 0.55 m ahead; 140/0.5: a 4.8 cm step read "0.06 m+" 0.7 m ahead and flown). A bound
still within the limits there is walked (``LATE_TAKEOFF_RISK``); one that grows past them flies
from where the robot stands. Not a drop whose foot is not seen (a bound on its depth): a
shallow step's foot is seen from afar, so an unseen one at ``COMMIT_M`` is flown as before
(waited on, a ravine's edge read "drop 0.10 m+" was walked up to and flown late, 0.4 m
before it, on seeds 100 and 112 at difficulty 0.25)."""
RAMP_RUN_M = 3.2
"""... while the body is within this of the ramp's near edge: the course's ramps run 1.5-3 m.
Kept longer, a wall read as a bound "step up 0.47 m+" 3.6 m past a ramp up 0.27 m whose far
level it happened to match was walked as that ramp (seed 101 at difficulty 0.25: the robot
fell at the wall; 151/0.75 the same at a 0.39 m wall 3.9 m past a ramp)."""
RAMP_SAME_M = 0.03
"""A drop (or rise) ahead whose foot (top) is within this of the foot (top) of the ramp being
walked is that ramp, seen from on it (where its profile no longer reads as a ramp, or too
little of it: the foot's corner in the window)."""
STEADY_SCANS = 3
"""A verdict to fly must come out the same this many scans in a row (60 ms): a scan taken as
the body pitches can show an edge's shadow as a hole for one scan."""


@dataclass
class Decision:
    """One decision, said as the video caption says it: "gap 0.80 m ahead: fly"."""

    t_s: float
    x_m: float
    text: str


class PilotChain:
    """What the course's watch and judge read of a controller that runs one ``Pilot`` per flight
    (``pilots``; ``pilot`` is the one flying now or next): its phase, throttle, whether it flies,
    how many flights it has planned. ``FlightSequence`` (told the course) and ``SensingPlanner``
    (finding it out) share these."""

    pilots: list[Pilot]

    @property
    def pilot(self) -> Pilot | None:
        raise NotImplementedError

    @property
    def phase(self) -> Phase:
        return self.pilot.phase if self.pilots else Phase.WALK

    @property
    def throttle(self) -> float:
        return self.pilot.throttle if self.pilots else 0.0

    @property
    def flying(self) -> bool:
        return not self.phase.on_ground

    @property
    def planned(self) -> int:
        return len(self.pilots)


class SensingPlanner(PilotChain):
    """The ``auto`` or ``fly`` planner as a controller (module doc). Offers what the course's
    watch and judge read of a planner: ``pilot``, ``pilots``, ``phase``, ``throttle``,
    ``flying``, ``planned``; and ``decisions``.

    ``charge_model`` prices flights and walks (``cost.ChargeModel``); ``battery`` is the
    robot's own charge (how much is left: its state, not the course's); a flight whose estimate
    times ``margin`` leaves less than ``reserve`` is not flown (a stop)."""

    def __init__(self, mode: str, rig: sensing.SensorRig, gait, make_pilot: Callable[[FlightPlan], Pilot],
                 pilot_keys, limits: Walkable, reach_m: float, map_from_m: float, map_length_m: float,
                 charge_model: ChargeModel | None = None, battery: Charge | None = None,
                 reserve: float = 0.15, margin: float = 1.1):
        if mode not in ("auto", "fly"):
            raise ValueError(f"sensing planner mode must be auto or fly, got {mode!r}")
        self.mode, self.rig, self.gait, self.make_pilot = mode, rig, gait, make_pilot
        self.keys, self.limits, self.reach = pilot_keys, limits, reach_m
        self.charge_model, self.battery = charge_model, battery
        self.reserve, self.margin = reserve, margin
        self.tmap = sensing.TerrainMap(map_from_m, map_length_m)
        self.pilots: list[Pilot] = []
        self.decisions: list[Decision] = []
        self._flight: dict | None = None  # the flight being planned: near edge, level, takeoff x
        self._last_said: tuple[str, float] | None = None
        self._next_scan = 0
        self._fly_scans = 0  # scans in a row whose verdict was to fly
        self._stopped = False
        self._ramp: tuple | None = None  # the ramp walked: far level, ratio, up, margin, near x

    # -- what the watch reads ---------------------------------------------------------------
    @property
    def pilot(self) -> Pilot | None:
        return self.pilots[-1] if self.pilots else None

    # -- controller protocol ----------------------------------------------------------------
    def start(self, sim) -> None:
        self.gait.start(sim)
        self._next_scan = sim.step

    def _walker(self):
        return self.pilot if self.pilot is not None else self.gait

    def next_event(self, step: int) -> int | None:
        nxt = self._walker().next_event(step)
        return self._next_scan if nxt is None else min(nxt, self._next_scan)

    def update(self, sim, step: int):
        if step >= self._next_scan:
            self._next_scan = step + self.rig.every_steps
            self.scan(self.rig.view(sim.data.sensordata, sim.time))
            if self._flight is not None and self._flight.get("pilot") is None:
                self._start_flight(sim)
        walker = self._walker()
        nxt = walker.next_event(step)
        if nxt is not None and nxt <= step:
            return walker.update(sim, step)
        return None

    # -- pricing ------------------------------------------------------------------------------
    def charge_left(self) -> float:
        """The share of the charge left above the reserve (the robot's own battery state)."""
        return (self.battery.remaining if self.battery is not None else 1.0) - self.reserve

    def estimate(self, takeoff_x: float, level: float, top: float, landing_x: float,
                 landing_level: float) -> float:
        """The charge (share) of a flight from ``takeoff_x`` on ground at ``level`` over ground
        up to ``top`` to ``landing_x`` on ground at ``landing_level`` (``cost.ChargeModel``);
        the reference flight's where no model is given."""
        if self.charge_model is None:
            return REFERENCE_FLIGHT_SHARE
        p = self.keys
        high = max(top, level, landing_level) + self.reach
        return self.charge_model.flight_between(
            level, high + p.clearance_m, max(high + p.cruise_height_m, high + p.clearance_m),
            landing_x - takeoff_x, landing_level).share

    def _estimate_det(self, det: sensing.Detection, level: float, takeoff_x: float) -> float:
        """A flight over ``det`` as sized now: landing ``land_beyond_edge_m`` past its far side
        (its near edge where the far side is not seen yet), on the level it leads to."""
        far = det.x0_m + (det.width_m or 0.0)
        # a step or cliff, its far level seen: landed on it; else back on the level
        after = level + det.height_m if det.width_m is None and det.height_complete else level
        return self.estimate(takeoff_x, level, max(level, level + det.height_m),
                             far + self.keys.land_beyond_edge_m, after)

    # -- deciding, from the view alone --------------------------------------------------------
    def _say(self, view: sensing.SensorView, said: str, verdict: str, edge_x: float,
             why: str = "") -> None:
        """Log a decision once per obstacle and verdict (a new near edge, or a changed mind)."""
        last = self._last_said
        if last is None or last[0] != verdict or abs(last[1] - edge_x) > 0.3:
            self.decisions.append(Decision(view.time_s, view.pose()[0],
                                           f"{said}: {verdict}" + (f" ({why})" if why else "")))
        self._last_said = (verdict, edge_x)

    def scan(self, view: sensing.SensorView) -> None:
        """One scan: map it; on the ground look ahead and decide; in a flight re-plan."""
        self.tmap.add(view)
        pose = view.pose()
        flight = self._flight
        if flight is not None:
            flight["x"] = pose[0]
            self._replan(flight, view)
            if flight.get("pilot") is not None and flight["pilot"].phase in (
                    Phase.WALK, Phase.STAND, Phase.REFUSED, Phase.FAILED) \
                    and flight["pilot"].touchdown is not None:
                self._flight = None  # landed: walking on, looking again
            return
        if self._stopped or (self.pilot is not None and self.pilot.phase != Phase.WALK):
            return  # a stop, a refused or failed flight: nothing more to decide
        level = sensing.ground_level(self.tmap, pose[0])
        if level is None:
            return
        det = sensing.detect_ahead(self.tmap, pose, level)
        shadow = det is None  # nothing hit: maybe a drop whose foot no ray reaches yet
        det = shadow_drop(self.tmap, pose[0], level, self.limits.step_down_m) if shadow else det
        if det is None or det.distance_m > DECIDE_M:
            self._fly_scans = 0
            return
        takeoff_x = max(pose[0], det.x0_m - self.keys.takeoff_before_edge_m)
        fly_share = self._estimate_det(det, level, takeoff_x)
        verdict = False  # fly: every obstacle it sees
        sized = None
        if self.mode == "auto":
            sized = limit_ratio(det, None if shadow else self.tmap, level, self.limits)
            angle = None if shadow else slope_deg(self.tmap, det, level)
            ramp = self._ramp
            if ramp is not None and pose[0] > ramp[4] + RAMP_RUN_M:
                self._ramp = ramp = None  # left behind: what is ahead is not that ramp
            unread = angle is None or math.isnan(angle)  # not (or no longer) read as a ramp
            if (unread and ramp is not None and det.up == ramp[2] and not det.holes
                    and det.width_m is None and abs(level + det.height_m - ramp[0]) < RAMP_SAME_M):
                sized = (ramp[1], True, ramp[3])  # the ramp it walks down (or up), seen from on it
            late = det.distance_m < LATE_TAKEOFF_M  # no room left to halt before its edge
            verdict = walk_or_fly(sized, fly_share + (LATE_TAKEOFF_RISK * FAILURE_COST
                                                      if late else 0.0), patient=det.up)
            if verdict and angle is not None and not math.isnan(angle):
                start = ramp[4] if ramp is not None and ramp[2] == det.up else det.x0_m
                self._ramp = (level + det.height_m, sized[0], det.up, sized[2], start)
            if verdict is None:  # not sized yet: wait, or fly on what is known by COMMIT_M
                angle = None if shadow else slope_deg(self.tmap, det, level)
                maybe_ramp = angle is not None and math.isnan(angle)
                within = det.up and limit_ratio(det, None, level, self.limits)[0] <= 1.0
                if det.distance_m > (COMMIT_RAMP_M if maybe_ramp else
                                     BOUND_WAIT_M if within else COMMIT_M):
                    return
                # decided on what is known: fly, unless it is too late to halt and what is
                # known so far (a bound) is within the legs' limits; a maybe-ramp as its edge
                # (0.5/153: a 3 cm+ bump's face 0.1 m ahead flown, the take-off fell)
                sized = limit_ratio(det, None, level, self.limits) if late and not sized else sized
                verdict = late and sized is not None and sized[0] <= 1.0
        said = describe(det, level, self.tmap)
        if verdict:
            self._fly_scans = 0
            risk = walk_risk(*sized[::2]) if sized is not None else 0.0
            late = det.distance_m < LATE_TAKEOFF_M
            self._say(view, said, "walk", det.x0_m,
                      f"risk about {100 * risk:.1f} % charge, a flight about"
                      f" {100 * fly_share:.0f} %" + (f" and a late take-off's risk"
                                                     f" {100 * LATE_TAKEOFF_RISK:.0f} %"
                                                     if late else ""))
            return
        self._fly_scans += 1
        if self._fly_scans < STEADY_SCANS:
            return
        self._fly_scans = 0
        self._ramp = None
        need, have = self.margin * fly_share, self.charge_left()
        self._flight = {"x0": det.x0_m, "level": level, "width": det.width_m,
                        "beyond": det.x0_m + (det.width_m or 0.0) + 0.05,
                        "edge": det.x0_m + (det.width_m or 0.0), "x": pose[0],
                        "takeoff_x": takeoff_x, "top": max(level, level + det.height_m),
                        "merged": 0, "said": said, "ref": level, "smooth_from": det.x0_m}
        if need > have:
            why = (f"the flight needs about {100 * need:.0f} % of the charge, only"
                   f" {100 * max(have, 0.0):.0f} % is left above the"
                   f" {100 * self.reserve:.0f} % reserve")
            self._say(view, said, "stop", det.x0_m, why)
            self._flight["stop"] = f"stop before the {said}: {why}"
            return
        self._say(view, said, "fly", det.x0_m, f"about {100 * fly_share:.0f} % charge")

    def _plan(self, flight: dict) -> FlightPlan:
        p = self.keys
        landing, landing_z = landing_point(self.tmap, flight, p, self.limits.step_down_m)
        flight["landing_seen"] = landing_z is not None
        flight["landing"], flight["landing_z"] = landing, landing_z
        lo, hi = self.tmap.bin_of(flight["takeoff_x"]), self.tmap.bin_of(landing + 0.3)
        seen = self.tmap.height[max(lo, 0):max(hi, 0) + 1]
        top = float(np.nanmax(seen)) if np.isfinite(seen).any() else flight["top"]
        flight["top"] = top = max(top, flight["top"])
        safe = top + self.reach + p.clearance_m
        cruise = top + self.reach + p.cruise_height_m
        return FlightPlan(takeoff=p.takeoff, takeoff_x_m=flight["takeoff_x"], safe_z_m=safe,
                          cruise_z_m=max(cruise, safe), descent_x_m=landing,
                          landing_speed_mps=p.landing_speed_mps,
                          surface=MapSurface(self.tmap, flight["level"]),
                          description=f"the flight from x = {flight['takeoff_x']:.1f} m",
                          settle_s=p.settle_s, walk_on=True)

    def _replan(self, flight: dict, view: sensing.SensorView | None = None) -> None:
        """The flight's plan from the map as it is now (while the pilot has not descended):
        higher heights as more is seen, the landing point on the first patch seen; ``auto``
        flies on over the next obstacle when one flight is cheaper than landing and taking off
        again (``_fly_on``)."""
        pilot = flight.get("pilot")
        if pilot is None or pilot.phase not in (Phase.WALK, Phase.STAND, Phase.TAKEOFF,
                                                Phase.CLIMB, Phase.CRUISE):
            return
        new = self._plan(flight)
        if (self.mode == "auto" and flight["landing_seen"] and view is not None
                and pilot.phase in (Phase.CLIMB, Phase.CRUISE) and self._fly_on(flight, view)):
            new = self._plan(flight)
        old = pilot.plan
        pilot.plan = replace(old, safe_z_m=max(old.safe_z_m, new.safe_z_m),
                             cruise_z_m=max(old.cruise_z_m, new.cruise_z_m),
                             descent_x_m=new.descent_x_m)

    def _fly_on(self, flight: dict, view: sensing.SensorView) -> bool:
        """With the landing patch seen: is the next obstacle beyond it one to fly, and is one
        flight over both cheaper than landing, walking up to it and taking off again? Then the
        flight goes on over it (True)."""
        p = self.keys
        landing, z = flight["landing"], flight["landing_z"]
        det = sensing.detect_ahead(self.tmap, (landing - 0.15, 0.0, 0.0), z)
        if det is None:
            return False
        sized = limit_ratio(det, self.tmap, z, self.limits)
        takeoff2 = max(landing, det.x0_m - p.takeoff_before_edge_m)
        second = self._estimate_det(det, z, takeoff2)
        if walk_or_fly(sized, second, patient=False) is not False:
            return False  # walkable, or not sized yet: land, and decide on the ground
        top = max(flight["top"], z + max(det.height_m, 0.0))
        far = det.x0_m + (det.width_m or 0.0) + p.land_beyond_edge_m
        after = z + det.height_m if det.width_m is None and det.height_complete else z
        level = flight["level"]
        merged = self.estimate(flight["takeoff_x"], level, top, far, after)
        first = self.estimate(flight["takeoff_x"], level, flight["top"], landing, z)
        split = first + second - (self.charge_model.walk(takeoff2 - landing)
                                  if self.charge_model is not None else 0.0)
        if merged >= split:
            return False
        if self.margin * (merged - first) > self.charge_left() - self.margin * first \
                and self.battery is not None:
            return False  # the charge will not do the longer flight: land
        flight["beyond"] = det.x0_m + (det.width_m or 0.0) + 0.05
        flight["edge"] = det.x0_m + (det.width_m or 0.0)
        flight["merged"] += 1
        # water lies below the bank before it: lower ground is judged from the bank flown from
        flight["ref"], flight["smooth_from"] = z, det.x0_m
        said = describe(det, z, self.tmap)
        self._say(view, said, "fly on", det.x0_m,
                  f"one flight about {100 * merged:.0f} % charge, landing and taking off again"
                  f" about {100 * split:.0f} %")
        return True

    def _start_flight(self, sim) -> None:
        flight = self._flight
        pilot = self.make_pilot(self._plan(flight))
        if flight.get("stop"):  # the charge will not do it: halt before it, the mission ends
            pilot.refusal = pilot.refusal or flight["stop"]
            self._stopped = True
        if self.pilot is None:
            self.gait.stop()
        flight["pilot"] = pilot
        self.pilots.append(pilot)
        pilot.start(sim)
