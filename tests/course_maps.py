"""Test helpers: a course terrain map filled from a height profile, as if every bin were seen
(``seen_map``, used by tests/test_course.py and tests/test_course_planner.py), and the map the
course robot's own rays make walking a course open loop (``walked_scans``,
tests/test_mapread.py)."""

from rhex_mj.control.gait import Gait
from rhex_mj.missions import hybrid
from rhex_mj.missions.course import sensing, terrain, walkability
from rhex_mj.paths import MISSIONS_DIR
from rhex_mj.physics.sim import Simulation


def high_pond(x):
    """A profile: taken off at 0 m, ground 0.8 m up from x = 2, a pond in it from 4 to 7 (its
    water at 0.5 m, above the take-off level), its far bank at 0.8 m."""
    if x < 2.0:
        return 0.0
    if x < 4.0:
        return 0.8
    return 0.5 if x < 7.0 else 0.8


def seen_map(profile, x0=-1.0, length=12.0) -> sensing.TerrainMap:
    """A ``TerrainMap`` from ``profile(x) -> height or None`` at every bin's centre."""
    tmap = sensing.TerrainMap(x0, length)
    for i in range(len(tmap.height)):
        x = x0 + (i + 0.5) * sensing.BIN_M
        z = profile(x)
        if z is not None:
            tmap.height[i], tmap.x_at_top[i], tmap.x_lo[i], tmap.x_hi[i] = z, x, x, x
    return tmap


def walked_scans(course: terrain.Course, until_x: float, max_s: float = 30.0):
    """Walk the course robot open loop (the course gait) on ``course``, mapping its rangefinders
    scan by scan as the sensing planner does; yields (pose, map) after each scan until the body
    centre passes ``until_x`` (the map is the same object, grown)."""
    model = hybrid.compiled_world(MISSIONS_DIR / "course.xml", walkability.course_design(), course)
    gait = Gait(walkability.CLOCK)
    sim = Simulation(model, controllers=[gait])
    gait.start(sim)
    rig = sensing.SensorRig(model)
    tmap = sensing.TerrainMap(-terrain.BEHIND_START_M, course.length_m + terrain.RUN_OUT_M
                              + terrain.BEHIND_START_M)
    while sim.time < max_s:
        sim.advance(rig.every_steps)
        view = rig.view(sim.data.sensordata, sim.time)
        tmap.add(view)
        pose = view.pose()
        if pose[0] > until_x:
            return
        yield pose, tmap
