"""Reading the sensing planner's map (``mapread.slope_deg``, ``sensing.detect_ahead``): a ramp
down is read as a ramp of its own angle from the rays' sparse hits, across the stretches the
rays skip, while a drop (a step or cliff down, its foot in its shadow) never reads as a ramp; a
ramp up keeps its angle; rough ground's bumps never read as a ramp and the stretch is as high
as its highest bump seen. Maps made by the course robot's own rays walking a course
(``course_maps.walked_scans``) and maps filled by hand."""

from __future__ import annotations

import math

import pytest

from course_maps import seen_map, walked_scans
from rhex_mj.missions.course import mapread, planner, sensing, terrain


def _readings(kind: str, height: float, width: float = 0.0):
    """(distance to the near edge, detection, slope_deg) at each scan of an open-loop walk up to
    0.2 m before the feature, where something is detected within ``planner.DECIDE_M``."""
    course = terrain.custom([(kind, {"height": height, "width": width})], run_m=3.0)
    ob = course.obstacles[0]
    out = []
    for pose, tmap in walked_scans(course, ob.x0_m - 0.2):
        level = sensing.ground_level(tmap, pose[0])
        det = sensing.detect_ahead(tmap, pose, level)
        if det is not None and det.distance_m <= planner.DECIDE_M:
            out.append((det.distance_m, det, mapread.slope_deg(tmap, det, level)))
    return out


# the dev courses' ramps down auto flew as drops: 0.25/103 (7.2 deg), 0.75/107 (13.8, 13.0 deg)
RAMPS_DOWN = [(-0.377, 2.97), (-0.695, 2.82), (-0.432, 1.87)]


@pytest.mark.parametrize("height, width", RAMPS_DOWN)
def test_a_ramp_down_seen_by_the_rays_reads_as_a_ramp_of_its_own_angle(height, width):
    """Seen from in front, a ramp down shows a point or two of itself across long unseen
    stretches at first (too little to tell: NaN), never an edge; by the time the planner must
    decide on a maybe-ramp (``planner.COMMIT_RAMP_M``) it reads as a ramp, within 0.5 deg."""
    true = math.degrees(math.atan2(-height, width))
    readings = _readings("slope", height, width)
    assert readings, "nothing detected"
    edges = [(round(d, 2), det) for d, det, angle in readings if angle is None]
    assert not edges, f"read as an edge at {edges[:3]}"
    angles = [(d, angle) for d, _, angle in readings if not math.isnan(angle)]
    assert angles and max(d for d, _ in angles) >= planner.COMMIT_RAMP_M, readings[-1]
    assert all(angle == pytest.approx(true, abs=0.5) for _, angle in angles), angles


DROPS = [("step", -0.07), ("step", -0.12), ("step", -0.2), ("cliff", -0.4), ("cliff", -0.6),
         ("cliff", -1.0)]


@pytest.mark.parametrize("kind, height", DROPS)
def test_a_drop_seen_by_the_rays_never_reads_as_a_ramp(kind, height):
    """A step or cliff down, its foot in the shadow of its edge: no scan reads it as a ramp (at
    most too little seen, NaN), and its depth is the true one once a floor is seen."""
    readings = _readings(kind, height)
    assert readings, "nothing detected"
    ramps = [(round(d, 2), angle) for d, _, angle in readings
             if angle is not None and not math.isnan(angle)]
    assert not ramps, f"read as a ramp at {ramps[:3]}"
    complete = [det for _, det, _ in readings if det.height_complete]
    assert complete and all(det.height_m == pytest.approx(height, abs=0.005) for det in complete)


def _sparse_ramp(points, foot_z, foot_from, x0=-1.0):
    """A ramp down seen as the rays see it: level ground to 2.0, the ramp's points at the xs
    given (on a 7 deg line from 2.0), nothing else until its foot (``foot_z``) from
    ``foot_from`` on."""
    slope = math.tan(math.radians(7.0))
    bins = {round((x - x0) / sensing.BIN_M - 0.5) for x in points}

    def profile(x):
        if x < 2.0:
            return 0.0
        if x >= foot_from:
            return foot_z
        if round((x - x0) / sensing.BIN_M - 0.5) in bins:
            return -(x - 2.0) * slope
        return None
    return seen_map(profile, x0=x0)


def test_a_ramp_is_read_across_the_stretches_the_rays_skip_and_an_edge_is_not():
    det = sensing.Detection(0.8, 2.0, -0.4, True, None)
    # one point of the ramp and its foot far on (0.25/103 at 0.8 m): too little to tell, no edge
    first = _sparse_ramp([2.55], -0.4, 2.0 + 0.4 / math.tan(math.radians(7.0)) + 0.1)
    assert math.isnan(mapread.slope_deg(first, det, 0.0))
    # two points of it 4 cm apart (4.9 mm between them, 0.25/134): no floor, still too little
    two = _sparse_ramp([2.55, 2.59], -0.4, 2.0 + 0.4 / math.tan(math.radians(7.0)) + 0.1)
    assert math.isnan(mapread.slope_deg(two, det, 0.0))
    # points 5-25 cm apart down to 2.9 m, its foot past the line's end: a 7 deg ramp
    seen = [2.05, 2.11, 2.15, 2.3, 2.37, 2.6, 2.66, 2.9]
    ramp = _sparse_ramp(seen, -0.4, 2.0 + 0.4 / math.tan(math.radians(7.0)) + 0.1)
    assert mapread.slope_deg(ramp, det, 0.0) == pytest.approx(7.0, abs=0.1)
    # the same points, then ground 0.4 m down 0.2 m on: an edge past the ramp
    assert mapread.slope_deg(_sparse_ramp(seen, -0.4, 3.1), det, 0.0) is None
    # ... or 0.12 m further down 0.3 m past its last point (22 deg: gentler than a face, steeper
    # than the ramp the rays passed above)
    assert mapread.slope_deg(_sparse_ramp(seen[:-1], -0.2, 2.96), det, 0.0) is None
    # a drop seen across its shadow: level, then its floor (two bins at one height)
    cliff = seen_map(lambda x: 0.0 if x < 2.0 else (-0.3 if x > 2.9 else None))
    assert mapread.slope_deg(cliff, det, 0.0) is None
    # a floor seen below the level with lower ground further on (a step down, then a cliff):
    # not one line through the level's edge
    steps = seen_map(lambda x: 0.0 if x < 2.0 else (-0.1 if x < 2.6 else -0.4))
    assert mapread.slope_deg(steps, det, 0.0) is None


# -- rises: ramps up, and rough ground's bumps -----------------------------------------------------

@pytest.mark.parametrize("height, width", [(0.2, 2.79), (0.277, 2.16), (0.4, 2.0)])
def test_a_ramp_up_seen_by_the_rays_reads_as_a_ramp_of_its_own_angle(height, width):
    true = math.degrees(math.atan2(height, width))
    readings = _readings("slope", height, width)
    assert not [d for d, _, angle in readings if angle is None]
    angles = [angle for d, _, angle in readings if not math.isnan(angle)]
    assert angles and all(angle == pytest.approx(true, abs=0.5) for angle in angles)


@pytest.mark.parametrize("height, width", [(0.06, 2.0), (0.083, 2.5)])
def test_rough_grounds_bumps_never_read_as_a_ramp(height, width):
    """A rounded bump's flank rises 15-22 deg and tops out within a few centimetres: a step to
    the legs, never a ramp (1.0/0 read its 0.083 m bumps as a 22 deg ramp, 0.75/114 its 0.05 m
    ones as a 15.6 deg one)."""
    readings = _readings("rough", height, width)
    assert readings
    ramps = [(round(d, 2), angle) for d, _, angle in readings
             if angle is not None and not math.isnan(angle)]
    assert not ramps, f"read as a ramp at {ramps[:3]}"


def _bumps(until):
    """Level ground with bumps 0.04, 0.065 and 0.05 m high from 3 m, seen up to ``until``."""
    bumps = [(3.0, 3.2, 0.04), (3.45, 3.7, 0.065), (3.95, 4.2, 0.05)]

    def profile(x):
        if x > until:
            return None
        return next((z for a, b, z in bumps if a <= x < b), 0.0)
    return seen_map(profile)


def test_rough_ground_is_as_high_as_its_highest_bump_seen():
    # all of it seen, its end too: its highest bump
    det = sensing.detect_ahead(_bumps(8.0), (2.0, 0.0, 0.0), 0.0)
    assert det.up and det.height_m == pytest.approx(0.065) and det.width_m < sensing.BUMP_M
    # seen to its second bump: that bump over the mean share of the stretch a bump stands
    det = sensing.detect_ahead(_bumps(3.8), (2.0, 0.0, 0.0), 0.0)
    assert det.height_m == pytest.approx(0.065 / sensing.BUMP_SHARE)
    # ... but from among its bumps (the first one behind the body), the highest seen: a take-off
    # from among bumps falls (0.5/112, 0.5/108 with the share applied there)
    det = sensing.detect_ahead(_bumps(3.8), (3.25, 0.0, 0.0), 0.0)
    assert det.up and det.height_m == pytest.approx(0.065)
    # a lone bump, level ground seen past it: itself
    lone = seen_map(lambda x: 0.05 if 3.0 <= x < 3.2 else 0.0)
    assert sensing.detect_ahead(lone, (2.0, 0.0, 0.0), 0.0).height_m == pytest.approx(0.05)
