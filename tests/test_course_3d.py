"""The course on the 3D robot (``robot.model = "3d"``): the free joint, ``RollKeeper`` beside the
planar pilot in the air, ``SteeredGait`` on the ground, the course's rangefinders and contact
sensors in the model, and the course's watch reading the 3D attitude."""

import math

import mujoco
import numpy as np
import pytest

from rhex_mj.control.attitude import RollKeeper, SteeredGait
from rhex_mj.missions.course import mission
from rhex_mj.missions.course.sensing import RANGEFINDERS
from rhex_mj.missions.spec import MissionSpec
from rhex_mj.physics.model import LEGS
from rhex_mj.physics.model3d import quat_from_euler
from rhex_mj.physics.sim3d import Simulation3D

COURSE = {"course.seed": 5, "course.difficulty": 0.3, "pilot.planner": "auto"}
"""A low-difficulty development course that needs flights."""
CHARGE_TOLERANCE = 0.10
"""The 3D run's charge within this share of the planar run's: the same flights, the same
walking; only roll, sideways drift and the attitude loops' small differences apart (measured:
0.2825 against 0.2824 of the charge, three flights each)."""


def _spec(model, **more):
    return MissionSpec.load("course", {**COURSE, "robot.model": model, **more})


@pytest.fixture(scope="module")
def runs():
    return {m: mission.run(_spec(m)) for m in ("planar", "3d")}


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


def test_a_low_difficulty_course_in_3d_finishes_level_and_pays_as_the_planar_one(runs):
    planar, _, _ = runs["planar"]
    summary, log, sim = runs["3d"]
    assert planar["success"], planar["failure_reason"]
    assert summary["success"], summary["failure_reason"]
    assert summary["final_x_m"] >= summary["course_length_m"]
    assert summary["flights"] == planar["flights"] >= 1
    ok = sim.mission.spec.success
    roll = np.abs(log["roll_deg"])
    flying = log["phase"] >= 2
    flying &= log["phase"] <= 6
    # roll kept small: level on average, within the in-flight limit in the air, and the gait's
    # rocking (a tripod lands on one side each stride) within the ground's tip limit
    assert float(np.mean(roll)) < 3.0
    assert roll[flying].max() < ok.max_abs_roll_in_flight_deg
    assert roll.max() < ok.max_abs_roll_deg
    assert np.abs(log["y"]).max() < 1.0  # on the 3 m wide course, far from its sides
    used3, used2 = summary["battery_used_fraction"], planar["battery_used_fraction"]
    assert abs(used3 - used2) <= CHARGE_TOLERANCE * used2
