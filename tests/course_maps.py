"""Test helper: a course terrain map filled from a height profile, as if every bin were seen
(used by tests/test_course.py and tests/test_course_planner.py)."""

from rhex_mj.missions.course import sensing


def seen_map(profile, x0=-1.0, length=12.0) -> sensing.TerrainMap:
    """A ``TerrainMap`` from ``profile(x) -> height or None`` at every bin's centre."""
    tmap = sensing.TerrainMap(x0, length)
    for i in range(len(tmap.height)):
        x = x0 + (i + 0.5) * sensing.BIN_M
        z = profile(x)
        if z is not None:
            tmap.height[i], tmap.x_at_top[i], tmap.x_lo[i], tmap.x_hi[i] = z, x, x, x
    return tmap
