"""Where a sensed flight lands (``missions.course.landing``): lower ground past a cliff is
landed on as soon as it is seen long enough, told from a pond's water and a ravine's floor by
their depths below the ground around them (the course's legend); and a flight over a cliff
down costs about what the oracle's flight over it costs."""

from __future__ import annotations

import pytest

from rhex_mj.missions.course import landing, mapread, terrain
from rhex_mj.missions.course import mission as course_mission
from rhex_mj.missions.spec import MissionSpec
from course_maps import high_pond, seen_map

ROOM, STEP_DOWN = 1.3, 0.15  # land_beyond_edge_m + LANDING_ROOM_M; Walkable.step_down_m


def patch(profile, beyond=2.05, length=12.0):
    return landing.patch_to_land(seen_map(profile, length=length), beyond, ROOM, 0.0,
                                 STEP_DOWN, 2.0)


def test_lower_ground_past_a_cliff_is_landed_on_before_its_end_is_seen():
    """2 m of ground 0.5 m down seen past a cliff, nothing beyond: the map's rule waits for its
    end (5.5 m, or no bank past it); the legend says it is neither water (0.3 m down) nor a
    floor (1.0 m down): it is landed on at the cliff's foot."""
    def cliff(x):
        return 0.0 if x < 2.0 else (-0.5 if x < 4.0 else None)
    assert mapread.landing_patch(seen_map(cliff), 2.05, ROOM, 0.0, STEP_DOWN, 2.0) is None
    start, z = patch(cliff)
    assert z == -0.5 and start == pytest.approx(2.05, abs=0.021)
    # a cliff down 1.2 m, one ray's hit on its face 0.99 m above the foot (as a floor would
    # lie): a face's single bin is no ground, the foot is landed on
    start, z = patch(lambda x: 0.0 if x < 2.0 else (-0.21 if x < 2.02 else -1.2))
    assert z == -1.2 and start == pytest.approx(2.05, abs=0.021)


def test_water_and_floors_are_still_not_landed_on():
    """A pond's water (0.3 m below both banks), a ravine's floor (1.0 m down), a pond in ground
    flown up onto (its water 0.3 m below its own bank, not below the take-off level) and a cliff
    down 0.3 m (water's depth: the legend cannot tell) are not landed on; the far bank is."""
    start, z = patch(lambda x: -0.3 if 2.0 <= x < 5.0 else 0.0)
    assert z == 0.0 and start == pytest.approx(5.0, abs=0.021)
    start, z = patch(lambda x: -1.0 if 2.0 <= x < 4.0 else 0.0)
    assert z == 0.0 and start == pytest.approx(4.0, abs=0.021)

    start, z = patch(high_pond, beyond=4.05, length=14.0)
    assert z == 0.8 and start == pytest.approx(7.0, abs=0.021)
    assert patch(lambda x: 0.0 if x < 2.0 else (-0.3 if x < 4.0 else None)) is None


def test_a_pond_past_a_short_drop_is_judged_from_the_ground_before_it():
    """A step down 0.2 m, 1 m of lower ground (too short to land on), a pond cut into it (its
    water 0.5 m below the take-off level but 0.3 m below its bank): the far bank is landed on,
    not the water."""
    def drop_then_pond(x):
        if x < 2.0:
            return 0.0
        return -0.5 if 3.0 <= x < 6.0 else -0.2
    start, z = patch(drop_then_pond, length=14.0)  # the far bank seen 5.5 m (mapread's rule)
    assert z == -0.2 and start == pytest.approx(6.0, abs=0.021)


def test_past_a_drop_the_pilot_lands_where_the_oracle_would_behind_a_wall_into_the_patch():
    """Past a cliff down 0.5 m the patch is seen from 2.7 m on (its shadow from the edge at 2.0
    unseen): the landing is land_beyond_edge_m (0.8 m) past the edge, as the oracle's (before:
    LAND_INTO_PATCH_M into the patch, 3.1 m); behind a wall (its top 2.0-2.3 m, its shadow to
    3.0 m) it stays LAND_INTO_PATCH_M into the patch."""
    keys = type("Keys", (), {"land_beyond_edge_m": 0.8})

    def flight(edge):
        return {"beyond": edge + 0.05, "edge": edge, "ref": 0.0, "smooth_from": edge,
                "x": edge - 0.5}
    cliff = seen_map(lambda x: 0.0 if x < 2.0 else (None if x < 2.7 else -0.5))
    x, z = landing.landing_point(cliff, flight(2.0), keys, STEP_DOWN)
    assert z == -0.5 and x == pytest.approx(2.8, abs=0.021)
    wall = seen_map(lambda x: 0.0 if x < 2.0 else (0.5 if x < 2.3 else (None if x < 3.0 else 0.0)))
    x, z = landing.landing_point(wall, flight(2.3), keys, STEP_DOWN)
    assert z == 0.0 and x == pytest.approx(3.0 + landing.LAND_INTO_PATCH_M, abs=0.021)
    # a deep cliff's long shadow (2.5 m): still past the edge, on the flat laid after it
    deep = seen_map(lambda x: 0.0 if x < 2.0 else (None if x < 4.5 else -1.2))
    x, z = landing.landing_point(deep, flight(2.0), keys, STEP_DOWN)
    assert z == -1.2 and x == pytest.approx(2.8, abs=0.021)
    # a ramp down read as a drop (its surface seen 2.0-3.5 m), or a hole seen in the shadow:
    # no shadow, into the patch as before
    ramp = seen_map(lambda x: 0.0 if x < 2.0 else (-0.5 * (x - 2.0) / 1.5 if x < 3.5 else -0.5))
    x, _ = landing.landing_point(ramp, flight(2.0), keys, STEP_DOWN)
    assert x >= 3.5 + landing.LAND_INTO_PATCH_M - 0.021
    holed = seen_map(lambda x: 0.0 if x < 2.0 else (-1.0 if 2.3 <= x < 2.32 else
                                                    (None if x < 2.7 else -0.5)))
    x, _ = landing.landing_point(holed, flight(2.0), keys, STEP_DOWN)
    assert x == pytest.approx(2.7 + landing.LAND_INTO_PATCH_M, abs=0.021)


def test_a_flight_over_a_cliff_down_costs_about_the_oracles(monkeypatch):
    """A cliff down 0.5 m: ``auto`` (its landing found by its own rays) spends no more than 5 %
    over the oracle's charge (told the course); before the legend it cruised on over the lower
    ground until 5.5 m of it was seen, came back, and spent 1.7 times the oracle's (1.18 times
    with the legend, landing into the patch past the drop's shadow)."""
    course = terrain.custom([("cliff", {"height": -0.5, "width": 0.0})], run_m=6.0)
    monkeypatch.setattr(course_mission, "course_of", lambda spec: course)
    spent = {}
    for name in ("auto", "oracle"):
        spec = MissionSpec.load("course", {"course.length_m": course.length_m,
                                           "pilot.planner": name})
        summary, _, _ = course_mission.run(spec)
        assert summary["success"], summary["failure_reason"]
        assert summary["flights"] == 1
        spent[name] = summary["energy_j"]
    assert spent["auto"] < 1.05 * spent["oracle"]
