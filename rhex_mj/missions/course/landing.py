"""Where a sensed flight lands (issue 12): the landing point the ``auto`` and ``fly`` planners'
pilot heads for, read from the planner's own terrain map (``sensing.TerrainMap``) alone, and
lower ground past a cliff told from water by the course's legend. ``planner`` plans its
flights with ``landing_point``; split out of it to keep the deciding and the landing apart.

- Until the landing patch is seen the pilot heads for the likely one (flat where seen, unseen
  bins between) and is kept ``PROVISIONAL_LEAD_M`` short of reaching its target, so it closes
  in slowly and never descends onto ground not yet seen; it lands ``LAND_INTO_PATCH_M`` into
  a patch whose start lies past the obstacle's far edge plus ``land_beyond_edge_m`` (a wall's
  shadow), not that again past it.
- Lower ground: ``mapread.landing_patch`` lands on a flat stretch more than a step down below
  the ground flown from only once it is seen to run ``mapread.LOW_PATCH_M`` (5.5 m) or to end
  in no bank, as rays cannot tell a pond's water from lower ground. Past a cliff down that is
  seen only once the robot has cruised on over the lower ground and its rays reach the next
  feature: the pilot passes the landing point and comes back. On seed 102 at difficulty 0.25
  (a cliff down 0.52 m) ``auto`` cruised 7.2 s against the oracle's 3.4 s over the same cliff
  (36.7 kJ in all against 23.9 kJ): it headed for x = 10.8 and landed at 9.7; seeds 113/0.5
  and 119/0.25 lost the same 3-4 s. But the course's legend says where water and floors lie
  (prior knowledge of the region, as the 5.5 m is): a pond's water ``terrain.WATER_BELOW_M``
  below its banks, the floor of a gap, a ravine or a pond ``terrain.FLOOR_DEPTH_M`` below the
  ground around it. A low flat stretch that no ground seen in the ``BANK_BACK_M`` before it,
  nor the ground flown from, stands either of those above (within ``LEGEND_TOLERANCE_M``) is
  neither: it is landed on as soon as it is seen long enough (``patch_to_land``). With it
  102/0.25 costs 24.4 kJ.
- The patch past a drop is first seen beyond the drop's shadow (the lower ground under the
  edge, that no ray reaches until the body is over it): landed on ``LAND_INTO_PATCH_M`` into
  it (as behind a wall) the pilot headed 0.3 m past the oracle's landing point, then back as
  the shadow was seen (a cliff down 0.5 m, ``terrain.custom``: 3.6 s of cruise against the
  oracle's 2.6 s, 22.5 kJ against 19.1 kJ). The course lays flat ground past every feature
  (``SHADOW_FLAT_M``): past a drop it lands ``land_beyond_edge_m`` past the edge, as the
  oracle does, in the shadow if need be (seen by the time the body is over it; its height is
  read from the map as the pilot descends): 17.5 kJ; 1.2 m down 31.8 -> 25.2 kJ (the oracle's
  21.4: the patch is seen late, after the pilot has sped on towards the provisional point).
"""

from __future__ import annotations

import math

import numpy as np

from rhex_mj.missions.course import sensing
from rhex_mj.missions.course.mapread import FLAT_TOLERANCE_M, landing_patch, last_seen_x
from rhex_mj.missions.course.terrain import FLOOR_DEPTH_M, WATER_BELOW_M

LANDING_ROOM_M = 0.5
"""A landing patch runs at least this far past the landing point."""
AHEAD_OF_SEEN_M = 1.0
"""Until a landing patch is seen, the landing point is kept this far past the last ground seen,
so the pilot cruises on (its rays mapping ahead) instead of sinking into the unknown."""
PROVISIONAL_LEAD_M = 0.4
"""Until its landing patch is seen, a flight's landing point is kept at least this far ahead of
the body (more than the pilot's ``hover_tolerance_m``), so the pilot closes on it slowly and
never descends onto ground not yet seen (module doc)."""
LAND_INTO_PATCH_M = 0.4
"""A landing patch that starts past the obstacle's far edge plus ``land_beyond_edge_m`` (the
unseen shadow behind a wall) is landed on this far into it."""
SHADOW_FLAT_M = 1.6
"""The course lays at least this much flat after every feature (``terrain.MIN_RUN_M`` times
0.8): a landing ``land_beyond_edge_m`` past a drop's edge, with ``LANDING_ROOM_M`` past it,
lies on it however long the drop's unseen shadow."""
FACE_M = 0.1
"""A drop's face is hit by the rays within this of its edge (the map's bins by where a ray
ended)."""
DROP_SHADOW_M = 0.15
"""A landing patch this far below the ground flown from and the last ground seen before its
shadow (the legs' step down) lies past a drop (``drop_shadow``)."""
BANK_BACK_M = 2.5
"""The ground seen this far before a low flat stretch is what a pond or a ravine would be cut
into: the course lays at least 1.6 m of flat before each feature, and a pond's water starts
right at its bank."""
LEGEND_TOLERANCE_M = 0.03
"""A low stretch within this of a pond's water depth or a floor's depth below ground seen
before it may be water or a floor (the map's bins on flat ground are exact to millimetres; a
pond cut into a rough patch's 1-11 cm bumps still has bins of its bank at the bank's height):
a cliff that deep (0.27-0.33 m, 0.97-1.03 m) is landed past as before."""


def legend_rules_out_water(tmap: sensing.TerrainMap, start_x: float, z: float,
                           ref: float) -> bool:
    """True where the flat stretch at height ``z`` starting at ``start_x`` can be neither a
    pond's water nor a gap's or ravine's floor: no flat ground seen in the ``BANK_BACK_M``
    before it, nor ``ref`` (the ground flown from), stands ``WATER_BELOW_M`` or
    ``FLOOR_DEPTH_M`` above it within ``LEGEND_TOLERANCE_M``."""
    lo, hi = tmap.bin_of(start_x - BANK_BACK_M), tmap.bin_of(start_x)
    before = tmap.height[max(lo, 0):max(hi, 0)]
    # ground: a bin level with a neighbour (a face's hits, one bin each, are not; a cliff down
    # 1.2 m showed one at 0.99 m above its foot, as a ravine's floor lies)
    flat = np.zeros(len(before), dtype=bool)
    level = np.abs(np.diff(before)) <= FLAT_TOLERANCE_M  # NaN compares False
    flat[1:] |= level
    flat[:-1] |= level
    above = np.append(before[flat], ref) - z
    return not any(np.any(np.abs(above - depth) < LEGEND_TOLERANCE_M)
                   for depth in (WATER_BELOW_M, FLOOR_DEPTH_M))


def patch_to_land(tmap: sensing.TerrainMap, beyond_x: float, room_m: float, ref: float,
                  low_m: float, edge_x: float) -> tuple[float, float] | None:
    """(start x, height) of the first flat stretch to land on beyond ``beyond_x``: the map's
    (``mapread.landing_patch``), or an earlier one on low ground that the legend says is
    neither water nor a floor (``legend_rules_out_water``; module doc)."""
    patch = landing_patch(tmap, beyond_x, room_m, ref, low_m, edge_x)
    first = landing_patch(tmap, beyond_x, room_m, ref, math.inf, edge_x)  # low or not
    if first is None or (patch is not None and patch[0] <= first[0]):
        return patch
    return first if legend_rules_out_water(tmap, first[0], first[1], ref) else patch


def drop_shadow(tmap: sensing.TerrainMap, edge_x: float, start_x: float, z: float,
                ref: float) -> bool:
    """The stretch between a drop's edge (``edge_x``) and a landing patch at ``z`` starting at
    ``start_x`` is the drop's shadow, the patch's own ground: the patch lies ``DROP_SHADOW_M``
    below the ground flown from (``ref``) and the last ground seen before the edge, and nothing
    was seen between but the drop's face (hits within ``FACE_M`` of the edge, above the patch)
    and the patch's own ground: a ramp down read as a drop shows its surface there, a hole its
    floor."""
    lo, hi = tmap.bin_of(edge_x), tmap.bin_of(start_x)
    if hi - lo < 1 or lo < 1 or z > ref - DROP_SHADOW_M:
        return False
    back = tmap.height[max(lo - 5, 0):lo + 1]
    seen_back = back[np.isfinite(back)]
    if seen_back.size == 0 or seen_back[-1] < z + DROP_SHADOW_M:
        return False
    face = lo + 1 + int(round(FACE_M / sensing.BIN_M))
    past_face, at_face = tmap.height[face:hi], tmap.height[lo + 1:face]
    past_face, at_face = past_face[np.isfinite(past_face)], at_face[np.isfinite(at_face)]
    return bool(np.all(np.abs(past_face - z) <= FLAT_TOLERANCE_M)
                and not np.any(at_face < z - FLAT_TOLERANCE_M))


def landing_point(tmap: sensing.TerrainMap, flight: dict, keys, low_m: float
                  ) -> tuple[float, float | None]:
    """Where a flight lands (x), and the ground there (None: no landing patch seen yet, the x
    only where to head for). ``flight`` is the planner's record of it (``beyond``: where the
    patch may start, ``edge``: the last obstacle's far edge, ``ref``: the ground flown from,
    ``smooth_from``: where a ramp down would leave it, ``x``: the body now); ``keys`` the
    pilot's parameters; ``low_m`` the legs' step down."""
    beyond, room = flight["beyond"], keys.land_beyond_edge_m + LANDING_ROOM_M
    patch = patch_to_land(tmap, beyond, room, flight["ref"], low_m, flight["smooth_from"])
    if patch is not None:
        start, z = patch
        edge = flight["edge"]
        if (keys.land_beyond_edge_m + LANDING_ROOM_M <= SHADOW_FLAT_M
                and drop_shadow(tmap, edge, start, z, flight["ref"])):  # where the oracle lands
            return edge + keys.land_beyond_edge_m, z
        return max(start + LAND_INTO_PATCH_M, min(start + keys.land_beyond_edge_m,
                                                  edge + keys.land_beyond_edge_m)), z
    likely = landing_patch(tmap, beyond, room, flight["ref"], low_m, flight["smooth_from"],
                           unseen_ok=True)
    head = (likely[0] + keys.land_beyond_edge_m if likely is not None
            else max(beyond, last_seen_x(tmap)) + AHEAD_OF_SEEN_M)
    return max(head, flight["x"] + PROVISIONAL_LEAD_M), None
