"""The course on the 3D robot (``robot.model = "3d"``): the free joint, ``RollKeeper`` beside the
planar pilot in the air, ``SteeredGait`` on the ground, the course's rangefinders and contact
sensors in the model, and the course's watch reading the 3D attitude."""

import math

import mujoco
import numpy as np
import pytest

from rhex_mj.control.attitude import RollKeeper, SteeredGait
from rhex_mj.missions.course import mission, terrain, walkability
from rhex_mj.missions.course.sensing import RANGEFINDERS
from rhex_mj.missions.spec import MissionSpec
from rhex_mj.physics.model import LEGS
from rhex_mj.physics.model3d import quat_from_euler
from rhex_mj.physics.sim3d import Simulation3D

COURSE = {"course.seed": 0, "course.difficulty": 0.3, "pilot.planner": "auto"}
"""A low-difficulty development course that needs flights (a pond, a wall, a cliff)."""
SAME_FLIGHTS = {"course.seed": 4, "course.difficulty": 0.3, "pilot.planner": "fly"}
"""A course on which both robots fly the same obstacles (``fly`` flies every one it senses), so
their charges compare: the same flights, the same walking between them."""
CHARGE_TOLERANCE = 0.20
"""The 3D run's charge within this share above or below the planar run's. Measured on
``SAME_FLIGHTS``: 0.5774 against 0.5201 of the charge (+11 %; seed 3: +16 %): the 3D robot
carries its roll vanes and holds its roll and heading in the air."""


def _spec(model, **more):
    return MissionSpec.load("course", {**COURSE, "robot.model": model, **more})


@pytest.fixture(scope="module")
def runs():
    return {m: mission.run(MissionSpec.load("course", {**SAME_FLIGHTS, "robot.model": m}))
            for m in ("planar", "3d")}


def test_the_3d_course_has_the_rangefinders_contacts_and_its_controllers():
    sim = mission.build(_spec("3d"))
    m = sim.model
    assert isinstance(sim, Simulation3D)
    assert m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    for name in (*RANGEFINDERS, *(f"contact_{leg}" for leg in LEGS)):
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name) >= 0, name
    assert any(isinstance(c, RollKeeper) for c in sim.controllers)
    assert isinstance(sim.mission.sequence.gait, SteeredGait)


@pytest.mark.parametrize("roll, pitch, yaw, says", [
    (50.0, 0.0, 0.0, "tipped sideways"), (-50.0, 0.0, 0.0, "tipped sideways"),
    (0.0, 65.0, 0.0, "fell over (pitch +65"), (0.0, -65.0, 0.0, "fell over (pitch -65"),
    (0.0, 0.0, 100.0, "turned away (yaw +100"), (20.0, 10.0, 0.0, None)])
def test_the_watch_reads_the_3d_attitude_from_the_quaternion(roll, pitch, yaw, says):
    sim = mission.build(_spec("3d"))
    q = sim.index.qpos_quat
    sim.data.qpos[q:q + 4] = quat_from_euler(*(math.radians(a) for a in (roll, pitch, yaw)))
    mujoco.mj_forward(sim.model, sim.data)
    watch = sim.mission.watch
    watch.update(sim, sim.step)
    if says is None:
        assert watch.failure is None
    else:
        assert watch.failure is not None and watch.failure.startswith(says), watch.failure


def test_a_low_difficulty_course_in_3d_finishes_level_on_its_own_sensing():
    summary, log, sim = mission.run(_spec("3d"))
    assert summary["success"], summary["failure_reason"]
    assert summary["final_x_m"] >= summary["course_length_m"]
    assert summary["flights"] >= 1
    ok = sim.mission.spec.success
    roll = np.abs(log["roll_deg"])
    flying = (log["phase"] >= 3) & (log["phase"] <= 5)  # climb, cruise, descend
    # roll kept small: level on average, within the in-flight limit in the air, and the gait's
    # rocking (a tripod lands on one side each stride) within the ground's tip limit
    assert float(np.mean(roll)) < 3.0
    assert roll[flying].max() < ok.max_abs_roll_in_flight_deg
    assert roll.max() < ok.max_abs_roll_deg
    assert np.abs(log["y"]).max() < 1.0  # on the 3 m wide course, far from its sides


def test_the_same_flights_in_3d_cost_the_planar_charge_within_the_tolerance(runs):
    planar, _, _ = runs["planar"]
    summary, _, _ = runs["3d"]
    assert planar["success"], planar["failure_reason"]
    assert summary["success"], summary["failure_reason"]
    assert [o["crossed_by"] for o in summary["obstacles"]] == \
        [o["crossed_by"] for o in planar["obstacles"]]
    assert summary["flights"] == planar["flights"] >= 3
    used3, used2 = summary["battery_used_fraction"], planar["battery_used_fraction"]
    assert abs(used3 - used2) <= CHARGE_TOLERANCE * used2


def test_the_3d_walkable_limits_hold_and_the_next_size_fails():
    """``walkability.WALKABLE_3D``: every start crosses at each limit, some start fails just past
    it; each is at most the planar robot's (it can roll where the planar one cannot)."""
    result = walkability.measure(walkability.WALKABLE_3D, model="3d")
    assert set(result) == set(walkability.BEYOND_3D)
    for limit, (at, beyond) in result.items():
        assert at, f"{limit}: a start failed at the 3D limit"
        assert beyond, f"{limit}: every start crossed past the 3D limit"
    for limit in walkability.BEYOND_3D:
        assert getattr(walkability.WALKABLE_3D, limit) <= getattr(terrain.WALKABLE, limit)


def test_the_3d_course_senses_within_the_3d_limits():
    sim = mission.build(_spec("3d"))
    assert sim.mission.sequence.limits == walkability.WALKABLE_3D
    assert mission.build(_spec("planar")).mission.sequence.limits == terrain.WALKABLE
