"""The course planners choose by charge (issue 12, "Sensing and deciding"): the charge model
against simulated flights and a measured walk, the oracle's least-charge dynamic programme
against costs computed by hand from the model, and ``auto``'s walk / fly / fly-on / stop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rhex_mj.control.gait import Gait
from rhex_mj.hardware.charge import Charge, HipMeter, pack_energy_j
from rhex_mj.missions import hybrid
from rhex_mj.missions.course import mission as course_mission
from rhex_mj.missions.course import planner, terrain, walkability
from rhex_mj.missions.course.cost import (FLIGHT_TOLERANCE, OVERSHOOT_S, WALK_J_PER_M,
                                         ChargeModel)
from rhex_mj.missions.course.oracle import Flight, flight_plan, least_charge
from rhex_mj.missions.spec import MissionSpec
from rhex_mj.paths import MISSIONS_DIR
from rhex_mj.physics.sim import Simulation
from course_maps import high_pond, seen_map

POND = ("pond", {"height": -1.0, "width": 1.5})


def run_on(monkeypatch, course: terrain.Course, **overrides):
    """The course mission on a given course (``terrain.custom``): (summary, log, sim)."""
    monkeypatch.setattr(course_mission, "course_of", lambda spec: course)
    spec = MissionSpec.load("course", {"course.length_m": course.length_m, **overrides})
    return course_mission.run(spec)


def charge_model(spec: MissionSpec | None = None) -> tuple[ChargeModel, float]:
    """The course design's charge model, and its reach (built on a flat course)."""
    sim = course_mission.build(spec or MissionSpec.load("course", {"course.difficulty": 0.0}))
    ms = sim.mission
    return ChargeModel.of(ms.airframe, ms.sequence.pilots[0].gains if ms.sequence.pilots
                          else hybrid.gains_from(ms.spec), ms.battery), ms.airframe.reach_m


# -- the charge model ---------------------------------------------------------------------------

def test_the_estimate_of_a_flight_is_the_charge_the_simulated_pilot_draws(monkeypatch):
    """Single flights far apart: over a pond, a wall and a ravine each one's estimate from its
    plan is within FLIGHT_TOLERANCE of the fans' draw in the simulation (the integral of
    u^1.5 dt / endurance over the logged throttle); over a cliff, whose 1.4 m cruise may
    overshoot the landing point and come back, the draw is at most OVERSHOOT_S of hover more."""
    course = terrain.custom([POND, ("wall", {"height": 0.6, "width": 0.3}),
                             ("ravine", {"height": -1.0, "width": 1.0}),
                             ("cliff", {"height": -0.5, "width": 0.0})], run_m=9.0)
    summary, log, sim = run_on(monkeypatch, course, **{"pilot.planner": "oracle"})
    assert summary["success"], summary["failure_reason"]
    ms = sim.mission
    assert summary["flights"] == 4
    model = ChargeModel.of(ms.airframe, ms.sequence.pilots[0].gains, ms.battery)
    u, t = np.asarray(log["throttle"]), np.asarray(log["t"])
    dt = float(np.median(np.diff(t)))
    for pilot in ms.sequence.pilots:
        aloft = (t >= pilot.phase_times["take-off"]) & (t <= pilot.done_at + 0.05)
        drawn = float(np.sum(u[aloft] ** 1.5) * dt / ms.endurance_s)
        estimate = model.flight(pilot.plan).share
        if "cliff" in pilot.plan.description:
            assert estimate * (1 - FLIGHT_TOLERANCE) < drawn \
                < estimate + OVERSHOOT_S * model.hover_share_per_s()
        else:
            assert estimate == pytest.approx(drawn, rel=FLIGHT_TOLERANCE), pilot.plan.description


def test_walking_draws_the_measured_joules_a_metre():
    """The hips' draw over 10 s of steady walking on flat ground, per metre, is WALK_J_PER_M
    within 10 %."""
    course = terrain.custom([], length_m=20.0)
    design = walkability.course_design()
    model = hybrid.compiled_world(MISSIONS_DIR / "course.xml", design, course)
    gait = Gait(walkability.CLOCK, ramp_s=0.3)
    meter = HipMeter(Charge(67.0, usable_energy_j=pack_energy_j(design)))
    sim = Simulation(model, controllers=[gait, meter])
    gait.start(sim)
    meter.start(sim)
    log = sim.run(3.0)
    e0, x0 = meter.energy_j, float(log["x"][-1])
    log = sim.run(10.0)
    per_m = (meter.energy_j - e0) / (float(log["x"][-1]) - x0)
    assert per_m == pytest.approx(WALK_J_PER_M, rel=0.10)


def test_a_flight_costs_its_seconds_at_hover_and_walking_is_nearly_free():
    model, _ = charge_model()
    est = model.flight_between(0.0, 0.5, 0.7, 3.0, 0.0)
    hover = model.hover_throttle ** model.exponent / model.endurance_s
    # take-off and landing ramps draw less than hover: the share is below seconds x hover
    assert hover * (est.seconds - 2.0) < est.share < hover * est.seconds
    # one more metre of cruise is one more second at hover (the loop is saturated beyond 1 m)
    longer = model.flight_between(0.0, 0.5, 0.7, 4.0, 0.0)
    assert longer.share - est.share == pytest.approx(hover / model.gains.cruise_speed_mps,
                                                     rel=1e-9)
    assert model.walk(1.0) < 0.02 * hover


# -- the oracle: least charge by dynamic programming ----------------------------------------------

def _by_hand(course, spec, model, reach, flights):
    """A plan's charge from the model: its flights less the walking they save, plus the walk."""
    total = model.walk(course.length_m - spec.start.x_m)
    for f in flights:
        plan = flight_plan(course, f, spec, reach)
        total += model.flight(plan).share - model.walk(plan.descent_x_m - plan.takeoff_x_m)
    return total


@pytest.mark.parametrize("flat_m, merged", [(2.5, True), (9.0, False)])
def test_the_oracle_joins_two_flights_only_when_one_is_cheaper(flat_m, merged):
    """Two ponds with ``flat_m`` of flat between: one flight over both, or one flight each,
    whichever the model says costs less (worked out here from cost.py), and the oracle's plan is
    that one with that total."""
    spec = MissionSpec.load("course", {"course.difficulty": 0.0})
    model, reach = charge_model(spec)
    course = terrain.custom([POND, POND], run_m=flat_m)
    one = _by_hand(course, spec, model, reach, [Flight(0, 1)])
    two = _by_hand(course, spec, model, reach, [Flight(0, 0), Flight(1, 1)])
    assert (one < two) == merged
    plan = least_charge(course, spec, model, reach, 1.0)
    assert plan.flights == ((Flight(0, 1),) if merged else (Flight(0, 0), Flight(1, 1)))
    assert plan.total_share == pytest.approx(min(one, two), rel=1e-12)
    assert plan.stop is None


def test_the_oracle_walks_what_it_can_and_flies_a_walkable_obstacle_only_inside_a_flight():
    spec = MissionSpec.load("course", {"course.difficulty": 0.0})
    model, reach = charge_model(spec)
    step = ("step", {"height": 0.04, "width": 0.0})
    spread = terrain.custom([step, POND, step], run_m=9.0)
    assert least_charge(spread, spec, model, reach, 1.0).flights == (Flight(1, 1),)
    tight = terrain.custom([POND, step, POND], run_m=1.5)  # no room to land beside the step
    assert least_charge(tight, spec, model, reach, 1.0).flights == (Flight(0, 2),)


def test_the_oracle_stops_before_the_flight_the_charge_cannot_pay(monkeypatch):
    spec = MissionSpec.load("course", {"course.difficulty": 0.0})
    model, reach = charge_model(spec)
    course = terrain.custom([POND, POND], run_m=9.0)
    full = least_charge(course, spec, model, reach, 1.0)
    first = full.shares[0] * spec.battery.estimate_margin_factor
    left = spec.battery.reserve_fraction + first + 0.01  # pays the first flight, not the second
    plan = least_charge(course, spec, model, reach, left)
    assert plan.stop == 1 and "stop before the pond" in plan.note and "reserve" in plan.note
    summary, _, _ = run_on(monkeypatch, course, **{"pilot.planner": "oracle",
                                                   "battery.used_fraction": 1.0 - left})
    assert not summary["success"] and summary["flights"] == 1
    assert "stop before the pond" in summary["failure_reason"]
    assert summary["obstacles"][1]["crossed_by"] is None


# -- auto: risk, fly on, stop ------------------------------------------------------------------

def test_a_walk_is_priced_by_its_chance_of_failing():
    assert planner.failure_chance(1.0) == pytest.approx(0.5)
    assert planner.walk_risk(planner.WALK_MARGIN) == pytest.approx(planner.REFERENCE_FLIGHT_SHARE)
    ratios = np.linspace(0.5, 1.5, 11)
    assert np.all(np.diff([planner.failure_chance(r) for r in ratios]) > 0)
    just_over = (planner.WALK_MARGIN + 0.01, True)
    assert planner.walk_or_fly(just_over, planner.REFERENCE_FLIGHT_SHARE) is False
    assert planner.walk_or_fly(just_over, 2 * planner.REFERENCE_FLIGHT_SHARE) is True  # dear
    assert planner.walk_or_fly((0.5, False), 0.05) is None  # a bound that may still be walked
    assert planner.walk_or_fly((1.5, False), 0.05) is False  # a bound already beyond


def test_a_bound_within_the_legs_limits_is_waited_on_not_flown():
    """A face whose top is not seen yet, its bound past WALK_MARGIN but within the legs' limit
    (a 4.8 cm step read "0.06 m+" 0.7 m ahead, 140/0.5), is waited on from the ground (and
    walked once BOUND_WAIT_M close if still a bound), not flown; in the air (a fly-on) it still
    flies. A bound past the limit flies at once."""
    share = planner.REFERENCE_FLIGHT_SHARE
    close = (0.06 / terrain.WALKABLE.step_up_m, False)
    assert planner.walk_risk(close[0]) > share  # the walk priced above the flight
    assert planner.walk_or_fly(close, share) is None
    assert planner.walk_or_fly(close, share, patient=False) is False
    assert planner.walk_or_fly((1.05, False), share) is False
    assert planner.BOUND_WAIT_M < planner.COMMIT_M


def test_a_dip_whose_bottom_is_seen_is_walked_down_and_out_when_shallow():
    """A hole's far side seen and its bottom too: the legs either span it (its width against
    the gap limit) or walk down into it and climb out (its depth against the step limits),
    whichever is easier; a hole whose bottom is not seen is only spanned."""
    from rhex_mj.missions.course import sensing

    w = terrain.WALKABLE

    def hole(depth, width, bottom_seen):
        return sensing.Detection(1.0, 2.0, -depth, bottom_seen, width)

    # a trough between rough bumps: 3.5 cm deep, 0.26 m wide (seed 142 at difficulty 0.5)
    ratio, final, _ = planner.limit_ratio(hole(0.035, 0.26, True), None, 0.0, w)
    assert final and ratio == pytest.approx(0.035 / min(w.step_up_m, w.step_down_m))
    assert planner.walk_or_fly((ratio, final), planner.REFERENCE_FLIGHT_SHARE) is True
    # the same width with its bottom unseen, or seen deep: a gap, flown
    for depth, seen in ((0.035, False), (1.0, True)):
        ratio = planner.limit_ratio(hole(depth, 0.26, seen), None, 0.0, w)[0]
        assert ratio == pytest.approx(0.26 / w.gap_m)
    # a narrow deep gap is still spanned by its width, not refused by its depth
    assert planner.limit_ratio(hole(1.0, 0.06, True), None, 0.0, w)[0] == pytest.approx(
        0.06 / w.gap_m)


def test_auto_flies_on_over_a_close_pond_and_lands_between_far_ones(monkeypatch):
    close, _, _ = run_on(monkeypatch, terrain.custom([POND, POND], run_m=2.5),
                         **{"pilot.planner": "auto"})
    assert close["success"], close["failure_reason"]
    assert close["flights"] == 1
    assert any(": fly on (one flight about" in d for d in close["decisions"])
    far, _, _ = run_on(monkeypatch, terrain.custom([POND, POND], run_m=9.0),
                       **{"pilot.planner": "auto"})
    assert far["success"], far["failure_reason"]
    assert far["flights"] == 2 and not any(": fly on" in d for d in far["decisions"])
    assert all("% charge)" in d for d in far["decisions"] if ": fly (" in d)


def test_a_wall_past_a_ramp_is_not_walked_as_that_ramp(monkeypatch):
    """A ramp up 0.27 m walked, 2.5 m of flat, a 0.47 m wall: the wall's face, first seen a
    few centimetres high at the ramp's far level, is no longer taken for the ramp seen from on
    it once the body is RAMP_RUN_M past the ramp's near edge (before: walked, and fell, as on
    seed 101 at difficulty 0.25); it is flown."""
    course = terrain.custom([("slope", {"height": 0.27, "width": 2.2}),
                             ("wall", {"height": 0.47, "width": 0.3})], run_m=2.5)
    summary, _, _ = run_on(monkeypatch, course, **{"pilot.planner": "auto"})
    assert summary["success"], summary["failure_reason"]
    assert summary["flights"] == 1
    assert any(": slope" in d and ": walk (" in d for d in summary["decisions"])  # the ramp


def test_auto_stops_before_a_flight_the_charge_cannot_pay_and_says_why(monkeypatch):
    course = terrain.custom([POND], run_m=6.0)
    summary, _, _ = run_on(monkeypatch, course, **{"pilot.planner": "auto",
                                                   "battery.used_fraction": 0.8})
    assert not summary["success"] and summary["flights"] == 0
    why = summary["failure_reason"]
    assert "stop before the gap" in why and "needs about" in why and "reserve" in why
    assert "at the pond" in why  # the judge names the obstacle it stopped at
    assert any(": stop (the flight needs about" in d for d in summary["decisions"])


# -- the landing patch ----------------------------------------------------------------------



def test_a_drop_whose_foot_no_ray_reaches_is_seen_by_its_shadow():
    """Ground mapped at the robot's level up to an edge 0.5 m ahead and nothing hit past it
    to the rays' reach: a drop (its edge found); a few unseen bins, or a step's top hit past
    them, or a first scan's scattered hits are not."""
    from rhex_mj.missions.course import mapread

    cliff = seen_map(lambda x: 0.0 if x < 2.5 else None)
    edge = mapread.unseen_drop(cliff, 2.0, 0.0, 0.6)
    assert edge == pytest.approx(2.5, abs=0.021)
    assert mapread.unseen_drop(cliff, 1.5, 0.0, 0.6) is None  # the edge 1 m off: not yet
    # 0.2 m of shadow, then ground again (a flat's unseen bins, a small step down's shadow)
    assert mapread.unseen_drop(seen_map(lambda x: None if 2.5 <= x < 2.7 else 0.0), 2.0, 0.0,
                               0.6) is None
    # the top of a step up hit 0.8 m past the edge
    assert mapread.unseen_drop(seen_map(lambda x: 0.0 if x < 2.5 else (0.05 if x > 3.3 else None)),
                               2.0, 0.0, 0.6) is None
    # the first scan: a hit every 0.1 m, nothing mapped between
    sparse = seen_map(lambda x: 0.0 if x < 2.5 and round(x / 0.02) % 5 == 0 else None)
    assert mapread.unseen_drop(sparse, 2.0, 0.0, 0.6) is None


def test_a_landing_patch_may_skip_a_bin_or_two_but_not_a_stretch_or_a_hole():
    def flat_but(lo, hi):
        return seen_map(lambda x: None if lo <= x < hi else 0.0)

    assert planner.landing_patch(flat_but(2.5, 2.54), 2.0, 1.3, 0.0, 0.15, 2.0)[0] \
        == pytest.approx(2.0, abs=0.021)  # two bins unseen: still one patch
    start, _ = planner.landing_patch(flat_but(2.5, 2.62), 2.0, 1.3, 0.0, 0.15, 2.0)
    assert start == pytest.approx(2.62, abs=0.021)  # six unseen: the patch starts after them
    holed = flat_but(2.5, 2.54)
    holed.ceiling[holed.bin_of(2.51)] = -0.3  # a ray passed under the ground there: a hole
    assert planner.landing_patch(holed, 2.0, 1.3, 0.0, 0.15, 2.0)[0] > 2.5
    # a likely patch (heading, not landing) takes unseen bins as they come
    sparse = seen_map(lambda x: 0.0 if int(x * 50) % 6 == 0 else None)  # 10 cm unseen runs
    assert planner.landing_patch(sparse, 2.0, 1.3, 0.0, 0.15, 2.0) is None
    assert planner.landing_patch(sparse, 2.0, 1.3, 0.0, 0.15, 2.0, unseen_ok=True) is not None


def _landing_patch_bin_by_bin(tmap, beyond_x, room_m, level, low_m, edge_x):
    """The landing patch as first written: bin by bin, any unseen bin breaking a stretch."""
    from rhex_mj.missions.course import mapread, sensing

    h = tmap.height
    i = max(tmap.bin_of(beyond_x), 0)
    seen = np.flatnonzero(~np.isnan(h[i:]))
    if seen.size == 0:
        return None
    end = i + int(seen[-1]) + 1
    i += int(seen[0])
    run_start, run_z, judged, low = None, None, None, False
    while i < end:
        z = h[i]
        if np.isnan(z) or (run_z is not None and abs(z - run_z) > mapread.FLAT_TOLERANCE_M):
            run_start, run_z = (None, None) if np.isnan(z) else (i, z)
        elif run_z is None:
            run_start, run_z = i, z
        if run_start is not None and (i - run_start + 1) * sensing.BIN_M >= room_m:
            if run_start != judged:
                judged = run_start
                low = run_z < level - low_m and not mapread._smooth(
                    tmap, tmap.bin_of(edge_x) - 5, run_start)
            if not low or (i - run_start + 1) * sensing.BIN_M >= mapread.LOW_PATCH_M:
                return tmap.x0 + run_start * sensing.BIN_M, float(run_z)
        i += 1
    return None


def test_the_vectorised_landing_patch_finds_what_the_bin_by_bin_search_finds(monkeypatch):
    """With no unseen bin allowed inside a patch (and low judged from the take-off level only,
    never taken for ground by what lies past it), the vectorised search gives the first writing's answer on random maps of
    flats, ramps, rough bits, drops and unseen runs."""
    from rhex_mj.missions.course import mapread

    monkeypatch.setattr(mapread, "UNSEEN_IN_PATCH_M", -1.0)
    monkeypatch.setattr(mapread, "BANK_SEEN_SHARE", 2.0)  # never seen enough: the old rule
    monkeypatch.setattr(mapread, "BANK_M", 100.0)  # no bank: low is below the take-off level
    rng = np.random.default_rng(12)
    found = 0
    for _ in range(60):
        pieces, z = [], 0.0
        while sum(len(p) for p in pieces) < 600:
            kind = rng.integers(5)
            n = int(rng.integers(3, 120))
            if kind == 0:  # flat
                pieces.append(np.full(n, z))
            elif kind == 1:  # ramp
                seg = z + np.arange(n) * 0.02 * rng.uniform(-0.2, 0.2)
                pieces.append(seg)
                z = float(seg[-1])
            elif kind == 2:  # rough
                pieces.append(z + rng.uniform(0.0, 0.02, n))
            elif kind == 3:  # a drop or rise
                z += float(rng.choice([-0.4, -0.1, 0.05, 0.3]))
                pieces.append(np.full(n, z))
            else:  # unseen
                pieces.append(np.full(int(rng.integers(1, 10)), np.nan))
        tmap = seen_map(lambda x: None, length=14.0)
        h = np.concatenate(pieces)[:len(tmap.height)]
        tmap.height[:len(h)] = h
        for room in (0.6, 1.3):
            want = _landing_patch_bin_by_bin(tmap, 0.5, room, 0.0, 0.15, 0.3)
            assert planner.landing_patch(tmap, 0.5, room, 0.0, 0.15, 0.3) == want
            found += want is not None
    assert 20 < found < 120  # the maps hold patches to find, and some with none


def test_low_ground_that_ends_in_no_bank_is_landed_on_and_water_between_banks_is_not():
    """Past a cliff down the lower ground (2 m of it, then a gap) is ground: nothing past it
    rises to a bank. A pond's water (0.3 m below the banks, 3 m across) is not landed on."""
    def cliff_then_gap(x):
        if x < 2.0:
            return 0.0
        if 4.0 <= x < 4.2:
            return None  # the gap, unseen
        return -0.5
    start, z = planner.landing_patch(seen_map(cliff_then_gap), 2.05, 1.3, 0.0, 0.15, 2.0)
    assert z == -0.5 and start == pytest.approx(2.05, abs=0.021)
    pond = seen_map(lambda x: -0.3 if 2.0 <= x < 5.0 else 0.0)
    start, z = planner.landing_patch(pond, 2.05, 1.3, 0.0, 0.15, 2.0)
    assert z == 0.0 and start == pytest.approx(5.0, abs=0.021)  # the far bank
    unseen_end = seen_map(lambda x: 0.0 if x < 2.0 else (-0.5 if x < 4.0 else None))
    assert planner.landing_patch(unseen_end, 2.05, 1.3, 0.0, 0.15, 2.0) is None  # not known yet


def test_water_is_judged_from_its_own_bank_not_from_the_take_off_level():
    """Taken off at 0 m, flown up onto 0.8 m ground: a pond in that ground (its water at 0.5 m,
    above the take-off level) is still water, its far bank the landing; a 0.4 m wall's top
    (shorter than a bank) makes the ground past it no water."""
    start, z = planner.landing_patch(seen_map(high_pond, length=14.0), 4.05, 1.3, 0.0, 0.15, 2.0)
    assert z == 0.8 and start == pytest.approx(7.0, abs=0.021)
    wall = seen_map(lambda x: 0.8 if 2.0 <= x < 2.4 else 0.0)
    start, z = planner.landing_patch(wall, 2.05, 1.3, 0.0, 0.15, 2.0)
    assert z == 0.0 and start == pytest.approx(2.4, abs=0.021)
