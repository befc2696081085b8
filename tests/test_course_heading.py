"""The course's heading hold on the ground (``control.heading.HeadingGait``): RHex's left/right
stance-sweep difference, from the yaw the robot measures."""

import math

import mujoco
import numpy as np
import pytest

from rhex_mj.control.gait import Gait
from rhex_mj.control.heading import RECHECK_S, HeadingGait, HeadingGains
from rhex_mj.missions import hybrid
from rhex_mj.missions.course import mission, terrain, walkability
from rhex_mj.missions.spec import MissionSpec
from rhex_mj.paths import MISSIONS_DIR
from rhex_mj.physics.sim import Simulation

START_YAW_DEG = 80.0
"""A robot that lands turned this far (the air has no yaw control in the planar model): the
open clock's self-aligning push along the x slide is gone this close to 90 deg."""


def _walk(gait, seconds=30.0, yaw_deg=START_YAW_DEG):
    """Walk ``gait`` on flat course ground with the course's design from a start yawed
    ``yaw_deg``: the log."""
    course = terrain.custom([], length_m=40.0)
    model = hybrid.compiled_world(MISSIONS_DIR / "course.xml", walkability.course_design(),
                                  course)
    sim = Simulation(model, controllers=[gait])
    sim.data.qpos[sim.index.qpos_yaw] = math.radians(yaw_deg)
    mujoco.mj_forward(sim.model, sim.data)
    gait.start(sim)
    return sim.run(seconds)


@pytest.fixture(scope="module")
def walks():
    return _walk(Gait(walkability.CLOCK)), _walk(HeadingGait(walkability.CLOCK))


def test_the_hold_turns_the_robot_back_to_its_heading_and_keeps_it(walks):
    _, held = walks
    t, yaw = held["t"], held["yaw_deg"]
    after = t >= 5.0
    # back within the gait's own stride-to-stride wobble (a few degrees) in 5 s, and kept there
    assert np.abs(yaw[after]).max() < 8.0
    assert abs(float(np.mean(yaw[t >= 10.0]))) < 3.0
    # and it walks on along the course: most of the open clock's flat-ground speed (~0.8 m/s)
    assert held["x"][-1] > 15.0


def test_without_the_hold_the_open_clock_turns_away(walks):
    open_, held = walks
    yaw = open_["yaw_deg"]
    # the open clock keeps turning: past 90 deg it walks backwards along the x slide
    assert np.abs(yaw).max() > 90.0
    assert open_["x"][-1] < 0.0
    assert np.abs(yaw).max() > 5 * np.abs(held["yaw_deg"][held["t"] >= 5.0]).max()


def test_a_positive_sweep_difference_turns_left():
    """delta > 0 sweeps the right legs farther: the robot turns toward +yaw (left)."""

    class Fixed(HeadingGait):
        def steer(self, yaw, yaw_rate):
            return self.fixed

    means = []
    for delta in (0.2, -0.2):
        g = Fixed(walkability.CLOCK)
        g.fixed = delta
        log = _walk(g, seconds=4.0, yaw_deg=0.0)
        means.append(float(np.mean(log["yaw_deg"][log["t"] >= 1.0])))
    assert means[0] > 1.0 and means[1] < -1.0


def test_steer_is_the_stated_law_within_its_limit():
    g = HeadingGait(gains=HeadingGains(sweep_per_rad=1.0, sweep_per_radps=0.05,
                                       max_sweep_difference_rad=0.6, deadband_rad=0.0))
    assert g.steer(-0.1, 0.0) == pytest.approx(0.1)
    assert g.steer(0.01, 2.0) == pytest.approx(-0.01 - 0.1)
    assert g.steer(-0.2, -1.0) == pytest.approx(0.2 + 0.05)
    assert g.steer(-1.5, 0.0) == pytest.approx(0.6)  # the limit
    # the error wraps: 350 deg of yaw is 10 deg to the right of a 0 heading
    assert g.steer(math.radians(350.0), 0.0) == pytest.approx(math.radians(10.0))


def test_within_the_dead_band_the_clock_is_left_open():
    band = math.radians(10.0)
    g = HeadingGait(gains=HeadingGains(sweep_per_rad=1.0, sweep_per_radps=0.05,
                                       deadband_rad=band), heading=0.0)
    assert g.steer(0.9 * band, 3.0) == 0.0 and g.steer(-0.9 * band, -3.0) == 0.0
    # beyond it, the error past the band's edge
    assert g.steer(-(band + 0.2), 0.0) == pytest.approx(0.2)


def test_the_course_walks_and_walks_on_with_the_hold():
    spec = MissionSpec.load("course", {"course.seed": 0, "course.difficulty": 0.3,
                                       "pilot.planner": "oracle"})
    assert isinstance(mission.course_gait(spec), HeadingGait)
    sim = mission.build(spec)
    seq = sim.mission.sequence
    assert isinstance(seq.gait, HeadingGait)
    assert seq.pilots and all(isinstance(p._walk, HeadingGait) for p in seq.pilots)
    off = MissionSpec.load("course", {"gait.heading_hold": False})
    g = mission.course_gait(off)
    assert type(g) is Gait and g.clock == walkability.CLOCK


# -- gaps: a foot on the near lip yaws the body; the hold must turn it back before the next ------

LIP_STARTS = tuple(round(1.3305 + 0.0035 * i, 4) for i in range(9))
"""Start x (m) of walks at a 0.10 m gap at x = 3 m (``terrain.custom``) whose tripod B meets
the gap with its right front foot on the near lip: the corner pushes that side on and the body
yaws ~2 rad/s for 0.1 s (found by walking 200 starts 1.4-2.1 m before the gap; with the old
hold all nine fall, as 147 and 152 at difficulty 0.25 did)."""
OLD_HOLD = {"gains": HeadingGains(sweep_per_rad=1.0, sweep_per_radps=0.05,
                                  max_sweep_difference_rad=0.6,
                                  deadband_rad=math.radians(10.0)),
            "recheck_s": 0.0}
"""The hold before issue 12's gaps: 1 per radian beyond 10 deg, read at the clock's segment
boundaries only."""


def _gap_walks(width=0.10, **hold):
    """(crossed, largest |yaw| deg) for each of ``LIP_STARTS``: 7 s, over the gap and 1 m past
    it; ``hold``: ``walkability.walk_course``'s ``gains``, ``recheck_s``, ``lock_yaw``."""
    course = terrain.custom([("gap", {"height": -terrain.FLOOR_DEPTH_M, "width": width})])
    end = course.obstacles[0].x1_m
    out = []
    for x0 in LIP_STARTS:
        _, log = walkability.walk_course(course, x0, seconds=7.0, **hold)
        pitch = float(np.abs(log["pitch_deg"]).max())
        out.append((bool(log["x"][-1] > end + 1.0 and pitch <= terrain.UPRIGHT_DEG),
                    float(np.abs(log["yaw_deg"]).max())))
    return out


def test_the_course_hold_walks_over_a_gap_met_with_a_foot_on_its_lip():
    """Measured: the course's hold crosses 8 of the 9 (one, at 1.355, still meets the second
    kick), the old hold none."""
    held = _gap_walks()
    assert sum(crossed for crossed, _ in held) >= 8, held
    old = _gap_walks(**OLD_HOLD)
    assert sum(crossed for crossed, _ in old) <= 1, old
    # the old hold lets the lip's kick grow: it turns the body farther on the way
    assert np.median([y for _, y in old]) > 15.0 > np.median([y for _, y in held])


def test_without_yaw_the_old_hold_crosses_too_so_the_yaw_is_the_cause():
    locked = _gap_walks(lock_yaw=True, **OLD_HOLD)
    assert all(crossed for crossed, _ in locked), locked
    assert max(y for _, y in locked) < 1.0, locked


def test_the_limits_are_measured_with_the_course_hold():
    """``walkability`` walks ``HeadingGains()`` read every ``RECHECK_S``: what ``[gait]`` gives
    the course."""
    g = mission.course_gait(MissionSpec.load("course"))
    assert g.gains == HeadingGains() and g.recheck_s == RECHECK_S
