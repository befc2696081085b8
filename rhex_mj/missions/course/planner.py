"""The sensing planners of the course (issue 12): ``auto`` and ``fly``, deciding from the
rangefinders alone.

``SensingPlanner`` is a controller. At each scan (the rangefinders' 50 Hz) it takes a
``sensing.SensorView`` (a frozen copy of sensordata) and passes it to the decision code, which
reads nothing else: it adds the scan to its own ``TerrainMap``, finds the obstacle ahead
(``detect_ahead``) and decides:

- ``fly``: every obstacle it detects is flown;
- ``auto``: an obstacle is walked when its sensed size is within the measured walkable limits
  (``terrain.WALKABLE``: a step up or down, a gap, a bump, a slope), flown otherwise; while
  a size is only a bound (a face whose top is not seen yet) it waits, and decides on the bound
  once the obstacle is ``COMMIT_M`` away.

A flight is a ``Pilot`` made for it (today one pilot flies one ``FlightPlan``): take off
``pilot.takeoff_before_edge_m`` before the near edge (at once, if that is behind), climb clear of
the highest ground seen, and land on the first flat stretch seen beyond the obstacle long
enough to land on. The plan is re-made at every scan as the map grows (the climb lets the rays
see over a wall and down a cliff), so the landing point and the heights follow what is seen:
``Pilot.plan`` is read by the pilot at each of its events. The ground the pilot lands on
(``FlightPlan.surface``) is the map's (``MapSurface``), not the course's.

What it does not do yet (issue 12): weigh a flight's charge against a walk's risk and the
reserve (it flies what it cannot walk; the pilot's pre-flight check refuses a flight the charge
will not do), and go around (the course is planar: there is no around).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from rhex_mj.control.pilot import FlightPlan, Phase, Pilot
from rhex_mj.missions.course import sensing
from rhex_mj.missions.course.terrain import Walkable

DECIDE_M = 1.2
"""Obstacles are looked at once their near edge is this close to the body centre."""
COMMIT_M = 0.75
"""... and decided on what is known by this distance (take-off 0.6 m before the edge)."""
FLAT_TOLERANCE_M = 0.005
"""Bins within this of each other are one flat surface (landing patches, step tops)."""
SLOPE_STEP_M = 0.02
"""A landing run reached from the take-off level with no jump larger than this between seen
neighbours is reached by a ramp (``_smooth``)."""
SLOPE_BEFORE_M = 0.6
SLOPE_AFTER_M = 1.2
SLOPE_SPAN_M = 0.06
"""... measured over at most this much x: a ramp seen from in front of it is hit bin by bin, and
the unseen stretch behind an edge going down (its shadow) is no ramp."""
SLOPE_POINTS = 4
COMMIT_RAMP_M = 0.35
"""Something that may be a ramp (``slope_deg`` NaN: too little seen) is waited for until this
close; a ramp's near edge (3 cm up or down) is half a metre into it, so the robot is on it."""
SLOPE_JUMP_DEG = 35.0
"""A ramp never rises or falls steeper than this between two neighbouring seen points (the
steepest the course lays is 23 deg); a face does."""
LANDING_ROOM_M = 0.5
"""A landing patch runs at least this far past the landing point."""
AHEAD_OF_SEEN_M = 1.0
"""Until a landing patch is seen, the landing point is kept this far past the last ground seen,
so the pilot cruises on (its rays mapping ahead) instead of sinking into the unknown."""
LOW_PATCH_M = 5.5
"""A flat surface more than ``Walkable.step_down_m`` below the take-off level is landed on only
if it runs at least this far: rays cannot tell a pond's water from lower ground, and the widest
pond the course lays is 5 m (prior knowledge of the region, as a map's legend would give)."""
WALK_MARGIN = 0.85
"""``auto`` walks a size only within this share of its measured limit: the limits were measured
walking straight at a feature from flat ground, and on a course the robot arrives pitched and
yawed by what came before (the risk ``auto`` does not yet price)."""
STEADY_SCANS = 3
"""A verdict to fly must come out the same this many scans in a row (60 ms): a scan taken as
the body pitches can show an edge's shadow as a hole for one scan."""


class MapSurface:
    """The ground under x as the map has seen it (``FlightPlan.surface`` for a sensed flight):
    the highest point seen in the nearest seen bin within 0.1 m, else ``default``."""

    def __init__(self, tmap: sensing.TerrainMap, default: float):
        self.tmap, self.default = tmap, default

    def __call__(self, x: float) -> float:
        t = self.tmap
        i = t.bin_of(x)
        for k in range(6):
            for j in (i - k, i + k):
                if 0 <= j < len(t.height) and not np.isnan(t.height[j]):
                    return float(t.height[j])
        return self.default


def slope_deg(tmap: sensing.TerrainMap, det: sensing.Detection, level: float) -> float | None:
    """The angle of a ramp at the detection; None where it is not a ramp; NaN where too little
    is seen yet to tell.

    The map is read from ``SLOPE_BEFORE_M`` before the near edge (a ramp leaves the level
    gently, before it is 3 cm off) on, as far as it is seen without a gap longer than
    ``SLOPE_SPAN_M`` (a ramp seen from in front of it is hit bin by bin; an edge's shadow, or
    ground far ahead hit only by the high rays, is not read). A ramp has no hole, changes height
    nowhere steeper than ``SLOPE_JUMP_DEG`` between neighbouring seen points, and shows at
    least ``SLOPE_POINTS`` points off the level past its near edge, through which a line gives
    the angle. A jump across a gap (an edge going down) is no ramp."""
    if det.holes:
        return None
    i0 = tmap.bin_of(det.x0_m)
    lo = max(i0 - int(SLOPE_BEFORE_M / sensing.BIN_M), 0)
    h = tmap.height[lo:i0 + int(SLOPE_AFTER_M / sensing.BIN_M)]
    idx = np.flatnonzero(~np.isnan(h))
    if idx.size < 2:
        return math.nan
    z, xs = h[idx], idx * sensing.BIN_M
    gaps = np.flatnonzero(np.diff(xs) > SLOPE_SPAN_M + 1e-9)
    steep = math.tan(math.radians(SLOPE_JUMP_DEG))
    if gaps.size:  # read only up to the first gap; a jump across it is an edge, not a ramp
        g = int(gaps[0])
        if abs(z[g + 1] - z[g]) > FLAT_TOLERANCE_M + steep * SLOPE_SPAN_M and z[g + 1] < z[g]:
            return None
        z, xs = z[:g + 1], xs[:g + 1]
    if np.any(np.abs(np.diff(z)) > FLAT_TOLERANCE_M + steep * np.diff(xs)):
        return None
    off = np.abs(z - level) > FLAT_TOLERANCE_M
    past = xs >= (i0 - lo) * sensing.BIN_M
    if np.count_nonzero(off & past) < SLOPE_POINTS:
        return math.nan
    return math.degrees(math.atan(abs(np.polyfit(xs[off], z[off], 1)[0])))


def walkable(det: sensing.Detection, tmap: sensing.TerrainMap, level: float,
             limits: Walkable) -> bool | None:
    """``auto``'s rule: True (walk), False (fly), None (not sized enough yet). Sizes are held
    to ``WALK_MARGIN`` of ``limits``."""
    limits = Walkable(**{f: WALK_MARGIN * getattr(limits, f) for f in limits.__dataclass_fields__})
    angle = slope_deg(tmap, det, level)
    if angle is not None and math.isnan(angle):
        return None
    if angle is not None:
        return angle <= (limits.slope_up_deg if det.up else limits.slope_down_deg)
    if det.up:
        if det.height_complete:
            back_down = det.width_m is not None
            return det.height_m <= (limits.bump_m if back_down and det.width_m < 0.4
                                    else limits.step_up_m)
        return False if det.height_m > limits.step_up_m else None
    if det.width_m is not None and det.width_m > limits.gap_m:
        return False
    if det.width_m is not None:  # a narrow hole or dip, its far side seen
        return True
    if det.height_complete:  # a step down, its foot seen
        return -det.height_m <= limits.step_down_m
    return False if -det.height_m > limits.step_down_m else None


def _smooth(tmap: sensing.TerrainMap, lo: int, hi: int) -> bool:
    """The seen bins from ``lo`` to ``hi`` change height gently (a ramp), most of them seen."""
    h = tmap.height[max(lo, 0):max(hi, 0) + 1]
    seen = h[~np.isnan(h)]
    return (seen.size >= 0.5 * max(len(h), 1) and seen.size >= 2
            and float(np.max(np.abs(np.diff(seen)))) <= SLOPE_STEP_M)


def landing_patch(tmap: sensing.TerrainMap, beyond_x: float, room_m: float, level: float,
                  low_m: float, edge_x: float) -> tuple[float, float] | None:
    """(start x, height) of the first flat stretch seen beyond ``beyond_x`` at least ``room_m``
    long (unseen bins inside it break it). One more than ``low_m`` below ``level`` that the
    ground does not reach gently from ``edge_x`` (a ramp) must run ``LOW_PATCH_M`` (its doc)."""
    h = tmap.height
    i = max(tmap.bin_of(beyond_x), 0)
    seen = np.flatnonzero(~np.isnan(h[i:]))
    if seen.size == 0:
        return None
    end = i + int(seen[-1]) + 1  # nothing is flat where nothing was seen
    i += int(seen[0])
    run_start, run_z, judged, low = None, None, None, False
    while i < end:
        z = h[i]
        if np.isnan(z) or (run_z is not None and abs(z - run_z) > FLAT_TOLERANCE_M):
            run_start, run_z = (None, None) if np.isnan(z) else (i, z)
        elif run_z is None:
            run_start, run_z = i, z
        if run_start is not None and (i - run_start + 1) * sensing.BIN_M >= room_m:
            if run_start != judged:  # is this run low water-like ground? (once per run)
                judged = run_start
                low = run_z < level - low_m and not _smooth(tmap, tmap.bin_of(edge_x) - 5,
                                                              run_start)
            if not low or (i - run_start + 1) * sensing.BIN_M >= LOW_PATCH_M:
                return tmap.x0 + run_start * sensing.BIN_M, float(run_z)
        i += 1
    return None


def last_seen_x(tmap: sensing.TerrainMap) -> float:
    """The x of the furthest bin any ray has hit."""
    seen = np.flatnonzero(~np.isnan(tmap.height))
    return tmap.x0 + (int(seen[-1]) + 1) * sensing.BIN_M if seen.size else tmap.x0


@dataclass
class Decision:
    """One decision, said as the video caption says it: "gap 0.80 m ahead: fly"."""

    t_s: float
    x_m: float
    text: str


def describe(det: sensing.Detection, level: float, tmap: sensing.TerrainMap) -> str:
    angle = slope_deg(tmap, det, level)
    what = ("slope" if angle is not None and not math.isnan(angle) else
            ("wall" if det.up and det.width_m is not None else "step up") if det.up else
            ("gap" if det.width_m is not None else "drop"))
    if what in ("gap",):
        size = f"{det.width_m:.2f} m"
    else:
        size = f"{abs(det.height_m):.2f} m" + ("" if det.height_complete else "+")
    return f"{what} {size} {det.distance_m:.1f} m ahead"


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
    ``flying``, ``planned``; and ``decisions``."""

    def __init__(self, mode: str, rig: sensing.SensorRig, gait, make_pilot: Callable[[FlightPlan], Pilot],
                 pilot_keys, limits: Walkable, reach_m: float, map_from_m: float, map_length_m: float):
        if mode not in ("auto", "fly"):
            raise ValueError(f"sensing planner mode must be auto or fly, got {mode!r}")
        self.mode, self.rig, self.gait, self.make_pilot = mode, rig, gait, make_pilot
        self.keys, self.limits, self.reach = pilot_keys, limits, reach_m
        self.tmap = sensing.TerrainMap(map_from_m, map_length_m)
        self.pilots: list[Pilot] = []
        self.decisions: list[Decision] = []
        self._flight: dict | None = None  # the flight being planned: near edge, level, takeoff x
        self._last_said: tuple[str, float] | None = None
        self._next_scan = 0
        self._fly_scans = 0  # scans in a row whose verdict was to fly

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

    # -- deciding, from the view alone --------------------------------------------------------
    def _say(self, view: sensing.SensorView, text: str, edge_x: float) -> None:
        """Log a decision once per obstacle and verdict (a new near edge, or a changed mind)."""
        verdict = text.rsplit(":", 1)[-1]
        last = self._last_said
        if last is None or last[0] != verdict or abs(last[1] - edge_x) > 0.3:
            self.decisions.append(Decision(view.time_s, view.pose()[0], text))
        self._last_said = (verdict, edge_x)

    def scan(self, view: sensing.SensorView) -> None:
        """One scan: map it; on the ground look ahead and decide; in a flight re-plan."""
        self.tmap.add(view)
        pose = view.pose()
        flight = self._flight
        if flight is not None:
            self._replan(flight)
            if flight.get("pilot") is not None and flight["pilot"].phase in (
                    Phase.WALK, Phase.STAND, Phase.REFUSED, Phase.FAILED) \
                    and flight["pilot"].touchdown is not None:
                self._flight = None  # landed: walking on, looking again
            return
        if self.pilot is not None and self.pilot.phase != Phase.WALK:
            return  # a refused or failed flight: nothing more to decide
        level = sensing.ground_level(self.tmap, pose[0])
        if level is None:
            return
        det = sensing.detect_ahead(self.tmap, pose, level)
        if det is None or det.distance_m > DECIDE_M:
            self._fly_scans = 0
            return
        verdict = False  # fly: every obstacle it sees
        if self.mode == "auto":
            verdict = walkable(det, self.tmap, level, self.limits)
            if verdict is None:  # not sized yet: wait, or fly on what is known by COMMIT_M
                angle = slope_deg(self.tmap, det, level)
                maybe_ramp = angle is not None and math.isnan(angle)
                if det.distance_m > (COMMIT_RAMP_M if maybe_ramp else COMMIT_M):
                    return
                verdict = False
        said = describe(det, level, self.tmap)
        if verdict:
            self._fly_scans = 0
            self._say(view, f"{said}: walk", det.x0_m)
            return
        self._fly_scans += 1
        if self._fly_scans < STEADY_SCANS:
            return
        self._fly_scans = 0
        self._say(view, f"{said}: fly", det.x0_m)
        self._flight = {"x0": det.x0_m, "level": level, "width": det.width_m,
                        "takeoff_x": max(pose[0], det.x0_m - self.keys.takeoff_before_edge_m),
                        "top": max(level, level + det.height_m)}

    def _plan(self, flight: dict) -> FlightPlan:
        p = self.keys
        beyond = flight["x0"] + (flight["width"] or 0.0) + 0.05
        patch = landing_patch(self.tmap, beyond, p.land_beyond_edge_m + LANDING_ROOM_M,
                              flight["level"], self.limits.step_down_m, flight["x0"])
        flight["landing_seen"] = patch is not None
        landing = (patch[0] + p.land_beyond_edge_m if patch is not None
                   else max(beyond, last_seen_x(self.tmap)) + AHEAD_OF_SEEN_M)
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

    def _replan(self, flight: dict) -> None:
        """The flight's plan from the map as it is now (while the pilot has not descended):
        higher heights as more is seen, the landing point on the first patch seen."""
        pilot = flight.get("pilot")
        if pilot is None or pilot.phase not in (Phase.WALK, Phase.STAND, Phase.TAKEOFF,
                                                Phase.CLIMB, Phase.CRUISE):
            return
        new = self._plan(flight)
        old = pilot.plan
        pilot.plan = replace(old, safe_z_m=max(old.safe_z_m, new.safe_z_m),
                             cruise_z_m=max(old.cruise_z_m, new.cruise_z_m),
                             descent_x_m=new.descent_x_m)

    def _start_flight(self, sim) -> None:
        flight = self._flight
        pilot = self.make_pilot(self._plan(flight))
        if self.pilot is None:
            self.gait.stop()
        flight["pilot"] = pilot
        self.pilots.append(pilot)
        pilot.start(sim)
