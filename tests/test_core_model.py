"""Model health, as Menagerie's tests do: every XML compiles and steps cleanly; the robot's
numbers are the thesis's."""

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from rhex_mj.physics.model import LEGS, RobotIndex, load_model
from rhex_mj.paths import ASSETS_DIR, MISSIONS_DIR, ROBOT_XML

XMLS = sorted([*ASSETS_DIR.glob("*.xml"), *MISSIONS_DIR.glob("*.xml")])


def test_there_are_models_to_check():
    names = {p.name for p in XMLS}
    assert {"rhex.xml", "scene.xml"} <= names


@pytest.mark.parametrize("path", XMLS, ids=lambda p: p.name)
def test_xml_steps_2s_with_random_hip_commands(path: Path):
    m = load_model(path)
    d = mujoco.MjData(m)
    if m.nkey:
        mujoco.mj_resetDataKeyframe(m, d, 0)
    idx = RobotIndex.of(m)
    rng = np.random.default_rng(0)
    worst_penetration = 0.0
    for step in range(2000):
        if step % 50 == 0:  # a new random set-speed for every hip, 20 times a second
            speeds = rng.uniform(-15, 15, size=len(LEGS))
            d.ctrl[idx.hip_pos_act] = speeds
            d.ctrl[idx.hip_vel_act] = speeds
        mujoco.mj_step(m, d)
        if d.ncon:
            worst_penetration = max(worst_penetration, -min(c.dist for c in d.contact[: d.ncon]))
    warnings = {w: d.warning[i].number for w, i in
                ((n, int(getattr(mujoco.mjtWarning, n))) for n in dir(mujoco.mjtWarning)
                 if n.startswith("mjWARN_")) if d.warning[i].number}
    assert not warnings, f"MuJoCo warnings: {warnings}"
    assert np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()
    assert worst_penetration < 0.010, f"penetration {worst_penetration * 1000:.1f} mm"


def test_body_and_legs_carry_the_thesis_numbers():
    m = load_model(ROBOT_XML)
    idx = RobotIndex.of(m)
    assert m.body_mass[idx.torso] == pytest.approx(3.15)
    # x roll, y pitch, z yaw (Table 3.2's box formulas): m(W^2+H^2)/12, m(L^2+H^2)/12, m(L^2+W^2)/12 with W = 0.125
    np.testing.assert_allclose(m.body_inertia[idx.torso],
                               [0.0050663, 3.15 * (0.25**2 + 0.07**2) / 12, 3.15 * (0.25**2 + 0.125**2) / 12],
                               rtol=1e-4)
    for b in idx.leg_bodies:
        assert m.body_mass[b] == pytest.approx(0.05184 / 2)
        assert m.body_inertia[b][1] == pytest.approx(6.248e-5 / 2, rel=2e-3)
        assert np.linalg.norm(m.body_ipos[b]) == pytest.approx(0.060, abs=2e-4)  # CoM from the hip
    # hips at +0.125, 0, -0.125 m along x
    xs = sorted({round(float(m.body_pos[b][0]), 4) for b in idx.leg_bodies})
    assert xs == [-0.125, 0.0, 0.125]


def test_root_joints_are_slide_x_slide_z_pitch_yaw_in_that_order():
    m = load_model(ROBOT_XML)
    names = [m.joint(j).name for j in range(4)]
    assert names == ["root_x", "root_z", "root_pitch", "root_yaw"]
    types = [int(m.jnt_type[j]) for j in range(4)]
    assert types == [mujoco.mjtJoint.mjJNT_SLIDE] * 2 + [mujoco.mjtJoint.mjJNT_HINGE] * 2
    np.testing.assert_allclose(m.jnt_axis[:4], [[1, 0, 0], [0, 0, 1], [0, -1, 0], [0, 0, 1]])
    # nose-up positive: a positive pitch lifts the front hip
    d = mujoco.MjData(m)
    d.qpos[2] = math.radians(10)
    mujoco.mj_kinematics(m, d)
    front = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "leg_fl")
    assert d.xpos[front][2] > m.body_pos[1][2]
    # yaw turns about the body z after pitch: the yaw axis tilts with the body
    assert d.xaxis[3] @ d.xmat[1].reshape(3, 3)[:, 2] == pytest.approx(1.0)


def test_legs_collide_as_capsule_chains_and_draw_a_mesh():
    m = load_model(ROBOT_XML)
    idx = RobotIndex.of(m)
    for b in idx.leg_bodies:
        geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == b]
        colliding = [g for g in geoms if m.geom_contype[g] or m.geom_conaffinity[g]]
        drawn = [g for g in geoms if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
        assert len(colliding) >= 5 and all(m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE for g in colliding)
        assert len(drawn) == 1 and m.geom_contype[drawn[0]] == 0 and m.geom_conaffinity[drawn[0]] == 0


def test_mesh_script_regenerates_the_committed_file(tmp_path):
    from rhex_mj.meshes import write_c_leg

    out = write_c_leg(tmp_path / "c_leg.stl")
    assert out.read_bytes() == (ASSETS_DIR / "meshes" / "c_leg.stl").read_bytes()


def test_sensors_and_camera_a_user_expects():
    m = load_model(ROBOT_XML)
    sensors = {m.sensor(i).name for i in range(m.nsensor)}
    assert {"body_pos", "body_quat", "body_linvel", "body_gyro"} <= sensors
    assert {f"contact_{leg}" for leg in LEGS} <= sensors
    cam = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, "side")
    assert cam >= 0 and m.cam_mode[cam] == mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "stand") >= 0
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "thruster") >= 0


def test_hip_torque_is_limited():
    m = load_model(ROBOT_XML)
    idx = RobotIndex.of(m)
    d = mujoco.MjData(m)
    d.ctrl[idx.hip_vel_act] = 100.0  # ask for far more than the motor has
    d.act[idx.hip_act_state] = 3.0
    mujoco.mj_forward(m, d)
    assert np.abs(d.qfrc_actuator[idx.hip_dof]).max() == pytest.approx(2.0)
